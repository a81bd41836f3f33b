"""The methods a mission can run: ours and the variants that switch parts of it off.

Each method is a set of ``MissionParams`` overrides. The paper's other baselines (Dong 2019, NBO×1/×4)
and the fixed-mode ablations (NoSw) need more than a switch and are not available yet.
"""

from __future__ import annotations

from typing import Any

METHODS: dict[str, dict[str, Any]] = {
    "ours": {},
    "noflow": {"synchronous": True},  # synchronous rounds: plan only when every robot is done
    "nore": {"reconstruction": False},  # exploration tasks only, no reconstructor mode
}
AVAILABLE_METHODS = tuple(METHODS)


def method_overrides(method: str) -> dict[str, Any]:
    try:
        return dict(METHODS[method])
    except KeyError:
        raise ValueError(f"method {method!r} is not available yet (available: {', '.join(METHODS)})") from None
