"""The methods a mission can run: ours, the paper's baselines and its ablations.

Each method is a set of ``MissionParams`` overrides of the same code (paper section 6, Tables 1-3):

- ``ours``: task-flow, both task kinds, mode switching, the modified MDMTSP.
- ``dong``: Dong et al. 2019 as we approximate it: synchronous intervals (plan only when every robot is
  done), frontier-based exploration tasks only, one sensor setup (explorer), capacity-balanced
  assignment plus a TSP per robot (``center.assignment.balanced``) for its optimal-mass-transport step.
- ``nbo1``: Liu et al. 2018's next-best-object guidance (``center.assignment.nbo``), sequential (plan when
  the robot is done), both task kinds. The experiment harness runs it as NBO x1 (one robot, its time and
  distance divided by the fleet size) and NBO x4 (one isolated mission per pre-split region).
- ``nosw-3e1r`` / ``nosw-2e2r`` / ``nosw-1e3r``: modes frozen per robot (explorers only explore,
  reconstructors only reconstruct), in those proportions of the fleet.
- ``nore``: exploration tasks only, every robot an explorer. ``noex``: every task with reconstructor
  properties (slow, hand camera). ``noflow``: synchronous rounds instead of the task-flow.
"""

from __future__ import annotations

from typing import Any

METHODS: dict[str, dict[str, Any]] = {
    "ours": {},
    "dong": {"synchronous": True, "reconstruction": False, "assigner": "balanced"},
    "nbo1": {"synchronous": True, "assigner": "nbo", "recon_reoffer_rounds": 0},
    "nosw-3e1r": {"mode_policy": "fixed", "explorer_share": 0.75},
    "nosw-2e2r": {"mode_policy": "fixed", "explorer_share": 0.5},
    "nosw-1e3r": {"mode_policy": "fixed", "explorer_share": 0.25},
    "nore": {"reconstruction": False},
    "noex": {"mode_policy": "reconstructor"},
    "noflow": {"synchronous": True},
}
AVAILABLE_METHODS = tuple(METHODS)
HARNESS_ONLY = {"nbo4": "NBO x4 runs one isolated single-robot mission per region: run it with `asyncscan bench`"}
"""Methods that are not one mission, and why."""


def method_overrides(method: str) -> dict[str, Any]:
    try:
        return dict(METHODS[method])
    except KeyError:
        raise ValueError(unavailable(method)) from None


def unavailable(method: str) -> str:
    """The error for a method that cannot run as one mission."""
    if method in HARNESS_ONLY:
        return f"method {method!r}: {HARNESS_ONLY[method]}"
    return f"unknown method {method!r} (available: {', '.join(METHODS)})"
