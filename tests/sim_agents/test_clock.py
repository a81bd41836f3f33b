"""Clocks and parameter validation."""

from __future__ import annotations

import math
import time

import pytest

from sim_agents.clock import Clock, ScaledWallClock, VirtualClock
from sim_agents.params import HAND_CAMERA, HEAD_CAMERA, BodySpec, CameraSpec, LidarSpec, SimParams


def test_virtual_clock():
    c = VirtualClock(start=10.0)
    assert isinstance(c, Clock)
    assert c.now() == 10.0
    assert c.advance(2.5) == 12.5
    c.sleep_until(20.0)
    assert c.now() == 20.0
    c.sleep_until(5.0)  # never goes back
    assert c.now() == 20.0
    with pytest.raises(ValueError):
        c.advance(-1.0)
    with pytest.raises(ValueError):
        c.sleep_until(math.inf)


def test_scaled_wall_clock():
    c = ScaledWallClock(time_scale=50.0, start=100.0)
    assert isinstance(c, Clock)
    t0 = c.now()
    assert 100.0 <= t0 < 101.0
    w0 = time.monotonic()
    c.sleep_until(t0 + 5.0)  # 5 sim s = 0.1 wall s
    wall = time.monotonic() - w0
    assert c.now() >= t0 + 5.0
    assert 0.09 <= wall < 0.5
    w0 = time.monotonic()
    c.sleep_until(0.0)  # in the past: immediate
    assert time.monotonic() - w0 < 0.01
    for bad in (0.0, -1.0, math.inf, math.nan):
        with pytest.raises(ValueError, match="time_scale"):
            ScaledWallClock(time_scale=bad)


def test_camera_defaults_and_intrinsics():
    fx, fy, cx, cy = HEAD_CAMERA.intrinsics()
    assert (HEAD_CAMERA.width, HEAD_CAMERA.height) == (320, 240)
    assert fx == pytest.approx(160 / math.tan(math.radians(29)))
    assert fy == pytest.approx(120 / math.tan(math.radians(22.5)))
    assert (cx, cy) == (159.5, 119.5)
    assert HAND_CAMERA.hfov_deg == 69.0 and HAND_CAMERA.max_range_m == 1.5
    assert HAND_CAMERA.effective_vfov_deg == pytest.approx(42.0)
    sq = CameraSpec(vfov_deg=None)
    assert sq.intrinsics()[1] == sq.intrinsics()[0]


@pytest.mark.parametrize(
    "kwargs",
    [
        {"width": 0},
        {"height": 2.5},
        {"hfov_deg": 180},
        {"vfov_deg": -1},
        {"min_range_m": 6.0},
        {"max_range_m": math.inf},
        {"depth_unit_m": 0},
        {"name": ""},
    ],
)
def test_bad_camera_params(kwargs):
    with pytest.raises(ValueError):
        CameraSpec(**kwargs)


@pytest.mark.parametrize(
    "cls,kwargs",
    [
        (LidarSpec, {"num_beams": 0}),
        (LidarSpec, {"fov_deg": 400}),
        (LidarSpec, {"min_range": 20.0}),
        (LidarSpec, {"noise_std": -0.1}),
        (BodySpec, {"radius": 0}),
        (BodySpec, {"explorer_speed": -1}),
        (BodySpec, {"angular_speed": math.nan}),
        (BodySpec, {"head_tilt_range_deg": (20.0, -10.0)}),
        (BodySpec, {"arm_min_height": 2.0}),
        (BodySpec, {"mode_switch_s": -1}),
    ],
)
def test_bad_params(cls, kwargs):
    with pytest.raises(ValueError):
        cls(**kwargs)


def test_sim_params_roundtrip():
    p = SimParams()
    d = p.to_dict()
    assert d["body"]["head_tilt_range_deg"] == [-35.0, 15.0]
    assert SimParams.from_dict(d) == p
    q = SimParams.from_dict({"hand_camera": {"width": 160, "height": 120}, "body": {"radius": 0.25}})
    assert q.hand_camera.width == 160 and q.hand_camera.hfov_deg == 69.0 and q.body.radius == 0.25
    assert q.head_camera == HEAD_CAMERA
    with pytest.raises(ValueError, match="unknown"):
        SimParams.from_dict({"camera": {}})
    with pytest.raises(ValueError, match="unknown"):
        SimParams.from_dict({"body": {"wheels": 4}})
    with pytest.raises(ValueError):
        SimParams.from_dict({"lidar": {"num_beams": -3}})
