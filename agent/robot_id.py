"""``--robot-id auto``: claim the lowest free id ``r0``, ``r1``, ... of a mission, with liveliness tokens.

Replicas of one container (``deploy.replicas`` in compose) all run the same command line, so they cannot
be told their ids. Each one instead holds a Zenoh liveliness token
``asyncscan/{m}/robot/{id}/claim/{nonce}`` for the id it claims, for as long as it runs:

1. watch every claim and every robot's ``alive`` token of the mission (with history), for ``settle_s``;
2. pick the lowest id that nobody claims or holds, declare a claim token for it, wait ``settle_s``;
3. if, meanwhile, a robot with that id came alive or another claim with a smaller nonce appeared, drop
   the claim and go back to 2; otherwise the id is ours.

Two agents that pick the same id at the same time both see both claims after the wait, and the smaller
nonce keeps it. An agent that arrives later sees the held claim in step 1 and never picks that id. A
crashed agent's token vanishes with its session, so a restarted one gets an id back. The claimed
number ``k`` also chooses the simulated robot's start pose. The scheme needs the wait to be longer than
the time a token takes to reach the others (milliseconds on a LAN; the default is 1 s).
"""

from __future__ import annotations

import random
import re
import threading
import uuid
from dataclasses import dataclass

from protocol import keys
from protocol.transport import Closeable, Transport

AUTO = "auto"
"""The ``--robot-id`` value that asks for a claimed id (so no robot can be named ``auto``)."""


@dataclass
class Claim:
    """A claimed robot id; ``close()`` releases it (the agent holds it for its lifetime)."""

    robot_id: str
    index: int
    token: Closeable

    def close(self) -> None:
        self.token.close()


class ClaimError(RuntimeError):
    """No id could be claimed (all taken, or interrupted)."""


def _claim_key(mission: str, robot: str, nonce: str) -> str:
    return f"{keys.ROOT}/{mission}/robot/{robot}/claim/{nonce}"


def claim_robot_id(transport: Transport, mission_id: str, *, prefix: str = "r", settle_s: float = 1.0,
                   max_robots: int = 64, nonce: str | None = None, stop: threading.Event | None = None,
                   rng: random.Random | None = None) -> Claim:
    """Claim the lowest free ``{prefix}{k}`` of ``mission_id`` (see the module docstring)."""
    keys.check_id(mission_id, "mission id")
    if not re.fullmatch(r"[A-Za-z_\-]{1,32}", prefix):
        raise ValueError(f"bad robot id prefix {prefix!r}")
    nonce = nonce or uuid.uuid4().hex
    keys.check_id(nonce, "claim nonce")
    stop = stop or threading.Event()
    rng = rng or random.Random(nonce)
    root = f"{keys.ROOT}/{mission_id}/robot/"
    claim_re = re.compile(rf"^{re.escape(root)}(?P<r>[^/]+)/claim/(?P<n>[^/]+)$")
    alive_re = re.compile(rf"^{re.escape(root)}(?P<r>[^/]+)/alive$")
    live: set[str] = set()
    lock = threading.Lock()

    def on_token(key: str, alive: bool) -> None:  # transport thread: record and return
        with lock:
            (live.add if alive else live.discard)(key)

    def snapshot() -> tuple[dict[str, set[str]], set[str]]:
        with lock:
            current = list(live)
        claims: dict[str, set[str]] = {}
        holders: set[str] = set()
        for key in current:
            if m := claim_re.match(key):
                claims.setdefault(m["r"], set()).add(m["n"])
            elif m := alive_re.match(key):
                holders.add(m["r"])
        return claims, holders

    def wait(seconds: float) -> None:
        if stop.wait(seconds):
            raise ClaimError("interrupted while claiming a robot id")

    subs = [transport.subscribe_liveliness(f"{root}*/claim/*", on_token),
            transport.subscribe_liveliness(f"{root}*/alive", on_token)]
    try:
        wait(settle_s)
        lost: set[str] = set()
        for _ in range(2 * max_robots):
            claims, holders = snapshot()
            taken = lost | holders | {r for r, ns in claims.items() if ns - {nonce}}
            index = next((k for k in range(max_robots) if f"{prefix}{k}" not in taken), None)
            if index is None:
                raise ClaimError(f"all {max_robots} robot ids {prefix}0..{prefix}{max_robots - 1} are taken")
            robot = f"{prefix}{index}"
            token = transport.declare_liveliness(_claim_key(mission_id, robot, nonce))
            wait(settle_s)
            claims, holders = snapshot()
            if robot in holders or any(n < nonce for n in claims.get(robot, set())):
                token.close()
                lost.add(robot)
                wait(rng.uniform(0.0, settle_s / 2))
                continue
            return Claim(robot, index, token)
        raise ClaimError("could not claim a robot id (too many concurrent claims)")
    finally:
        for sub in subs:
            sub.close()
