"""A short soak: eight agent processes and the center on loopback Zenoh, scanning at their normal rate.

The full soak (16 processes for 10 simulated minutes, 32 robots in lockstep) is
``benchmarks/bench_soak.py``; this one checks in about a minute that the center keeps up: no scan
produced by any agent is dropped and its inbox stays short.
"""

from __future__ import annotations

import pytest

from sim_agents.soak import distributed_soak

pytestmark = pytest.mark.slow


def test_eight_agent_processes_lose_no_scan(tmp_path) -> None:
    result = distributed_soak(agents=8, sim_s=60.0, size="small", seed=0, time_scale=4.0, light=True,
                              out_dir=tmp_path, sample_s=1.0)
    print("\n" + "\n".join(result.lines()))
    assert result.details["agents_reporting"] == 8, result.details
    # every agent scanned (ten scans each at least): how many depends on how much CPU the eight processes get
    # (806 alone on the 2-core machine, 226 beside the parallel test suite); throughput is the soak benchmark's
    assert result.scans > 10 * 8
    assert result.dropped == 0, result.details
    assert result.queue_depth_max < 400
    assert result.rss_end_mb < 3000
    assert 0 < result.maps_start_mb <= result.maps_end_mb < result.rss_end_mb  # the maps' share is accounted
