"""The small mission the fuzz tests attack, and a digest of everything it has stored.

The mission is the lockstep runner's own world (the real ``CenterService`` on the in-memory bus) in the
two-room scene, stepped until both robots have joined, scanned and received task paths, then paused so
that nothing but the fuzzed messages could change it. ``stored_state`` is what "nothing already stored
is lost or changed" means: robots (poses, paths, revisions, counters), both map layers, the object
reconstruction and the planning figures; the rejection counters are left out (they must rise).
"""

from __future__ import annotations

import dataclasses
import hashlib
from typing import Any

import numpy as np

from center.core.mission import MissionCore
from sim_agents.lockstep import LockstepConfig, LockstepWorld, build_lockstep
from sim_agents.scenes import two_room_scene

MISSION = "m"
ROBOTS = ("r0", "r1")


def build_fuzz_mission(steps: int = 60) -> LockstepWorld:
    """Mission "m", robots r0 and r1 (the roster), ``steps`` x 0.2 s simulated, then paused."""
    world = build_lockstep(two_room_scene(samples_per_object=200), LockstepConfig(robots=len(ROBOTS)), MISSION)
    world.step(steps)
    assert world.core.counters.scans > 0 and all(r.path for r in world.core.robots.values())
    assert world.service.command("pause") == "paused"
    world.service.pump()
    world.service.tick()  # flush paths still pending, so the digest below is final
    return world


def _digest(*arrays: np.ndarray) -> str:
    h = hashlib.sha256()
    for a in arrays:
        a = np.ascontiguousarray(a)
        h.update(str((a.dtype.str, a.shape)).encode())
        h.update(a.tobytes())
    return h.hexdigest()


def stored_state(core: MissionCore) -> dict[str, Any]:
    """Everything a bad message must not touch (compare two calls with ``==``)."""
    c = core.counters
    clouds = core.objects.clouds()
    return {
        "state": str(core.state),
        "now": core.now,
        "accepted": (c.received, c.bytes, c.scans, c.statuses, c.stale, dict(c.by_robot),
                     dict(c.bytes_by_robot)),
        "robots": {rid: dataclasses.asdict(r) for rid, r in sorted(core.robots.items())},
        "map": (core.map._version, _digest(core.map.lidar.logodds, core.map.depth.logodds)),
        "objects": (core.objects.frames, core.objects.assessments, core.objects.views(),
                    {k: _digest(v) for k, v in sorted(clouds.items())}),
        "planning": core.planning.summary(),
        "pending_paths": sorted(core._pending_paths),
    }


def rejections(core: MissionCore) -> tuple[int, dict[str, int]]:
    return core.counters.rejected, dict(core.counters.rejected_by_reason)
