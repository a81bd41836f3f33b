"""Mission outputs people look at: the map picture with every robot's path and tasks, and metrics.json."""

from __future__ import annotations

import io
import json
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from protocol import TaskKind  # noqa: E402

from .core.mission import MissionCore  # noqa: E402

_ROBOT_COLORS = plt.get_cmap("tab10").colors


def render_map_png(core: MissionCore, title: str | None = None, dpi: int = 110) -> bytes:
    """The occupancy map (unknown grey, free white, occupied black), robot trails and task markers."""
    rgb, extent = core.map.image()
    fig, ax = plt.subplots(figsize=(9, 7), dpi=dpi)
    ax.imshow(rgb, extent=extent, origin="upper", interpolation="nearest")
    for k, robot in enumerate(sorted(core.robots.values(), key=lambda r: r.id)):
        color = _ROBOT_COLORS[k % len(_ROBOT_COLORS)]
        if robot.trail:
            trail = np.asarray([(x, y) for _, x, y in robot.trail])
            ax.plot(trail[:, 0], trail[:, 1], "-", color=color, lw=1.4, alpha=0.85, label=f"{robot.id}")
        for i, task in enumerate(robot.path):
            done = i < robot.task_index
            failed = task.id in robot.failed
            marker = {TaskKind.TURNAROUND: "o", TaskKind.EXPLORATION: "^", TaskKind.RECONSTRUCTION: "s"}[task.kind]
            ax.plot(task.x, task.y, marker, ms=6, mec=color, mfc=color if done and not failed else "none",
                    mew=1.3)
            if failed:
                ax.plot(task.x, task.y, "x", ms=6, color="red")
            if task.kind is not TaskKind.TURNAROUND:
                ax.arrow(task.x, task.y, 0.35 * np.cos(task.theta), 0.35 * np.sin(task.theta), width=0.02,
                         color=color, alpha=0.7, length_includes_head=True)
        ax.plot(robot.x, robot.y, "o", ms=10, mec="k", mfc=color)
    if core.robots:
        ax.legend(loc="upper right", fontsize=8, framealpha=0.8)
    frac = core.explored_fraction()
    ax.set_title(title or (
        f"{core.params.mission_id} — {core.state}, t = {core.mission_time_s() / 60:.1f} min"
        + (f", explored {100 * frac:.1f} %" if frac is not None else "")
        + "\n▲ exploration  ● turn-around  ■ reconstruction   (filled = done, × = failed)"
    ), fontsize=9)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_aspect("equal")
    buf = io.BytesIO()
    fig.tight_layout()
    fig.savefig(buf, format="png")
    plt.close(fig)
    return buf.getvalue()


def write_report(core: MissionCore, out_dir: Path, metrics: dict[str, Any]) -> dict[str, Path]:
    """Write ``metrics.json`` and ``map.png`` into ``out_dir`` (the event log is streamed there)."""
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = {"metrics": out_dir / "metrics.json", "map": out_dir / "map.png"}
    paths["metrics"].write_text(json.dumps(metrics, indent=2, default=_json_default) + "\n")
    paths["map"].write_bytes(render_map_png(core))
    paths.update(core.objects.save(out_dir))
    return paths


def _json_default(obj: Any) -> Any:
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    return str(obj)
