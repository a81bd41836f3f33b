"""Synthetic run records, shaped like the lines of ``runs.jsonl``, for the table and statistics tests."""

from __future__ import annotations

from typing import Any

import pytest


def record(method: str, size: str, seed: int, robots: int = 4, status: str = "ok", **metrics: float) -> dict[str, Any]:
    """One run record; metrics not given get plausible defaults."""
    base = {"o_comp": 70.0, "o_rms": 0.035, "t_c_min": 15.0, "d_c_m": 500.0, "d_lb": 0.15, "t_lb": 0.04,
            "terminated": True, "explored_fraction": 0.99}
    rec: dict[str, Any] = {"key": f"{method}_{size}_s{seed}_r{robots}", "method": method, "size": size, "seed": seed,
                           "robots": robots, "status": status, "config": "test", "wall_s": 1.0}
    if status == "ok":
        rec["metrics"] = {**base, **metrics}
    else:
        rec["error"] = "RuntimeError: boom"
    return rec


@pytest.fixture
def ours_vs_dong() -> list[dict[str, Any]]:
    """Five seeds of two size classes where Ours is clearly faster than Dong (T-C 10+s vs 20+2s minutes)
    and Dong waits more (T-LB), so every Dong ordering must hold; plus one failed Dong run on seed 5."""
    recs = []
    for size in ("small", "medium"):
        for seed in range(5):
            recs.append(record("ours", size, seed, t_c_min=10.0 + seed, t_lb=0.03, o_comp=72.0 + seed))
            recs.append(record("dong", size, seed, t_c_min=20.0 + 2 * seed, t_lb=0.2 + 0.01 * seed,
                               o_comp=50.0 + 0.5 * seed))
    recs.append(record("dong", "small", 5, status="failed"))
    return recs
