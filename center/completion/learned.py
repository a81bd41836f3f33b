"""The learned completer: :class:`PCNSmall` behind the ``Completer`` protocol, plus its checkpoint I/O.

Why checkpoints carry their own architecture and normalisation: the center must be able to load any
committed or freshly trained file without code changes, and refuse (clearly) a file it cannot use rather
than complete clouds with mismatched weights. Nothing is ever downloaded -- the default checkpoint ships
inside this package (``weights/pcn_small.pt``).
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
import torch

from .base import as_cloud, sample_points
from .pcn import CHECKPOINT_FORMAT, NORMALISATION, PCNConfig, PCNSmall, denormalise, normalise

__all__ = ["DEFAULT_CHECKPOINT", "CheckpointError", "LearnedCompleter", "save_checkpoint", "load_checkpoint"]

DEFAULT_CHECKPOINT = Path(__file__).resolve().parent / "weights" / "pcn_small.pt"


class CheckpointError(RuntimeError):
    """A completion checkpoint is missing, unreadable or not a PCN-small checkpoint."""


def save_checkpoint(model: PCNSmall, path: Path, metrics: dict[str, Any] | None = None, half: bool = True) -> Path:
    """Write weights (float16 by default: half the size, no measurable completion loss), architecture,
    normalisation and ``metrics`` to ``path`` atomically (temp file in the same folder + rename), so a
    killed training run never leaves a truncated checkpoint behind."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    state = {k: (v.detach().to(torch.float16) if half and v.is_floating_point() else v.detach()).clone()
             for k, v in model.state_dict().items()}
    payload = {
        "format": CHECKPOINT_FORMAT,
        "config": model.config.to_dict(),
        "normalisation": NORMALISATION,
        "state_dict": state,
        "metrics": dict(metrics or {}),
    }
    fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".pt.tmp")
    os.close(fd)
    try:
        torch.save(payload, tmp)
        os.chmod(tmp, 0o644)  # mkstemp creates 0600; a shipped file must be readable
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return path


def load_checkpoint(path: Path | None = None) -> tuple[PCNSmall, dict[str, Any]]:
    """Rebuild the network (float32, eval mode) from a checkpoint; returns (model, metrics).

    Raises :class:`CheckpointError` with the path and the reason for a missing, corrupt or foreign file.
    """
    path = Path(path) if path is not None else DEFAULT_CHECKPOINT
    if not path.is_file():
        raise CheckpointError(
            f"completion checkpoint not found: {path} (train one with `asyncscan train-completer --out {path}`)"
        )
    try:
        payload = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # torch raises many types for a damaged file
        raise CheckpointError(f"completion checkpoint {path} is unreadable: {exc}") from exc
    if not isinstance(payload, dict) or payload.get("format") != CHECKPOINT_FORMAT:
        raise CheckpointError(f"{path} is not a {CHECKPOINT_FORMAT} checkpoint")
    if payload.get("normalisation") != NORMALISATION:
        raise CheckpointError(f"{path}: unsupported normalisation {payload.get('normalisation')!r}")
    try:
        model = PCNSmall(PCNConfig(**payload["config"]))
        model.load_state_dict({k: v.float() if v.is_floating_point() else v for k, v in payload["state_dict"].items()})
    except (KeyError, TypeError, ValueError, RuntimeError) as exc:
        raise CheckpointError(f"completion checkpoint {path} does not match the network: {exc}") from exc
    model.eval()
    return model, dict(payload.get("metrics", {}))


class LearnedCompleter:
    """PCN-small completion in the world frame; implements ``Completer``.

    ``complete`` resamples the scan to the network's input size (seeded, so repeated calls agree),
    normalises it (bbox centre, unit sphere), runs the network and maps the fine cloud back.

    ``include_input`` (default on) appends the resampled scan (2048 points) to the prediction, so the
    output is 4096 points. Why: the network's fine cloud is blurry where the scan is already sharp;
    keeping the observed points gives them a zero incompleteness score and cut the held-out Chamfer
    distance substantially (see RESULTS.md). Set it off to get the network's 2048 points alone.


    ``num_threads`` (default 1) is the torch intra-op thread count used *during* a call (restored
    afterwards): a one-object forward is ~5 ms single-threaded, while two threads on a loaded two-core
    machine measured ~240 ms from synchronisation overhead. None leaves torch's setting alone.
    """

    def __init__(
        self,
        checkpoint_path: Path | None = None,
        seed: int = 0,
        include_input: bool = True,
        num_threads: int | None = 1,
    ) -> None:
        if num_threads is not None and (isinstance(num_threads, bool) or not isinstance(num_threads, int) or num_threads < 1):
            raise ValueError(f"num_threads must be a positive int or None, got {num_threads!r}")
        self.model, self.metrics = load_checkpoint(checkpoint_path)
        self.seed = int(seed)
        self.include_input = bool(include_input)
        self.num_threads = num_threads

    @property
    def config(self) -> PCNConfig:
        return self.model.config

    def complete(self, points: np.ndarray) -> np.ndarray:
        """Partial world cloud (N, 3) -> predicted complete cloud (2048 [+ 2048 observed], 3), float64."""
        return self.complete_batch([points])[0]

    def complete_batch(self, clouds: list[np.ndarray]) -> list[np.ndarray]:
        """Complete several objects in one forward pass (same results as calling ``complete`` each)."""
        if not clouds:
            return []
        inputs, frames, raw = [], [], []
        for c in clouds:
            rng = np.random.default_rng(self.seed)  # fresh per cloud: batch == one-by-one
            p = sample_points(as_cloud(c, min_points=1), self.config.input_points, rng)
            raw.append(p)
            x, centre, scale = normalise(p)
            inputs.append(x)
            frames.append((centre, scale))
        previous = torch.get_num_threads()
        if self.num_threads is not None:
            torch.set_num_threads(self.num_threads)
        try:
            with torch.inference_mode():
                _, fine = self.model(torch.from_numpy(np.stack(inputs)))
        finally:
            torch.set_num_threads(previous)
        out = []
        for f, (centre, scale), p in zip(fine.numpy(), frames, raw, strict=True):
            w = denormalise(f, centre, scale)
            out.append(np.concatenate([w, p], axis=0) if self.include_input else w)
        return out
