"""glibc heap settings for a long-running center: big temporary arrays go back to the OS when freed.

Why: the maps grow by re-allocating sorted numpy arrays (``VoxelVotes``) and Open3D buffers of tens of
MB, frame after frame. glibc raises its mmap threshold dynamically (up to 32 MB) after such frees, so
later arrays come from the heap, and the freed ones stay resident as fragmentation: the center's RSS
climbs well beyond what it holds. A fixed 8 MB threshold keeps large arrays in their own mappings
(returned on free), and ``malloc_trim`` every few seconds gives back what the heap freed. Measured on a
lockstep soak (16 robots, xlarge, 1 -> 5 simulated minutes): RSS beyond the maps +26 % untuned, +15 %
with the trim alone, +10 % with both (a 1 MB threshold: also +10 %, but ~20 % slower; 8 MB: ~10 %).
No-ops where glibc is not the allocator.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import logging

log = logging.getLogger(__name__)

M_MMAP_THRESHOLD = -3
MMAP_THRESHOLD_BYTES = 8 << 20

_libc: ctypes.CDLL | None = None


def _load() -> ctypes.CDLL | None:
    global _libc
    if _libc is None:
        name = ctypes.util.find_library("c")
        try:
            lib = ctypes.CDLL(name) if name else None
        except OSError:
            lib = None
        if lib is None or not hasattr(lib, "mallopt") or not hasattr(lib, "malloc_trim"):
            return None
        _libc = lib
    return _libc


def tune_heap() -> bool:
    """Fix the mmap threshold (call once at process start); False where it is not glibc."""
    lib = _load()
    if lib is None:
        return False
    ok = bool(lib.mallopt(M_MMAP_THRESHOLD, MMAP_THRESHOLD_BYTES))
    if not ok:
        log.debug("mallopt(M_MMAP_THRESHOLD) refused")
    return ok


def trim_heap() -> None:
    """Return freed heap memory to the OS (cheap when there is little to give back)."""
    lib = _load()
    if lib is not None:
        lib.malloc_trim(0)
