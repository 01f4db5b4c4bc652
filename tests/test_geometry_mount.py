from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from emfall.geometry import R_RS_AXES, RadarMount, points_to_robot, tracks_to_robot
from emfall.types import POINT_DTYPE, TRACK_DTYPE, readonly


def ti_visualizer_matrix(az_deg: float, el_deg: float) -> np.ndarray:
    """TI's people-tracking visualizer rotation (sensor → TI world: x right, y fwd, z up)."""
    a, e = np.deg2rad(az_deg), np.deg2rad(el_deg)
    ca, sa, ce, se = np.cos(a), np.sin(a), np.cos(e), np.sin(e)
    return np.array([[ca, ce * sa, se * sa], [-sa, ce * ca, se * ca], [0.0, -se, ce]])


def _points(xyz: list[list[float]]) -> np.ndarray:
    p = np.zeros(len(xyz), dtype=POINT_DTYPE)
    arr = np.asarray(xyz, dtype=np.float32).reshape(-1, 3)
    p["x"], p["y"], p["z"] = arr[:, 0], arr[:, 1], arr[:, 2]
    p["doppler"] = np.arange(len(xyz), dtype=np.float32) - 1.0
    p["snr"] = 12.5
    p["noise"] = np.nan
    p["track_id"] = np.arange(len(xyz)) - 1
    return p


def test_ti_positive_azimuth_tilt_turns_boresight_right() -> None:
    mount = RadarMount.from_ti_sensor_position(0.0, 90.0, 0.0)
    p = mount.sensor_to_robot([[0.0, 1.0, 0.0]])
    np.testing.assert_allclose(p, [[0.0, -1.0, 0.0]], atol=1e-12)  # robot -y = right


@given(st.floats(-80, 80), st.floats(-60, 89), st.floats(0, 3))
def test_from_ti_sensor_position_matches_ti_visualizer(az: float, el: float, h: float) -> None:
    mount = RadarMount.from_ti_sensor_position(h, az, el)
    expected = R_RS_AXES @ ti_visualizer_matrix(az, el)  # TI world axes → REP-103
    np.testing.assert_allclose(mount.R_RS, expected, atol=1e-12)
    assert mount.height_m == h


def test_points_to_robot_hand_worked() -> None:
    # 2 m high, 30° down: a point 2 m along boresight lands 1 m lower, √3 m ahead.
    mount = RadarMount(height_m=2.0, elevation_tilt_deg=30.0)
    pts = readonly(_points([[0.0, 2.0, 0.0], [1.0, 0.0, 0.0]]))
    out = points_to_robot(pts, mount)
    assert out.dtype == POINT_DTYPE
    np.testing.assert_allclose(out["x"], [np.sqrt(3.0), 0.0], atol=1e-6)
    np.testing.assert_allclose(out["y"], [0.0, -1.0], atol=1e-6)
    np.testing.assert_allclose(out["z"], [1.0, 2.0], atol=1e-6)
    for name in ("doppler", "snr", "track_id"):
        np.testing.assert_array_equal(out[name], pts[name])
    assert np.isnan(out["noise"]).all()
    # input untouched
    np.testing.assert_array_equal(pts["x"], np.float32([0.0, 1.0]))


def test_points_to_robot_empty_and_bad_dtype() -> None:
    mount = RadarMount()
    assert points_to_robot(np.zeros(0, dtype=POINT_DTYPE), mount).shape == (0,)
    with pytest.raises(TypeError, match="points must have dtype"):
        points_to_robot(np.zeros(3), mount)


def test_points_agree_with_sensor_to_robot() -> None:
    rng = np.random.default_rng(0)
    xyz = rng.uniform(-5, 5, size=(50, 3)).astype(np.float32)
    mount = RadarMount(height_m=1.1, azimuth_tilt_deg=20.0, elevation_tilt_deg=10.0, x_m=0.05)
    out = points_to_robot(_points(xyz.tolist()), mount)
    expected = mount.sensor_to_robot(xyz.astype(np.float64))
    np.testing.assert_allclose(np.stack([out["x"], out["y"], out["z"]], -1), expected, atol=1e-5)


def test_tracks_to_robot_rotates_velocity_without_translating() -> None:
    mount = RadarMount(height_m=2.0, elevation_tilt_deg=90.0)  # looking straight down
    tracks = np.zeros(1, dtype=TRACK_DTYPE)
    tracks["tid"] = 7
    tracks["y"] = 1.5  # 1.5 m along boresight = 1.5 m below the antenna
    tracks["vy"] = -1.0  # moving toward the antenna = upward
    tracks["ax"] = 2.0  # sensor right = robot right
    tracks["confidence"] = 0.9
    out = tracks_to_robot(readonly(tracks), mount)
    assert out.dtype == TRACK_DTYPE
    np.testing.assert_allclose([out["x"][0], out["y"][0], out["z"][0]], [0, 0, 0.5], atol=1e-6)
    np.testing.assert_allclose([out["vx"][0], out["vy"][0], out["vz"][0]], [0, 0, 1], atol=1e-6)
    np.testing.assert_allclose([out["ax"][0], out["ay"][0], out["az"][0]], [0, -2, 0], atol=1e-6)
    assert out["tid"][0] == 7
    assert out["confidence"][0] == pytest.approx(0.9)
    assert tracks["z"][0] == 0.0


def test_tracks_to_robot_empty() -> None:
    assert tracks_to_robot(np.zeros(0, dtype=TRACK_DTYPE), RadarMount()).shape == (0,)
