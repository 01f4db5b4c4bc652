from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from emfall.geometry import (
    RadarMount,
    cartesian_to_spherical,
    invert_transform,
    make_transform,
    rot_z,
    spherical_to_cartesian,
    transform_points,
)


def test_untilted_boresight_is_robot_forward_at_mount_height() -> None:
    mount = RadarMount(height_m=1.0, x_m=0.1)
    p = mount.sensor_to_robot([[0.0, 2.0, 0.0]])  # 2 m along boresight
    np.testing.assert_allclose(p, [[2.1, 0.0, 1.0]], atol=1e-12)
    right = mount.sensor_to_robot([[1.0, 0.0, 0.0]])  # sensor +x = right = robot -y
    np.testing.assert_allclose(right, [[0.1, -1.0, 1.0]], atol=1e-12)


def test_positive_elevation_tilt_points_boresight_down() -> None:
    mount = RadarMount(height_m=2.0, elevation_tilt_deg=30.0)
    p = mount.sensor_to_robot([[0.0, 2.0, 0.0]])
    np.testing.assert_allclose(p, [[2 * np.cos(np.pi / 6), 0.0, 2.0 - 1.0]], atol=1e-12)


def test_positive_azimuth_tilt_turns_boresight_left() -> None:
    mount = RadarMount(height_m=0.0, azimuth_tilt_deg=90.0)
    p = mount.sensor_to_robot([[0.0, 1.0, 0.0]])
    np.testing.assert_allclose(p, [[0.0, 1.0, 0.0]], atol=1e-12)


@given(
    st.floats(0.1, 3),
    st.floats(-45, 45),
    st.floats(-30, 30),
    st.lists(st.floats(-5, 5), min_size=3, max_size=3),
)
def test_mount_round_trip(h: float, az: float, el: float, xyz: list[float]) -> None:
    mount = RadarMount(height_m=h, azimuth_tilt_deg=az, elevation_tilt_deg=el)
    back = mount.robot_to_sensor(mount.sensor_to_robot([xyz]))
    np.testing.assert_allclose(back, [xyz], atol=1e-9)


def test_invert_transform() -> None:
    T = make_transform(rot_z(0.7), [1.0, -2.0, 0.5])
    np.testing.assert_allclose(invert_transform(T) @ T, np.eye(4), atol=1e-12)
    pts = np.array([[1.0, 2.0, 3.0], [0.0, 0.0, 0.0]])
    np.testing.assert_allclose(transform_points(invert_transform(T), transform_points(T, pts)), pts)


def test_spherical_matches_ti_formula() -> None:
    x, y, z = spherical_to_cartesian(2.0, np.deg2rad(30), np.deg2rad(10))
    assert x == pytest.approx(2 * np.cos(np.deg2rad(10)) * 0.5)
    assert y == pytest.approx(2 * np.cos(np.deg2rad(10)) * np.cos(np.deg2rad(30)))
    assert z == pytest.approx(2 * np.sin(np.deg2rad(10)))
    r, az, el = cartesian_to_spherical(np.array([[x, y, z]]))
    np.testing.assert_allclose([r[0], az[0], el[0]], [2.0, np.deg2rad(30), np.deg2rad(10)])
