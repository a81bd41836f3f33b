"""``asyncscan router``: a Zenoh router from Python (a session in router mode), for machines without zenohd.

The center and the agents then run as clients of it (``--mode client --connect tcp/<host>:7447``). It
prints where it really listens (port 0 picks a free one), runs until SIGINT or SIGTERM, closes its
session and exits 0. A ``--zenoh-config`` file (e.g. ``deploy/zenoh/router.json5``, with its access
control) is read by Zenoh itself; explicit ``--listen``/``--connect`` flags override its endpoints.
"""

from __future__ import annotations

import argparse
import json
import signal
import sys
import threading
from typing import Any

from .errors import UsageError

DEFAULT_LISTEN = "tcp/127.0.0.1:7447"


def add_router_command(sub: Any) -> None:
    """The ``router`` subcommand's flags."""
    p = sub.add_parser("router", help="a Zenoh router (for machines without zenohd)")
    p.add_argument("--listen", action="append", default=None, metavar="ENDPOINT",
                   help=f"endpoint to listen on (repeatable; default {DEFAULT_LISTEN}, or the config file's; "
                        "tcp/0.0.0.0:7447 for robots on other machines)")
    p.add_argument("--connect", action="append", default=None, metavar="ENDPOINT",
                   help="another router to connect to (repeatable)")
    p.add_argument("--zenoh-config", default=None, metavar="FILE", help="a zenoh JSON5 config file (router)")


def _options(args: argparse.Namespace) -> Any:
    from protocol.transport import ZenohOptions

    listen = args.listen or ([] if args.zenoh_config else [DEFAULT_LISTEN])
    try:
        return ZenohOptions(mode="router", listen=tuple(listen), connect=tuple(args.connect or ()),
                            config_file=args.zenoh_config)
    except ValueError as exc:
        raise UsageError(str(exc)) from None


def listening_locators(session: Any, fallback: list[str]) -> list[str]:
    """The router's real locators from its admin space; the configured endpoints if that is closed."""
    try:
        for reply in session.get(f"@/{session.info.zid()}/router", timeout=2.0):
            if reply.ok is not None:
                locators = json.loads(reply.ok.payload.to_string()).get("locators") or []
                if locators:
                    return [str(x) for x in locators]
    except Exception:  # an admin space closed by the config file: fall back, it is only for the message
        pass
    return fallback


def _configured_endpoints(conf: Any) -> list[str]:
    try:
        value = json.loads(conf.get_json("listen/endpoints"))
    except Exception:
        return []
    if isinstance(value, dict):  # per-mode endpoints: {router: [...], peer: [...]}
        value = value.get("router", [])
    return [str(v) for v in value] if isinstance(value, list) else []


def router_command(args: argparse.Namespace) -> int:
    import zenoh

    options = _options(args)
    try:
        conf = options.to_config()
        if not args.zenoh_config:
            # read-only admin space, as zenohd has by default: it tells us (and tools) the real locators
            conf.insert_json5("adminspace", json.dumps({"enabled": True, "permissions": {"read": True, "write": False}}))
    except Exception as exc:  # zenoh.ZError or OSError on a bad file
        raise UsageError(f"bad zenoh config {args.zenoh_config}: {exc}") from None
    stop = threading.Event()
    signal.signal(signal.SIGINT, lambda *_: stop.set())
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    try:
        session = zenoh.open(conf)
    except Exception as exc:  # e.g. the port is taken
        raise UsageError(f"cannot start the router: {str(exc).split(' at /')[0]}") from None
    try:
        locators = listening_locators(session, _configured_endpoints(conf))
        print(f"asyncscan router {session.info.zid()} listening on {', '.join(locators) or '(nothing)'}", flush=True)
        stop.wait()
    finally:
        session.close()
    print("asyncscan router stopped", file=sys.stderr, flush=True)
    return 0
