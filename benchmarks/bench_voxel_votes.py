"""The object map's vote store: attributes appended in first-vote order (``VoxelVotes``) against the layout before
session 36, which inserted the seven summed float columns in key order, side by side on one vote stream.

Run: ``.venv/bin/python benchmarks/bench_voxel_votes.py [--frames N] [--points P] [--seed S]``. The stream is what a
robot's frames give the object map: each frame votes ``P`` points with a few labels into a 2 m window that sweeps a
20 m x 20 m floor plan, on three levels of surface points 4 cm apart (2 cm voxels), so frames see voxels again and
add new ones to a map of several hundred thousand. Both stores see the same frames; their keys, labels and values
are checked equal at the end.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from center.mapping import VoxelVotes


class KeyOrderVotes(VoxelVotes):
    """``VoxelVotes`` as it was: the attributes in key order, one ``np.insert`` along axis 0 per frame (the
    store's two attribute hooks overridden; the votes and majorities are the same code)."""

    def __init__(self, voxel_size: float, channels: int = 0) -> None:
        super().__init__(voxel_size, channels)
        self._sorted = np.empty((0, channels))

    @property
    def values(self) -> np.ndarray:
        return self._sorted

    def values_at(self, rows: np.ndarray) -> np.ndarray:
        return self._sorted[rows]

    @property
    def nbytes(self) -> int:
        return int(super().nbytes + self._sorted.nbytes)

    def _add_values(self, rows: np.ndarray, vals: np.ndarray) -> None:
        self._sorted[rows] += vals

    def _insert_values(self, at: np.ndarray, vals: np.ndarray) -> None:
        self._sorted = np.insert(self._sorted, at, vals, axis=0)


def _stream(frames: int, points: int, seed: int):
    """(points (P, 3), labels (P,), values (P, 7)) per frame: a 2 m window sweeping the volume in a lawnmower path."""
    rng = np.random.default_rng(seed)
    for i in range(frames):
        t = i / max(frames - 1, 1)
        row, along = divmod(t * 10.0, 1.0)
        cx = 1.0 + 18.0 * (along if int(row) % 2 == 0 else 1.0 - along)
        cy = 1.0 + 1.8 * row
        xy = np.round(rng.normal((cx, cy), 0.6, size=(points, 2)) / 0.04) * 0.04 + 0.01  # surfaces seen again
        p = np.column_stack([xy, rng.choice((0.31, 0.75, 1.21), size=points)])
        lab = rng.integers(0, 6, size=points)
        vals = np.concatenate([p, rng.normal(size=(points, 3)), np.ones((points, 1))], axis=1)
        yield p, lab, vals


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=800)
    ap.add_argument("--points", type=int, default=12000)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    stores = {"appended (VoxelVotes)": VoxelVotes(0.02, channels=7), "key order (before)": KeyOrderVotes(0.02, channels=7)}
    spent = dict.fromkeys(stores, 0.0)
    for p, lab, vals in _stream(args.frames, args.points, args.seed):
        for name, store in stores.items():
            t0 = time.perf_counter()
            store.add(p, lab, vals)
            spent[name] += time.perf_counter() - t0
    new, old = stores.values()
    assert np.array_equal(new.keys, old.keys) and np.array_equal(new.label, old.label)
    assert np.array_equal(new.values, old.values), "the two layouts must hold the same sums"
    for name, store in stores.items():
        print(f"{name:22s}: {1000 * spent[name] / args.frames:6.2f} ms/frame, {len(store):,} voxels, "
              f"{store.nbytes / 2**20:6.1f} MiB")
    a, b = spent.values()
    print(f"key order / appended: {b / a:.2f}x ({args.frames} frames of {args.points} points, same keys, labels, sums)")


if __name__ == "__main__":
    main()
