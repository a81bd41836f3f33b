"""Simulation parameters for a Fetch-like scanning robot.

Every parameter block is a frozen dataclass that validates itself in ``__post_init__`` so that a bad
configuration (e.g. loaded from TOML) fails loudly at load time rather than producing silent nonsense
deep inside a rendering or motion loop.

Defaults follow the Fetch mobile manipulator used in "Asynchronous Collaborative Autoscanning with Mode
Switching" (TOG 2022): a Primesense Carmine 1.09 head camera for the fast *explorer* mode, a RealSense
D435i hand camera for the slow, close-range, narrow-FOV *reconstructor* mode, and a 2D laser scanner.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any

__all__ = [
    "CameraSpec",
    "LidarSpec",
    "BodySpec",
    "NoiseSpec",
    "SimParams",
    "HEAD_CAMERA",
    "HAND_CAMERA",
]


def _finite(name: str, value: float) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise ValueError(f"{name} must be a finite number, got {value!r}")
    return float(value)


def _positive(name: str, value: float) -> float:
    v = _finite(name, value)
    if v <= 0.0:
        raise ValueError(f"{name} must be > 0, got {value!r}")
    return v


def _non_negative(name: str, value: float) -> float:
    v = _finite(name, value)
    if v < 0.0:
        raise ValueError(f"{name} must be >= 0, got {value!r}")
    return v


def _positive_int(name: str, value: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value <= 0:
        raise ValueError(f"{name} must be a positive int, got {value!r}")
    return value


@dataclass(frozen=True)
class CameraSpec:
    """A pinhole depth camera.

    The field of view is given horizontally; ``vfov_deg`` is optional. When it is ``None`` the pixels are
    square (``fy == fx``) and the vertical FOV follows from the aspect ratio; when it is set, ``fy`` is
    derived from it (non-square pixels), which lets a 4:3 render reproduce a sensor's quoted FOV pair.

    Pixel convention (OpenCV): pixel ``(u, v)`` has its centre at integer coordinates, ``u`` to the right,
    ``v`` downward; the principal point is the image centre ``((W-1)/2, (H-1)/2)``, so the FOV spans the
    outer pixel *edges* (``u = -0.5`` .. ``W-0.5``).
    """

    name: str = "head"
    width: int = 320
    height: int = 240
    hfov_deg: float = 58.0
    min_range_m: float = 0.35
    max_range_m: float = 5.0
    depth_unit_m: float = 0.001
    vfov_deg: float | None = 45.0

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise ValueError(f"CameraSpec.name must be a non-empty string, got {self.name!r}")
        _positive_int("CameraSpec.width", self.width)
        _positive_int("CameraSpec.height", self.height)
        h = _finite("CameraSpec.hfov_deg", self.hfov_deg)
        if not 0.0 < h < 180.0:
            raise ValueError(f"CameraSpec.hfov_deg must be in (0, 180), got {self.hfov_deg!r}")
        if self.vfov_deg is not None:
            v = _finite("CameraSpec.vfov_deg", self.vfov_deg)
            if not 0.0 < v < 180.0:
                raise ValueError(f"CameraSpec.vfov_deg must be in (0, 180) or None, got {self.vfov_deg!r}")
        lo = _non_negative("CameraSpec.min_range_m", self.min_range_m)
        hi = _positive("CameraSpec.max_range_m", self.max_range_m)
        if lo >= hi:
            raise ValueError(f"CameraSpec.min_range_m ({lo}) must be < max_range_m ({hi})")
        _positive("CameraSpec.depth_unit_m", self.depth_unit_m)

    def intrinsics(self) -> tuple[float, float, float, float]:
        """Pinhole ``(fx, fy, cx, cy)`` in pixels (see the class docstring for the pixel convention)."""
        fx = (self.width / 2.0) / math.tan(math.radians(self.hfov_deg) / 2.0)
        if self.vfov_deg is None:
            fy = fx
        else:
            fy = (self.height / 2.0) / math.tan(math.radians(self.vfov_deg) / 2.0)
        return fx, fy, (self.width - 1) / 2.0, (self.height - 1) / 2.0

    def intrinsic_matrix(self) -> list[list[float]]:
        """3x3 upper-triangular ``K`` as nested lists (cheap to turn into any array type)."""
        fx, fy, cx, cy = self.intrinsics()
        return [[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]]

    @property
    def effective_vfov_deg(self) -> float:
        """Vertical FOV actually rendered (useful when ``vfov_deg`` is None)."""
        _, fy, _, _ = self.intrinsics()
        return math.degrees(2.0 * math.atan((self.height / 2.0) / fy))

    def scaled(self, width: int, height: int) -> CameraSpec:
        """Same optics at another resolution (e.g. 160x120 for speed)."""
        return dataclasses.replace(self, width=width, height=height)


#: Primesense Carmine 1.09 head camera (58 x 45 deg, 0.35-5.0 m), rendered at 320x240.
HEAD_CAMERA = CameraSpec()

#: RealSense D435i hand camera, narrowed to 69 x 42 deg (the paper's "narrow" reconstructor view),
#: close range 0.2-1.5 m, rendered at 320x240.
HAND_CAMERA = CameraSpec(
    name="hand", width=320, height=240, hfov_deg=69.0, min_range_m=0.2, max_range_m=1.5, vfov_deg=42.0
)


@dataclass(frozen=True)
class LidarSpec:
    """A planar 2D laser scanner (SICK/RPLIDAR-like) mounted ``height`` metres above the floor.

    Beams are evenly spaced over ``fov_deg`` centred on the robot heading; for a full 360 deg scan the
    last beam does not duplicate the first.
    """

    num_beams: int = 360
    fov_deg: float = 360.0
    min_range: float = 0.05
    max_range: float = 10.0
    height: float = 0.3
    noise_std: float = 0.01

    def __post_init__(self) -> None:
        _positive_int("LidarSpec.num_beams", self.num_beams)
        f = _finite("LidarSpec.fov_deg", self.fov_deg)
        if not 0.0 < f <= 360.0:
            raise ValueError(f"LidarSpec.fov_deg must be in (0, 360], got {self.fov_deg!r}")
        lo = _non_negative("LidarSpec.min_range", self.min_range)
        hi = _positive("LidarSpec.max_range", self.max_range)
        if lo >= hi:
            raise ValueError(f"LidarSpec.min_range ({lo}) must be < max_range ({hi})")
        _non_negative("LidarSpec.height", self.height)
        _non_negative("LidarSpec.noise_std", self.noise_std)


@dataclass(frozen=True)
class BodySpec:
    """Fetch-like body and kinematic limits. Speeds in m/s, angular speed in rad/s, times in seconds.

    The explorer drives fast with the arm tucked; the reconstructor drives slowly with the arm deployed
    (as in the paper). ``mode_switch_s`` is the time to (un)tuck the arm when switching modes.
    ``arm_min_height`` / ``arm_max_height``: the hand camera's height range; 0.1 m at the bottom because a
    Fetch arm reaches the floor (the center's ``ReconstructionParams`` has the same limits, see there why).
    """

    radius: float = 0.3
    height: float = 1.1
    explorer_speed: float = 0.6
    reconstructor_speed: float = 0.2
    angular_speed: float = 1.0
    head_camera_height: float = 1.05
    head_tilt_range_deg: tuple[float, float] = (-35.0, 15.0)
    arm_reach_m: float = 1.0
    arm_min_height: float = 0.1
    arm_max_height: float = 1.4
    mode_switch_s: float = 5.0
    heading_tolerance_deg: float = 5.0
    robot_contacts: bool = False
    """Bodies are solid to each other (runs that hold every body in one process: lockstep). Off, they
    pass through each other: in session 8's quick suite two of Ours' four robots overlapped 12-28 % of a
    mission's time, Dong's 29-54 %."""
    robot_wait_s: float = 3.0
    """With ``robot_contacts``: how long a body holds behind another before it stops and reports blocked;
    the robot that comes first in the roster waits twice as long, so that of two robots that meet head on
    the other one gives way (its task fails and the center routes it around, BENCHMARKS.md)."""

    def __post_init__(self) -> None:
        _positive("BodySpec.radius", self.radius)
        _positive("BodySpec.height", self.height)
        _positive("BodySpec.explorer_speed", self.explorer_speed)
        _positive("BodySpec.reconstructor_speed", self.reconstructor_speed)
        _positive("BodySpec.angular_speed", self.angular_speed)
        _positive("BodySpec.robot_wait_s", self.robot_wait_s)
        _positive("BodySpec.head_camera_height", self.head_camera_height)
        tr = self.head_tilt_range_deg
        if not isinstance(tr, tuple) or len(tr) != 2:
            raise ValueError(f"BodySpec.head_tilt_range_deg must be a (min, max) tuple, got {tr!r}")
        lo = _finite("BodySpec.head_tilt_range_deg[0]", tr[0])
        hi = _finite("BodySpec.head_tilt_range_deg[1]", tr[1])
        if not -90.0 <= lo <= hi <= 90.0:
            raise ValueError(f"BodySpec.head_tilt_range_deg must satisfy -90 <= min <= max <= 90, got {tr!r}")
        _positive("BodySpec.arm_reach_m", self.arm_reach_m)
        amin = _non_negative("BodySpec.arm_min_height", self.arm_min_height)
        amax = _positive("BodySpec.arm_max_height", self.arm_max_height)
        if amin > amax:
            raise ValueError(f"BodySpec.arm_min_height ({amin}) must be <= arm_max_height ({amax})")
        _non_negative("BodySpec.mode_switch_s", self.mode_switch_s)
        t = _non_negative("BodySpec.heading_tolerance_deg", self.heading_tolerance_deg)
        if t >= 90.0:
            raise ValueError(f"BodySpec.heading_tolerance_deg must be < 90, got {t}")

    @property
    def head_tilt_range_rad(self) -> tuple[float, float]:
        return math.radians(self.head_tilt_range_deg[0]), math.radians(self.head_tilt_range_deg[1])

    def speed_for_mode(self, mode: str) -> float:
        """Default linear speed of a mode ("explorer" fast, "reconstructor" slow)."""
        if mode == "explorer":
            return self.explorer_speed
        if mode == "reconstructor":
            return self.reconstructor_speed
        raise ValueError(f"unknown mode {mode!r}; expected 'explorer' or 'reconstructor'")


@dataclass(frozen=True)
class NoiseSpec:
    """Depth-noise model after Handa et al. 2014 (ICL-NUIM); see :mod:`sim_agents.noise`.

    ``disparity_std_px`` and ``disparity_step_px`` are in (sub)pixels of a virtual structured-light
    sensor; the virtual baseline*focal product is chosen so that the resulting depth noise is
    ``depth_std_at_1m`` at 1 m, growing with z**2. ``lateral_std_px`` is the std of the per-pixel
    bilinear lookup shift (0 disables it); ``disparity_step_px == 0`` disables quantisation.
    """

    enabled: bool = True
    disparity_std_px: float = 1.0 / 6.0
    disparity_step_px: float = 1.0 / 8.0
    depth_std_at_1m: float = 0.0015
    lateral_std_px: float = 0.5

    def __post_init__(self) -> None:
        if not isinstance(self.enabled, bool):
            raise ValueError(f"NoiseSpec.enabled must be a bool, got {self.enabled!r}")
        _non_negative("NoiseSpec.disparity_std_px", self.disparity_std_px)
        _non_negative("NoiseSpec.disparity_step_px", self.disparity_step_px)
        _positive("NoiseSpec.depth_std_at_1m", self.depth_std_at_1m)
        _non_negative("NoiseSpec.lateral_std_px", self.lateral_std_px)

    @property
    def baseline_focal(self) -> float:
        """Virtual baseline*focal (px*m): disparity_px = baseline_focal / z_m.

        From sigma_z = z**2 * sigma_d / (b*f): b*f = sigma_d / sigma_z(1 m). With the defaults this is
        ~111 px*m. If ``disparity_std_px`` is 0 the quantisation step sets the scale instead (so that one
        step corresponds to ``depth_std_at_1m`` * sqrt(12) at 1 m, i.e. the same std from rounding alone).
        """
        if self.disparity_std_px > 0.0:
            return self.disparity_std_px / self.depth_std_at_1m
        if self.disparity_step_px > 0.0:
            return self.disparity_step_px / (self.depth_std_at_1m * math.sqrt(12.0))
        return 1.0 / self.depth_std_at_1m


_SECTIONS: dict[str, type] = {
    "head_camera": CameraSpec,
    "hand_camera": CameraSpec,
    "lidar": LidarSpec,
    "body": BodySpec,
    "noise": NoiseSpec,
}


def _section_from_dict(cls: type, name: str, data: Any, default: Any) -> Any:
    if not isinstance(data, dict):
        raise ValueError(f"SimParams.{name} must be a table/dict, got {type(data).__name__}")
    known = {f.name for f in dataclasses.fields(cls)}
    unknown = set(data) - known
    if unknown:
        raise ValueError(f"SimParams.{name}: unknown keys {sorted(unknown)}; known: {sorted(known)}")
    values = dict(data)
    if "head_tilt_range_deg" in values and isinstance(values["head_tilt_range_deg"], list):
        values["head_tilt_range_deg"] = tuple(values["head_tilt_range_deg"])
    return dataclasses.replace(default, **values)


@dataclass(frozen=True)
class SimParams:
    """All simulated-robot parameters, loadable from a nested dict (e.g. parsed TOML).

    Sections missing from the dict keep their defaults; keys missing inside a section keep that
    section's defaults (so ``{"hand_camera": {"width": 160, "height": 120}}`` is a valid config).
    """

    head_camera: CameraSpec = field(default_factory=lambda: HEAD_CAMERA)
    hand_camera: CameraSpec = field(default_factory=lambda: HAND_CAMERA)
    lidar: LidarSpec = field(default_factory=LidarSpec)
    body: BodySpec = field(default_factory=BodySpec)
    noise: NoiseSpec = field(default_factory=NoiseSpec)

    def __post_init__(self) -> None:
        for name, cls in _SECTIONS.items():
            if not isinstance(getattr(self, name), cls):
                raise ValueError(f"SimParams.{name} must be a {cls.__name__}")

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> SimParams:
        if not isinstance(data, dict):
            raise ValueError(f"SimParams.from_dict expects a dict, got {type(data).__name__}")
        unknown = set(data) - set(_SECTIONS)
        if unknown:
            raise ValueError(f"SimParams: unknown sections {sorted(unknown)}; known: {sorted(_SECTIONS)}")
        defaults = cls()
        kwargs = {
            name: _section_from_dict(sec_cls, name, data[name], getattr(defaults, name))
            for name, sec_cls in _SECTIONS.items()
            if name in data
        }
        return dataclasses.replace(defaults, **kwargs)

    def to_dict(self) -> dict[str, Any]:
        """Plain nested dict (tuples become lists). ``vfov_deg`` may be ``None``; TOML has no null, so a
        TOML writer should drop such keys -- but note that a dropped ``vfov_deg`` reloads as the default."""
        out: dict[str, Any] = {}
        for name in _SECTIONS:
            sec = dataclasses.asdict(getattr(self, name))
            out[name] = {k: (list(v) if isinstance(v, tuple) else v) for k, v in sec.items()}
        return out
