# asyncscan simulation on one host: a Zenoh router, the center and four simulated robots.
#
#   export ASYNCSCAN_API_TOKEN=$(python3 -c 'import secrets; print(secrets.token_urlsafe(32))')
#   docker compose -f deploy/docker-compose.yml up --build
#   curl -H "Authorization: Bearer $ASYNCSCAN_API_TOKEN" http://127.0.0.1:8000/mission
#
# Variables (shell environment or deploy/.env): ASYNCSCAN_API_TOKEN (required), SEED (scene seed,
# default 0), TIME_SCALE (simulated seconds per wall second, default 5), MISSION (mission id, default
# sim). See deploy/README.md.
#
# No --epoch is passed: each process takes its own start time as simulated t = 0, so the robots'
# clocks lag the center's by their start-up delay (a few seconds x TIME_SCALE). README.md shows how
# to share one epoch.
name: asyncscan

x-asyncscan: &asyncscan
  image: asyncscan:latest
  build:
    context: ..
    dockerfile: deploy/Dockerfile
  restart: "no"
  init: true
  stop_signal: SIGINT
  stop_grace_period: 15s
  networks: [scan]

x-agent: &agent
  <<: *asyncscan
  restart: on-failure
  volumes:
    - scene:/data:ro
    - ./zenoh/compose:/etc/asyncscan/zenoh:ro
  depends_on:
    scene:
      condition: service_completed_successfully
    zenoh-router:
      condition: service_started
    center:
      condition: service_healthy

services:
  zenoh-router:
    image: eclipse/zenoh:1.1.0
    init: true
    restart: unless-stopped
    # The image's entrypoint runs zenohd with these arguments.
    command: ["-c", "/etc/zenoh/router.json5"]
    environment:
      RUST_LOG: info
    volumes:
      - ./zenoh/router.json5:/etc/zenoh/router.json5:ro
      - ./zenoh/users.txt:/etc/zenoh/users.txt:ro
    ports:
      # Loopback only: for local debugging tools. Robots on other machines use router-tls.json5.
      - "127.0.0.1:7447:7447"
    networks: [scan]

  scene:
    <<: *asyncscan
    # One shot: writes the simulated apartment into the shared volume, then exits 0.
    command: ["scene", "generate", "--size", "medium", "--seed", "${SEED:-0}", "-o", "/data/scene"]
    volumes:
      - scene:/data

  center:
    <<: *asyncscan
    restart: on-failure
    command:
      - center
      - --mission-id
      - ${MISSION:-sim}
      - --mode
      - client
      - --connect
      - tcp/zenoh-router:7447
      - --zenoh-config
      - /etc/asyncscan/zenoh/center.json5
      - --api-host
      - 0.0.0.0
      - --api-port
      - "8000"
      - --data-dir
      - /var/lib/asyncscan/out
      - --expected-robots
      - "4"
      - --time-scale
      - ${TIME_SCALE:-5}
    environment:
      # The center refuses a non-loopback API address without a token.
      ASYNCSCAN_API_TOKEN: ${ASYNCSCAN_API_TOKEN:?set ASYNCSCAN_API_TOKEN (see deploy/README.md)}
    volumes:
      - center-data:/var/lib/asyncscan
      - ./zenoh/compose:/etc/asyncscan/zenoh:ro
    ports:
      # The API is published on the host's loopback interface only.
      - "127.0.0.1:8000:8000"
    depends_on:
      zenoh-router:
        condition: service_started
    healthcheck:
      test:
        - CMD
        - python
        - -c
        - "import os, urllib.request as u; u.urlopen(u.Request('http://127.0.0.1:8000/mission', headers={'Authorization': 'Bearer ' + os.environ['ASYNCSCAN_API_TOKEN']}), timeout=3)"
      interval: 10s
      timeout: 5s
      retries: 5
      start_period: 60s

  agent-r0:
    <<: *agent
    command: [agent, --robot-id, r0, --mission-id, "${MISSION:-sim}", --driver, sim, --mode, client,
              --connect, tcp/zenoh-router:7447, --zenoh-config, /etc/asyncscan/zenoh/r0.json5,
              --scene, /data/scene, --start-index, "0", --seed, "0", --time-scale, "${TIME_SCALE:-5}"]

  agent-r1:
    <<: *agent
    command: [agent, --robot-id, r1, --mission-id, "${MISSION:-sim}", --driver, sim, --mode, client,
              --connect, tcp/zenoh-router:7447, --zenoh-config, /etc/asyncscan/zenoh/r1.json5,
              --scene, /data/scene, --start-index, "1", --seed, "1", --time-scale, "${TIME_SCALE:-5}"]

  agent-r2:
    <<: *agent
    command: [agent, --robot-id, r2, --mission-id, "${MISSION:-sim}", --driver, sim, --mode, client,
              --connect, tcp/zenoh-router:7447, --zenoh-config, /etc/asyncscan/zenoh/r2.json5,
              --scene, /data/scene, --start-index, "2", --seed, "2", --time-scale, "${TIME_SCALE:-5}"]

  agent-r3:
    <<: *agent
    command: [agent, --robot-id, r3, --mission-id, "${MISSION:-sim}", --driver, sim, --mode, client,
              --connect, tcp/zenoh-router:7447, --zenoh-config, /etc/asyncscan/zenoh/r3.json5,
              --scene, /data/scene, --start-index, "3", --seed, "3", --time-scale, "${TIME_SCALE:-5}"]

volumes:
  scene:
  center-data:

networks:
  scan:
