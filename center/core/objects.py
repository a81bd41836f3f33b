"""Objects reconstructed well: the TSDF, the instance map, completeness and reconstruction tasks.

One component of the mission core (no transport): every depth frame — head and hand — is fused into the
TSDF and the Voxblox++-style object map with other robots' bodies masked out; each planning round
re-assesses the objects whose scans grew (completion + incompleteness scores, paper section 4.2) and
proposes reconstruction tasks for the incomplete ones; finished tasks feed the viewpoint history.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from protocol import DepthFrame, Task

from ..generation.reconstruction import (
    ObjectObservation,
    ViewSearch,
    coverage_floor,
    generate_reconstruction_tasks,
    score_object,
    view_coverage,
)
from ..generation.reconstruction_params import ReconstructionParams
from ..generation.viewpoint_history import ViewpointHistory
from ..mapping.body_mask import body_mask
from ..mapping.instances import ObjectMap
from ..mapping.segmentation import GeometricSegmenter, GroundTruthSegmenter, Segmenter
from ..mapping.tsdf import TSDFMap, TSDFParams
from ..params_mapping import params_from_mapping
from .params import MissionParams

log = logging.getLogger(__name__)


def reconstruction_params(mission: MissionParams, overrides: dict[str, Any] | None) -> ReconstructionParams:
    data = {"robot_radius_m": mission.robot_radius_m, **(overrides or {})}
    return params_from_mapping(ReconstructionParams, data, "reconstruction")


def make_segmenter(name: str) -> Segmenter:
    if name == "ground_truth":
        return GroundTruthSegmenter()
    if name == "geometric":
        return GeometricSegmenter()
    raise ValueError(f"unknown segmenter {name!r} (ground_truth or geometric)")


def make_completer(name: str) -> Any:
    from .. import completion

    if name == "learned":
        return completion.LearnedCompleter()
    if name == "geometric":
        return completion.GeometricCompleter()
    if name == "union":
        return completion.UnionCompleter([completion.LearnedCompleter(), completion.GeometricCompleter()])
    raise ValueError(f"unknown completer {name!r} (learned, geometric or union)")


@dataclass
class ObjectState:
    """What the center knows of one object between rounds."""

    instance: int
    category: str = "unknown"
    points: int = 0
    assessed_points: int = 0
    mean_score: float | None = None
    completeness: float | None = None
    complete: bool = False
    reason: str = ""
    view_search: ViewSearch | None = None
    """The viewpoint search of its last assessment that looked for views (why it got no more tasks)."""
    tasks: list[str] = field(default_factory=list)
    pending: set[str] = field(default_factory=set)
    dirty: bool = True
    checked_points: int = 0
    """Its points when a completeness check last looked at it while views were pending (``_check_pending``)."""
    pending_key: tuple[frozenset[str], int] | None = None
    """The pending tasks and the outstanding cap of its last assessment (one for spare robots is not repeated
    while they stay the same)."""


@dataclass
class PendingView:
    """What the component keeps of one reconstruction view of this mission's until it is finished or withdrawn."""

    instance: int
    viewpoint: tuple[float, ...]
    before: float | None
    """The object's completeness (or points, ``recon_history_gain="surface"``) when the view was made: its gain."""
    frames: np.ndarray
    """(k, 5) hand-camera frames (``Task.views``)."""
    for_complete: bool = False
    """Made while its object stood judged complete (a fill view)."""
    seen_through: bool = False
    """A check found it would see too little now (``_check_pending``)."""


@dataclass(frozen=True)
class ReconPlan:
    """A reconstruction task ready to append: base pose, camera viewpoint, target."""

    instance: int
    x: float
    y: float
    theta: float
    viewpoint: tuple[float, float, float, float, float]
    target: tuple[float, float, float]
    coverage: float
    views: tuple[tuple[float, float, float, float, float], ...]
    """The hand-camera frames, ``viewpoint`` first (``ReconstructionTask.views``): ``Task.views``."""

    @classmethod
    def of(cls, task: Any) -> ReconPlan:
        """The plan of one generated ``ReconstructionTask``."""
        return cls(int(task.instance), float(task.base_x), float(task.base_y), float(task.base_theta),
                   tuple(float(v) for v in task.viewpoint), tuple(float(v) for v in task.target),
                   float(task.coverage), tuple(tuple(float(x) for x in v) for v in task.views))

    @property
    def wire_views(self) -> list[tuple[float, float, float, float, float]]:
        """``Task.views``, as the wire model takes them."""
        return list(self.views)


def tsdf_params(params: MissionParams) -> TSDFParams:
    """The TSDF's settings from the mission's: its memory bound in blocks (0: unbounded)."""
    base = TSDFParams()
    block_bytes = base.block_resolution ** 3 * 8  # float32 tsdf + float32 weight per voxel
    blocks = int(params.tsdf_resident_mb * 1024 * 1024 // block_bytes)
    if params.tsdf_resident_mb and blocks < 1000:
        raise ValueError(f"tsdf_resident_mb {params.tsdf_resident_mb} is below 4 MB (1000 blocks)")
    return replace(base, resident_blocks=blocks)


class ObjectReconstruction:
    def __init__(self, params: MissionParams, overrides: dict[str, Any] | None = None) -> None:
        self.params = params
        self.recon_params = reconstruction_params(params, overrides)
        self.tsdf = TSDFMap(tsdf_params(params), page_dir=params.tsdf_page_dir or None)
        self.map = ObjectMap()
        self.segmenter = make_segmenter(params.segmenter)
        self._completer: Any = None
        self.history = ViewpointHistory(min_gain=params.recon_min_gain, give_up_after=params.recon_give_up_after)
        self.states: dict[int, ObjectState] = {}
        self._views: dict[str, PendingView] = {}
        self._awaiting: list[tuple[int, tuple[float, ...], float | None]] = []
        self._released: list[tuple[ReconPlan, int]] = []  # viewpoints of lost robots' tasks, offers left
        self._fill: dict[int, tuple[int, list[ReconPlan]]] = {}  # fill views per object: (its points then, plans)
        self.frames = 0
        self.assessments = 0

    @property
    def completer(self) -> Any:
        if self._completer is None:
            self._completer = make_completer(self.params.completer)
        return self._completer

    # ---------------------------------------------------------------- frames
    def integrate(self, frame: DepthFrame, exclude: np.ndarray) -> None:
        """Fuse one depth frame into the TSDF and the object map, other robots masked out."""
        mask = None
        if len(exclude):
            k = frame.intrinsics
            depth = frame.depth.astype(np.float64) * frame.depth_unit
            mask = body_mask(depth, (k.fx, k.fy, k.cx, k.cy), np.asarray(frame.camera_pose), exclude,
                             height=self.params.robot_height_m)
            if not mask.any():
                mask = None
        stride = self.params.tsdf_head_stride if frame.sensor == "head" else 1
        self.tsdf.integrate_frame(frame, mask, stride=stride)
        self.map.integrate_frame(frame, self.segmenter, mask)
        self.frames += 1

    def refresh(self) -> None:
        """Bring the per-object states up to date with the instance map (once per planning round)."""
        for obj in self.map.objects():
            state = self.states.get(obj.instance_id)
            if state is None:
                state = self.states[obj.instance_id] = ObjectState(obj.instance_id)
            state.category = obj.category
            if obj.n_points != state.points:
                state.points = obj.n_points
                if self._grew(state.points, state.assessed_points):
                    state.dirty = True

    def _grew(self, points: int, since: int) -> bool:
        """An object's scan of ``points`` grew by ``recon_reassess_growth`` since it had ``since``."""
        return points - since > self.params.recon_reassess_growth * max(since, 1)

    # ---------------------------------------------------------------- planning
    def plan(self, planning: Any, occupancy: Any, assess_pending: bool = False, spare: int = 0,
             every_object: bool = False, final_check: bool = False) -> list[ReconPlan]:
        """Re-assess the objects whose scans grew; reconstruction tasks for the incomplete ones.

        At most ``recon_objects_per_round`` objects are assessed (those whose scans grew most), to keep a
        task-flow round short; ``every_object``: all of them, for the rounds that decide a mission's end
        (an object whose scan grew since its last assessment is not known to be complete) and the
        synchronous rounds every robot waits for anyway (NoFlow's ten rounds a mission assessed 30 of
        its objects' growths and ended with a third of them incomplete and never looked at again).

        ``assess_pending``: objects with tasks still pending may be re-assessed too (their views count as
        taken). ``spare``: robots that would wait with nothing to do (no exploration task is left for them):
        an object may then have up to ``spare`` more views outstanding, and one whose views are all still
        pending is assessed again for them (its pending views counted as taken). Without it an object's
        next views wait until its last ones are done: at a mission's end one or two robots scanned the last
        objects in rounds of three views while the others stood idle. ``final_check``: the round that decides
        the mission's end, where objects from ``recon_min_points_final`` points are assessed too."""
        self.refresh()
        if not self.params.reconstruction:
            return []
        released = self._offer_released()
        cap = self.recon_params.max_tasks_per_object
        outstanding = cap + spare if spare > 0 else cap
        pending_ok = assess_pending or spare > 0
        min_points = self.params.recon_min_points
        if final_check:
            min_points = min(min_points, self.params.recon_min_points_final)

        def wanted(s: ObjectState) -> bool:
            if s.pending and not (pending_ok and len(s.pending) < outstanding):
                return False
            if not s.dirty and not (spare > 0 and s.pending and s.pending_key != (frozenset(s.pending), outstanding)):
                return False
            return (s.points >= min_points and self._budget_left(s) > 0
                    and not self.history.no_more_tasks(s.instance))

        if self.params.recon_check_pending and self.params.recon_withdraw_complete:  # nothing to weigh them for
            self._check_pending(min_points)
        candidates = [s for s in self.states.values() if wanted(s)]
        candidates.sort(key=lambda s: (-(s.points - s.assessed_points), s.instance))
        chosen = candidates if every_object else candidates[: self.params.recon_objects_per_round]
        if not chosen:
            return released
        assessed = {s.instance for s in chosen}  # a fresh assessment supersedes an object's offered plans
        released = [p for p in released if p.instance not in assessed]
        self._released = [(p, n) for p, n in self._released if p.instance not in assessed]
        observations = []
        for s in chosen:
            pts = self.map.points(s.instance)
            normals = self.map.normals(s.instance)
            taken = [self._views[t].viewpoint for t in sorted(s.pending) if t in self._views]
            observations.append(ObjectObservation(s.instance, s.category, pts, normals,
                                                  np.array(taken, dtype=np.float64).reshape(-1, 5)))
        params = self.recon_params if outstanding == cap else replace(self.recon_params, max_tasks_per_object=outstanding)
        result = generate_reconstruction_tasks(observations, self.completer, planning, params,
                                               self.history, occupancy)
        self.assessments += len(chosen)
        for s in chosen:
            s.pending_key = (frozenset(s.pending), outstanding)
        for a in result.objects:
            s = self.states[a.instance]
            s.assessed_points = s.points
            s.dirty = False
            s.mean_score = None if a.mean_score is None else float(a.mean_score)
            s.completeness = None if a.completeness is None else float(a.completeness)
            s.complete = bool(a.complete)
            s.reason = str(a.reason)
            if a.view_search is not None or a.complete:
                s.view_search = a.view_search  # an object not searched this round keeps its last search
            self._settle_history(s)
        plans = []
        granted: dict[int, int] = {}
        for t in result.tasks:
            instance = int(t.instance)
            granted[instance] = granted.get(instance, 0) + 1
            if granted[instance] > self._budget_left(self.states[instance]):
                continue
            plans.append(ReconPlan.of(t))
        return released + plans

    def _check_pending(self, min_points: int) -> None:
        """Weigh the pending views of the objects whose scans grew by ``recon_reassess_growth`` since they were
        last assessed or checked (``recon_check_pending``), those that grew most first, ``recon_objects_per_round``
        at most: the object is scored against its scan now, and each pending view (fill views aside) that would
        see less of the predicted surface not yet observed than the viewpoint search asks of a new view
        (``view_coverage`` below ``coverage_floor``) is marked seen through; the mission withdraws it
        (``recon_withdraw_complete``, :meth:`moot`). Nothing else of the object's state changes -- its
        completeness verdict included: a view that still sees a missing part stays, whatever the mean score
        says (the first version of this check withdrew every view of an object it judged complete and lost the
        reconstruction tasks' whole gain on the two-room test scene)."""
        def looked(s: ObjectState) -> int:
            return max(s.assessed_points, s.checked_points)

        checks = [s for s in self.states.values() if s.pending and s.points >= min_points
                  and self._grew(s.points, looked(s))]
        checks.sort(key=lambda s: (-(s.points - looked(s)), s.instance))
        for s in checks[: self.params.recon_objects_per_round]:
            s.checked_points = s.points
            views = [self._views[t] for t in sorted(s.pending) if t in self._views]
            views = [v for v in views if not v.for_complete and not v.seen_through]
            if not views:
                continue
            obs = ObjectObservation(s.instance, s.category, self.map.points(s.instance), self.map.normals(s.instance))
            scores = score_object(obs, self.completer, self.recon_params)
            self.assessments += 1
            if isinstance(scores, str):  # too few points or the completion failed: nothing to weigh
                continue
            cover = view_coverage(obs, scores, [v.frames for v in views], self.recon_params)
            floor = coverage_floor(scores, self.recon_params)
            for view, c in zip(views, cover, strict=True):
                view.seen_through = bool(c < floor)

    def fill_plans(self, planning: Any, occupancy: Any, objects: int, near: np.ndarray | None = None,
                   nearest: int = 0) -> list[ReconPlan]:
        """Views for robots that would otherwise wait until the mission's end: the ``objects`` least complete
        objects with no view pending and assessed since their last view, judged complete or not (the
        completeness test left out; the viewpoint history -- which that assessment fed --, task budget and
        coverage thresholds kept), and besides them the ``nearest`` such objects to each point of ``near``
        (the waiting robots, (N, 2); by the centroid of the object's points), whose views a robot can reach
        within a fill view's time when the least complete ones lie across the scene.

        Why: near a mission's end one robot is still driving to the last frontiers while the others have
        nothing to do (three quarters of the waiting time came after a robot's last task). An object that
        passed the completeness test is still short of its whole surface (O-Comp 78-80 %), and a view of it
        costs a waiting robot nothing. The mission decides who gets one and whether it ends in time
        (``MissionCore._fill_idle``). An object's plans are kept until its scan grows by
        ``recon_reassess_growth`` or it gets a task."""
        self.refresh()
        if not self.params.reconstruction:
            return []
        scored = [s for s in self.states.values()
                  if not s.pending and not s.dirty and s.mean_score is not None
                  and s.points >= self.params.recon_min_points
                  and self._budget_left(s) > 0 and not self.history.no_more_tasks(s.instance)]
        scored.sort(key=lambda s: (-(s.mean_score or 0.0), s.instance))
        chosen = scored[:objects]
        if nearest > 0 and near is not None and len(near) and len(scored) > objects:
            rest = scored[objects:]
            centres = np.array([self.map.points(s.instance)[:, :2].mean(axis=0) for s in rest])
            gaps = np.linalg.norm(centres[None, :, :] - np.asarray(near, dtype=float)[:, None, :2], axis=2)
            picked = np.unique(np.argsort(gaps, axis=1, kind="stable")[:, :nearest])
            chosen += [rest[i] for i in picked]
        growth = self.params.recon_reassess_growth
        stale = [s for s in chosen if s.instance not in self._fill
                 or s.points > (1.0 + growth) * max(self._fill[s.instance][0], 1)]
        if stale:
            observations = [ObjectObservation(s.instance, s.category, self.map.points(s.instance),
                                              self.map.normals(s.instance), np.zeros((0, 5)))
                            for s in stale]
            params = replace(self.recon_params, tau=1e-9, max_objects_per_round=None)
            result = generate_reconstruction_tasks(observations, self.completer, planning, params,
                                                   self.history, occupancy)
            for s in stale:
                self._fill[s.instance] = (s.points, [])
            for t in result.tasks:
                self._fill[int(t.instance)][1].append(ReconPlan.of(t))
        return [plan for s in chosen for plan in self._fill[s.instance][1]]

    def _budget_left(self, state: ObjectState) -> int:
        budget = self.params.recon_task_budget
        return 1 << 30 if budget == 0 else budget - len(state.tasks)

    def _offer_released(self) -> list[ReconPlan]:
        """Released viewpoints go into the next rounds again (``recon_reoffer_rounds`` at most, then the
        object's own re-assessment takes over), unless their object got complete meanwhile."""
        keep, offer = [], []
        for plan, left in self._released:
            state = self.states.get(plan.instance)
            if left <= 0 or (state is not None and state.complete):
                continue
            offer.append(plan)
            keep.append((plan, left - 1))
        self._released = keep
        return offer

    def plans_unassigned(self, plans: list[ReconPlan]) -> None:
        """Plans of this round that no robot got (the assignment's travel-energy cut, or no robot of the
        mode reaches them): offered again in the next rounds, as the paper's exploration tasks come back
        with every round, instead of waiting for the object's scan to grow. A plan already being re-offered
        keeps the offers it has left."""
        offered = {(p.instance, p.viewpoint) for p, _ in self._released}
        for plan in plans:
            if (plan.instance, plan.viewpoint) not in offered:
                self._released.append((plan, self._offers()))

    def task_released(self, task: Task) -> None:
        """A task of a lost robot: withdrawn from it, its viewpoint offered to the others."""
        info = self._views.get(task.id)
        self.task_withdrawn(task.id)
        if info is None or task.views is None:  # not one of this mission's reconstruction tasks
            return
        plan = ReconPlan(info.instance, task.x, task.y, task.theta, tuple(task.viewpoint), tuple(task.target), 0.0,
                         tuple(tuple(v) for v in task.views))
        self._released.append((plan, self._offers()))

    def _offers(self) -> int:
        rounds = self.params.recon_reoffer_rounds
        return 1 << 30 if rounds == 0 else rounds

    def _settle_history(self, state: ObjectState) -> None:
        """Scans of this object since its last assessment: did they raise its completeness?"""
        keep = []
        surface = self.params.recon_history_gain == "surface"
        for instance, viewpoint, before in self._awaiting:
            if instance == state.instance and before is not None and surface:
                # the share of new surface (voxels of the object) since the task was made
                self.history.record(instance, viewpoint, 0.0, (state.points - before) / max(before, 1.0))
            elif instance == state.instance and before is not None and state.completeness is not None:
                self.history.record(instance, viewpoint, before, state.completeness)
            else:
                keep.append((instance, viewpoint, before))
        self._awaiting = keep

    def task_created(self, task: Task) -> None:
        assert task.target_instance is not None and task.viewpoint is not None
        state = self.states.setdefault(task.target_instance, ObjectState(task.target_instance))
        self._released = [(p, n) for p, n in self._released
                          if not (p.instance == task.target_instance and p.viewpoint == tuple(task.viewpoint))]
        state.tasks.append(task.id)
        state.pending.add(task.id)
        self._fill.pop(task.target_instance, None)
        before = float(state.points) if self.params.recon_history_gain == "surface" else state.completeness
        frames = np.asarray(task.views if task.views else [task.viewpoint], dtype=np.float64).reshape(-1, 5)
        self._views[task.id] = PendingView(task.target_instance, task.viewpoint, before, frames,
                                           for_complete=state.complete)

    def task_finished(self, task: Task, ok: bool) -> None:
        info = self._views.pop(task.id, None)
        if info is None:
            return
        instance, viewpoint, before = info.instance, info.viewpoint, info.before
        state = self.states.get(instance)
        if state is not None:
            state.pending.discard(task.id)
            state.dirty = True
        if ok:
            self._awaiting.append((instance, viewpoint, before))

    def bookkeeping(self) -> dict[str, Any]:
        """What a restarted center cannot rebuild from the scans: the viewpoint history (which viewpoints
        were tried and what they gained) and the finished tasks whose gain is not settled yet."""
        return {"history": self.history.to_dict(),
                "awaiting": [[inst, list(vp), before] for inst, vp, before in self._awaiting]}

    def restore(self, data: dict[str, Any]) -> None:
        """Inverse of :meth:`bookkeeping` (after the stored scans were replayed into the maps)."""
        if "history" in data:
            self.history = ViewpointHistory.from_dict(data["history"])
        self._awaiting = [(int(inst), tuple(float(v) for v in vp), None if before is None else float(before))
                          for inst, vp, before in data.get("awaiting", [])]

    def completed_since(self, task_id: str) -> bool:
        """Whether an assessment after this reconstruction view was made judged its object complete: the view
        no longer decides anything (``recon_withdraw_complete``). A view made for an object already judged
        complete (a fill view) is not; neither is a task that is no reconstruction view of this mission's."""
        view = self._views.get(task_id)
        state = self.states.get(view.instance) if view is not None else None
        return state is not None and state.complete and not view.for_complete

    def moot(self, task_id: str) -> str | None:
        """Why this reconstruction view no longer needs taking, or None: "object complete"
        (:meth:`completed_since`) or "view seen through" (a check found it would see too little now,
        ``recon_check_pending``)."""
        if self.completed_since(task_id):
            return "object complete"
        view = self._views.get(task_id)
        return "view seen through" if view is not None and view.seen_through else None

    def task_withdrawn(self, task_id: str) -> None:
        view = self._views.pop(task_id, None)
        if view is not None and view.instance in self.states:
            self.states[view.instance].pending.discard(task_id)

    # ---------------------------------------------------------------- views and outputs
    def views(self) -> list[dict[str, Any]]:
        self.refresh()
        out = []
        for s in sorted(self.states.values(), key=lambda s: s.instance):
            if s.points == 0:
                continue
            out.append({"instance": s.instance, "category": s.category, "points": s.points,
                        "completeness": s.completeness, "mean_score": s.mean_score, "complete": s.complete,
                        "status": self._status(s), "tasks": list(s.tasks),
                        "viewpoint_candidates": s.view_search.candidates if s.view_search else 0,
                        "viewpoint_rejections": dict(s.view_search.rejected) if s.view_search else {}})
        return out

    def _status(self, state: ObjectState) -> str:
        if not state.complete and not state.pending and self._budget_left(state) <= 0:
            return "task budget spent"
        if not state.complete and self.history.no_more_tasks(state.instance):
            return "given up (no gain from the last tasks)"
        search = state.view_search
        main = search.main_reason() if search is not None and state.reason == "incomplete" and not state.pending else None
        if main is None:
            return state.reason or "not assessed"
        if main[0] == "low_coverage":
            return "incomplete, no reachable view would see enough of what is missing"
        return (f"incomplete, no reachable viewpoint ({main[1]:.0%} of {search.candidates} candidates: "
                f"{main[0].replace('_', ' ')})")

    def clouds(self) -> dict[int, np.ndarray]:
        return {i: self.map.points(i) for i in self.map.instance_ids()}

    def save(self, out_dir: Path) -> dict[str, Path]:
        """``scene.ply`` (the TSDF mesh) and ``objects/<instance>-<category>.ply`` (point clouds)."""
        self.refresh()
        out_dir.mkdir(parents=True, exist_ok=True)
        written = {"scene": out_dir / "scene.ply"}
        if self.tsdf.frames:
            self.tsdf.save_mesh(written["scene"])
        objects_dir = out_dir / "objects"
        objects_dir.mkdir(exist_ok=True)
        for s in self.states.values():
            if s.points == 0 or s.instance not in self.map.instance_ids():
                continue
            safe = "".join(c if c.isalnum() else "_" for c in s.category)
            path = objects_dir / f"{s.instance}-{safe}.ply"
            self.map.save_ply(s.instance, path)
            written[f"object_{s.instance}"] = path
        return written
