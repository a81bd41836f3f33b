# asyncscan simulation on one host: a Zenoh router (the upstream zenohd image), the center with its
# REST API, and N simulated robots (AGENTS, default 4).
#
#   cp deploy/.env.example deploy/.env      # then put a long random ASYNCSCAN_API_TOKEN in it
#   docker compose -f deploy/compose.yaml up --build
#   AGENTS=6 docker compose -f deploy/compose.yaml up      # six robots
#   curl -H "Authorization: Bearer $ASYNCSCAN_API_TOKEN" http://127.0.0.1:8000/mission
#
# Variables (shell environment or deploy/.env, see .env.example): ASYNCSCAN_API_TOKEN (required),
# AGENTS (robots, 1..8: the medium scene has 8 start poses; default 4), SEED (scene seed, default 0),
# TIME_SCALE (simulated seconds per wall second, default 3), MISSION (mission id, default sim),
# ZENOH_IMAGE (the zenohd image, default eclipse/zenoh:1.10.2, the version of the Python package).
#
# Compose has no loops, so the robots are one service with AGENTS replicas running the same command:
# each replica starts with `--robot-id auto` and claims the lowest free id r0, r1, ... of the mission
# over Zenoh liveliness tokens (agent/robot_id.py); its number k picks the scene's start pose k and
# offsets its noise seed. The replicas share the Zenoh user "fleet" (zenoh/compose/fleet.json5).
#
# No --epoch is passed: each process takes its own start time as simulated t = 0, so the robots'
# clocks lag the center's by their start-up delay (a few seconds x TIME_SCALE); deploy/README.md
# shows how to share one epoch.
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

services:
  zenoh-router:
    image: ${ZENOH_IMAGE:-eclipse/zenoh:1.10.2}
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
      - ${AGENTS:-4}
      - --time-scale
      - ${TIME_SCALE:-3}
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

  agent:
    <<: *asyncscan
    # Exit 2 (e.g. more replicas than start poses) is not worth many retries.
    restart: on-failure:3
    deploy:
      replicas: ${AGENTS:-4}
    command: [agent, --robot-id, auto, --mission-id, "${MISSION:-sim}", --driver, sim, --mode, client,
              --connect, tcp/zenoh-router:7447, --zenoh-config, /etc/asyncscan/zenoh/fleet.json5,
              --scene, /data/scene, --seed, "${SEED:-0}", --time-scale, "${TIME_SCALE:-3}"]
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

volumes:
  scene:
  center-data:

networks:
  scan:
