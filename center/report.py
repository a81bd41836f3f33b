"""Mission outputs people look at: the map picture with every robot's path and tasks, and metrics.json."""

from __future__ import annotations

import io
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import numpy as np  # noqa: E402
from matplotlib.backends.backend_agg import FigureCanvasAgg  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from protocol import TaskKind  # noqa: E402

from .core.mission import MissionCore  # noqa: E402

_ROBOT_COLORS = matplotlib.colormaps["tab10"].colors


@dataclass(frozen=True)
class _RobotDrawing:
    id: str
    x: float
    y: float
    trail: np.ndarray  # (N, 2)
    tasks: list[tuple[TaskKind, float, float, float, bool, bool]]  # kind, x, y, theta, done, failed


@dataclass(frozen=True)
class MapDrawing:
    """What the map picture shows, copied out of the mission so that drawing needs no lock."""

    rgb: np.ndarray
    extent: tuple[float, float, float, float]
    robots: list[_RobotDrawing]
    title: str


def map_drawing(core: MissionCore, title: str | None = None) -> MapDrawing:
    """Copy the map image, trails, paths and title out of ``core`` (a few ms; call under its lock)."""
    rgb, extent = core.map.image()
    robots = []
    for robot in sorted(core.robots.values(), key=lambda r: r.id):
        trail = np.asarray([(x, y) for _, x, y in robot.trail], dtype=np.float64).reshape(-1, 2)
        tasks = [(t.kind, t.x, t.y, t.theta, i < robot.task_index, t.id in robot.failed)
                 for i, t in enumerate(robot.path)]
        robots.append(_RobotDrawing(robot.id, robot.x, robot.y, trail, tasks))
    frac = core.explored_fraction()
    title = title or (
        f"{core.params.mission_id} — {core.state}, t = {core.mission_time_s() / 60:.1f} min"
        + (f", explored {100 * frac:.1f} %" if frac is not None else "")
        + "\n▲ exploration  ● turn-around  ■ reconstruction   (filled = done, × = failed)"
    )
    return MapDrawing(np.array(rgb, copy=True), tuple(extent), robots, title)  # type: ignore[arg-type]


def draw_map_png(d: MapDrawing, dpi: int = 110) -> bytes:
    """The occupancy map (unknown grey, free white, occupied black), robot trails and task markers, as PNG.

    Uses a bare ``Figure`` (no pyplot state), so API threads may draw at the same time."""
    fig = Figure(figsize=(9, 7), dpi=dpi)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    ax.imshow(d.rgb, extent=d.extent, origin="upper", interpolation="nearest")
    for k, robot in enumerate(d.robots):
        color = _ROBOT_COLORS[k % len(_ROBOT_COLORS)]
        if len(robot.trail):
            ax.plot(robot.trail[:, 0], robot.trail[:, 1], "-", color=color, lw=1.4, alpha=0.85, label=robot.id)
        for kind, x, y, theta, done, failed in robot.tasks:
            marker = {TaskKind.TURNAROUND: "o", TaskKind.EXPLORATION: "^", TaskKind.RECONSTRUCTION: "s"}[kind]
            ax.plot(x, y, marker, ms=6, mec=color, mfc=color if done and not failed else "none", mew=1.3)
            if failed:
                ax.plot(x, y, "x", ms=6, color="red")
            if kind is not TaskKind.TURNAROUND:
                ax.arrow(x, y, 0.35 * np.cos(theta), 0.35 * np.sin(theta), width=0.02,
                         color=color, alpha=0.7, length_includes_head=True)
        ax.plot(robot.x, robot.y, "o", ms=10, mec="k", mfc=color)
    if d.robots:
        ax.legend(loc="upper right", fontsize=8, framealpha=0.8)
    ax.set_title(d.title, fontsize=9)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_aspect("equal")
    buf = io.BytesIO()
    fig.tight_layout()
    fig.savefig(buf, format="png")
    return buf.getvalue()


def render_map_png(core: MissionCore, title: str | None = None, dpi: int = 110) -> bytes:
    """The map picture of ``core`` now (see ``draw_map_png``)."""
    return draw_map_png(map_drawing(core, title), dpi)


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
