"""Object completion: time per object (geometric, learned) and the held-out Chamfer table.

Run: ``python benchmarks/bench_completion.py [--scenes 12] [--checkpoint PATH] [--data-dir DIR]``.
Held-out objects come from the test scene seeds of ``sim_agents.completion_data`` (disjoint from the
training seeds); the rendered pairs are cached in ``--data-dir`` (default: the system temp folder).
Chamfer distance is CD-L1 in metres (see ``center.completion.metrics``).
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

from center.completion import GeometricCompleter
from center.completion.learned import LearnedCompleter
from sim_agents.completion_data import TEST_SEEDS, load_or_make_dataset
from sim_agents.completion_training import evaluate_completers


def _time_per_object(fn, clouds: np.ndarray, repeats: int = 3) -> float:
    best = float("inf")
    for _ in range(repeats):
        t = time.perf_counter()
        for c in clouds:
            fn(c)
        best = min(best, (time.perf_counter() - t) / len(clouds))
    return 1000.0 * best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--scenes", type=int, default=len(TEST_SEEDS), help="held-out scenes to use")
    ap.add_argument("--checkpoint", type=Path, default=None, help="default: the committed checkpoint")
    ap.add_argument("--data-dir", type=Path, default=Path(tempfile.gettempdir()) / "asyncscan-completion-data")
    ap.add_argument("--threads", type=int, default=2)
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    seeds = list(TEST_SEEDS[: args.scenes])
    data = load_or_make_dataset(args.data_dir, seeds, name="test")
    sample = data["partial"][:32]
    geo, ml = GeometricCompleter(), LearnedCompleter(args.checkpoint)
    ml.complete(sample[0])  # warm-up (first call initialises the torch kernels)
    print(f"completion time per object ({len(sample)} objects, best of 3, {args.threads} threads):")
    print(f"  geometric: {_time_per_object(geo.complete, sample):7.1f} ms")
    print(f"  learned:   {_time_per_object(ml.complete, sample):7.1f} ms")
    res = evaluate_completers(args.checkpoint, seeds, data_dir=args.data_dir)
    print(f"held-out Chamfer (CD-L1, m) on {res['objects']} objects from scene seeds {seeds[0]}..{seeds[-1]}:")
    rows = [("no completion (raw partial)", res["cd_raw_m"]), ("geometric", res["cd_geometric_m"]),
            ("learned (network only)", res["cd_learned_net_only_m"]),
            ("learned (+ observed points, default)", res["cd_learned_m"])]
    for name, v in rows:
        print(f"  {name:38s} {v:.4f}   {100 * (1 - v / res['cd_raw_m']):+6.1f} % vs raw")
    print(json.dumps(res))


if __name__ == "__main__":
    main()
