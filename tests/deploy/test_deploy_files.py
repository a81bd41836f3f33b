"""Static checks of the deployment files in deploy/ (no Docker engine needed).

The compose file is parsed with PyYAML and checked against the compose-spec structure; every service's
command, after the variables' defaults are substituted, is parsed by the real ``asyncscan`` argparse
parser (``asyncscan.cli.build_parser``) and the center's by its settings validation too. The Zenoh
json5 files are parsed by the ``json5`` package and by Zenoh's own config parser; the systemd unit is
read with configparser and its command parsed like the compose ones.
"""

from __future__ import annotations

import argparse
import ast
import configparser
import importlib.metadata
import json
import re
import shlex
import tomllib
from pathlib import Path

import json5
import pytest
import yaml

from asyncscan.center_cmd import settings_from_args
from asyncscan.cli import build_parser

ROOT = Path(__file__).resolve().parents[2]
DEPLOY = ROOT / "deploy"
ZENOH = DEPLOY / "zenoh"
ROBOTS_DIR = DEPLOY / "robots"
ROBOTS = ["r0", "r1", "r2", "r3"]
ACL_MESSAGES = {
    "put", "delete", "declare_subscriber", "query", "reply", "declare_queryable",
    "liveliness_token", "liveliness_query", "declare_liveliness_subscriber",
}
VAR_RE = re.compile(r"\$\{(?P<name>\w+)(?:(?P<op>:?[-?])(?P<arg>[^}]*))?\}")


# ---------------------------------------------------------------- helpers

def load_json5(path: Path) -> dict:
    data = json5.loads(path.read_text())
    assert isinstance(data, dict), path
    return data


def substitute(text: str, env: dict[str, str] | None = None) -> str:
    """Compose-style interpolation: ``${VAR:-default}`` -> env or default; a required variable fails."""
    env = env or {}

    def one(m: re.Match[str]) -> str:
        name, op, arg = m["name"], m["op"], m["arg"]
        if name in env:
            return env[name]
        if op in (":-", "-"):
            return arg
        raise AssertionError(f"${{{name}}} has no default (op {op!r}) in {text!r}")

    return VAR_RE.sub(one, text)


def parse_cli(command: list[str], env: dict[str, str] | None = None) -> argparse.Namespace:
    """Parse a command line with the real ``asyncscan`` parser; a bad flag fails the test with its message."""
    argv = [substitute(str(a), env) for a in command]
    try:
        return build_parser().parse_args(argv)
    except SystemExit as exc:
        pytest.fail(f"`asyncscan {' '.join(argv)}` does not parse (exit {exc.code})")


def subcommands() -> set[str]:
    parser = build_parser()
    action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return set(action.choices)


def arg(command: list[str], flag: str) -> str:
    assert flag in command, f"{flag} missing from {command}"
    return str(command[command.index(flag) + 1])


def mounted_host_file(svc: dict, container_path: str) -> Path:
    """The repository file behind a container path of a bind mount."""
    for vol in svc.get("volumes") or []:
        source, target = vol.split(":")[:2]
        if source.startswith(".") and container_path.startswith(target):
            return DEPLOY / source / Path(container_path).relative_to(target)
    raise AssertionError(f"{container_path} is not bind-mounted in {svc.get('command')}")


@pytest.fixture(scope="module")
def compose() -> dict:
    data = yaml.safe_load((DEPLOY / "compose.yaml").read_text())
    assert isinstance(data, dict)
    return data


def compose_variables() -> dict[str, str | None]:
    """Every ``${VAR...}`` in compose.yaml with its default (None when required)."""
    out: dict[str, str | None] = {}
    for m in VAR_RE.finditer((DEPLOY / "compose.yaml").read_text()):
        out[m["name"]] = m["arg"] if m["op"] in (":-", "-") else None
    return out


# ---------------------------------------------------------------- compose

def test_the_old_compose_file_is_gone() -> None:
    assert not (DEPLOY / "docker-compose.yml").exists(), "deploy/compose.yaml replaces docker-compose.yml"


def test_compose_structure(compose: dict) -> None:
    assert "version" not in compose, "the compose spec has no version: key"
    services = compose["services"]
    assert set(services) == {"zenoh-router", "scene", "center", "agent"}
    declared_volumes = set(compose.get("volumes") or {})
    declared_networks = set(compose.get("networks") or {}) | {"default"}
    for name, svc in services.items():
        assert "image" in svc or "build" in svc, f"{name} has neither image nor build"
        assert isinstance(svc.get("command"), list), f"{name}: command should be an exec-form list"
        assert "container_name" not in svc, f"{name}: a fixed container name breaks replicas and parallel projects"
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


def test_every_asyncscan_command_parses_with_the_real_cli(compose: dict) -> None:
    known = subcommands()
    for name, svc in compose["services"].items():
        if name == "zenoh-router":
            continue
        command = [str(a) for a in svc["command"]]
        assert command[0] in known, f"{name}: {command[0]!r} is not an asyncscan subcommand ({sorted(known)})"
        parse_cli(command)
    assert {"router", "center", "agent", "scene"} <= known


def test_router_service(compose: dict) -> None:
    router = compose["services"]["zenoh-router"]
    image = substitute(router["image"])
    assert image.startswith("eclipse/zenoh:"), "the upstream zenohd image"
    tag = image.split(":", 1)[1]
    python_zenoh = importlib.metadata.version("eclipse-zenoh")
    assert tag.split(".")[:2] == python_zenoh.split(".")[:2], (
        f"zenohd {tag} should match the Python package's Zenoh {python_zenoh} (the configs are checked with it)")
    assert any(str(p).endswith("7447:7447") and str(p).startswith("127.0.0.1:") for p in router["ports"])
    mounts = {v.split(":")[1]: v.split(":")[0] for v in router["volumes"]}
    config_path = arg(router["command"], "-c")
    assert mounts[config_path] == "./zenoh/router.json5"
    dictionary = load_json5(ZENOH / "router.json5")["transport"]["auth"]["usrpwd"]["dictionary_file"]
    assert dictionary in mounts, "the router's users dictionary is not mounted"


def test_scene_service(compose: dict) -> None:
    scene = compose["services"]["scene"]
    args = parse_cli(scene["command"])
    assert (args.command, args.size, args.seed, str(args.output)) == ("scene", "medium", 0, "/data/scene")
    assert any(v.startswith("scene:/data") for v in scene["volumes"])


def test_center_service(compose: dict, monkeypatch: pytest.MonkeyPatch) -> None:
    center = compose["services"]["center"]
    args = parse_cli(center["command"])
    assert args.command == "center" and args.mode == "client"
    assert args.connect == ["tcp/zenoh-router:7447"] and args.api_host == "0.0.0.0"
    assert args.expected_robots == int(compose_variables()["AGENTS"] or 0) == 4
    assert args.time_scale == 3.0
    # the settings validation of `asyncscan center` accepts it, with the token compose requires
    monkeypatch.setenv("ASYNCSCAN_API_TOKEN", "x" * 32)
    settings = settings_from_args(args)
    assert settings.api_token and settings.api_port == 8000
    monkeypatch.delenv("ASYNCSCAN_API_TOKEN")
    with pytest.raises(Exception, match="api_token"):
        settings_from_args(args)  # why compose insists on ASYNCSCAN_API_TOKEN
    token = center["environment"]["ASYNCSCAN_API_TOKEN"]
    assert re.fullmatch(r"\$\{ASYNCSCAN_API_TOKEN:\?[^}]+\}", token), token
    # the API is published on loopback only, at the port the center binds
    ports = [str(p) for p in center["ports"]]
    assert ports and all(p.startswith("127.0.0.1:") for p in ports), ports
    assert any(p.endswith(f":{args.api_port}") for p in ports)
    # data on a named volume, under --data-dir
    assert any(not v.startswith((".", "/")) and args.data_dir.startswith(v.split(":")[1]) for v in center["volumes"])
    assert load_json5(mounted_host_file(center, args.zenoh_config))["transport"]["auth"]["usrpwd"]["user"] == "center"
    # health check: python urllib on /mission, with the bearer token
    test = " ".join(center["healthcheck"]["test"])
    assert "urllib" in test and "/mission" in test and "ASYNCSCAN_API_TOKEN" in test
    assert str(args.api_port) in test


def test_agent_replicas(compose: dict) -> None:
    agent = compose["services"]["agent"]
    assert agent["deploy"]["replicas"] == "${AGENTS:-4}", "N agents = one replicated service"
    args = parse_cli(agent["command"], {"AGENTS": "6"})
    assert args.command == "agent" and args.robot_id == "auto", "replicas must claim their ids"
    assert args.driver == "sim" and args.mode == "client" and args.connect == ["tcp/zenoh-router:7447"]
    assert args.scene == "/data/scene" and args.start_index is None and args.start_pose is None
    center = parse_cli(compose["services"]["center"]["command"])
    assert args.mission_id == center.mission_id
    assert args.time_scale == center.time_scale
    assert "--expected-robots" in compose["services"]["center"]["command"]
    assert arg(compose["services"]["center"]["command"], "--expected-robots") == "${AGENTS:-4}"
    # every replica logs in as the shared fleet user, which the router knows
    auth = load_json5(mounted_host_file(agent, args.zenoh_config))["transport"]["auth"]["usrpwd"]
    assert auth["user"] == "fleet"
    deps = agent["depends_on"]
    assert deps["scene"]["condition"] == "service_completed_successfully"
    assert deps["center"]["condition"] == "service_healthy" and "zenoh-router" in deps
    assert any(v.startswith("scene:/data") and v.endswith(":ro") for v in agent["volumes"])


def test_env_example_matches_the_compose_variables() -> None:
    example = {}
    for line in (DEPLOY / ".env.example").read_text().splitlines():
        if line.strip() and not line.lstrip().startswith("#"):
            key, value = line.split("=", 1)
            assert " #" not in value, f"{key}: keep comments on their own lines"
            example[key.strip()] = value.strip()
    variables = compose_variables()
    assert set(example) == set(variables), set(example) ^ set(variables)
    for key, default in variables.items():
        if default is not None:
            assert example[key] == default, f"{key}: .env.example says {example[key]}, compose {default}"
    assert ".env" in (DEPLOY / "Dockerfile.dockerignore").read_text()


def test_compose_credentials_match_router_dictionary() -> None:
    users = dict(line.split(":", 1) for line in (ZENOH / "users.txt").read_text().split() if line)
    for name in ["center", "fleet", *ROBOTS]:
        auth = load_json5(ZENOH / "compose" / f"{name}.json5")["transport"]["auth"]["usrpwd"]
        assert auth["user"] == name and users.get(name) == auth["password"], name


# ---------------------------------------------------------------- zenoh configs

ZENOH_FILES = ["router.json5", "router-tls.json5", "agent-tls.json5", "center-tls.json5",
               *(f"compose/{n}.json5" for n in ["center", "fleet", *ROBOTS])]


@pytest.mark.parametrize("name", ZENOH_FILES)
def test_zenoh_file_parses(name: str) -> None:
    load_json5(ZENOH / name)
    import zenoh

    zenoh.Config.from_file(str(ZENOH / name))  # Zenoh's own validation (unknown keys are errors)


def _granted(cfg: dict, identity: str) -> dict[str, list[dict]]:
    acl = cfg["access_control"]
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
    return granted


@pytest.mark.parametrize("name, proto, identity, fleet", [("router.json5", "tcp", "usernames", True),
                                                          ("router-tls.json5", "tls", "cert_common_names", False)])
def test_router_acl(name: str, proto: str, identity: str, fleet: bool) -> None:
    cfg = load_json5(ZENOH / name)
    assert cfg["mode"] == "router"
    assert cfg["listen"]["endpoints"] == [f"{proto}/[::]:7447"]
    assert cfg["scouting"]["multicast"]["enabled"] is False
    acl = cfg["access_control"]
    assert acl["enabled"] is True and acl["default_permission"] == "deny"
    granted = _granted(cfg, identity)
    assert set(granted) == {"center", *ROBOTS} | ({"fleet"} if fleet else set())
    # the center: everything under asyncscan/**
    assert any(r["key_exprs"] == ["asyncscan/**"] and set(r["flows"]) == {"ingress", "egress"}
               and {"put", "declare_subscriber", "declare_queryable", "reply", "declare_liveliness_subscriber"}
               <= set(r["messages"]) for r in granted["center"])
    # each robot: only its own keys, publish under its id, subscribe/receive only its path
    for robot in ROBOTS:
        own = re.compile(rf"^asyncscan/\*/robot/{robot}/(\*\*|path)$")
        allowed = [r for r in granted[robot] if r["permission"] == "allow"]
        center_keys = re.compile(r"^asyncscan/\*/center/(state|alive)$")
        for r in allowed:
            # foreign knowledge a robot needs: the center's subscriptions (robot/*/status|scan), and
            # reading the center's liveliness token and state queryable (the link, agent/node.py)
            seeing = r["flows"] == ["egress"] and r["messages"] == ["declare_subscriber"]
            reading = set(r["messages"]) <= {"query", "liveliness_query", "declare_liveliness_subscriber",
                                             "reply", "declare_queryable", "liveliness_token"}
            for ke in r["key_exprs"]:
                ok = (own.match(ke) or (seeing and re.fullmatch(r"asyncscan/\*/robot/\*/(status|scan)", ke))
                      or (reading and center_keys.match(ke)
                          and ("liveliness_token" not in r["messages"] or r["flows"] == ["egress"])))
                assert ok, f"{robot} is allowed {r['messages']} {r['flows']} on foreign key {ke}"
        asks = {m for r in allowed if any(center_keys.match(k) for k in r["key_exprs"]) for m in r["messages"]}
        assert {"query", "reply", "liveliness_token", "declare_liveliness_subscriber"} <= asks, robot
        # without the center's subscriber declarations, the robot's client drops its own puts after the first
        sees = {ke for r in allowed if "declare_subscriber" in r["messages"] and "egress" in r["flows"]
                for ke in r["key_exprs"]}
        assert {"asyncscan/*/robot/*/status", "asyncscan/*/robot/*/scan"} <= sees, robot
        pub = [r for r in allowed if "put" in r["messages"] and "ingress" in r["flows"]]
        assert pub and all(r["key_exprs"] == [f"asyncscan/*/robot/{robot}/**"] for r in pub)
        assert any("liveliness_token" in r["messages"] for r in pub)
        sub = [r for r in allowed if "declare_subscriber" in r["messages"] and "ingress" in r["flows"]]
        assert sub and all(r["key_exprs"] == [f"asyncscan/*/robot/{robot}/path"] for r in sub)
        recv = [r for r in allowed if "put" in r["messages"] and "egress" in r["flows"]]
        assert recv and all(r["key_exprs"] == [f"asyncscan/*/robot/{robot}/path"] for r in recv)
    if fleet:  # robot keys only, paths only inbound, and watching nothing but claim/alive tokens
        assert any(r["key_exprs"] == ["asyncscan/*/robot/*/**"] and r["messages"] == ["declare_subscriber"]
                   and r["flows"] == ["egress"] for r in granted["fleet"]), "fleet must see the center's subscribers"
        for r in granted["fleet"]:
            for ke in r["key_exprs"]:
                assert re.fullmatch(r"asyncscan/\*/(robot/\*/(\*\*|path|claim/\*|alive)|center/(state|alive))", ke), ke
            if any("/center/" in ke for ke in r["key_exprs"]):
                assert not {"put", "delete", "declare_subscriber"} & set(r["messages"]), r["id"]
                continue
            watching = "declare_liveliness_subscriber" in r["messages"] or (
                "liveliness_token" in r["messages"] and "egress" in r["flows"])
            if watching:
                assert all(ke.endswith(("/claim/*", "/alive")) for ke in r["key_exprs"]), r["id"]
            assert not {"query", "declare_queryable", "reply"} & set(r["messages"]), r["id"]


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


# ---------------------------------------------------------------- real robots

def read_unit(path: Path) -> configparser.ConfigParser:
    cp = configparser.ConfigParser(strict=False, interpolation=None)
    cp.optionxform = str  # systemd keys are case-sensitive
    cp.read_string(path.read_text())
    return cp


def env_file(path: Path) -> dict[str, str]:
    return dict(line.split("=", 1) for line in path.read_text().splitlines()
                if line.strip() and not line.lstrip().startswith("#"))


def test_systemd_unit() -> None:
    unit = read_unit(ROBOTS_DIR / "asyncscan-agent@.service")
    assert {"Unit", "Service", "Install"} <= set(unit.sections())
    svc = unit["Service"]
    assert svc["EnvironmentFile"] == "/etc/asyncscan/agent-%i.env"
    assert svc["Restart"] == "on-failure" and svc["KillSignal"] == "SIGINT" and svc["TimeoutStopSec"] == "15"
    assert svc["NoNewPrivileges"] == "yes" and svc["ProtectSystem"] == "strict"
    assert svc["ReadWritePaths"].strip()
    assert svc.get("User") not in (None, "root")
    assert unit["Install"]["WantedBy"] == "multi-user.target"
    shell, flag, script = shlex.split(svc["ExecStart"])
    assert (shell, flag) == ("/bin/bash", "-c")
    source, _, agent = script.partition(" && exec ")
    assert source == 'source "${ROS_SETUP}"', "the unit sources ROS 2 before the agent"
    env = env_file(ROBOTS_DIR / "agent.env.example")
    used = set(re.findall(r"\$\{(\w+)\}", svc["ExecStart"]))
    assert used and used <= set(env), used - set(env)  # every ${VAR} is set by the example env file
    command = [a.replace("%i", "tb3_1") for a in shlex.split(agent)]
    assert command[0] == "/opt/asyncscan/.venv/bin/asyncscan"
    args = parse_cli(command[1:], env)
    assert (args.command, args.robot_id, args.driver, args.mode) == ("agent", "tb3_1", "ros2", "client")
    assert args.connect == [env["ASYNCSCAN_CONNECT"]] and args.mission_id == env["ASYNCSCAN_MISSION"]
    assert args.config == env["ASYNCSCAN_AGENT_CONFIG"] == "/etc/asyncscan/turtlebot3.toml"
    # the scan buffer survives restarts in the unit's state directory, which it may write
    assert args.buffer_dir.startswith("/var/lib/asyncscan") and "/var/lib/asyncscan" in svc["ReadWritePaths"]


def test_turtlebot3_settings_load() -> None:
    from agent.drivers.ros2_params import Ros2Params
    from agent.params import AgentParams
    from asyncscan.agent_cmd import AGENT_SECTIONS

    data = tomllib.loads((ROBOTS_DIR / "turtlebot3.toml").read_text())
    assert set(data) <= set(AGENT_SECTIONS)
    params = Ros2Params.from_dict(data["ros2"])
    assert params.reconstructor_speed < params.explorer_speed
    AgentParams.from_dict(data["agent"])


def test_launch_file_starts_nav2_and_the_agent() -> None:
    source = (ROBOTS_DIR / "asyncscan_agent.launch.py").read_text()
    tree = ast.parse(source)
    assert any(isinstance(n, ast.FunctionDef) and n.name == "generate_launch_description" for n in tree.body)
    strings = {n.value for n in ast.walk(tree) if isinstance(n, ast.Constant) and isinstance(n.value, str)}
    assert {"nav2_bringup", "bringup_launch.py", "agent", "--driver", "ros2"} <= strings
    agent = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction)).choices["agent"]
    agent_flags = {opt for action in agent._actions for opt in action.option_strings}
    flags = {s for s in strings if s.startswith("--")}
    assert flags and flags <= agent_flags, flags - agent_flags


# ---------------------------------------------------------------- Dockerfile and docs

def _stages(text: str) -> list[list[str]]:
    stages: list[list[str]] = []
    logical = re.sub(r"\\\n", " ", text)
    for line in logical.splitlines():
        line = line.strip()
        if not line or line.startswith("#"):
            continue
        if line.startswith("FROM "):
            stages.append([])
        stages[-1].append(line)
    return stages


def test_dockerfile() -> None:
    stages = _stages((DEPLOY / "Dockerfile").read_text())
    assert len(stages) == 2, "a build stage and a slim runtime stage"
    build, final = stages
    assert final[0] == "FROM python:3.11-slim-bookworm"
    build_text = "\n".join(build)
    assert 'torch==2.13.0" --index-url https://download.pytorch.org/whl/cpu' in build_text
    assert "pip install ." in build_text and "[test]" not in build_text, "no test extras in the image"
    # every package of pyproject goes into the image
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())
    packages = {p.rstrip("*") for p in project["tool"]["setuptools"]["packages"]["find"]["include"]}
    copied = {ln.split()[1] for ln in build if ln.startswith("COPY ") and "--from" not in ln}
    assert packages <= copied, packages - copied
    final_text = "\n".join(final)
    assert "libusb-1.0-0" in final_text and "libgomp1" in final_text
    assert "COPY --from=build /opt/asyncscan/.venv /opt/asyncscan/.venv" in final
    users = [ln.split()[1] for ln in final if ln.startswith("USER ")]
    assert users and users[-1] not in ("root", "0")
    entry = [ln for ln in final if ln.startswith("ENTRYPOINT")]
    assert entry and json.loads(entry[-1][len("ENTRYPOINT"):]) == ["asyncscan"]
    assert ".venv/bin:$PATH" in final_text
    cmd = json.loads(next(ln for ln in final if ln.startswith("CMD"))[len("CMD"):])
    assert cmd == ["--help"]
    assert not any(ln.startswith("HEALTHCHECK") for ln in final)
    assert (DEPLOY / "Dockerfile.dockerignore").read_text().count(".venv")


def test_readmes_mention_the_essentials() -> None:
    readme = (DEPLOY / "README.md").read_text()
    for needle in ("docker compose -f deploy/compose.yaml up", "ASYNCSCAN_API_TOKEN", "AGENTS",
                   "http://127.0.0.1:8000/mission", "--robot-id auto", "asyncscan router"):
        assert needle in readme, needle
    robots = (ROBOTS_DIR / "README.md").read_text()
    for needle in ("asyncscan-agent@", "rclpy", "Nav2", "NavigateThroughPoses", "LaserScan", "16UC1",
                   "ros2 launch", "ROS_DOMAIN_ID"):
        assert needle in robots, needle
    top = (ROOT / "README.md").read_text()
    assert "docker compose -f deploy/compose.yaml up" in top
    zreadme = (ZENOH / "README.md").read_text()
    for needle in ("openssl req", "openssl x509", "CN", "cert_common_names"):
        assert needle in zreadme, needle
    for path in (ROOT / "README.md", DEPLOY / "README.md", ZENOH / "README.md", ROBOTS_DIR / "README.md"):
        assert "docker-compose.yml" not in path.read_text(), f"{path} still names docker-compose.yml"
