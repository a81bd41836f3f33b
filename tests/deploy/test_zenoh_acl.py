"""The Zenoh access-control lists of deploy/zenoh, enforced by a real Zenoh router on loopback.

The router is a Python Zenoh session in ``router`` mode (the same Zenoh 1.10 runtime zenohd is built
from) loaded with the real deploy file; only endpoints and file paths are substituted. Robots and the
center connect as clients with their own deploy files: with a username/password (``router.json5`` +
``compose/<id>.json5``) and with mutual TLS, where the identity is the client certificate's common name
(``router-tls.json5`` + ``agent-tls.json5``/``center-tls.json5``, certificates made here with
``cryptography``). The bar: a robot publishing under another robot's id is refused by the ACL.

No fixed sleeps: each check that something did *not* arrive sends an allowed marker after it on the
same session and waits for the marker (a session's puts arrive in order).
"""

from __future__ import annotations

import datetime as dt
import ipaddress
import json
import socket
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pytest

zenoh = pytest.importorskip("zenoh")
json5 = pytest.importorskip("json5")

ZENOH_DIR = Path(__file__).resolve().parents[2] / "deploy" / "zenoh"
MISSION = "m"
Factory = Callable[[str], Any]


def load_config(name: str) -> dict[str, Any]:
    """A deploy file as a dict (json5: comments, bare keys, trailing commas)."""
    data = json5.loads((ZENOH_DIR / name).read_text())
    assert isinstance(data, dict)
    return data


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def open_session(cfg: dict[str, Any]) -> Any:
    return zenoh.open(zenoh.Config.from_json5(json.dumps(cfg)))


def as_client(cfg: dict[str, Any], endpoint: str) -> dict[str, Any]:
    """A client file pointed at the test router; no listener (so no port clashes on a shared host)."""
    cfg = {**cfg, "mode": "client", "connect": {"endpoints": [endpoint]}}
    cfg.setdefault("listen", {})["endpoints"] = []
    return cfg


def swap_paths(node: Any, old: str, new: str) -> Any:
    """Replace the directory prefix ``old`` in every string of a config tree."""
    if isinstance(node, dict):
        return {k: swap_paths(v, old, new) for k, v in node.items()}
    if isinstance(node, list):
        return [swap_paths(v, old, new) for v in node]
    if isinstance(node, str) and node.startswith(old):
        return new + node[len(old):]
    return node


# ---------------------------------------------------------------- certificates (mTLS setup)

def _write_cert(
    directory: Path, stem: str, cn: str, ca: tuple[Any, Any] | None, server: bool = False
) -> tuple[Any, Any]:
    """An EC P-256 certificate with CN=``cn`` signed by ``ca`` (self-signed CA when None)."""
    from cryptography import x509
    from cryptography.hazmat.primitives import hashes, serialization
    from cryptography.hazmat.primitives.asymmetric import ec
    from cryptography.x509.oid import ExtendedKeyUsageOID, NameOID

    key = ec.generate_private_key(ec.SECP256R1())
    name = x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, cn)])
    now = dt.datetime.now(dt.UTC)
    builder = (
        x509.CertificateBuilder()
        .subject_name(name)
        .issuer_name(ca[0].subject if ca else name)
        .public_key(key.public_key())
        .serial_number(x509.random_serial_number())
        .not_valid_before(now - dt.timedelta(minutes=5))
        .not_valid_after(now + dt.timedelta(days=1))
    )
    if ca is None:
        builder = builder.add_extension(x509.BasicConstraints(ca=True, path_length=None), critical=True)
        builder = builder.add_extension(
            x509.KeyUsage(digital_signature=True, key_cert_sign=True, crl_sign=True, content_commitment=False,
                          key_encipherment=False, data_encipherment=False, key_agreement=False,
                          encipher_only=False, decipher_only=False), critical=True)
    else:
        builder = builder.add_extension(x509.BasicConstraints(ca=False, path_length=None), critical=True)
        usage = ExtendedKeyUsageOID.SERVER_AUTH if server else ExtendedKeyUsageOID.CLIENT_AUTH
        builder = builder.add_extension(x509.ExtendedKeyUsage([usage]), critical=False)
        alt: list[x509.GeneralName] = [x509.DNSName(cn)]
        if server:
            alt += [x509.DNSName("localhost"), x509.IPAddress(ipaddress.ip_address("127.0.0.1"))]
        builder = builder.add_extension(x509.SubjectAlternativeName(alt), critical=False)
    cert = builder.sign(ca[1] if ca else key, hashes.SHA256())
    directory.mkdir(parents=True, exist_ok=True)
    (directory / f"{stem}.pem").write_bytes(cert.public_bytes(serialization.Encoding.PEM))
    (directory / f"{stem}.key").write_bytes(key.private_bytes(
        serialization.Encoding.PEM, serialization.PrivateFormat.PKCS8, serialization.NoEncryption()))
    return cert, key


def make_pki(root: Path, clients: list[str]) -> None:
    """The layout the deploy files expect: router/{ca,router}.*, and <id>/{ca,robot|center}.* per client."""
    ca = _write_cert(root / "ca", "ca", "asyncscan-test-ca", None)
    ca_pem = (root / "ca" / "ca.pem").read_bytes()
    _write_cert(root / "router", "router", "router", ca, server=True)
    (root / "router" / "ca.pem").write_bytes(ca_pem)
    for cid in clients:
        _write_cert(root / cid, "center" if cid == "center" else "robot", cid, ca)
        (root / cid / "ca.pem").write_bytes(ca_pem)


# ---------------------------------------------------------------- the two setups

@dataclass
class Deployment:
    """A running router with the ACL, and a way to open a client session as a given identity."""

    name: str
    client: Factory
    endpoint: str
    """What clients dial (for the mTLS setup a name in the router certificate)."""
    certs: Path
    router: Any = None
    sessions: list[Any] = field(default_factory=list)

    def open(self, identity: str) -> Any:
        session = self.client(identity)
        self.sessions.append(session)
        return session


def _usrpwd(tmp_path: Path) -> tuple[dict[str, Any], Factory, str]:
    port = free_port()
    router = load_config("router.json5")
    router["listen"]["endpoints"] = [f"tcp/127.0.0.1:{port}"]
    router["transport"]["auth"]["usrpwd"]["dictionary_file"] = str(ZENOH_DIR / "users.txt")

    def client(identity: str) -> Any:
        return open_session(as_client(load_config(f"compose/{identity}.json5"), f"tcp/127.0.0.1:{port}"))

    return router, client, f"tcp/127.0.0.1:{port}"


def _mtls(tmp_path: Path) -> tuple[dict[str, Any], Factory, str]:
    port = free_port()
    make_pki(tmp_path, ["center", "r0", "r1"])
    router = swap_paths(load_config("router-tls.json5"), "/etc/zenoh/certs/", f"{tmp_path}/router/")
    router["listen"]["endpoints"] = [f"tls/127.0.0.1:{port}"]

    def client(identity: str) -> Any:
        name = "center-tls.json5" if identity == "center" else "agent-tls.json5"
        cfg = swap_paths(load_config(name), "/etc/asyncscan/certs/", f"{tmp_path}/{identity}/")
        return open_session(as_client(cfg, f"tls/localhost:{port}"))

    return router, client, f"tls/localhost:{port}"


SETUPS = {"usrpwd": _usrpwd, "mtls": _mtls}


@pytest.fixture(params=sorted(SETUPS))
def deployment(request: pytest.FixtureRequest, tmp_path: Path) -> Iterator[Deployment]:
    """The router of one deploy file on a loopback port, with the client factory that matches it."""
    router_cfg, client, endpoint = SETUPS[request.param](tmp_path)
    dep = Deployment(request.param, client, endpoint, tmp_path)
    dep.router = open_session(router_cfg)
    try:
        yield dep
    finally:
        for session in reversed(dep.sessions):
            session.close()
        dep.router.close()


# ---------------------------------------------------------------- helpers

class Inbox:
    """Samples received by a callback, with a condition to wait on (no fixed sleeps)."""

    def __init__(self) -> None:
        self.keys: list[str] = []
        self.items: list[tuple[str, bytes]] = []
        self._cond = threading.Condition()

    def __call__(self, sample: Any) -> None:
        payload = sample.payload.to_bytes() if sample.payload is not None else b""
        with self._cond:
            self.keys.append(str(sample.key_expr))
            self.items.append((str(sample.key_expr), payload))
            self._cond.notify_all()

    def wait_for_item(self, item: tuple[str, bytes], timeout_s: float = 10.0) -> None:
        deadline = time.monotonic() + timeout_s
        with self._cond:
            while item not in self.items:
                left = deadline - time.monotonic()
                assert left > 0, f"{item} never arrived; got {self.items}"
                self._cond.wait(left)

    def wait_for(self, key: str, timeout_s: float = 10.0) -> None:
        deadline = time.monotonic() + timeout_s
        with self._cond:
            while key not in self.keys:
                left = deadline - time.monotonic()
                assert left > 0, f"{key} never arrived; got {self.keys}"
                self._cond.wait(left)


def robot_key(robot: str, leaf: str) -> str:
    return f"asyncscan/{MISSION}/robot/{robot}/{leaf}"


def put_until_seen(session: Any, key: str, inbox: Inbox, timeout_s: float = 10.0) -> None:
    """Put ``key`` until ``inbox`` has it: the subscription takes a moment to reach the router."""
    deadline = time.monotonic() + timeout_s
    while key not in inbox.keys:
        assert time.monotonic() < deadline, f"{key} never arrived; got {inbox.keys}"
        session.put(key, b"ready")
        try:
            inbox.wait_for(key, timeout_s=0.2)
        except AssertionError:
            continue


# ---------------------------------------------------------------- the tests

def test_robot_publishes_only_under_its_own_id(deployment: Deployment) -> None:
    center = deployment.open("center")
    inbox = Inbox()
    sub = center.declare_subscriber("asyncscan/**", inbox)
    r0, r1 = deployment.open("r0"), deployment.open("r1")
    try:
        put_until_seen(r0, robot_key("r0", "alive-check"), inbox)
        put_until_seen(r1, robot_key("r1", "alive-check"), inbox)
        for me, other, session in (("r0", "r1", r0), ("r1", "r0", r1)):
            for leaf in ("status", "scan", "alive"):
                session.put(robot_key(other, leaf), f"{me} as {other}".encode())  # refused by the ACL
            for wildcard in ("*", "r$*", "**"):  # a wildcard robot id would reach every robot's key
                session.put(robot_key(wildcard, "status"), f"{me} as {wildcard}".encode())
            session.put(f"asyncscan/{MISSION}/**", f"{me} as everyone".encode())
            session.put(f"asyncscan/{MISSION}/center/state", f"{me} as center".encode())  # not its key
            for leaf in ("status", "scan"):
                session.put(robot_key(me, leaf), f"{me} genuine".encode())  # allowed, sent after them
        for me in ("r0", "r1"):
            inbox.wait_for_item((robot_key(me, "scan"), f"{me} genuine".encode()))
        assert (robot_key("r0", "status"), b"r0 genuine") in inbox.items
        assert (robot_key("r1", "status"), b"r1 genuine") in inbox.items
        leaked = [item for item in inbox.items if b"genuine" not in item[1] and item[1] != b"ready"]
        assert leaked == [], f"the ACL let through {leaked}"
    finally:
        sub.undeclare()


def test_robot_receives_only_its_own_path(deployment: Deployment) -> None:
    center = deployment.open("center")
    r0 = deployment.open("r0")
    own, foreign = Inbox(), Inbox()
    subs = [r0.declare_subscriber(robot_key("r0", "path"), own),
            r0.declare_subscriber(robot_key("r1", "path"), foreign)]  # refused by the ACL
    try:
        put_until_seen(center, robot_key("r0", "path"), own)
        center.put(robot_key("r1", "path"), b"r1's tasks")
        center.put(robot_key("r0", "path"), b"r0's tasks, sent after")
        deadline = time.monotonic() + 10.0
        while own.keys.count(robot_key("r0", "path")) < 2:
            assert time.monotonic() < deadline, own.keys
            time.sleep(0.01)
        assert foreign.keys == [], "r0 received r1's task path"
    finally:
        for sub in subs:
            sub.undeclare()


def test_liveliness_token_only_for_its_own_id(deployment: Deployment) -> None:
    center = deployment.open("center")
    seen = Inbox()
    sub = center.liveliness().declare_subscriber(f"asyncscan/{MISSION}/robot/*/alive", seen)
    r0 = deployment.open("r0")
    try:
        foreign = r0.liveliness().declare_token(robot_key("r1", "alive"))  # refused by the ACL
        mine = r0.liveliness().declare_token(robot_key("r0", "alive"))
        seen.wait_for(robot_key("r0", "alive"))
        assert robot_key("r1", "alive") not in seen.keys, "r0 declared r1's liveliness token"
        mine.undeclare()
        foreign.undeclare()
    finally:
        sub.undeclare()


def test_unauthenticated_clients_are_refused(deployment: Deployment) -> None:
    """A wrong password (usrpwd) or no client certificate (mTLS) gets no session at all."""
    deployment.open("r0")  # the control: with its own credentials r0 gets in
    if deployment.name == "usrpwd":
        cfg = load_config("compose/r0.json5")
        cfg["transport"]["auth"]["usrpwd"]["password"] = "not-r0s-password"
    else:
        cfg = swap_paths(load_config("agent-tls.json5"), "/etc/asyncscan/certs/", f"{deployment.certs}/r0/")
        tls = cfg["transport"]["link"]["tls"]
        del tls["connect_certificate"], tls["connect_private_key"]
        tls["enable_mtls"] = False
    cfg = as_client(cfg, deployment.endpoint)
    cfg["connect"]["timeout_ms"] = 2000
    with pytest.raises(zenoh.ZError):
        open_session(cfg).close()
