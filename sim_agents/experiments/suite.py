"""The benchmark suites: which runs make the paper's tables, and the runner that makes them.

A suite is a run matrix (method x size class x seed x robot count) plus the fleet sweep (a few methods at
2..16 robots on one size class). ``run_suite`` runs every missing run of it in lockstep, one process per
core, appends each finished run to ``runs.jsonl`` in the output folder and saves what the figures need
(events, trails, tasks) to ``runs/<key>.json.gz``, so that running the same suite into the same folder
again resumes where it stopped. A run that raises is recorded as failed with its error and retried on the
next resume; the suite goes on. Methods that this build does not have yet are listed, not run.

Seeds: seed ``s`` of size class ``c`` is the scene ``generate_scene(c, s)`` *and* the mission seed ``s``
(sensor noise, tie breaks), so runs with the same (size, seed, robots) are paired across methods.
"""

from __future__ import annotations

import gzip
import hashlib
import json
import multiprocessing
import os
import queue
import threading
import time
import traceback
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from dataclasses import asdict, dataclass, field, replace
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np

ALL_METHODS: tuple[str, ...] = ("ours", "dong", "nbo1", "nbo4", "nosw-3e1r", "nosw-2e2r", "nosw-1e3r", "nore",
                                "noex", "noflow")
"""Every method of the paper's experiments, in table order (the CLI's ``--method`` choices)."""

METHOD_LABELS: dict[str, str] = {
    "ours": "Ours", "dong": "Dong", "nbo1": "NBO×1", "nbo4": "NBO×4", "nosw-3e1r": "NoSw(3E1R)",
    "nosw-2e2r": "NoSw(2E2R)", "nosw-1e3r": "NoSw(1E3R)", "nore": "NoRe", "noex": "NoEx", "noflow": "NoFlow",
}
SIZES: tuple[str, ...] = ("small", "medium", "large")
FIXTURE = "fixture"
"""The size name of the two-room test scene (``two_room_scene``), used by the smoke suite."""

SMALL_CAMERAS: dict[str, Any] = {"sim": {"head_camera": {"width": 80, "height": 60},
                                         "hand_camera": {"width": 64, "height": 48}}}
"""Lockstep overrides for test-speed runs: tiny depth images (the smoke suite)."""


def available_methods() -> tuple[str, ...]:
    """The methods ``run_method`` accepts in this build (read at call time: the list grows)."""
    from .methods import EXPERIMENT_METHODS

    return tuple(EXPERIMENT_METHODS)


@dataclass(frozen=True, order=True)
class RunSpec:
    """One run of the matrix."""

    method: str
    size: str
    seed: int
    robots: int

    @property
    def key(self) -> str:
        return f"{self.method}_{self.size}_s{self.seed}_r{self.robots}"


@dataclass(frozen=True)
class Suite:
    """A run matrix: ``methods x sizes x seeds x robots`` plus the fleet sweep.

    The fleet sweep runs ``fleet_methods x fleet_robots`` on ``fleet_size`` with ``fleet_seeds``; its runs
    at a robot count of the main matrix are the same runs (done once). ``overrides`` are extra
    ``LockstepConfig`` fields for every run; ``figure_seed`` picks the scene of the Gantt and path figures.
    ``method_seeds`` narrows the main matrix for some methods: method -> size class -> the seeds it runs
    there (a size class it does not list, none), so that the slow ablations need not run on every seed of
    the methods the orderings pair most (the ``record`` suite).
    """

    name: str
    description: str
    methods: tuple[str, ...] = ALL_METHODS
    sizes: tuple[str, ...] = SIZES
    seeds: tuple[int, ...] = (0, 1, 2)
    robots: tuple[int, ...] = (4,)
    fleet_methods: tuple[str, ...] = ("ours", "noflow", "dong")
    fleet_robots: tuple[int, ...] = ()
    fleet_size: str = "medium"
    fleet_seeds: tuple[int, ...] = ()
    overrides: dict[str, Any] = field(default_factory=dict, hash=False, compare=False)
    max_sim_s: float = 3600.0
    figure_seed: int | None = None
    method_seeds: dict[str, dict[str, tuple[int, ...]]] = field(default_factory=dict, hash=False, compare=False)

    def __post_init__(self) -> None:
        for m in (*self.methods, *self.fleet_methods, *self.method_seeds):
            if m not in ALL_METHODS:
                raise ValueError(f"unknown method {m!r} (one of {', '.join(ALL_METHODS)})")
        limited_sizes = [s for by_size in self.method_seeds.values() for s in by_size]
        for s in (*self.sizes, self.fleet_size, *limited_sizes):
            if s not in (*SIZES, FIXTURE):
                raise ValueError(f"unknown size class {s!r} (one of {', '.join((*SIZES, FIXTURE))})")
        if any(s < 0 for by_size in self.method_seeds.values() for seeds in by_size.values() for s in seeds):
            raise ValueError("seeds must be >= 0")
        if not self.methods or not self.sizes or not self.seeds or not self.robots:
            raise ValueError("a suite needs at least one method, size, seed and robot count")
        if any(r < 1 for r in (*self.robots, *self.fleet_robots)):
            raise ValueError("robot counts must be >= 1")
        if any(s < 0 for s in (*self.seeds, *self.fleet_seeds)):
            raise ValueError("seeds must be >= 0")
        if self.max_sim_s <= 0:
            raise ValueError("max_sim_s must be positive")

    @property
    def has_fleet(self) -> bool:
        return bool(self.fleet_robots and self.fleet_seeds and self.fleet_methods)

    @property
    def main_robots(self) -> int:
        """The robot count of Tables 1-3 and the orderings (the first of ``robots``)."""
        return self.robots[0]

    @property
    def gantt_seed(self) -> int:
        return self.seeds[0] if self.figure_seed is None else self.figure_seed

    def config_tag(self) -> str:
        """A short hash of what changes a run's outcome besides its spec (overrides, time limit)."""
        text = json.dumps({"overrides": self.overrides, "max_sim_s": self.max_sim_s}, sort_keys=True)
        return hashlib.sha1(text.encode()).hexdigest()[:10]

    def runs(self) -> list[RunSpec]:
        """Every run of the suite, deduplicated, the slowest (largest scene, most robots) first."""
        specs = {RunSpec(m, s, seed, r) for m in self.methods for s in self.sizes for seed in self.seeds
                 for r in self.robots if self.runs_seed(m, s, seed)}
        if self.has_fleet:
            specs |= {RunSpec(m, self.fleet_size, seed, r) for m in self.fleet_methods for seed in self.fleet_seeds
                      for r in self.fleet_robots}
        order = {s: i for i, s in enumerate((FIXTURE, *SIZES))}
        return sorted(specs, key=lambda r: (-order[r.size], -r.robots, r.method, r.seed))

    def runs_seed(self, method: str, size: str, seed: int) -> bool:
        """Whether the main matrix runs ``method`` on (``size``, ``seed``): ``method_seeds`` allows it."""
        by_size = self.method_seeds.get(method)
        return by_size is None or seed in by_size.get(size, ())

    def start_poses_needed(self) -> dict[str, int]:
        """The most robots any run asks of each size class."""
        need: dict[str, int] = {}
        for r in self.runs():
            need[r.size] = max(need.get(r.size, 0), r.robots)
        return need

    def narrowed(self, methods: Sequence[str] | None = None, sizes: Sequence[str] | None = None,
                 seeds: Sequence[int] | None = None, robots: Sequence[int] | None = None,
                 fleet_robots: Sequence[int] | None = None, max_sim_s: float | None = None) -> Suite:
        """The suite with some of its axes replaced (the CLI's ``--methods`` etc.)."""
        changes: dict[str, Any] = {}
        if methods is not None:
            changes["methods"] = tuple(dict.fromkeys(methods))
            changes["fleet_methods"] = tuple(m for m in self.fleet_methods if m in changes["methods"])
        if sizes is not None:
            changes["sizes"] = tuple(dict.fromkeys(sizes))
            if self.fleet_size not in changes["sizes"]:
                changes["fleet_size"] = changes["sizes"][-1]
        if seeds is not None:
            changes["seeds"] = tuple(dict.fromkeys(seeds))
            changes["method_seeds"] = {m: {size: tuple(x for x in allowed if x in changes["seeds"])
                                           for size, allowed in by_size.items()}
                                       for m, by_size in self.method_seeds.items()}
            changes["fleet_seeds"] = tuple(s for s in self.fleet_seeds if s in changes["seeds"]) or (
                changes["seeds"][:1] if self.fleet_seeds else ())
            changes["figure_seed"] = None
        if robots is not None:
            changes["robots"] = tuple(dict.fromkeys(robots))
        if fleet_robots is not None:
            changes["fleet_robots"] = tuple(dict.fromkeys(fleet_robots))
            if fleet_robots and not self.fleet_seeds:
                changes["fleet_seeds"] = changes.get("seeds", self.seeds)[:1]
        if max_sim_s is not None:
            changes["max_sim_s"] = float(max_sim_s)
        return replace(self, **changes)


RECORD_SEEDS: tuple[int, ...] = tuple(range(20))
_ABLATION_SEEDS: dict[str, tuple[int, ...]] = {size: (0, 1, 2) for size in SIZES}
RECORD_METHOD_SEEDS: dict[str, dict[str, tuple[int, ...]]] = {
    "noflow": {"small": tuple(range(10)), "medium": tuple(range(5)), "large": tuple(range(5))},
    "noex": {"small": tuple(range(5)), "medium": tuple(range(3)), "large": tuple(range(3))},
    "nbo1": {size: tuple(range(5)) for size in SIZES},
    "nbo4": {size: tuple(range(10)) for size in SIZES},
    "nore": _ABLATION_SEEDS,
    "nosw-1e3r": _ABLATION_SEEDS,
    "nosw-2e2r": _ABLATION_SEEDS,
    "nosw-3e1r": _ABLATION_SEEDS,
}
"""The matrix of BENCHMARKS.md's table of record: Ours and Dong on every seed of every class (the orderings
that pair them are the closest), the others on fewer; NBO×4 on ten seeds since session 33 (a minute a run; on
seeds 0-4 Ours was below it at p 0.007 or p 0.12 with one setting changed, on 0-9 at neither: five seeds did not
settle the ordering). Since session 38 every method runs on every size class, and every ablation on seeds 0-2 of
each, so that Table 3's pooled rows compare the methods on the same nine scenes (``tables.common_scenes``);
before, NoSw(3E1R) and NoSw(2E2R) had one medium run each and no method but Ours and Dong a large one."""

SUITES: dict[str, Suite] = {
    "record": Suite(
        "record", "the table of record (BENCHMARKS.md): Ours and Dong on 20 seeds of each size class; NoFlow, "
        "NoEx, NBO×1, NBO×4 on seeds 0-2 to 0-9 of each; NoRe and the three NoSw on seeds 0-2 of each; fleet sweep "
        "2/4/8/16 robots on medium seeds 0-2 (about 4.8 h on 2 cores)",
        seeds=RECORD_SEEDS, fleet_robots=(2, 4, 8, 16), fleet_seeds=(0, 1, 2), method_seeds=RECORD_METHOD_SEEDS),
    "paper": Suite(
        "paper", "every method, the three size classes, 5 seeds, 4 robots; fleet sweep 2/4/8/16 robots on medium",
        seeds=(0, 1, 2, 3, 4), fleet_robots=(2, 4, 8, 16), fleet_seeds=(0, 1, 2)),
    # the quick suite used half-size depth images until session 36: in that regime exploration alone left objects
    # thin (Dong's O-Comp 61.8 against 76.0), Ours made five times the reconstruction views and took a third longer
    # than Dong, so the check after a change answered for another regime than the tables of record. With the paper
    # suite's cameras it ran in 7.6-8.7 min on 2 cores in session 36 and 10.5 min, quiet, in session 38 (bar 10):
    # its NoEx runs were 30 % of the CPU time (120 s a run, 3x Ours') and its 8-robot fleet point 14 %, so NoEx runs
    # on two seeds (its ordering needs two pairs; it is 2.5x Ours' T-C) and the fleet sweep on 2 and 4 robots (the
    # record's sweep on medium scenes has 2-16): 8.2 min, quiet, in session 38. At two pairs the NoEx ordering comes
    # out "not significant" here (p 0.155; the record holds it at p < 0.001 on 11 pairs).
    "quick": Suite(
        "quick", "the methods of the orderings (ours, dong, nbo1, nbo4, noflow on small seeds 0-2, noex on 1-2), "
        "4 robots, the paper suite's cameras; fleet sweep 2/4 robots (seed 0)",
        methods=("ours", "dong", "nbo1", "nbo4", "noex", "noflow"), sizes=("small",), seeds=(0, 1, 2),
        fleet_size="small", fleet_robots=(2, 4), fleet_seeds=(0,), max_sim_s=1800.0,
        method_seeds={"noex": {"small": (1, 2)}}),
    "smoke": Suite(
        "smoke", "ours and noflow on the two-room test scene, 2 seeds, 2 robots, tiny depth images (tests)",
        methods=("ours", "noflow"), sizes=(FIXTURE,), seeds=(0, 1), robots=(2,), fleet_methods=(),
        overrides=SMALL_CAMERAS, max_sim_s=600.0),
}


# ---------------------------------------------------------------------------- scenes
@lru_cache(maxsize=4)
def suite_scene(size: str, seed: int, min_start_poses: int = 0) -> Any:
    """The scene of (size, seed), with at least ``min_start_poses`` start poses.

    Generated apartments come with 8 start poses (``GeneratorParams.num_start_poses``). For the larger
    fleets the first poses are kept as they are (so the runs with fewer robots are unchanged) and more are
    appended by the same greedy rule the generator uses: the reachable cell nearest to the first pose that
    keeps a robot's clearance and 1 m (then 0.8 m, then 0.7 m) from every pose already chosen.
    """
    from ..scenes import generate_scene, two_room_scene

    scene = two_room_scene(samples_per_object=500) if size == FIXTURE else generate_scene(size, seed)
    if len(scene.start_poses) < min_start_poses:
        scene.start_poses = extend_start_poses(scene, min_start_poses, seed)
    return scene


def extend_start_poses(scene: Any, count: int, seed: int, spacing: float = 1.0) -> np.ndarray:
    """``scene.start_poses`` followed by new poses up to ``count`` (see ``suite_scene``)."""
    poses = np.asarray(scene.start_poses, dtype=np.float64)
    grid = scene.ground_truth()
    cand = grid.reachable & (grid.clearance >= grid.robot_radius + 0.1)
    iy, ix = np.nonzero(cand)
    if len(iy) == 0:
        raise ValueError(f"scene {scene.name}: no free cell for extra start poses")
    xy = grid.cell_to_world(np.column_stack([iy, ix]))
    origin = poses[0, :2] if len(poses) else xy[int(np.argmax(grid.clearance[iy, ix]))]
    d_first = np.linalg.norm(xy - origin, axis=1)
    rng = np.random.default_rng([int(seed), count, 16])
    for gap in (spacing, 0.8 * spacing, 2.0 * grid.robot_radius + 0.1):
        chosen = [p for p in poses[:, :2]]
        dmin = np.min([np.linalg.norm(xy - p, axis=1) for p in chosen], axis=0) if chosen else np.full(len(xy), np.inf)
        while len(chosen) < count:
            score = np.where(dmin >= gap, d_first, np.inf)
            k = int(np.argmin(score))
            if not np.isfinite(score[k]):
                break
            chosen.append(xy[k])
            dmin = np.minimum(dmin, np.linalg.norm(xy - xy[k], axis=1))
        if len(chosen) >= count:
            extra = np.asarray(chosen[len(poses):count])
            theta = rng.uniform(-np.pi, np.pi, size=len(extra))
            return np.vstack([poses, np.column_stack([extra, theta])]) if len(poses) else np.column_stack([extra, theta])
    raise ValueError(f"scene {scene.name}: cannot fit {count} robot start poses")


# ---------------------------------------------------------------------------- one run (in a worker)
_PROGRESS: Any = None
"""The worker's queue for (key, sim_s) progress reports (set by the pool initializer)."""


def _exit_with_parent(parent: int, period_s: float = 1.0) -> None:
    """End this worker once the suite's process is gone (killed, or stopped by SIGTERM).

    Why: the pool never stops a running worker, and an orphaned one goes on taking runs from the queue
    it still holds: two workers of a killed suite ran beside the next one for two hours (session 30).
    """
    def watch() -> None:
        while True:
            time.sleep(period_s)
            if os.getppid() != parent:
                os._exit(1)

    threading.Thread(target=watch, name="exit-with-parent", daemon=True).start()


def _init_worker(progress_queue: Any, parent: int) -> None:
    global _PROGRESS
    _PROGRESS = progress_queue
    _exit_with_parent(parent)
    for var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
        os.environ[var] = "1"
    try:
        import torch

        torch.set_num_threads(1)
    except ImportError:  # pragma: no cover - torch is a dependency
        pass


def execute_run(spec: RunSpec, overrides: dict[str, Any], max_sim_s: float, runs_dir: str,
                min_start_poses: int, config: str) -> dict[str, Any]:
    """Run one spec to its end and save its events/trails/tasks; never raises (failures are records)."""
    from .methods import run_method

    t0 = time.perf_counter()
    record: dict[str, Any] = {"key": spec.key, **asdict(spec), "config": config}
    last = [0.0]

    def progress(sim_s: float) -> None:
        now = time.perf_counter()
        if _PROGRESS is not None and now - last[0] > 1.0:
            last[0] = now
            try:
                _PROGRESS.put_nowait((spec.key, float(sim_s)))
            except (queue.Full, OSError, ValueError):
                pass

    try:
        scene = suite_scene(spec.size, spec.seed, min_start_poses)
        run = run_method(scene, spec.method, spec.robots, spec.seed, progress=progress, max_sim_s=max_sim_s,
                         overrides=json.loads(json.dumps(overrides)))
        detail = {"metrics": run.metrics, "events": run.events, "trails": run.trails, "tasks": run.tasks,
                  "scene": run.scene}
        path = Path(runs_dir) / f"{spec.key}.json.gz"
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(".tmp")
        with gzip.open(tmp, "wt", encoding="utf-8") as fh:
            json.dump(detail, fh, default=_json_default)
        tmp.replace(path)
        clouds = save_clouds(Path(runs_dir) / f"{spec.key}{CLOUDS_SUFFIX}", run.clouds, run.matching)
        record.update(status="ok", scene=run.scene, metrics=_strip(run.metrics), detail=str(path.name),
                      clouds=clouds.name)
    except Exception as exc:  # a failing run is a result, not the end of the suite
        record.update(status="failed", error=f"{type(exc).__name__}: {exc}",
                      traceback=traceback.format_exc(limit=8))
    record["wall_s"] = time.perf_counter() - t0
    return json.loads(json.dumps(record, default=_json_default))


CLOUDS_SUFFIX = ".clouds.npz"
"""A run's reconstructed object points, next to its detail file (what ``rescore`` scores again)."""


def save_clouds(path: Path, clouds: dict[int, np.ndarray], matching: str) -> Path:
    """Write a run's object clouds (float32 per instance) and how they meet the ground truth's instances."""
    arrays = {f"i{int(inst)}": np.asarray(pts, dtype=np.float32).reshape(-1, 3) for inst, pts in clouds.items()}
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "wb") as fh:
        np.savez_compressed(fh, matching=np.array(matching), **arrays)
    tmp.replace(path)
    return path


def load_clouds(path: Path) -> tuple[dict[int, np.ndarray], str]:
    """(instance -> points, matching) as :func:`save_clouds` wrote them."""
    with np.load(path, allow_pickle=False) as data:
        clouds = {int(k[1:]): data[k].astype(np.float64) for k in data.files if k.startswith("i")}
        return clouds, str(data["matching"])


def _strip(metrics: dict[str, Any]) -> dict[str, Any]:
    """metrics.json minus the bulky per-object list (it stays in the run's detail file)."""
    return {k: v for k, v in metrics.items() if k != "objects"}


def _json_default(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, (set, frozenset)):
        return sorted(value)
    return str(value)


# ---------------------------------------------------------------------------- the runner
@dataclass
class SuiteResult:
    """What ``run_suite`` did: every record of this suite's config (old and new), and what it skipped."""

    out_dir: Path
    suite: Suite
    records: list[dict[str, Any]]
    ran: int
    resumed: int
    unavailable: tuple[str, ...]
    wall_s: float

    @property
    def failed(self) -> list[dict[str, Any]]:
        return [r for r in self.records if r["status"] != "ok"]


def load_records(out_dir: Path, config: str | None = None) -> list[dict[str, Any]]:
    """The latest record of each run key in ``out_dir/runs.jsonl`` (of one config tag, if given)."""
    path = Path(out_dir) / "runs.jsonl"
    latest: dict[str, dict[str, Any]] = {}
    if path.exists():
        for line in path.read_text(encoding="utf-8").splitlines():
            line = line.strip()
            if not line:
                continue
            try:
                rec = json.loads(line)
            except json.JSONDecodeError:  # a half-written last line of an interrupted run
                continue
            if config is None or rec.get("config") == config:
                latest[rec["key"]] = rec
    return list(latest.values())


SUITE_FILE = "suite.json"
"""The suite a folder's runs were made with, written by :func:`run_suite` (the last one into that folder)."""


def write_suite_file(out_dir: Path, suite: Suite) -> Path:
    """Record in ``out_dir`` the suite its runs are made with (read back by :func:`folder_suite`)."""
    path = Path(out_dir) / SUITE_FILE
    path.write_text(json.dumps({**asdict(suite), "config": suite.config_tag()}, indent=2) + "\n", encoding="utf-8")
    return path


def folder_suite(out_dir: Path) -> Suite | None:
    """The matrix of the runs a folder holds: its ``suite.json``, widened to every run of that file's
    config tag in ``runs.jsonl`` (at its main robot counts the main matrix, at others on its fleet size
    class the fleet sweep); None when the folder has no ``suite.json``.

    Why widen: a folder resumed with other ``--seeds`` or ``--methods`` (or one whose ``runs.jsonl`` was
    merged from several folders) holds runs that the last suite written there does not list, and a report
    of the folder should show them all. Raises ValueError on a ``suite.json`` that is not a suite.
    """
    path = Path(out_dir) / SUITE_FILE
    if not path.exists():
        return None
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
        if not isinstance(data, dict):
            raise TypeError("not a JSON object")
        stored_tag = data.pop("config", None)
        tuples = ("methods", "sizes", "seeds", "robots", "fleet_methods", "fleet_robots", "fleet_seeds")
        for name in tuples:
            if name in data:
                data[name] = tuple(data[name])
        if "method_seeds" in data:
            data["method_seeds"] = {m: {size: tuple(seeds) for size, seeds in by_size.items()}
                                    for m, by_size in data["method_seeds"].items()}
        suite = Suite(**data)
    except (json.JSONDecodeError, TypeError, ValueError) as exc:
        raise ValueError(f"{path} is not a suite file: {exc}") from None
    if stored_tag is not None and stored_tag != suite.config_tag():
        raise ValueError(f"{path}: its config tag {stored_tag} does not match its overrides "
                         f"({suite.config_tag()}); was it edited by hand?")
    runs = [r for r in load_records(out_dir, suite.config_tag())
            if r.get("method") in ALL_METHODS and r.get("size") in (*SIZES, FIXTURE)
            and isinstance(r.get("seed"), int) and r["seed"] >= 0 and isinstance(r.get("robots"), int)
            and r["robots"] >= 1]
    main = [r for r in runs if r["robots"] in suite.robots]
    fleet = [r for r in runs if r["robots"] not in suite.robots and r["size"] == suite.fleet_size]
    size_order = (FIXTURE, *SIZES)
    methods = {*suite.methods, *(r["method"] for r in main)}
    sizes = {*suite.sizes, *(r["size"] for r in main)}
    fleet_methods = {*suite.fleet_methods, *(r["method"] for r in fleet)}
    method_seeds = {m: {size: set(seeds) for size, seeds in by_size.items()} for m, by_size in suite.method_seeds.items()}
    for r in main:  # a run the narrowed matrix leaves out is still one of the folder's
        if r["method"] in method_seeds:
            method_seeds[r["method"]].setdefault(r["size"], set()).add(r["seed"])
    return replace(suite, methods=tuple(m for m in ALL_METHODS if m in methods),
                   method_seeds={m: {size: tuple(sorted(seeds)) for size, seeds in by_size.items()}
                                 for m, by_size in method_seeds.items()},
                   sizes=tuple(s for s in size_order if s in sizes),
                   seeds=tuple(sorted({*suite.seeds, *(r["seed"] for r in main)})),
                   fleet_methods=tuple(m for m in ALL_METHODS if m in fleet_methods),
                   fleet_robots=tuple(sorted({*suite.fleet_robots, *(r["robots"] for r in fleet)})),
                   fleet_seeds=tuple(sorted({*suite.fleet_seeds, *(r["seed"] for r in fleet)})))


def load_detail(out_dir: Path, record: dict[str, Any]) -> dict[str, Any] | None:
    """The events/trails/tasks saved for a run record (None when missing)."""
    name = record.get("detail")
    path = Path(out_dir) / "runs" / str(name)
    if not name or not path.exists():
        return None
    with gzip.open(path, "rt", encoding="utf-8") as fh:
        return json.load(fh)


Reporter = Callable[[str], None]


def run_suite(suite: Suite, out_dir: Path, jobs: int | None = None, progress: bool = True,
              log: Reporter | None = None) -> SuiteResult:
    """Run every run of ``suite`` not already done in ``out_dir``; see the module docstring."""
    out_dir = Path(out_dir)
    runs_dir = out_dir / "runs"
    runs_dir.mkdir(parents=True, exist_ok=True)
    config = suite.config_tag()
    write_suite_file(out_dir, suite)
    available = set(available_methods())
    specs = suite.runs()
    unavailable = tuple(m for m in ALL_METHODS if m in {s.method for s in specs} and m not in available)
    done = {r["key"] for r in load_records(out_dir, config) if r["status"] == "ok"}
    todo = [s for s in specs if s.method in available and s.key not in done]
    resumed = sum(1 for s in specs if s.key in done)
    need = suite.start_poses_needed()
    t0 = time.perf_counter()
    if todo:
        _run_pool(suite, todo, out_dir, runs_dir, need, config, jobs, progress)
    keys = {s.key for s in specs}
    records = [r for r in load_records(out_dir, config) if r["key"] in keys]
    return SuiteResult(out_dir, suite, records, len(todo), resumed, unavailable, time.perf_counter() - t0)


def _run_pool(suite: Suite, todo: list[RunSpec], out_dir: Path, runs_dir: Path, need: dict[str, int],
              config: str, jobs: int | None, show: bool) -> None:
    jobs = max(1, min(jobs or os.cpu_count() or 1, len(todo)))
    ctx = multiprocessing.get_context("spawn")  # no fork of a process holding open3d / torch threads
    progress_queue = ctx.Queue()
    saved = {v: os.environ.get(v) for v in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS")}
    os.environ.update({v: "1" for v in saved})  # spawned workers start with one thread per library
    bar = _Bar(len(todo), show)
    sim_now: dict[str, float] = {}
    try:
        with ProcessPoolExecutor(jobs, mp_context=ctx, initializer=_init_worker,
                                 initargs=(progress_queue, os.getpid())) as pool:
            futures: dict[Future[dict[str, Any]], RunSpec] = {
                pool.submit(execute_run, spec, suite.overrides, suite.max_sim_s, str(runs_dir), need[spec.size],
                            config): spec for spec in todo}
            with (out_dir / "runs.jsonl").open("a", encoding="utf-8") as sink:
                pending = set(futures)
                try:
                    _collect(futures, pending, sink, config, progress_queue, sim_now, bar)
                except KeyboardInterrupt:  # finished runs are saved: the next call resumes after them
                    pool.shutdown(wait=False, cancel_futures=True)
                    raise
    finally:
        bar.close()
        for var, value in saved.items():
            if value is None:
                os.environ.pop(var, None)
            else:
                os.environ[var] = value
        progress_queue.close()


def _collect(futures: dict[Future[dict[str, Any]], RunSpec], pending: set[Future[dict[str, Any]]], sink: Any,
             config: str, progress_queue: Any, sim_now: dict[str, float], bar: _Bar) -> None:
    """Append each finished run's record to ``runs.jsonl`` as it comes; keep the bar's postfix current."""
    sim_done, failed = 0.0, 0
    while pending:
        finished, pending = wait(pending, timeout=0.5, return_when=FIRST_COMPLETED)
        _drain(progress_queue, sim_now)
        for fut in finished:
            spec = futures[fut]
            try:
                record = fut.result()
            except Exception as exc:  # the worker process died (e.g. out of memory)
                record = {"key": spec.key, **asdict(spec), "config": config, "status": "failed",
                          "error": f"{type(exc).__name__}: {exc}", "wall_s": None}
            sink.write(json.dumps(record) + "\n")
            sink.flush()
            sim_now.pop(spec.key, None)
            if record["status"] == "ok":
                sim_done += 60.0 * float(record["metrics"].get("t_c_min") or 0.0)
            else:
                failed += 1
            bar.advance(f"{spec.key} {record['status']}")
        bar.postfix(sim_done, sim_now, failed)


def _drain(q: Any, sim_now: dict[str, float]) -> None:
    while True:
        try:
            key, sim_s = q.get_nowait()
        except (queue.Empty, OSError, ValueError, EOFError):
            return
        sim_now[key] = sim_s


class _Bar:
    """tqdm over runs; the postfix shows simulated time done and of the runs in flight."""

    def __init__(self, total: int, show: bool) -> None:
        self.bar = None
        if show:
            from tqdm import tqdm

            self.bar = tqdm(total=total, unit="run", desc="bench", dynamic_ncols=True)

    def advance(self, text: str) -> None:
        if self.bar is not None:
            self.bar.update(1)
            self.bar.set_description_str(f"bench (last: {text})", refresh=False)

    def postfix(self, sim_done: float, sim_now: dict[str, float], failed: int) -> None:
        if self.bar is None:
            return
        running = ", ".join(f"{k.split('_r')[0]} {v / 60:.1f}" for k, v in sorted(sim_now.items()))
        self.bar.set_postfix_str(f"sim {(sim_done + sum(sim_now.values())) / 60:.0f} min"
                                 + (f", failed {failed}" if failed else "")
                                 + (f" | running: {running} min" if running else ""), refresh=False)
        self.bar.refresh()

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def suite_summary(result: SuiteResult) -> list[str]:
    """A few lines for the terminal: what ran, what failed, where things are."""
    ok = [r for r in result.records if r["status"] == "ok"]
    lines = [f"suite {result.suite.name}: {len(ok)} runs ok, {len(result.failed)} failed, "
             f"{result.ran} run now, {result.resumed} resumed, {result.wall_s / 60:.1f} min wall"]
    if result.unavailable:
        lines.append("not available in this build: " + ", ".join(result.unavailable))
    for rec in result.failed:
        lines.append(f"  failed {rec['key']}: {rec.get('error')}")
    return lines


def iter_ok(records: Iterable[dict[str, Any]]) -> Iterable[dict[str, Any]]:
    return (r for r in records if r.get("status") == "ok")
