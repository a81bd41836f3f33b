"""Parameters of reconstruction task generation (paper section 4.2).

Defaults follow the paper (N = 2048, tau = 0.2, doubled range of the apex cone) and a
Fetch-like robot: hand camera = RealSense D435i (69 x 42 deg, 0.2-1.5 m, the
reconstructor mode), 7-DOF arm reaching 1.0 m horizontally from the base centre with
the camera between 0.1 and 1.4 m high, base radius 0.3 m.  Why as low as 0.1 m: a Fetch arm
reaches the floor (it picks objects off the ground), so its wrist camera can be held a hand's
width above it, looking level or up; the lowest compartments of cabinets and shelves, the strip
under a bed frame or a sofa and the undersides of low boards are only seen from there (on a
tuning scene 1.6 of the 7.3 O-Comp points the thorough profile missed were visible only from
below 0.3 m, benchmarks/diagnose_ocomp.py).  The simulated body's limit is the same
(sim_agents.params.BodySpec.arm_min_height).
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["ReconstructionParams"]


@dataclass(frozen=True)
class ReconstructionParams:
    """Incompleteness scoring, optic-cone candidates, reachability and greedy coverage.

    Scoring (paper eq. 2 and its normalisation):
        n_samples: N points uniformly sampled from the partial cloud (P) and fed to the
            completer.  "Uniformly" = uniform over the surface, not over the raw points:
            points are drawn with weights 1 / (points in their ``sample_voxel_m`` voxel),
            so parts scanned from close by (dense) do not dominate P.
        tau: an object whose mean normalised incompleteness is below tau is complete.
        completeness_test: "mean_score" (the paper: mean normalised score < tau) or
            "coverage": complete when the share of C farther than the dead band from the
            scan is below tau.  Why the second: normalising by the max makes the mean
            score small whenever a few predicted points lie far off, so objects with half
            their predicted surface unseen still pass; the share of unseen predicted
            surface is an absolute measure.  Objects are ranked by mean score either way.
        observed_tol_m, observed_tol_factor: dead band subtracted from S_c(q) before
            normalisation: max(observed_tol_m, factor * median nearest-neighbour spacing
            of P).  Why: with the literal formula a *fully* observed object still gets
            S_c = sampling noise, and dividing by its max gives a mean of ~0.3 (> tau),
            so no object would ever be complete.  Distances inside the dead band mean
            "observed".  Set both to 0 for the literal paper formula.
        score_reference: what S_c(q) is measured to: "samples" (the paper: the N points P fed to the
            completer) or "scan" (every observed point of the object, with the dead band from the
            scan's own spacing).  Why the second: P's spacing on a large object is a few cm (2048
            points over a few m^2), so the dead band (3x that spacing) grows to 5-10 cm (9.5 cm on a
            bed of a tuning scene) and holes up to twice as wide -- narrow gaps, the inside of a
            compartment, a strip under a board -- score as observed; the scan itself is dense (one
            point per 2 cm map voxel), so against it (with observed_tol_factor 2) the dead band stays
            at 2-3.5 cm, below O-Comp's 5 cm.
        score_norm_floor_m: the normaliser is max(max_q S_c(q), this); keeps a few
            residual millimetres on a complete object from being blown up to score 1.
        max_completion_points: a larger predicted cloud is subsampled (uniformly over
            the surface, deterministic) to this many points; coverage costs
            candidates x points, and GR-Net-like nets return up to 16k points.
        min_point_height_m: predicted points lower than this are dropped: faces resting
            on the floor (table feet, box bottoms) can never be observed and would only
            attract unreachable apexes.
        min_object_points: objects with fewer observed points are not assessed.
        normal_k: neighbours of the PCA normal estimate on C.
        normal_orientation: how C's PCA normals get their sign: "centroid" (away from C's
            centroid) or "scan" (from the scan's camera-facing normals: a predicted point within the
            dead band of the scan takes its nearest scan point's side; an unobserved one points away
            from the observed surface it lies behind or beside; "centroid" where the scan has no
            normals).  Why: away-from-centroid is wrong on thin and concave parts -- a table top's
            underside lies above the centroid of a table and gets an upward normal, the inside of a
            cabinet faces the centroid -- so the optic cone and the front-facing test aim at the
            wrong side.
        seed: base seed of the (deterministic) sampling of P.

    Candidates (optic cone with apex q and axis n):
        cone_half_angle_deg: half-angle of the cone at q; 30 deg keeps candidates within
            +-30 deg of the surface normal, where a depth camera still measures well
            (grazing views give sparse, noisy depth).
        cone_polar_fractions: candidate rings at these fractions of the half-angle (plus
            one candidate on the axis).
        n_cone_azimuths: samples per ring (rotation about n).
        cone_distances_m: distances |v - q| of the candidate rings.  The paper doubles the
            range of the apex cone, so distances may go up to ``apex_range_factor *
            recon_max_range_m``; coverage is computed with the reconstructor range, so a
            far candidate only wins when near ones are unreachable or see less.

    Camera (reconstructor mode): recon_min_range_m, recon_max_range_m (depth along the
    optical axis), hfov_deg, vfov_deg.

    Reachability: arm_reach_m (max horizontal base-centre-to-camera distance),
    arm_min_reach_m (min distance: the camera must be outside the robot body), camera
    height in [arm_min_height, arm_max_height], robot_radius_m, robot_height_m (object
    points below it keep the base away), base_clearance_cap_m (more clearance than this
    is no safer), base_behind_camera (the base must not stand in front of the camera,
    where the robot body would occlude the view), camera_clearance_m (min distance from
    the camera to the predicted surface C: the camera must not be inside the object),
    inside_test_radius_m (a camera most of whose nearest observed points within this
    radius face away from it is inside the object: see ``behind_observed_surface``),
    los_object_margin_m (occupied cells within this margin of the object's own xy
    footprint do not block line of sight: the object itself is occupied in 2D).

    Visibility: zbuffer_px (w, h) coarse depth buffer per candidate for self-occlusion
    (0 disables it), zbuffer_depth_tol_m.

    Selection: max_tasks_per_object, max_objects_per_round (None = all), stop when the
    best coverage is below min_coverage (absolute, sum of normalised scores) or below
    min_coverage_fraction of the object's initial total score; max_apex_tries apexes
    are tried per task (an apex with no reachable candidate excludes its neighbourhood
    of apex_exclusion_radius_m from further apex choice).
    """

    n_samples: int = 2048
    tau: float = 0.2
    completeness_test: str = "mean_score"
    observed_tol_m: float = 0.02
    observed_tol_factor: float = 3.0
    score_reference: str = "samples"
    score_norm_floor_m: float = 0.05
    sample_voxel_m: float = 0.03
    max_completion_points: int = 2048
    min_point_height_m: float = 0.03
    min_object_points: int = 20
    normal_k: int = 16
    normal_orientation: str = "centroid"
    seed: int = 0

    cone_half_angle_deg: float = 30.0
    cone_polar_fractions: tuple[float, ...] = (0.5, 1.0)
    n_cone_azimuths: int = 16
    cone_distances_m: tuple[float, ...] = (0.6, 1.0, 1.4, 2.2)
    apex_range_factor: float = 2.0

    recon_min_range_m: float = 0.2
    recon_max_range_m: float = 1.5
    hfov_deg: float = 69.0
    vfov_deg: float = 42.0

    arm_reach_m: float = 1.0
    arm_min_reach_m: float = 0.35
    arm_min_height: float = 0.1
    arm_max_height: float = 1.4
    robot_radius_m: float = 0.3
    robot_height_m: float = 1.1
    base_clearance_cap_m: float = 0.6
    base_behind_camera: bool = True
    camera_clearance_m: float = 0.1
    inside_test_radius_m: float = 0.3
    los_object_margin_m: float = 0.15

    zbuffer_px: tuple[int, int] = (32, 20)
    zbuffer_depth_tol_m: float = 0.05

    max_tasks_per_object: int = 3
    max_objects_per_round: int | None = None
    min_coverage: float = 2.0
    min_coverage_fraction: float = 0.03
    max_apex_tries: int = 24
    apex_exclusion_radius_m: float = 0.25

    views_per_task: int = 3
    """Hand-camera frames a task asks for (``ReconstructionTask.views``): its viewpoint and neighbours
    rotated about the target's vertical axis by +1, -1, +2, ... times ``view_spread_deg``, each kept only
    when it passes the viewpoint's own tests from the task's base. Why: the agent used to take the
    neighbours unchecked, and near a wall they put the camera inside it (32 empty frames in a small
    mission, an arm driven into a wall on a real robot)."""
    view_spread_deg: float = 12.0
    neighbour_retry_fraction: float = 0.5
    """A neighbour view that fails a test is tried again turned this share of its angle (0: left out)."""
    neighbour_coverage: bool = False
    """Count what the kept neighbour views will see as covered when the object's next views are chosen
    (False: only the viewpoint's own coverage counts, the neighbours' frames are a bonus)."""

    def __post_init__(self) -> None:
        if self.completeness_test not in ("mean_score", "coverage"):
            raise ValueError(f"completeness_test must be 'mean_score' or 'coverage', got {self.completeness_test!r}")
        if self.normal_orientation not in ("centroid", "scan"):
            raise ValueError(f"normal_orientation must be 'centroid' or 'scan', got {self.normal_orientation!r}")
        if self.score_reference not in ("samples", "scan"):
            raise ValueError(f"score_reference must be 'samples' or 'scan', got {self.score_reference!r}")
        positive = {
            "tau": self.tau,
            "sample_voxel_m": self.sample_voxel_m,
            "cone_half_angle_deg": self.cone_half_angle_deg,
            "apex_range_factor": self.apex_range_factor,
            "recon_max_range_m": self.recon_max_range_m,
            "hfov_deg": self.hfov_deg,
            "vfov_deg": self.vfov_deg,
            "arm_reach_m": self.arm_reach_m,
            "robot_height_m": self.robot_height_m,
            "base_clearance_cap_m": self.base_clearance_cap_m,
            "score_norm_floor_m": self.score_norm_floor_m,
        }
        for name, v in positive.items():
            if not v > 0:
                raise ValueError(f"{name} must be > 0, got {v}")
        non_negative = {
            "observed_tol_m": self.observed_tol_m,
            "min_point_height_m": self.min_point_height_m,
            "observed_tol_factor": self.observed_tol_factor,
            "recon_min_range_m": self.recon_min_range_m,
            "arm_min_reach_m": self.arm_min_reach_m,
            "robot_radius_m": self.robot_radius_m,
            "camera_clearance_m": self.camera_clearance_m,
            "inside_test_radius_m": self.inside_test_radius_m,
            "los_object_margin_m": self.los_object_margin_m,
            "zbuffer_depth_tol_m": self.zbuffer_depth_tol_m,
            "min_coverage": self.min_coverage,
            "min_coverage_fraction": self.min_coverage_fraction,
            "apex_exclusion_radius_m": self.apex_exclusion_radius_m,
        }
        for name, v in non_negative.items():
            if not v >= 0:
                raise ValueError(f"{name} must be >= 0, got {v}")
        if self.n_samples < 1 or self.min_object_points < 1 or self.max_completion_points < 1:
            raise ValueError("n_samples, max_completion_points and min_object_points must be >= 1")
        if self.normal_k < 3:
            raise ValueError(f"normal_k must be >= 3 (a plane needs 3 points), got {self.normal_k}")
        if not self.tau < 1:
            raise ValueError(f"tau must be < 1 (scores are normalised to [0, 1]), got {self.tau}")
        if not self.recon_min_range_m < self.recon_max_range_m:
            raise ValueError("recon_min_range_m must be < recon_max_range_m")
        if self.hfov_deg >= 180 or self.vfov_deg >= 180:
            raise ValueError("hfov_deg and vfov_deg must be < 180 (pinhole camera)")
        if self.cone_half_angle_deg >= 90:
            raise ValueError(f"cone_half_angle_deg must be < 90, got {self.cone_half_angle_deg}")
        if not self.cone_distances_m:
            raise ValueError("cone_distances_m must not be empty")
        apex_range = self.apex_range_m
        for d in self.cone_distances_m:
            if not self.recon_min_range_m <= d <= apex_range:
                raise ValueError(
                    f"cone distance {d} must lie in [recon_min_range_m, apex range {apex_range}]"
                )
        for f in self.cone_polar_fractions:
            if not 0 < f <= 1:
                raise ValueError(f"cone_polar_fractions must be in (0, 1], got {f}")
        if self.n_cone_azimuths < 1:
            raise ValueError("n_cone_azimuths must be >= 1")
        if not self.arm_min_reach_m < self.arm_reach_m:
            raise ValueError("arm_min_reach_m must be < arm_reach_m")
        if not 0 <= self.arm_min_height < self.arm_max_height:
            raise ValueError("need 0 <= arm_min_height < arm_max_height")
        if len(self.zbuffer_px) != 2 or min(self.zbuffer_px) < 0:
            raise ValueError("zbuffer_px must be (width, height) >= 0")
        if self.max_tasks_per_object < 0 or self.max_apex_tries < 1:
            raise ValueError("max_tasks_per_object must be >= 0 and max_apex_tries >= 1")
        if self.max_objects_per_round is not None and self.max_objects_per_round < 0:
            raise ValueError("max_objects_per_round must be >= 0 or None")
        if not 1 <= self.views_per_task <= 16:
            raise ValueError(f"views_per_task must be in [1, 16] (a task's views on the wire), got {self.views_per_task}")
        if not 0.0 <= self.neighbour_retry_fraction < 1.0:
            raise ValueError(f"neighbour_retry_fraction must be in [0, 1), got {self.neighbour_retry_fraction}")
        if not 0.0 < self.view_spread_deg < 90.0:
            raise ValueError(f"view_spread_deg must be in (0, 90), got {self.view_spread_deg}")

    @property
    def apex_range_m(self) -> float:
        """Range of the optic cone at q: doubled reconstructor range (paper 4.2)."""
        return self.apex_range_factor * self.recon_max_range_m
