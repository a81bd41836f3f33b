"""The experiment figures (matplotlib, Agg): the mode Gantt chart (Fig. 9), path plots (Figs. 10-11), fleet plot,
where the robot time goes, and the orderings run by run.

Everything is drawn from what a run saved: its mission events (modes, idle/busy, planning rounds), its
robot trails and its tasks; the floor plan under the paths comes from the scene generator's ground truth.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.patches import Patch, Rectangle  # noqa: E402

from .timeline import robot_order, timeline  # noqa: E402

MODE_COLOURS = {"explorer": "#d62728", "reconstructor": "#1f77b4"}
"""As in the paper's Figure 9: explorer red, reconstructor blue."""
ROBOT_COLOURS = plt.get_cmap("tab10").colors + plt.get_cmap("Dark2").colors
TASK_MARKERS = {"exploration": "^", "reconstruction": "s", "turnaround": "o"}


# ---------------------------------------------------------------------------- shared helpers
def _kind(value: Any) -> str:
    """'TaskKind.EXPLORATION' / 'exploration' -> 'exploration'."""
    return str(value).rsplit(".", 1)[-1].lower()


# ---------------------------------------------------------------------------- Gantt chart (Fig. 9)
def gantt_chart(panels: Sequence[tuple[str, Sequence[dict[str, Any]]]], path: Path, title: str = "") -> Path:
    """One Gantt panel per (label, events), stacked on one time axis (minutes).

    Bars: the robot's mode (explorer red, reconstructor blue); hatched black: idle (waiting for tasks);
    dotted vertical lines: planning rounds (task generation and assignment); black ticks: mode switches.
    """
    lines = [timeline(ev) for _, ev in panels]
    n_rows = [max(1, len(tl.robots)) for tl in lines]
    t_max = max((tl.end for tl in lines), default=1.0) / 60.0
    fig_h = 1.2 + sum(0.38 * n + 0.9 for n in n_rows)
    fig, axes = plt.subplots(len(panels), 1, figsize=(11, fig_h), sharex=True, squeeze=False,
                             gridspec_kw={"height_ratios": n_rows}, layout="constrained")
    for ax, (label, _), tl in zip(axes[:, 0], panels, lines, strict=True):
        robots = list(tl.robots)
        for row, rid in enumerate(robots):
            y = len(robots) - 1 - row
            rt = tl.robots[rid]
            for t0, t1, mode in rt.modes:
                ax.barh(y, (t1 - t0) / 60, left=t0 / 60, height=0.62, color=MODE_COLOURS.get(mode, "#999999"),
                        edgecolor="none")
            for t0, t1 in rt.idle:
                ax.barh(y, (t1 - t0) / 60, left=t0 / 60, height=0.62, color="white", edgecolor="black",
                        hatch="////", linewidth=0.0)
            for t in rt.switches:
                ax.plot([t / 60, t / 60], [y - 0.36, y + 0.36], color="black", lw=1.2)
        for t in tl.planning:
            ax.axvline(t / 60, color="black", ls=":", lw=0.8, alpha=0.75)
        ax.set_yticks(range(len(robots)), list(reversed(robots)))
        ax.set_ylim(-0.6, len(robots) - 0.4)
        idle = sum(t1 - t0 for rt in tl.robots.values() for t0, t1 in rt.idle)
        busy = sum(max(tl.end - tl.start, 0.0) for _ in tl.robots) or 1.0
        ax.set_ylabel(label, fontsize=11, fontweight="bold")
        ax.set_title(f"{label}: T-C {tl.end / 60:.1f} min, {len(tl.planning)} planning rounds, "
                     f"idle {100 * idle / busy:.1f} % of robot-time", fontsize=9, loc="left")
        ax.set_xlim(0, t_max * 1.01)
        ax.grid(axis="x", alpha=0.25)
    axes[-1, 0].set_xlabel("mission time [min]")
    handles = [Patch(color=MODE_COLOURS["explorer"], label="explorer"),
               Patch(color=MODE_COLOURS["reconstructor"], label="reconstructor"),
               Patch(facecolor="white", edgecolor="black", hatch="////", label="idle (waiting)"),
               Line2D([], [], color="black", ls=":", label="planning round"),
               Line2D([], [], color="black", lw=1.2, label="mode switch")]
    fig.legend(handles=handles, loc="outside lower center", ncol=5, fontsize=9, frameon=False)
    if title:
        fig.suptitle(title, fontsize=10)
    return _save(fig, path)


# ---------------------------------------------------------------------------- path plots (Figs. 10-11)
def draw_floor(ax: Any, scene: Any) -> None:
    """The scene's floor plan from its ground truth: free floor light, walls and furniture grey, objects
    outlined, start poses as black circles."""
    grid = scene.ground_truth()
    h, w = grid.free.shape
    extent = (grid.origin[0], grid.origin[0] + w * grid.resolution,
              grid.origin[1], grid.origin[1] + h * grid.resolution)
    image = np.ones((h, w, 3))
    image[~grid.free] = (0.55, 0.55, 0.55)
    image[grid.free] = (0.97, 0.97, 0.97)
    image[grid.free & ~grid.reachable & ~grid.robot_free] = (0.92, 0.92, 0.92)
    ax.imshow(image, origin="lower", extent=extent, interpolation="nearest", zorder=0)
    for obj in scene.objects:
        ax.add_patch(Rectangle((obj.bbox_min[0], obj.bbox_min[1]), obj.size[0], obj.size[1], facecolor="#c8b9a6",
                               edgecolor="#5a4a3a", linewidth=0.6, alpha=0.8, zorder=1))


def path_plot(panels: Sequence[tuple[str, dict[str, Any]]], scene: Any, path: Path, title: str = "") -> Path:
    """One panel per (label, run detail with ``trails`` and ``tasks``) on the scene's floor plan.

    Per robot colour: its trail and its tasks (▲ exploration, ■ reconstruction, ● turn-around; filled when
    done, hollow when not reached, a red × when failed); a black circle at each robot's start.
    """
    lo, hi = scene.bounds()
    span = np.maximum(hi[:2] - lo[:2], 1e-6)
    cols = min(len(panels), 3) or 1
    rows = math.ceil(len(panels) / cols) or 1
    panel_w = 6.0 if cols > 1 else 8.0
    panel_h = (panel_w - 0.7) * span[1] / span[0] + 0.9
    fig, axes = plt.subplots(rows, cols, figsize=(panel_w * cols, panel_h * rows + 1.0), squeeze=False,
                             layout="constrained")
    robot_ids: list[str] = []
    for ax, (label, detail) in zip(axes.ravel(), panels, strict=False):
        draw_floor(ax, scene)
        trails = detail.get("trails") or {}
        tasks = detail.get("tasks") or []
        ids = sorted(set(trails) | {t["robot"] for t in tasks}, key=robot_order)
        robot_ids = ids if len(ids) > len(robot_ids) else robot_ids
        for rid in ids:
            colour = ROBOT_COLOURS[robot_order(rid)[0] % len(ROBOT_COLOURS)]
            trail = np.asarray([(p[1], p[2]) for p in trails.get(rid, [])], dtype=float).reshape(-1, 2)
            if len(trail):
                ax.plot(trail[:, 0], trail[:, 1], "-", color=colour, lw=1.5, alpha=0.9, zorder=3)
                ax.plot(trail[0, 0], trail[0, 1], "o", ms=9, mfc="none", mec="black", mew=1.5, zorder=5)
            failed = {e.get("task") for e in detail.get("events", []) if e.get("type") == "task_failed"}
            for task in (t for t in tasks if t["robot"] == rid):
                kind = _kind(task["kind"])
                marker = TASK_MARKERS.get(kind, "D")
                ms = 4.5 if kind == "turnaround" else 6.5
                ax.plot(task["x"], task["y"], marker, ms=ms, mec=colour, mew=1.2,
                        mfc=colour if task.get("done") else "white", zorder=4)
                if task["id"] in failed:
                    ax.plot(task["x"], task["y"], "x", ms=7, color="red", mew=1.6, zorder=6)
        m = detail.get("metrics") or {}
        stats = (f"T-C {m['t_c_min']:.1f} min, D-C {m['d_c_m']:.0f} m, O-Comp {m['o_comp']:.1f} %"
                 if all(k in m for k in ("t_c_min", "d_c_m", "o_comp")) else "")
        ax.set_title(f"{label}" + (f"\n{stats}" if stats else ""), fontsize=10)
        ax.set_xlim(lo[0] - 0.3, hi[0] + 0.3)
        ax.set_ylim(lo[1] - 0.3, hi[1] + 0.3)
        ax.set_aspect("equal")
        ax.tick_params(labelsize=7)
    for ax in axes.ravel()[len(panels):]:
        ax.axis("off")
    handles = [Line2D([], [], color=ROBOT_COLOURS[robot_order(r)[0] % len(ROBOT_COLOURS)], lw=2, label=r)
               for r in robot_ids]
    handles += [Line2D([], [], marker="^", ls="", color="k", mfc="k", label="exploration task (done)"),
                Line2D([], [], marker="s", ls="", color="k", mfc="k", label="reconstruction task (done)"),
                Line2D([], [], marker="s", ls="", color="k", mfc="white", label="not reached"),
                Line2D([], [], marker="x", ls="", color="red", label="failed"),
                Line2D([], [], marker="o", ls="", mfc="none", mec="k", ms=9, label="start")]
    fig.legend(handles=handles, loc="outside lower center", ncol=min(len(handles), 9), fontsize=8, frameon=False)
    if title:
        fig.suptitle(title, fontsize=11)
    return _save(fig, path)


# ---------------------------------------------------------------------------- fleet plot
def fleet_plot(series: dict[str, tuple[list[int], list[float], list[float]]], path: Path, size: str,
               ylabel: str = "T-C [min]", seeds: str = "seeds") -> Path:
    """Mean ± std of a metric against the robot count, one line per method (log2 robot axis)."""
    fig, ax = plt.subplots(figsize=(6.5, 4.2))
    styles = {"ours": ("#2ca02c", "o"), "noflow": ("#9467bd", "s"), "dong": ("#ff7f0e", "^")}
    from .suite import METHOD_LABELS

    counts: set[int] = set()
    for k, (method, (xs, ms, ss)) in enumerate(series.items()):
        if not xs:
            continue
        colour, marker = styles.get(method, (None, "d"))
        dodge = 2.0 ** (0.03 * (k - (len(series) - 1) / 2))  # keep the error bars apart
        ax.errorbar([x * dodge for x in xs], ms, yerr=ss, marker=marker, color=colour, capsize=3, lw=1.6,
                    label=METHOD_LABELS.get(method, method))
        counts |= set(xs)
    if counts:
        ax.set_xscale("log", base=2)
        ax.set_xticks(sorted(counts), [str(c) for c in sorted(counts)])
        ax.legend()
    else:
        ax.text(0.5, 0.5, "no fleet runs", ha="center", va="center", transform=ax.transAxes)
    ax.set_xlabel("robots")
    ax.set_ylabel(ylabel)
    ax.set_title(f"Mission time vs fleet size ({size} scenes; mean ± std over {seeds})", fontsize=10)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    return _save(fig, path)


TIME_PARTS = (("exploration_driving", "exploration: driving", "#d62728", None),
              ("exploration_standing", "exploration: at the viewpoint", "#f4a3a3", None),
              ("reconstruction_driving", "reconstruction: driving", "#1f77b4", None),
              ("reconstruction_standing", "reconstruction: at the viewpoint", "#9ecae9", None),
              ("turnaround", "turn-around", "#7f7f7f", None),
              ("waiting", "waiting", "white", "///"),
              ("other", "other", "#dddddd", None))
"""The parts of a time-share bar: (key, legend, colour, hatch); explorer red and reconstructor blue as in Fig. 9."""


def timeshare_plot(rows: Sequence[dict[str, Any]], path: Path, robots: int) -> Path:
    """One horizontal bar per (size class, method) from ``timeshare.csv`` rows: the robot-seconds of a run on
    average, split as ``TIME_PARTS`` (the bar's length is robots x T-C; NBO x1's is its one robot's mission)."""
    from .suite import METHOD_LABELS

    fig, ax = plt.subplots(figsize=(8.0, 0.9 + 0.42 * max(len(rows), 1)))
    labels = []
    for i, row in enumerate(rows):
        n = max(int(row.get("n", 1)), 1)
        value = {
            "exploration_driving": row.get("exploration_driving_s", 0.0),
            "exploration_standing": row.get("exploration_standing_s", 0.0),
            "reconstruction_driving": row.get("reconstruction_driving_s", 0.0),
            "reconstruction_standing": row.get("reconstruction_standing_s", 0.0),
            "turnaround": row.get("turnaround_s", 0.0),
            "waiting": row.get("waiting_s", 0.0),
            "other": row.get("other_s", 0.0),
        }
        left = 0.0
        for key, _, colour, hatch in TIME_PARTS:
            width = max(float(value[key]), 0.0) / n
            ax.barh(i, width, left=left, color=colour, hatch=hatch, edgecolor="#444444", linewidth=0.4)
            left += width
        labels.append(f"{row['scenes']} · {METHOD_LABELS.get(row['method'], row['method'])}")
    if rows:
        ax.set_yticks(range(len(rows)), labels)
        ax.invert_yaxis()
    else:
        ax.text(0.5, 0.5, "no runs with details", ha="center", va="center", transform=ax.transAxes)
    ax.set_xlabel(f"robot-seconds per run ({robots} robots × T-C; NBO×1: its one robot's mission)")
    ax.set_title("Where the robot time goes (mean over the runs)", fontsize=10)
    ax.legend(handles=[Patch(facecolor=c, hatch=h, edgecolor="#444444", label=lab) for _, lab, c, h in TIME_PARTS],
              fontsize=7, loc="lower center", bbox_to_anchor=(0.5, 1.06), ncol=4, frameon=False)
    ax.grid(axis="x", alpha=0.3)
    ax.margins(x=0.03)
    fig.tight_layout()
    return _save(fig, path)


SIZE_COLOURS = {"small": "#2ca02c", "medium": "#ff7f0e", "large": "#9467bd", "fixture": "#7f7f7f"}
_CLIP = (-100.0, 200.0)


def margin_percent(a: float, b: float, relation: str) -> float:
    """How far ``a`` is on the claimed side of ``b``, in % of ``b``: positive when ``a < b`` for a "less"
    claim (``a > b`` for "greater"), so that right of zero always reads "as claimed"."""
    if b == 0:
        return 0.0
    d = (b - a) if relation == "less" else (a - b)
    return 100.0 * d / abs(b)


def orderings_plot(claims: Sequence[tuple[str, str, str, dict[str, Sequence[tuple[int, float, float]]]]],
                   path: Path) -> Path:
    """One row per claim (label, verdict, relation, size class -> (seed, a, b) pairs): every pair's margin
    (:func:`margin_percent`), coloured by size class, the mean of each class as a bar; right of the zero
    line the pair is ordered as claimed. Margins beyond the axis are drawn at its edge (a ▸ / ◂ marker)."""
    fig, ax = plt.subplots(figsize=(9.0, 1.0 + 0.55 * max(len(claims), 1)))
    rng = np.random.default_rng(0)
    sizes_seen: set[str] = set()
    for row, (_label, _verdict, relation, by_size) in enumerate(claims):
        scopes = [s for s in by_size if by_size[s]]
        for k, size in enumerate(scopes):
            m = np.array([margin_percent(a, b, relation) for _, a, b in by_size[size]], dtype=float)
            y = row + 0.22 * (k - (len(scopes) - 1) / 2)
            colour = SIZE_COLOURS.get(size, "#333333")
            clipped = np.clip(m, *_CLIP)
            inside = clipped == m
            ax.scatter(clipped[inside], y + rng.uniform(-0.06, 0.06, inside.sum()), s=9, color=colour, alpha=0.7,
                       linewidths=0)
            for x in clipped[~inside]:
                ax.scatter([x], [y], s=22, color=colour, marker=">" if x > 0 else "<")
            ax.plot([np.clip(m.mean(), *_CLIP)] * 2, [y - 0.09, y + 0.09], color=colour, lw=2.5)
            sizes_seen.add(size)
    ax.axvline(0.0, color="black", lw=1.0)
    ax.set_yticks(range(len(claims)), [f"{label}  [{verdict}]" for label, verdict, _, _ in claims], fontsize=8)
    ax.invert_yaxis()
    ax.set_xlim(_CLIP[0] - 5, _CLIP[1] + 5)
    ax.set_xlabel("margin of each paired run, % of B (right of 0: ordered as claimed; bar: mean of the class)")
    ax.set_title("The orderings, run by run", fontsize=10)
    ax.grid(axis="x", alpha=0.3)
    if sizes_seen:
        ax.legend(handles=[Line2D([], [], color=SIZE_COLOURS.get(s, "#333333"), marker="o", lw=0, label=s)
                           for s in SIZE_COLOURS if s in sizes_seen], fontsize=8, loc="center right")
    else:
        ax.text(0.5, 0.5, "no paired runs", ha="center", va="center", transform=ax.transAxes)
    fig.tight_layout()
    return _save(fig, path)


def _save(fig: Any, path: Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120, bbox_inches="tight", pad_inches=0.15)
    plt.close(fig)
    return path
