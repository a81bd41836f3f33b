"""Floor-plan PNG of a scene: walls, objects by category with ids, start poses, rooms, scale bar.

Meant for humans checking a generated world at a glance (and for reports), so it shows
exactly what the ground truth sees: the wall cross-section at robot height comes from the
ground-truth grid, objects from their bounding boxes.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .ground_truth import GroundTruthGrid
from .model import CATEGORIES, Scene

_COLOURS = {
    "table": "#8c564b", "chair": "#e377c2", "sofa": "#1f77b4", "bed": "#9467bd", "shelf": "#ff7f0e",
    "desk": "#2ca02c", "cabinet": "#7f7f7f", "lamp": "#bcbd22", "plant": "#17becf",
}


def render_floor_plan(scene: Scene, path: Path, grid: GroundTruthGrid | None = None) -> None:
    """Write a PNG floor plan of `scene` to `path` (matplotlib Agg; creates parent folders)."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt
    from matplotlib.patches import Patch, Rectangle

    grid = grid if grid is not None else scene.ground_truth()
    lo, hi = scene.bounds()
    span = hi[:2] - lo[:2]
    fig_w = 10.0
    fig, ax = plt.subplots(figsize=(fig_w, max(4.0, fig_w * span[1] / max(span[0], 1e-6)) + 0.6), dpi=110)
    h, w = grid.free.shape
    extent = (grid.origin[0], grid.origin[0] + w * grid.resolution, grid.origin[1], grid.origin[1] + h * grid.resolution)
    image = np.ones((h, w, 3))
    image[grid.free] = (0.93, 0.93, 0.93)
    image[grid.reachable] = (0.84, 0.93, 0.84)
    walls = _wall_mask(scene, grid)
    image[walls] = (0.1, 0.1, 0.1)
    ax.imshow(image, origin="lower", extent=extent, interpolation="nearest")

    used: set[str] = set()
    for obj in scene.objects:
        colour = _COLOURS.get(obj.category, "#d62728")
        used.add(obj.category)
        ax.add_patch(Rectangle((obj.bbox_min[0], obj.bbox_min[1]), obj.size[0], obj.size[1],
                               facecolor=colour, edgecolor="black", linewidth=0.6, alpha=0.75))
        ax.text(obj.center[0], obj.center[1], str(obj.instance_id), fontsize=6, ha="center", va="center")
    for room in scene.rooms:
        ax.text(room.x_min + 0.15, room.y_max - 0.15, f"{room.name}\n{room.kind} {room.area_m2:.0f} m²",
                fontsize=7, ha="left", va="top", color="#303030")
    if len(scene.start_poses):
        p = scene.start_poses
        ax.scatter(p[:, 0], p[:, 1], s=30, c="red", zorder=5, label="start poses")
        ax.quiver(p[:, 0], p[:, 1], np.cos(p[:, 2]), np.sin(p[:, 2]), color="red", scale=25, width=0.003, zorder=6)
        for k, (x, y) in enumerate(p[:, :2]):
            ax.text(x + 0.12, y + 0.12, f"r{k}", fontsize=6, color="red")
    bar_x, bar_y = lo[0] + 0.3, lo[1] - 0.5
    ax.plot([bar_x, bar_x + 5.0], [bar_y, bar_y], color="black", linewidth=3)
    ax.text(bar_x + 2.5, bar_y - 0.15, "5 m", ha="center", va="top", fontsize=8)
    order = [c for c in CATEGORIES if c in used] + sorted(used - set(CATEGORIES))
    handles = [Patch(facecolor=_COLOURS.get(c, "#d62728"), label=c) for c in order]
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize=7, frameon=False)
    ax.set_xlim(lo[0] - 0.5, hi[0] + 0.5)
    ax.set_ylim(lo[1] - 1.0, hi[1] + 0.5)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(f"{scene.name} ({scene.size_class}): {scene.floor_area_m2():.1f} m² floor, "
                 f"{len(scene.rooms)} rooms, {len(scene.objects)} objects, "
                 f"{grid.reachable_area_m2():.1f} m² reachable")
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)


def _wall_mask(scene: Scene, grid: GroundTruthGrid) -> np.ndarray:
    """Cells whose robot-height band holds structure (wall solid, sills), not furniture or floor."""
    import open3d as o3d

    h, w = grid.free.shape
    ix, iy = np.meshgrid(np.arange(w), np.arange(h))
    xy = grid.origin + (np.column_stack([ix.ravel(), iy.ravel()]) + 0.5) * grid.resolution
    rays = np.zeros((len(xy), 6), dtype=np.float32)
    rays[:, :2] = xy
    rays[:, 2] = grid.robot_height
    rays[:, 5] = -1.0
    hit = scene.raycasting_scene().cast_rays(o3d.core.Tensor(rays))
    t = hit["t_hit"].numpy()
    prim = hit["primitive_ids"].numpy()
    inst = scene.instance_of_primitive(prim)
    ok = np.isfinite(t)
    nz = np.zeros(len(t), dtype=np.float32)
    nz[ok] = scene.triangle_normals()[prim[ok].astype(np.int64), 2]
    floor = (rays[:, 2] - t <= 0.02) & (nz > 0.5)
    return ((inst == 0) & ok & ~floor).reshape(h, w)
