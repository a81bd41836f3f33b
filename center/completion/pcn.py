"""A small PCN-style point completion network (Yuan et al. 2018), sized for CPU training and inference.

Why PCN rather than the paper's GR-Net: GR-Net needs 3-D gridding CUDA kernels and ~10 GB of GPU memory;
the center runs on a CPU and the task generator only needs a coarse guess of the missing surface. A
two-stage PointNet encoder + MLP coarse decoder + folding refinement is pure ``torch.nn``, trains in
minutes on two cores and infers in milliseconds.

Frame: the network works in a *normalised* frame -- the partial cloud centred at its bounding-box centre
and scaled so its farthest point is at radius 1 (:func:`normalise`); :class:`center.completion.learned.
LearnedCompleter` maps world points in and out.

Loss: :func:`chamfer_l1` -- the symmetric Chamfer distance with plain Euclidean (not squared) nearest
distances, ``0.5 * (mean_a min_b |a-b| + mean_b min_a |a-b|)`` ("CD-L1" in PCN/GR-Net), the same
definition as the NumPy :func:`center.completion.metrics.chamfer_distance` used for evaluation.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np
import torch
from torch import nn

__all__ = ["PCNConfig", "PCNSmall", "chamfer_l1", "normalise", "denormalise", "CHECKPOINT_FORMAT"]

CHECKPOINT_FORMAT = "asyncscan-pcn-small/1"
NORMALISATION = "bbox_centre_unit_sphere"


@dataclass(frozen=True)
class PCNConfig:
    """Architecture of :class:`PCNSmall` (stored in every checkpoint so it can be rebuilt exactly)."""

    input_points: int = 2048
    latent: int = 256
    coarse_points: int = 256
    coarse_hidden: int = 384
    grid_u: int = 2
    grid_v: int = 4
    grid_scale: float = 0.05  # half-extent of the folding grid around each coarse point (normalised units)
    fold_hidden: int = 128

    def __post_init__(self) -> None:
        for name in ("input_points", "latent", "coarse_points", "coarse_hidden", "grid_u", "grid_v", "fold_hidden"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ValueError(f"PCNConfig.{name} must be a positive int, got {v!r}")
        if not (isinstance(self.grid_scale, int | float) and math.isfinite(self.grid_scale) and self.grid_scale > 0):
            raise ValueError(f"PCNConfig.grid_scale must be > 0, got {self.grid_scale!r}")

    @property
    def fine_points(self) -> int:
        return self.coarse_points * self.grid_u * self.grid_v

    def to_dict(self) -> dict[str, int | float]:
        return asdict(self)


class PCNSmall(nn.Module):
    """(B, N, 3) normalised partial cloud -> (coarse (B, Mc, 3), fine (B, Mc * grid, 3))."""

    def __init__(self, config: PCNConfig | None = None) -> None:
        super().__init__()
        cfg = config or PCNConfig()
        self.config = cfg
        self.enc1 = nn.Sequential(nn.Conv1d(3, 64, 1), nn.ReLU(inplace=True), nn.Conv1d(64, 128, 1))
        self.enc2 = nn.Sequential(nn.Conv1d(256, 192, 1), nn.ReLU(inplace=True), nn.Conv1d(192, cfg.latent, 1))
        h = cfg.coarse_hidden
        self.coarse = nn.Sequential(
            nn.Linear(cfg.latent, h), nn.ReLU(inplace=True), nn.Linear(h, h), nn.ReLU(inplace=True),
            nn.Linear(h, cfg.coarse_points * 3),
        )
        # Folding: first layer split into a per-object term (global feature, computed once per object)
        # and a per-point term (grid coordinate + coarse point) -- mathematically the PCN concat-MLP,
        # but ~3x cheaper because the 256-wide feature is not repeated for every fine point.
        self.fold_global = nn.Linear(cfg.latent, cfg.fold_hidden)
        self.fold_point = nn.Linear(5, cfg.fold_hidden, bias=False)
        self.fold_mlp = nn.Sequential(
            nn.ReLU(inplace=True), nn.Linear(cfg.fold_hidden, cfg.fold_hidden), nn.ReLU(inplace=True),
            nn.Linear(cfg.fold_hidden, 3),
        )
        u = torch.linspace(-cfg.grid_scale, cfg.grid_scale, cfg.grid_u)
        v = torch.linspace(-cfg.grid_scale, cfg.grid_scale, cfg.grid_v)
        grid = torch.stack(torch.meshgrid(u, v, indexing="ij"), dim=-1).reshape(-1, 2)
        self.register_buffer("grid", grid, persistent=False)

    def encode(self, points: torch.Tensor) -> torch.Tensor:
        x = points.transpose(1, 2)  # (B, 3, N)
        f = self.enc1(x)
        g = f.max(dim=2, keepdim=True).values.expand_as(f)
        f = self.enc2(torch.cat([g, f], dim=1))
        return f.max(dim=2).values  # (B, latent)

    def forward(self, points: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        cfg = self.config
        b = points.shape[0]
        z = self.encode(points)
        coarse = self.coarse(z).reshape(b, cfg.coarse_points, 3)
        k = self.grid.shape[0]
        centres = coarse.unsqueeze(2).expand(b, cfg.coarse_points, k, 3)
        grid = self.grid.view(1, 1, k, 2).expand(b, cfg.coarse_points, k, 2)
        h = self.fold_point(torch.cat([grid, centres], dim=-1)) + self.fold_global(z).view(b, 1, 1, -1)
        fine = self.fold_mlp(h) + centres
        return coarse, fine.reshape(b, cfg.coarse_points * k, 3)


def chamfer_l1(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """Batched symmetric CD-L1 (see module docstring): (B, N, 3), (B, M, 3) -> (B,).

    Nearest neighbours are found with ``torch.cdist`` outside autograd, then the matched distances are
    recomputed from gathered points with autograd. Value and gradient equal the textbook
    ``cdist(...).min()`` form (the min is piecewise the selected pair), but the backward pass is O(N + M)
    instead of O(N * M) -- it was ~75 % of a training step.
    """
    with torch.no_grad():
        d = torch.cdist(a, b)  # (B, N, M) Euclidean
        ia = d.argmin(dim=2)  # nearest b for each a
        ib = d.argmin(dim=1)  # nearest a for each b
    nb = torch.gather(b, 1, ia.unsqueeze(-1).expand(-1, -1, 3))
    na = torch.gather(a, 1, ib.unsqueeze(-1).expand(-1, -1, 3))
    dab = torch.sqrt(((a - nb) ** 2).sum(dim=-1) + 1e-12)
    dba = torch.sqrt(((b - na) ** 2).sum(dim=-1) + 1e-12)
    return 0.5 * (dab.mean(dim=1) + dba.mean(dim=1))


def normalise(points: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """Centre a cloud at its bounding-box centre and scale it into the unit sphere.

    Returns (normalised float32 points, centre (3,), scale); world = normalised * scale + centre. The bbox
    centre (not the centroid) is used because it is insensitive to how densely each side was scanned.
    """
    p = np.asarray(points, dtype=np.float64)
    centre = 0.5 * (p.min(axis=0) + p.max(axis=0))
    scale = float(np.linalg.norm(p - centre, axis=1).max())
    scale = scale if scale > 1e-9 else 1.0
    return ((p - centre) / scale).astype(np.float32), centre, scale


def denormalise(points: np.ndarray, centre: np.ndarray, scale: float) -> np.ndarray:
    """Inverse of :func:`normalise` (float64 world points)."""
    return np.asarray(points, dtype=np.float64) * scale + centre
