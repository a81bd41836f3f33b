"""Train the center's PCN-small completer on rendered scene objects, evaluate it, and the CLI hook.

Why a wall-clock budget instead of an epoch count: the checkpoint is trained on whatever CPU the
developer has (two shared cores here); a time budget with a time-based cosine learning-rate schedule
gives a finished, annealed model in predictable time on any machine.

The CLI sub-command ``train-completer`` is mounted by the top-level ``asyncscan`` CLI::

    add_train_commands(sub)
    if args.command == "train-completer":
        return run_train_command(args)

Exit codes: 0 ok, 2 bad arguments or unusable data (one line on stderr); stdout is one JSON line.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch

from center.completion.geometric import GeometricCompleter
from center.completion.learned import LearnedCompleter, save_checkpoint
from center.completion.metrics import chamfer_distance
from center.completion.pcn import PCNConfig, PCNSmall, chamfer_l1
from sim_agents.completion_cli import DEFAULT_OUT, add_train_commands
from sim_agents.completion_data import (
    TEST_SEEDS,
    TRAIN_SEEDS,
    PairParams,
    check_disjoint,
    load_or_make_dataset,
)

__all__ = [
    "TrainParams",
    "train_completer",
    "train_steps",
    "evaluate_completers",
    "add_train_commands",
    "run_train_command",
]

EXIT_OK = 0
EXIT_BAD_INPUT = 2
DEFAULT_DATA_DIR = Path("out/completion/data")


@dataclass(frozen=True)
class TrainParams:
    """Optimiser and augmentation settings (the architecture is :class:`PCNConfig`)."""

    batch_size: int = 16
    lr: float = 1e-3
    lr_floor: float = 0.05  # final lr = lr * lr_floor (cosine over the time budget)
    input_points: int = 768  # random subset fed to the encoder per step (PointNet is count-agnostic)
    target_points: int = 768  # random subset of the complete cloud each step's Chamfer is taken against
    scale_jitter: float = 0.1  # anisotropic per-axis scale in [1 - j, 1 + j]
    yaw_augment: bool = True  # random rotation about z (objects are upright; yaw is arbitrary)
    threads: int = 1  # measured 4x faster than 2 on the shared 2-core box (0.5 vs 2.0 s/step)
    checkpoint_every_s: float = 120.0

    def __post_init__(self) -> None:
        for name in ("batch_size", "input_points", "target_points", "threads"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ValueError(f"TrainParams.{name} must be a positive int, got {v!r}")
        if not (math.isfinite(self.lr) and self.lr > 0):
            raise ValueError("TrainParams.lr must be > 0")
        if not 0.0 < self.lr_floor <= 1.0:
            raise ValueError("TrainParams.lr_floor must be in (0, 1]")
        if not 0.0 <= self.scale_jitter < 1.0:
            raise ValueError("TrainParams.scale_jitter must be in [0, 1)")
        if not self.checkpoint_every_s > 0:
            raise ValueError("TrainParams.checkpoint_every_s must be > 0")


def _normalise_batch(partial: torch.Tensor, complete: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Batched twin of :func:`center.completion.pcn.normalise` (frame taken from the partial cloud)."""
    centre = 0.5 * (partial.amin(dim=1, keepdim=True) + partial.amax(dim=1, keepdim=True))
    p = partial - centre
    scale = p.norm(dim=2).amax(dim=1).clamp_min(1e-9).view(-1, 1, 1)
    return p / scale, (complete - centre) / scale


def _augment(
    partial: torch.Tensor, complete: torch.Tensor, params: TrainParams, gen: torch.Generator
) -> tuple[torch.Tensor, torch.Tensor]:
    b = partial.shape[0]
    m = torch.eye(3).repeat(b, 1, 1)
    if params.yaw_augment:
        yaw = torch.rand(b, generator=gen) * (2.0 * math.pi)
        c, s = torch.cos(yaw), torch.sin(yaw)
        m[:, 0, 0], m[:, 0, 1], m[:, 1, 0], m[:, 1, 1] = c, -s, s, c
    if params.scale_jitter > 0:
        sc = 1.0 + (torch.rand(b, 1, 3, generator=gen) * 2.0 - 1.0) * params.scale_jitter
        m = m * sc  # scales the columns: x_world -> R @ diag(sc) @ x
    return partial @ m.transpose(1, 2), complete @ m.transpose(1, 2)


def train_steps(
    model: PCNSmall,
    partial: np.ndarray,
    complete: np.ndarray,
    *,
    params: TrainParams | None = None,
    seed: int = 0,
    max_steps: int | None = None,
    seconds: float | None = None,
    on_step: Callable[[int, float, float], None] | None = None,
) -> list[float]:
    """Adam on (K, P, 3) world-frame pairs until ``max_steps`` or ``seconds`` run out; returns the
    per-step losses (CD-L1 coarse + fine, normalised units). Augmentation and batching draw from one
    ``torch.Generator(seed)`` -- no global random state."""
    params = params or TrainParams()
    if max_steps is None and seconds is None:
        raise ValueError("train_steps needs max_steps or seconds")
    gen = torch.Generator().manual_seed(int(seed))
    part = torch.as_tensor(np.asarray(partial, dtype=np.float32))
    comp = torch.as_tensor(np.asarray(complete, dtype=np.float32))
    if part.ndim != 3 or comp.ndim != 3 or len(part) != len(comp) or len(part) == 0:
        raise ValueError("partial and complete must be non-empty (K, P, 3) arrays of equal K")
    opt = torch.optim.Adam(model.parameters(), lr=params.lr)
    model.train()
    losses: list[float] = []
    start = time.perf_counter()
    step = 0
    while True:
        elapsed = time.perf_counter() - start
        if (max_steps is not None and step >= max_steps) or (seconds is not None and elapsed >= seconds):
            break
        frac = elapsed / seconds if seconds else step / max(max_steps or 1, 1)
        lr = params.lr * (params.lr_floor + (1 - params.lr_floor) * 0.5 * (1 + math.cos(math.pi * min(frac, 1.0))))
        for g in opt.param_groups:
            g["lr"] = lr
        idx = torch.randint(len(part), (min(params.batch_size, len(part)),), generator=gen)
        pi = torch.randperm(part.shape[1], generator=gen)[: params.input_points]
        ti = torch.randperm(comp.shape[1], generator=gen)[: params.target_points]
        p, c = _augment(part[idx], comp[idx], params, gen)
        p, c = _normalise_batch(p, c)
        coarse, fine = model(p[:, pi])
        target = c[:, ti]
        loss = (chamfer_l1(coarse, target) + chamfer_l1(fine, target)).mean()
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
        losses.append(float(loss.detach()))
        step += 1
        if on_step is not None:
            on_step(step, losses[-1], time.perf_counter() - start)
    model.eval()
    return losses


def train_completer(
    out: Path = DEFAULT_OUT,
    minutes: float = 25.0,
    seed: int = 0,
    *,
    data_dir: Path | None = None,
    train_seeds: Sequence[int] = TRAIN_SEEDS,
    test_seeds: Sequence[int] = TEST_SEEDS,
    config: PCNConfig | None = None,
    params: TrainParams | None = None,
    pair_params: PairParams | None = None,
    log: Callable[[str], None] | None = print,
) -> dict[str, Any]:
    """Build (or load cached) training pairs, train PCN-small for ``minutes`` of wall clock on the CPU,
    save the checkpoint atomically to ``out`` and return its metrics (training loss, dataset sizes,
    held-out Chamfer table from :func:`evaluate_completers`).

    ``data_dir`` caches the rendered datasets (default: ``out``'s folder / "data"); it must not be inside
    the package. Intermediate checkpoints are written every ``params.checkpoint_every_s``.
    """
    if not (isinstance(minutes, int | float) and math.isfinite(minutes) and minutes > 0):
        raise ValueError(f"minutes must be > 0, got {minutes!r}")
    params = params or TrainParams()
    config = config or PCNConfig()
    out = Path(out)
    data_dir = Path(data_dir) if data_dir is not None else out.parent / "data"
    check_disjoint(train_seeds, test_seeds)
    torch.set_num_threads(params.threads)
    say = log or (lambda _msg: None)
    t0 = time.perf_counter()
    train = load_or_make_dataset(data_dir, train_seeds, pair_params, name="train")
    say(f"train pairs: {len(train['partial'])} from {len(train_seeds)} scenes ({time.perf_counter() - t0:.0f} s)")
    torch.manual_seed(seed)  # parameter init only; all training randomness uses explicit generators
    model = PCNSmall(config)
    budget = float(minutes) * 60.0 - (time.perf_counter() - t0)
    if budget <= 0:
        raise ValueError("the time budget was used up building the dataset; raise --minutes")
    last_save = [time.perf_counter()]
    running = [float("nan")]

    def on_step(step: int, loss: float, elapsed: float) -> None:
        running[0] = loss if math.isnan(running[0]) else 0.98 * running[0] + 0.02 * loss
        if time.perf_counter() - last_save[0] >= params.checkpoint_every_s:
            save_checkpoint(model, out, {"partial": True, "steps": step, "train_loss": running[0]})
            model.train()
            last_save[0] = time.perf_counter()
            say(f"step {step}  loss {running[0]:.4f}  {elapsed / 60:.1f} min")

    losses = train_steps(model, train["partial"], train["complete"], params=params, seed=seed, seconds=budget,
                         on_step=on_step)
    metrics: dict[str, Any] = {
        "steps": len(losses),
        "train_loss_first": float(np.mean(losses[:20])),
        "train_loss_last": float(np.mean(losses[-50:])),
        "train_objects": int(len(train["partial"])),
        "train_scene_seeds": [int(min(train_seeds)), int(max(train_seeds))],
        "minutes": round((time.perf_counter() - t0) / 60.0, 2),
        "seed": int(seed),
        "train_params": asdict(params),
    }
    save_checkpoint(model, out, metrics)
    evaluation = evaluate_completers(out, test_seeds, data_dir=data_dir, pair_params=pair_params)
    metrics["heldout"] = evaluation
    save_checkpoint(model, out, metrics)
    say(json.dumps(evaluation))
    return metrics


def evaluate_completers(
    checkpoint: Path | None,
    test_seeds: Sequence[int] = TEST_SEEDS,
    *,
    data_dir: Path | None = None,
    pair_params: PairParams | None = None,
    max_objects: int | None = None,
) -> dict[str, Any]:
    """Mean Chamfer distance (CD-L1, metres, world frame) to the complete cloud on held-out objects of:
    the raw partial cloud (no completion), :class:`GeometricCompleter` and :class:`LearnedCompleter`
    (``checkpoint``; None = the committed default) both as used by the center (prediction + observed
    points) and network-only, plus per-object completion times."""
    import tempfile

    if data_dir is None:
        data_dir = Path(tempfile.gettempdir()) / "asyncscan-completion-data"
    data = load_or_make_dataset(Path(data_dir), test_seeds, pair_params, name="test")
    partial, complete = data["partial"], data["complete"]
    if max_objects is not None:
        partial, complete = partial[:max_objects], complete[:max_objects]
    geo, learned = GeometricCompleter(), LearnedCompleter(checkpoint)
    net_only = LearnedCompleter(checkpoint, include_input=False)
    raw_cd, geo_cd, ml_cd, net_cd = [], [], [], []
    t_geo = t_ml = 0.0
    for p, c in zip(partial, complete, strict=True):
        raw_cd.append(chamfer_distance(p, c))
        t = time.perf_counter()
        g = geo.complete(p)
        t_geo += time.perf_counter() - t
        geo_cd.append(chamfer_distance(g, c))
        t = time.perf_counter()
        m = learned.complete(p)
        t_ml += time.perf_counter() - t
        ml_cd.append(chamfer_distance(m, c))
        net_cd.append(chamfer_distance(net_only.complete(p), c))
    n = len(raw_cd)
    raw, gcd, mcd = float(np.mean(raw_cd)), float(np.mean(geo_cd)), float(np.mean(ml_cd))
    return {
        "objects": n,
        "test_scene_seeds": [int(min(test_seeds)), int(max(test_seeds))],
        "cd_raw_m": raw,
        "cd_geometric_m": gcd,
        "cd_learned_m": mcd,
        "cd_learned_net_only_m": float(np.mean(net_cd)),
        "learned_vs_raw": 1.0 - mcd / raw,
        "learned_net_only_vs_raw": 1.0 - float(np.mean(net_cd)) / raw,
        "geometric_vs_raw": 1.0 - gcd / raw,
        "learned_better_fraction": float(np.mean(np.array(ml_cd) < np.array(raw_cd))),
        "ms_geometric": 1000.0 * t_geo / n,
        "ms_learned": 1000.0 * t_ml / n,
    }


# ------------------------------------------------------------------------------------------------ CLI


def run_train_command(args: argparse.Namespace) -> int:
    """Execute a parsed ``train-completer`` command; returns the process exit code."""
    try:
        minutes = float(args.minutes)
        if not (math.isfinite(minutes) and minutes > 0):
            raise ValueError(f"--minutes must be > 0, got {args.minutes}")
        out = Path(args.out)
        if out.exists() and out.is_dir():
            raise ValueError(f"--out {out} is a folder; give a checkpoint file path")
        metrics = train_completer(out, minutes, int(args.seed), data_dir=args.data_dir,
                                  log=lambda m: print(m, file=sys.stderr))
    except (ValueError, OSError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    print(json.dumps({"checkpoint": str(out), **{k: v for k, v in metrics.items() if k != "train_params"}}))
    return EXIT_OK


def main(argv: list[str] | None = None) -> int:
    """Stand-alone entry (``python -m sim_agents.completion_training train-completer ...``)."""
    parser = argparse.ArgumentParser(prog="asyncscan")
    sub = parser.add_subparsers(dest="command")
    add_train_commands(sub)
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:
        return EXIT_BAD_INPUT if exc.code else EXIT_OK
    if args.command != "train-completer":
        parser.print_usage(sys.stderr)
        return EXIT_BAD_INPUT
    return run_train_command(args)


if __name__ == "__main__":
    raise SystemExit(main())
