from __future__ import annotations

from pathlib import Path

import numpy as np
from PIL import Image

from sim_agents.scenes import Scene, render_floor_plan


def test_floor_plan_png(tmp_path: Path, two_rooms: Scene) -> None:
    out = tmp_path / "plans" / "two.png"
    render_floor_plan(two_rooms, out)
    img = np.asarray(Image.open(out).convert("RGB"))
    assert img.shape[0] > 300 and img.shape[1] > 600
    red = (img[..., 0] > 200) & (img[..., 1] < 60) & (img[..., 2] < 60)
    assert red.sum() > 50  # start poses drawn
    dark = img.sum(axis=2) < 80
    assert dark.sum() > 2000  # walls drawn


def test_floor_plan_with_given_grid(tmp_path: Path, small_scene: Scene) -> None:
    out = tmp_path / "small.png"
    render_floor_plan(small_scene, out, grid=small_scene.ground_truth(resolution=0.1))
    assert out.stat().st_size > 10_000
