"""Parameters of exploration task generation (paper section 4.1)."""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["ExplorationParams"]


@dataclass(frozen=True)
class ExplorationParams:
    """Frontier extraction, viewpoint candidates, validity score and greedy covering.

    Attributes:
        frontier_min_length_m: frontier segments whose bounding-box diagonal is shorter
            are dropped (speckles of unobserved cells inside known space).
        frontier_min_unknown_m2: unknown pockets smaller than this (8-connected, not
            reaching the map's edge) make no frontier: the specks of unknown inside a bed or a
            sofa's mapped footprint (see ``frontier_mask``). 0 (default) keeps every pocket:
            with 0.1 m2, small and medium seeds 0-4 ended exploration sooner but lost 3-4
            O-Comp points, since the views of those specks are also close views of the furniture
            (BENCHMARKS.md, session 11).
        frontier_spacing_m: farthest-point sampling stops when every frontier cell is
            closer than this to a sampled point; sampled points are >= this apart.
        max_frontier_points: hard cap on sampled frontier points per round.
        min_view_dist_m, max_view_dist_m: viewpoint-to-frontier distance range (explorer
            head camera).
        fov_deg: horizontal field of view used to decide which frontier points a
            selected viewpoint covers ("vision angle in the explorer mode").
        max_tasks: number of viewpoints selected per round.
        w_r, w_f: weights of travel distance to the nearest robot and of clearance.
        d_f_cap_m: clearance saturates at this value (beyond it, more room is no safer).
        robot_radius_m, coarse_resolution_m: used only when no PlanningGrid is passed.
        unknown_los_grace_m: unknown cells within this distance of a frontier point do
            not block line of sight (the frontier borders unknown space by definition).
        los_angular_res_deg: angular resolution of the visibility sweep around frontiers.
        strict_suppression: True = the paper's literal rule: after a selection, remove
            every candidate that sees *any* covered frontier point.  False (default) =
            remove only candidates left without any *uncovered* visible frontier point;
            later selections then count only uncovered points.  Both cover each
            frontier point at most once; the literal rule often ends a round after one
            task when frontier points are close together (a single room edge), leaving
            the other robots idle, whereas the paper's Fig. 6(b) shows all frontiers
            covered -- hence the default.
        w_gain: metres of travel one unit of expected gain is worth (default 2; 0 = the
            paper's score, which ignores gain). A view's gain is the sum, over the uncovered frontier points
            it would cover at its best heading, of ``(gain_range_m - d) / gain_range_m``
            (``d`` the view's distance to the point, clipped at 0): how deep past each
            frontier point the camera can see. Without it the nearest view wins, which
            sits at ``max_view_dist_m`` from a single frontier point, sees 1.5 m past it,
            and the robot creeps in 1 m steps along a corridor of unknown.
        gain_range_m: depth range used by the gain (the explorer head camera's range).
    """

    frontier_min_length_m: float = 0.3
    frontier_min_unknown_m2: float = 0.0
    frontier_spacing_m: float = 0.8
    max_frontier_points: int = 200
    min_view_dist_m: float = 0.5
    max_view_dist_m: float = 3.5
    fov_deg: float = 58.0
    max_tasks: int = 8
    w_r: float = 1.0
    w_f: float = 1.0
    d_f_cap_m: float = 1.0
    robot_radius_m: float = 0.3
    coarse_resolution_m: float = 0.1
    unknown_los_grace_m: float = 0.3
    los_angular_res_deg: float = 1.0
    strict_suppression: bool = False
    w_gain: float = 2.0
    gain_range_m: float = 5.0

    def __post_init__(self) -> None:
        positive = {
            "frontier_spacing_m": self.frontier_spacing_m,
            "max_view_dist_m": self.max_view_dist_m,
            "fov_deg": self.fov_deg,
            "d_f_cap_m": self.d_f_cap_m,
            "coarse_resolution_m": self.coarse_resolution_m,
            "los_angular_res_deg": self.los_angular_res_deg,
            "gain_range_m": self.gain_range_m,
        }
        for name, v in positive.items():
            if not v > 0:
                raise ValueError(f"{name} must be > 0, got {v}")
        non_negative = {
            "frontier_min_length_m": self.frontier_min_length_m,
            "frontier_min_unknown_m2": self.frontier_min_unknown_m2,
            "min_view_dist_m": self.min_view_dist_m,
            "w_r": self.w_r,
            "w_f": self.w_f,
            "w_gain": self.w_gain,
            "robot_radius_m": self.robot_radius_m,
            "unknown_los_grace_m": self.unknown_los_grace_m,
        }
        for name, v in non_negative.items():
            if not v >= 0:
                raise ValueError(f"{name} must be >= 0, got {v}")
        if not self.min_view_dist_m < self.max_view_dist_m:
            raise ValueError(
                f"min_view_dist_m ({self.min_view_dist_m}) must be < max_view_dist_m ({self.max_view_dist_m})"
            )
        if self.fov_deg > 360:
            raise ValueError(f"fov_deg must be <= 360, got {self.fov_deg}")
        if self.max_tasks < 0 or self.max_frontier_points < 1:
            raise ValueError("max_tasks must be >= 0 and max_frontier_points >= 1")
