"""Geometric visibility models of the camera and the 2-D LiDAR (issue 11 §5b)."""

from __future__ import annotations

from types import SimpleNamespace

from emfall.eval.availability import (
    availability_markdown,
    availability_table,
    camera_sees_fall,
    lidar_sees_legs,
)

POSE = (0.0, 0.0, 0.0)  # at the origin, looking along +x


def test_camera_needs_light_view_range_and_a_clear_sight_line() -> None:
    kw = {"sensor_xyyaw": POSE, "sensor_h": 1.0, "occluder": None}
    assert camera_sees_fall(dark=False, event_xy=(2.5, 0.0), **kw)
    assert not camera_sees_fall(dark=True, event_xy=(2.5, 0.0), **kw)
    assert not camera_sees_fall(dark=False, event_xy=(0.0, 2.5), **kw)  # 90° off axis
    assert not camera_sees_fall(dark=False, event_xy=(7.0, 0.0), **kw)  # past 6 m
    blocked = {**kw, "occluder": "sofa_back"}
    assert not camera_sees_fall(dark=False, event_xy=(2.5, 0.0), **blocked)
    # a camera high above a low occluder near the person still sees the lying body
    high = {**blocked, "sensor_h": 6.0}
    assert camera_sees_fall(dark=False, event_xy=(1.5, 0.0), **high)


def test_lidar_ignores_light_and_is_blocked_by_any_occluder() -> None:
    assert lidar_sees_legs(sensor_xyyaw=POSE, event_xy=(3.0, 1.0), occluder=None)
    assert not lidar_sees_legs(sensor_xyyaw=POSE, event_xy=(3.0, 1.0), occluder="curtain")
    assert not lidar_sees_legs(sensor_xyyaw=POSE, event_xy=(-3.0, 0.0), occluder=None)  # behind


def test_table_counts_per_family_and_labels_the_models() -> None:
    def info(seq: str, scene: str, dark: bool, occ: str | None) -> SimpleNamespace:
        meta = {"radar_xy_yaw": list(POSE), "event_xy": [2.5, 0.0], "dark": dark,
                "occluder": occ, "setup": {"height_m": 1.0}}  # fmt: skip
        return SimpleNamespace(seq_id=seq, scene=scene, is_fall=True, meta=meta)

    infos = [info("a", "S1", False, None), info("b", "S2", True, None),
             info("c", "S3", False, "sofa_back"), info("d", "S3", False, "sofa_back")]  # fmt: skip
    rows = availability_table(infos, {"a": [True], "c": [True, False], "d": [False]})
    by = {r.family: r for r in rows}
    assert (by["S1"].camera, by["S1"].lidar, by["S1"].radar_detected) == (1, 1, 1)
    assert (by["S2"].camera, by["S2"].lidar, by["S2"].radar_tested) == (0, 1, 0)
    assert (by["S3"].falls, by["S3"].camera, by["S3"].lidar) == (2, 0, 0)
    assert (by["S3"].radar_detected, by["S3"].radar_tested) == (1, 3)
    md = availability_markdown(rows, {"S1": "lit living room"})
    assert "geometric visibility models, not detectors" in md
    assert "| S3 |  | 2 | 0% | 0% | 33% (1/3) |" in md
