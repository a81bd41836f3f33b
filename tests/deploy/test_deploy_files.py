"""Static checks of the deployment files in deploy/ (no Docker engine needed).

The compose file is parsed with PyYAML and checked against the compose-spec structure and against the
flags `asyncscan agent --help` / `asyncscan center --help` really accept; the Zenoh json5 files are
parsed twice (a small json5 reader here, and Zenoh's own config parser when eclipse-zenoh is
importable); the systemd unit is read with configparser.
"""

from __future__ import annotations

import configparser
import json
import re
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[2]
DEPLOY = ROOT / "deploy"
ZENOH = DEPLOY / "zenoh"
ROBOTS = ["r0", "r1", "r2", "r3"]
ACL_MESSAGES = {
    "put", "delete", "declare_subscriber", "query", "reply", "declare_queryable",
    "liveliness_token", "liveliness_query", "declare_liveliness_subscriber",
}
FLAG_RE = re.compile(r"(?<![\w-])(--[a-z][a-z0-9-]*)")


# ---------------------------------------------------------------- helpers

def load_json5(path: Path) -> dict:
    """Enough json5 for config files: // and /* */ comments, bare keys, trailing commas, 'strings'."""
    text = path.read_text()
    out, i, n = [], 0, len(text)
    while i < n:  # drop comments outside strings
        c = text[i]
        if c in "\"'":
            j = i + 1
            while j < n and text[j] != c:
                j += 2 if text[j] == "\\" else 1
            s = text[i + 1:j]
            out.append(json.dumps(s.replace('\\"', '"').replace("\\'", "'")) if c == "'" else text[i:j + 1])
            i = j + 1
        elif text.startswith("//", i):
            i = text.find("\n", i) if "\n" in text[i:] else n
        elif text.startswith("/*", i):
            i = text.index("*/", i) + 2
        else:
            out.append(c)
            i += 1
    src = "".join(out)
    # Bare keys -> quoted keys (only after { or , so values are left alone), then trailing commas.
    src = re.sub(r'([{,]\s*)([A-Za-z_$][\w$]*)\s*:', r'\1"\2":', src)
    src = re.sub(r",(\s*[}\]])", r"\1", src)
    return json.loads(src)


def cli_flags(*subcommand: str) -> set[str]:
    proc = subprocess.run([sys.executable, "-m", "asyncscan", *subcommand, "--help"], cwd=ROOT,
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, f"asyncscan {' '.join(subcommand)} --help failed: {proc.stderr[-2000:]}"
    flags = set(FLAG_RE.findall(proc.stdout))
    assert "--help" in flags
    return flags


def flags_in(command: list[str]) -> set[str]:
    return {a.split("=", 1)[0] for a in command if isinstance(a, str) and a.startswith("--")}


def arg(command: list[str], flag: str) -> str:
    assert flag in command, f"{flag} missing from {command}"
    return str(command[command.index(flag) + 1])


@pytest.fixture(scope="module")
def compose() -> dict:
    data = yaml.safe_load((DEPLOY / "docker-compose.yml").read_text())
    assert isinstance(data, dict)
    return data


@pytest.fixture(scope="module")
def agent_flags() -> set[str]:
    return cli_flags("agent")


@pytest.fixture(scope="module")
def center_flags() -> set[str]:
    return cli_flags("center")


def agents(compose: dict) -> dict[str, dict]:
    return {k: v for k, v in compose["services"].items() if k.startswith("agent-")}


# ---------------------------------------------------------------- compose

def test_compose_structure(compose: dict) -> None:
    assert "version" not in compose, "the compose spec has no version: key"
    services = compose["services"]
    assert {"zenoh-router", "scene", "center", *(f"agent-{r}" for r in ROBOTS)} <= set(services)
    declared_volumes = set(compose.get("volumes") or {})
    declared_networks = set(compose.get("networks") or {}) | {"default"}
    for name, svc in services.items():
        assert "image" in svc or "build" in svc, f"{name} has neither image nor build"
        assert isinstance(svc.get("command"), list), f"{name}: command should be an exec-form list"
        deps = svc.get("depends_on") or {}
        for dep in deps:
            assert dep in services, f"{name} depends on unknown service {dep}"
            if isinstance(deps, dict):
                assert deps[dep]["condition"] in {"service_started", "service_healthy",
                                                  "service_completed_successfully"}
        for vol in svc.get("volumes") or []:
            source = vol.split(":")[0] if isinstance(vol, str) else vol.get("source")
            if source.startswith((".", "/")):  # bind mount: the file must be in the repo
                assert (DEPLOY / source).exists(), f"{name} mounts missing {source}"
            else:
                assert source in declared_volumes, f"{name} uses undeclared volume {source}"
        for net in svc.get("networks") or []:
            assert net in declared_networks, f"{name} uses undeclared network {net}"
        for dep_name, cond in (deps.items() if isinstance(deps, dict) else []):
            if cond["condition"] == "service_healthy":
                assert "healthcheck" in services[dep_name], f"{name} waits for {dep_name} health, none defined"


def test_router_service(compose: dict) -> None:
    router = compose["services"]["zenoh-router"]
    assert router["image"] == "eclipse/zenoh:1.1.0"
    assert any(str(p).endswith("7447:7447") for p in router["ports"])
    mounts = {v.split(":")[1]: v.split(":")[0] for v in router["volumes"]}
    config_path = arg(router["command"], "-c")
    assert mounts[config_path] == "./zenoh/router.json5"
    dictionary = load_json5(ZENOH / "router.json5")["transport"]["auth"]["usrpwd"]["dictionary_file"]
    assert dictionary in mounts, "the router's users dictionary is not mounted"


def test_scene_service(compose: dict) -> None:
    scene = compose["services"]["scene"]
    cmd = scene["command"]
    assert cmd[:2] == ["scene", "generate"]
    assert arg(cmd, "--size") == "medium" and arg(cmd, "--seed") == "${SEED:-0}"
    assert arg(cmd, "-o") == "/data/scene"
    assert any(v.startswith("scene:/data") for v in scene["volumes"])


def test_scene_generate_cli_exists() -> None:
    flags = cli_flags("scene", "generate")
    assert {"--size", "--seed"} <= flags


def test_center_service(compose: dict, center_flags: set[str]) -> None:
    center = compose["services"]["center"]
    cmd = [str(a) for a in center["command"]]
    assert cmd[0] == "center"
    unknown = flags_in(cmd) - center_flags
    assert not unknown, f"center flags not accepted by `asyncscan center`: {unknown}"
    assert arg(cmd, "--api-host") == "0.0.0.0"
    assert arg(cmd, "--connect") == "tcp/zenoh-router:7447"
    assert arg(cmd, "--mode") in {"client", "peer"}
    assert arg(cmd, "--expected-robots") == str(len(ROBOTS))
    assert arg(cmd, "--time-scale") == "${TIME_SCALE:-5}"
    # API published on loopback only
    ports = [str(p) for p in center["ports"]]
    assert ports and all(p.startswith("127.0.0.1:") for p in ports), ports
    assert any(p.endswith(":" + arg(cmd, "--api-port")) for p in ports)
    # token from the environment, required
    token = center["environment"]["ASYNCSCAN_API_TOKEN"]
    assert re.fullmatch(r"\$\{ASYNCSCAN_API_TOKEN:\?[^}]+\}", token), token
    # data on a named volume, under --data-dir
    data_dir = arg(cmd, "--data-dir")
    assert any(not v.startswith((".", "/")) and data_dir.startswith(v.split(":")[1]) for v in center["volumes"])
    # health check: python urllib on /mission, with the bearer token
    test = " ".join(center["healthcheck"]["test"])
    assert "urllib" in test and "/mission" in test and "ASYNCSCAN_API_TOKEN" in test
    assert "8000" in test


def test_agents(compose: dict, agent_flags: set[str]) -> None:
    svcs = agents(compose)
    assert sorted(svcs) == [f"agent-{r}" for r in ROBOTS]
    ids, starts, missions = [], [], set()
    for name, svc in svcs.items():
        cmd = [str(a) for a in svc["command"]]
        assert cmd[0] == "agent"
        unknown = flags_in(cmd) - agent_flags
        assert not unknown, f"{name}: flags not accepted by `asyncscan agent`: {unknown}"
        robot = arg(cmd, "--robot-id")
        assert name == f"agent-{robot}"
        ids.append(robot)
        starts.append(arg(cmd, "--start-index"))
        missions.add(arg(cmd, "--mission-id"))
        assert arg(cmd, "--driver") == "sim"
        assert arg(cmd, "--connect") == "tcp/zenoh-router:7447"
        assert arg(cmd, "--scene") == "/data/scene"
        # the Zenoh client file names this robot's user, and the router knows that user
        zcfg = arg(cmd, "--zenoh-config")
        mount = next(v for v in svc["volumes"] if zcfg.startswith(v.split(":")[1]))
        host_file = DEPLOY / mount.split(":")[0] / Path(zcfg).relative_to(mount.split(":")[1])
        assert load_json5(host_file)["transport"]["auth"]["usrpwd"]["user"] == robot
        deps = svc["depends_on"]
        assert deps["scene"]["condition"] == "service_completed_successfully"
        assert "zenoh-router" in deps
    assert len(set(ids)) == len(ids) == len(ROBOTS)
    assert len(set(starts)) == len(starts)
    center_mission = arg([str(a) for a in compose["services"]["center"]["command"]], "--mission-id")
    assert missions == {center_mission}


def test_compose_credentials_match_router_dictionary(compose: dict) -> None:
    users = dict(line.split(":", 1) for line in (ZENOH / "users.txt").read_text().split() if line)
    for name in ["center", *ROBOTS]:
        auth = load_json5(ZENOH / "compose" / f"{name}.json5")["transport"]["auth"]["usrpwd"]
        assert users.get(auth["user"]) == auth["password"], name


# ---------------------------------------------------------------- zenoh configs

ZENOH_FILES = ["router.json5", "router-tls.json5", "agent-tls.json5", "center-tls.json5",
               *(f"compose/{n}.json5" for n in ["center", *ROBOTS])]


@pytest.mark.parametrize("name", ZENOH_FILES)
def test_zenoh_file_parses(name: str) -> None:
    assert isinstance(load_json5(ZENOH / name), dict)
    try:
        import zenoh
    except ImportError:  # pragma: no cover - eclipse-zenoh is a dependency
        pytest.skip("eclipse-zenoh not importable")
    zenoh.Config.from_file(str(ZENOH / name))  # Zenoh's own validation (unknown keys are errors)


def test_json5_reader_handles_the_syntax(tmp_path: Path) -> None:
    f = tmp_path / "x.json5"
    f.write_text('// c\n{ a: "x // not a comment", /* b */ b: [1, 2,], "c": { d: \'q\', }, }\n')
    assert load_json5(f) == {"a": "x // not a comment", "b": [1, 2], "c": {"d": "q"}}


@pytest.mark.parametrize("name, proto, identity", [("router.json5", "tcp", "usernames"),
                                                   ("router-tls.json5", "tls", "cert_common_names")])
def test_router_acl(name: str, proto: str, identity: str) -> None:
    cfg = load_json5(ZENOH / name)
    assert cfg["mode"] == "router"
    assert cfg["listen"]["endpoints"] == [f"{proto}/[::]:7447"]
    assert cfg["scouting"]["multicast"]["enabled"] is False
    acl = cfg["access_control"]
    assert acl["enabled"] is True and acl["default_permission"] == "deny"
    rules = {r["id"]: r for r in acl["rules"]}
    subjects = {s["id"]: s for s in acl["subjects"]}
    assert len(rules) == len(acl["rules"]) and len(subjects) == len(acl["subjects"]), "duplicate ids"
    for r in rules.values():
        assert r["permission"] in {"allow", "deny"}
        assert set(r["messages"]) <= ACL_MESSAGES, r["id"]
        assert set(r["flows"]) <= {"ingress", "egress"} and r["flows"]
        assert r["key_exprs"]
    for s in subjects.values():
        assert set(s) - {"id"} == {identity}, f"subject {s['id']} should match on {identity} only"
    granted: dict[str, list[dict]] = {}
    for p in acl["policies"]:
        for sid in p["subjects"]:
            assert sid in subjects, f"policy names unknown subject {sid}"
            for rid in p["rules"]:
                assert rid in rules, f"policy names unknown rule {rid}"
                for who in subjects[sid][identity]:
                    granted.setdefault(who, []).append(rules[rid])
    assert set(granted) == {"center", *ROBOTS}
    # the center: everything under asyncscan/**
    center = granted["center"]
    assert any(r["key_exprs"] == ["asyncscan/**"] and set(r["flows"]) == {"ingress", "egress"}
               and {"put", "declare_subscriber", "declare_queryable", "reply", "declare_liveliness_subscriber"}
               <= set(r["messages"]) for r in center)
    # each robot: only its own keys, publish under its id, subscribe/receive only its path
    for robot in ROBOTS:
        own = re.compile(rf"^asyncscan/\*/robot/{robot}/(\*\*|path)$")
        allowed = [r for r in granted[robot] if r["permission"] == "allow"]
        for r in allowed:
            for ke in r["key_exprs"]:
                assert own.match(ke), f"{robot} is allowed {r['messages']} on foreign key {ke}"
        pub = [r for r in allowed if "put" in r["messages"] and "ingress" in r["flows"]]
        assert pub and all(r["key_exprs"] == [f"asyncscan/*/robot/{robot}/**"] for r in pub)
        assert any("liveliness_token" in r["messages"] for r in pub)
        sub = [r for r in allowed if "declare_subscriber" in r["messages"]]
        assert sub and all(r["key_exprs"] == [f"asyncscan/*/robot/{robot}/path"] for r in sub)
        recv = [r for r in allowed if "put" in r["messages"] and "egress" in r["flows"]]
        assert recv and all(r["key_exprs"] == [f"asyncscan/*/robot/{robot}/path"] for r in recv)


def test_router_tls_transport() -> None:
    tls = load_json5(ZENOH / "router-tls.json5")["transport"]["link"]["tls"]
    assert tls["enable_mtls"] is True
    for key in ("root_ca_certificate", "listen_certificate", "listen_private_key"):
        assert tls[key].startswith("/etc/zenoh/certs/"), key


@pytest.mark.parametrize("name, cert", [("agent-tls.json5", "robot"), ("center-tls.json5", "center")])
def test_client_tls(name: str, cert: str) -> None:
    cfg = load_json5(ZENOH / name)
    assert cfg["mode"] == "client"
    assert cfg["connect"]["endpoints"] == ["tls/router:7447"]
    tls = cfg["transport"]["link"]["tls"]
    assert tls["enable_mtls"] is True
    assert tls["connect_certificate"].endswith(f"/{cert}.pem")
    assert tls["connect_private_key"].endswith(f"/{cert}.key")
    assert tls["root_ca_certificate"].endswith("/ca.pem")


# ---------------------------------------------------------------- systemd

def read_unit(path: Path) -> configparser.ConfigParser:
    cp = configparser.ConfigParser(strict=False, interpolation=None)
    cp.optionxform = str  # systemd keys are case-sensitive
    cp.read_string(path.read_text())
    return cp


def test_systemd_unit(agent_flags: set[str]) -> None:
    unit = read_unit(DEPLOY / "systemd" / "asyncscan-agent@.service")
    assert {"Unit", "Service", "Install"} <= set(unit.sections())
    svc = unit["Service"]
    assert svc["EnvironmentFile"] == "/etc/asyncscan/agent-%i.env"
    assert svc["Restart"] == "on-failure"
    assert svc["KillSignal"] == "SIGINT"
    assert svc["TimeoutStopSec"] == "15"
    assert svc["NoNewPrivileges"] == "yes"
    assert svc["ProtectSystem"] == "strict"
    assert svc["ReadWritePaths"].strip()
    assert svc.get("User") not in (None, "root")
    exec_start = svc["ExecStart"].split()
    assert exec_start[:2] == ["/opt/asyncscan/.venv/bin/asyncscan", "agent"]
    assert arg(exec_start, "--robot-id") == "%i"
    assert arg(exec_start, "--driver") == "ros2"
    assert arg(exec_start, "--mode") == "client"
    assert arg(exec_start, "--connect") == "${ASYNCSCAN_CONNECT}"
    assert arg(exec_start, "--mission-id") == "${ASYNCSCAN_MISSION}"
    unknown = flags_in(exec_start) - agent_flags
    assert not unknown, f"ExecStart flags not accepted by `asyncscan agent`: {unknown}"
    assert unit["Install"]["WantedBy"] == "multi-user.target"
    # every ${VAR} in ExecStart is set by the example env file
    env = {line.split("=", 1)[0] for line in (DEPLOY / "systemd" / "agent.env.example").read_text().splitlines()
           if line.strip() and not line.lstrip().startswith("#")}
    used = set(re.findall(r"\$\{(\w+)\}", svc["ExecStart"]))
    assert used and used <= env, used - env


# ---------------------------------------------------------------- Dockerfile and docs

def test_dockerfile() -> None:
    lines = [ln.strip() for ln in (DEPLOY / "Dockerfile").read_text().splitlines()]
    instr = [ln for ln in lines if ln and not ln.startswith("#")]
    assert instr[0] == "FROM python:3.11-slim-bookworm"
    text = "\n".join(instr)
    assert "libusb-1.0-0" in text and "libgomp1" in text
    assert "scripts/install.sh" in text and "torch==2.13.0" in text
    users = [ln.split()[1] for ln in instr if ln.startswith("USER ")]
    assert users and users[-1] not in ("root", "0")
    assert instr.index(next(ln for ln in instr if ln.startswith("USER "))) < instr.index(
        next(ln for ln in instr if "install.sh" in ln)), "install as the unprivileged user"
    entry = [ln for ln in instr if ln.startswith("ENTRYPOINT")]
    assert entry and json.loads(entry[-1][len("ENTRYPOINT"):]) == ["asyncscan"]
    assert any(ln.startswith("ENV") and ".venv/bin" in ln for ln in lines) or ".venv/bin:$PATH" in text
    assert not any(ln.startswith("HEALTHCHECK") for ln in instr)
    assert (DEPLOY / "Dockerfile.dockerignore").read_text().count(".venv")


def test_readmes_mention_the_essentials() -> None:
    readme = (DEPLOY / "README.md").read_text()
    for needle in ("docker compose -f deploy/docker-compose.yml up", "ASYNCSCAN_API_TOKEN",
                   "http://127.0.0.1:8000/mission", "asyncscan-agent@", "rclpy", "Nav2"):
        assert needle in readme, needle
    zreadme = (ZENOH / "README.md").read_text()
    for needle in ("openssl req", "openssl x509", "CN", "cert_common_names"):
        assert needle in zreadme, needle
