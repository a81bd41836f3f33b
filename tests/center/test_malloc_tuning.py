"""The center's heap settings: freed big arrays leave the resident set (glibc), harmless elsewhere."""

from __future__ import annotations

import subprocess
import sys

PROBE = """
import sys
import numpy as np
from center.malloc_tuning import trim_heap, tune_heap
from sim_agents.soak import rss_mb
if sys.argv[1] == "tuned":
    assert tune_heap()
base = rss_mb()
big = np.ones(24 * 1024 * 1024 // 8); del big  # glibc raises its mmap threshold to 24 MB
chunks, keep = [], []
for _ in range(14):  # 12 MB arrays with small long-lived ones between them, as the maps' re-allocations
    chunks.append(np.ones(12 * 1024 * 1024 // 8))
    keep.append(np.ones(2000))
del chunks
if sys.argv[1] == "tuned":
    trim_heap()
print(round(rss_mb() - base))
"""


def _retained_mb(mode: str) -> int:
    out = subprocess.run([sys.executable, "-c", PROBE, mode], capture_output=True, text=True, timeout=60, check=True)
    return int(out.stdout.strip())


def test_freed_big_arrays_leave_the_resident_set() -> None:
    assert _retained_mb("default") > 100  # 160 MB freed, most of it still resident: fragmentation
    assert _retained_mb("tuned") < 20
