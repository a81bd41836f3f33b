"""Partial/complete point-cloud pairs for training and evaluating the center's object completers.

Why render instead of cropping: the completer must learn the holes robots actually leave -- objects
seen from one to three floor positions at robot-like heights, with the far side, the wall-facing side
and whatever neighbouring furniture occludes missing. So every object of every generated apartment is
ray-cast from 1-3 collision-free camera positions 0.8-3 m away (head or hand camera, as the two robot
modes would), the pixels labelled with that object's instance id are back-projected and unioned
(the partial cloud), and the complete cloud is sampled from the scene's ground-truth surface samples.

Everything is deterministic by scene seed (each object's camera draws come from
``np.random.default_rng([seed, instance_id, ...])``), and train/test splits are split *by scene seed*
so no held-out object was ever seen in training, even from another viewpoint.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import os
import tempfile
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from center.completion.base import sample_points
from sim_agents.params import HAND_CAMERA, HEAD_CAMERA, CameraSpec
from sim_agents.scenes import Scene, SceneObject, generate_scene
from sim_agents.sensors import depth_to_points, look_pose, render_depth

__all__ = [
    "PairParams",
    "TRAIN_SEEDS",
    "TEST_SEEDS",
    "check_disjoint",
    "object_pair",
    "scene_pairs",
    "make_dataset",
    "save_dataset",
    "load_dataset",
    "load_or_make_dataset",
]

#: Default split: training scenes 0..79, held-out scenes from 1_000_000 on (disjoint by construction).
TRAIN_SEEDS: tuple[int, ...] = tuple(range(0, 80))
TEST_SEEDS: tuple[int, ...] = tuple(range(1_000_000, 1_000_012))

_KEYS = ("partial", "complete", "category", "scene_seed", "instance_id", "n_observed", "n_views")


@dataclass(frozen=True)
class PairParams:
    """How partial views are rendered (defaults mimic the robots' viewpoints, see module docstring)."""

    points: int = 2048  # size of both clouds in a pair
    min_views: int = 1
    max_views: int = 3
    min_distance_m: float = 0.8  # horizontal camera distance from the object's bbox centre
    max_distance_m: float = 3.0
    min_height_m: float = 0.4
    max_height_m: float = 1.3
    hand_max_distance_m: float = 1.2  # the hand camera (0.2-1.5 m range) is only used this close
    hand_probability: float = 0.5
    render_width: int = 160  # camera optics kept, resolution reduced: 4x cheaper, plenty of points
    render_height: int = 120
    min_observed: int = 64  # objects with fewer observed points are skipped
    candidates: int = 64  # camera positions drawn per object before the collision-free filter
    sizes: tuple[str, ...] = ("small", "medium")  # scene size class = sizes[seed % len(sizes)]

    def __post_init__(self) -> None:
        for name in ("points", "min_views", "max_views", "render_width", "render_height", "min_observed", "candidates"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ValueError(f"PairParams.{name} must be a positive int, got {v!r}")
        if self.min_views > self.max_views:
            raise ValueError("PairParams.min_views must be <= max_views")
        for lo, hi in (("min_distance_m", "max_distance_m"), ("min_height_m", "max_height_m")):
            a, b = getattr(self, lo), getattr(self, hi)
            if not (math.isfinite(a) and math.isfinite(b) and 0.0 < a <= b):
                raise ValueError(f"PairParams.{lo}/{hi} must satisfy 0 < {lo} <= {hi}, got {a}, {b}")
        if not 0.0 <= self.hand_probability <= 1.0:
            raise ValueError("PairParams.hand_probability must be in [0, 1]")
        if not self.sizes or any(not isinstance(s, str) for s in self.sizes):
            raise ValueError("PairParams.sizes must be a non-empty tuple of size-class names")

    def key(self) -> str:
        """Stable digest of the parameters (part of the dataset cache key)."""
        return hashlib.sha256(json.dumps(dataclasses.asdict(self), sort_keys=True).encode()).hexdigest()[:16]


def check_disjoint(train_seeds: Iterable[int], test_seeds: Iterable[int]) -> None:
    """Raise ValueError when a scene seed is in both splits (held-out numbers would be meaningless)."""
    common = set(train_seeds) & set(test_seeds)
    if common:
        raise ValueError(f"train and test scene seeds overlap: {sorted(common)[:10]}")


def _cameras(
    scene: Scene, obj: SceneObject, params: PairParams, rng: np.random.Generator
) -> list[tuple[CameraSpec, np.ndarray]]:
    """1-3 (spec, world_from_camera) poses at collision-free floor positions looking at the object."""
    centre = obj.center
    ang = rng.uniform(0.0, 2.0 * math.pi, params.candidates)
    dist = rng.uniform(params.min_distance_m, params.max_distance_m, params.candidates)
    xy = centre[:2] + np.stack([np.cos(ang), np.sin(ang)], axis=1) * dist[:, None]
    free = np.flatnonzero(scene.ground_truth().is_collision_free(xy))
    if free.size == 0:
        return []
    n_views = int(rng.integers(params.min_views, params.max_views + 1))
    chosen = rng.choice(free, size=min(n_views, free.size), replace=False)
    heights = rng.uniform(params.min_height_m, params.max_height_m, chosen.size)
    hand_draw = rng.random(chosen.size)
    out = []
    for i, h, hd in zip(chosen, heights, hand_draw, strict=True):
        base = HAND_CAMERA if (dist[i] <= params.hand_max_distance_m and hd < params.hand_probability) else HEAD_CAMERA
        spec = base.scaled(params.render_width, params.render_height)
        pos = np.array([xy[i, 0], xy[i, 1], h])
        delta = centre - pos
        yaw = math.atan2(delta[1], delta[0])
        pitch = math.atan2(delta[2], math.hypot(delta[0], delta[1]))
        out.append((spec, look_pose(pos, yaw, pitch)))
    return out


def object_pair(scene: Scene, obj: SceneObject, params: PairParams | None = None) -> dict[str, np.ndarray] | None:
    """Render one object's partial cloud and pair it with its complete cloud; None if too few points."""
    params = params or PairParams()
    rng = np.random.default_rng([int(scene.seed) & 0xFFFFFFFF, int(obj.instance_id), 0xC0])
    cams = _cameras(scene, obj, params, rng)
    rc = scene.raycasting_scene()
    parts = []
    for spec, pose in cams:
        r = render_depth(rc, scene.triangle_instance, spec, pose)
        depth = np.where(r.instance == obj.instance_id, r.depth_m, 0.0).astype(np.float32)
        parts.append(depth_to_points(depth, spec, pose))
    observed = np.concatenate(parts, axis=0) if parts else np.zeros((0, 3))
    if len(observed) < params.min_observed:
        return None
    gt = scene.gt_samples[obj.instance_id]
    return {
        "partial": sample_points(observed, params.points, rng).astype(np.float32),
        "complete": sample_points(gt, params.points, rng).astype(np.float32),
        "category": np.array(obj.category),
        "scene_seed": np.array(int(scene.seed), dtype=np.int64),
        "instance_id": np.array(int(obj.instance_id), dtype=np.int32),
        "n_observed": np.array(len(observed), dtype=np.int32),
        "n_views": np.array(len(cams), dtype=np.int32),
    }


def scene_pairs(seed: int, params: PairParams | None = None) -> list[dict[str, np.ndarray]]:
    """All usable pairs of the generated scene ``seed`` (size class from ``params.sizes``)."""
    params = params or PairParams()
    scene = generate_scene(params.sizes[int(seed) % len(params.sizes)], int(seed))
    pairs = []
    for obj in scene.objects:
        pair = object_pair(scene, obj, params)
        if pair is not None:
            pairs.append(pair)
    return pairs


def make_dataset(seeds: Sequence[int], params: PairParams | None = None) -> dict[str, np.ndarray]:
    """Stack the pairs of every scene seed into arrays: ``partial``/``complete`` float32 (K, P, 3),
    ``category`` str (K,), ``scene_seed`` int64, ``instance_id``/``n_observed``/``n_views`` int32."""
    params = params or PairParams()
    pairs = [p for s in seeds for p in scene_pairs(int(s), params)]
    if not pairs:
        raise ValueError("no usable objects in the given scene seeds")
    return {k: np.stack([p[k] for p in pairs]) for k in _KEYS}


def save_dataset(data: dict[str, np.ndarray], path: Path, meta: dict | None = None) -> Path:
    """Write ``data`` (+ optional JSON ``meta``) to ``path`` (.npz) atomically (temp file + rename)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".npz.tmp")
    os.close(fd)
    try:
        with open(tmp, "wb") as fh:
            np.savez(fh, meta=np.array(json.dumps(meta or {})), **data)
        os.chmod(tmp, 0o644)  # mkstemp creates 0600; a shipped file must be readable
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return path


def load_dataset(path: Path) -> tuple[dict[str, np.ndarray], dict]:
    """Read a dataset written by :func:`save_dataset`; returns (arrays, meta)."""
    with np.load(Path(path), allow_pickle=False) as z:
        data = {k: z[k] for k in _KEYS}
        meta = json.loads(str(z["meta"])) if "meta" in z.files else {}
    return data, meta


def load_or_make_dataset(
    cache_dir: Path, seeds: Sequence[int], params: PairParams | None = None, name: str = "pairs"
) -> dict[str, np.ndarray]:
    """Cached :func:`make_dataset`: ``cache_dir/<name>-<key>.npz`` keyed by the seeds and params."""
    params = params or PairParams()
    seeds = [int(s) for s in seeds]
    digest = hashlib.sha256(json.dumps([seeds, params.key()]).encode()).hexdigest()[:16]
    path = Path(cache_dir) / f"{name}-{digest}.npz"
    if path.exists():
        data, _ = load_dataset(path)
        return data
    data = make_dataset(seeds, params)
    save_dataset(data, path, {"seeds": seeds, "params": dataclasses.asdict(params)})
    return data
