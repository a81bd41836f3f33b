"""TSDF memory bound: the same recorded depth frames fused at several ``tsdf_resident_mb`` bounds.

    .venv/bin/python benchmarks/bench_tsdf_paging.py --store out/bench/soak/run4/soak --bounds 0 128 192 256

``--store`` is any mission's data directory (``mission.sqlite`` + ``scans/``: what ``asyncscan run`` or a
soak keeps under ``out/``); its depth frames are replayed in the order the center accepted them, with the
head frames at the mission's default stride, into a fresh :class:`center.mapping.tsdf.TSDFMap` per bound.
Prints per bound: frames per wall second of integration (paging included), the TSDF's memory at the end
(hash map as allocated), blocks in memory / in all, tiles written to disk and read back, MB on disk, and
the time to mesh the whole map at the end (slab by slab when paged). Bound 0 is the unbounded reference:
the meshes must have the same triangle count.
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import replace
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from center.core.objects import tsdf_params  # noqa: E402
from center.core.params import MissionParams  # noqa: E402
from center.mapping.tsdf import TSDFMap  # noqa: E402
from center.persistence.store import MissionStore  # noqa: E402
from protocol import DepthFrame, ProtocolError, decode_scan  # noqa: E402


def frames(store_dir: Path, limit: int) -> list[DepthFrame]:
    store = MissionStore.open_readonly(store_dir)
    out: list[DepthFrame] = []
    try:
        for stored in store.iter_scans():
            if not stored.kind.startswith("depth"):
                continue
            try:
                scan = decode_scan(stored.payload)
            except ProtocolError:
                continue
            if isinstance(scan, DepthFrame):
                out.append(scan)
                if limit and len(out) >= limit:
                    break
    finally:
        store.close()
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--store", required=True, help="a mission data directory (holds mission.sqlite)")
    ap.add_argument("--bounds", type=float, nargs="+", default=[0.0, 128.0, 192.0, 256.0],
                    help="tsdf_resident_mb values to compare (0: unbounded)")
    ap.add_argument("--max-frames", type=int, default=0, help="replay at most this many depth frames (0: all)")
    args = ap.parse_args()
    t0 = time.perf_counter()
    recorded = frames(Path(args.store), args.max_frames)
    print(f"{len(recorded)} depth frames from {args.store} (read in {time.perf_counter() - t0:.1f} s)", flush=True)
    if not recorded:
        print("no depth frames in the store")
        return 1
    base = MissionParams(mission_id="bench")
    print("| bound MB | frames/s | TSDF MB in memory | blocks in memory / all | tiles written / read | MB on disk "
          "| mesh s | triangles |")
    print("|---|---|---|---|---|---|---|---|")
    reference = None
    for bound in args.bounds:
        tsdf = TSDFMap(tsdf_params(replace(base, tsdf_resident_mb=float(bound))))
        t = time.perf_counter()
        for f in recorded:
            tsdf.integrate_frame(f, None, stride=base.tsdf_head_stride if f.sensor == "head" else 1)
        fps = len(recorded) / (time.perf_counter() - t)
        mem = (tsdf.nbytes - tsdf.labels.nbytes) / 2 ** 20
        paging = tsdf.paging or {"tiles_written": 0, "tiles_read": 0, "bytes_on_disk": 0}
        t = time.perf_counter()
        tris = len(tsdf.extract_mesh().triangles)
        mesh_s = time.perf_counter() - t
        reference = tris if reference is None else reference
        print(f"| {bound:g} | {fps:.1f} | {mem:.0f} | {tsdf.resident_block_count} / {tsdf.block_count} "
              f"| {paging['tiles_written']} / {paging['tiles_read']} | {paging['bytes_on_disk'] / 2 ** 20:.0f} "
              f"| {mesh_s:.1f} | {tris}{'' if tris == reference else ' (differs!)'} |", flush=True)
        tsdf.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
