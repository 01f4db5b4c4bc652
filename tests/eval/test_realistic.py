"""The table-driven recordings have the statistics they claim (calibration.md A, D, E, H)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from emfall.config import load_config
from emfall.eval.realistic import (
    ACTIVITIES,
    ALL_ACTIVITIES,
    EXTRA_FALLS,
    FALLS,
    RealisticCase,
    make_recording,
    realistic_config,
    score_events,
)
from emfall.geometry import RadarMount, transform_points
from emfall.types import FallEvent


def _world_points(rec, case):
    """Person-ish points (within 1.2 m of the frame's median) in the world frame, per frame."""
    mount = RadarMount(height_m=case.height_m, elevation_tilt_deg=case.tilt_deg)
    out = []
    for f in rec.frames:
        p = f.points
        if p.shape[0] == 0:
            out.append(np.zeros((0, 3)))
            continue
        xyz = transform_points(mount.T_RS, np.stack([p["x"], p["y"], p["z"]], axis=1).astype(float))
        r = np.hypot(xyz[:, 0], xyz[:, 1])
        xyz = xyz[(r > 0.5) & (r < 6.8)]
        if xyz.shape[0]:
            med = np.median(xyz[:, :2], axis=0)
            xyz = xyz[np.hypot(*(xyz[:, :2] - med).T) < 1.2]
        out.append(xyz)
    return out


def test_same_case_same_frames_and_different_seed_differs() -> None:
    case = RealisticCase("fall_fast", seed=3)
    a, b = make_recording(case), make_recording(case)
    assert len(a.frames) == len(b.frames)
    for fa, fb in zip(a.frames, b.frames, strict=True):
        assert fa.points.tobytes() == fb.points.tobytes()
    c = make_recording(RealisticCase("fall_fast", seed=4))
    assert c.frames[10].points.tobytes() != a.frames[10].points.tobytes()


def test_unknown_activity_is_refused() -> None:
    with pytest.raises(ValueError, match="unknown activity"):
        make_recording(RealisticCase("cartwheel"))


@pytest.mark.parametrize("period", [0.055, 0.1])
def test_fall_heights_follow_table_h_and_d(period: float) -> None:
    """Mean point height before vs. 1.5-2.5 s after the impact, pooled over seeds, on a
    tilted radar that sees the floor (AOP-like field of view)."""
    before, after = [], []
    for seed in range(8):
        case = RealisticCase(
            "fall_fast", 1.7, 15.0, period, "pose", "points", seed, elevation_fov_deg=40.0
        )
        rec = make_recording(case)
        t = np.array([f.timestamp_s for f in rec.frames])
        pts = _world_points(rec, case)
        t0 = rec.t_impact_s - 1.7 / 0.608 * 0.5  # well before the descent ends
        for ti, p in zip(t, pts, strict=True):
            if p.shape[0] == 0:
                continue
            if t0 - 1.5 < ti < t0 - 0.8:
                before.append(p[:, 2].mean())
            elif rec.t_impact_s + 1.5 < ti < rec.t_impact_s + 2.5:
                after.append(p[:, 2].mean())
    assert abs(np.median(before) - 1.5) < 0.25  # table D standing 1.66, H 1.46
    assert abs(np.median(after) - 0.22) < 0.12  # table D lying 0.22


def test_3dpt_rates_walking_and_after_a_fall() -> None:
    walk, settle = [], []
    for seed in range(6):
        rec = make_recording(RealisticCase("walk", 1.2, 0.0, 0.055, "3dpt", "points", seed))
        pts = _world_points(rec, rec.case)
        walk.extend(p.shape[0] for p in pts)
        rec = make_recording(RealisticCase("fall_fast", 1.7, 15.0, 0.055, "3dpt", "points", seed))
        pts = _world_points(rec, rec.case)
        for f, p in zip(rec.frames, pts, strict=True):
            if rec.t_impact_s + 0.3 < f.timestamp_s < rec.t_impact_s + 2.3:
                settle.append(p.shape[0])
    walk_a, settle_a = np.array(walk), np.array(settle)
    assert 3.0 < walk_a.mean() < 6.5  # table A 4.3 (plus a little multipath)
    assert 0.10 < (walk_a == 0).mean() < 0.35  # table A 23 % empty
    assert 0.8 < settle_a.mean() < 2.2  # table H 1.16-1.66
    assert 0.35 < (settle_a == 0).mean() < 0.65  # table H 49-50 % empty


def test_3dpt_doppler_never_below_one_bin() -> None:
    rec = make_recording(RealisticCase("sit_chair", seed=2))
    dop = np.concatenate([f.points["doppler"] for f in rec.frames])
    snr = np.concatenate([f.points["snr"] for f in rec.frames])
    assert dop.size > 100
    assert np.all(np.abs(dop) >= 0.06)
    assert np.all(snr >= 5.0)


def test_elevation_is_clipped_at_the_field_of_view() -> None:
    """A radar 2.2 m up with no tilt cannot see a person lying 2-4 m away: every point is
    reported inside +-20 deg elevation, so the lying person reads far above the floor."""
    for seed in range(3):
        rec = make_recording(RealisticCase("fall_fast", 2.2, 0.0, 0.1, "pose", "points", seed))
        for f in rec.frames:
            p = f.points
            if p.shape[0] == 0:
                continue
            el = np.degrees(np.arctan2(p["z"], np.hypot(p["x"], p["y"])))
            assert np.all(np.abs(el) <= 20.0 + 1e-3)


def test_track_only_log_has_one_target_with_heights_and_no_points() -> None:
    rec = make_recording(RealisticCase("fall_slow", 1.7, 8.0, 0.1, "3dpt", "track", 1))
    with_track = [f for f in rec.frames if f.tracks.shape[0]]
    assert all(f.points.shape[0] == 0 for f in rec.frames)
    assert len(with_track) > 0.5 * len(rec.frames)
    assert all(f.tracks.shape[0] == 1 and f.heights.shape[0] == 1 for f in with_track)
    mount = RadarMount(height_m=1.7, elevation_tilt_deg=8.0)
    tops = np.array([f.heights["max_z"][0] for f in with_track])
    t = np.array([f.timestamp_s for f in with_track])
    xyz = np.array(
        [
            transform_points(
                mount.T_RS,
                np.array([[f.tracks["x"][0], f.tracks["y"][0], f.tracks["z"][0]]], dtype=float),
            )[0]
            for f in with_track
        ]
    )
    pre = t < rec.t_impact_s - 3.0
    post = (t > rec.t_impact_s + 1.5) & (t < rec.t_impact_s + 3.0)
    assert tops[pre].mean() > 1.3
    assert tops[post].mean() < 0.6
    assert xyz[pre, 2].mean() > 1.0
    assert xyz[post, 2].mean() < 0.45


def test_config_sets_the_mount_period_and_track_source() -> None:
    base = load_config()
    cfg = realistic_config(base, RealisticCase("walk", 2.2, 15.0, 0.1, "3dpt", "track"))
    assert cfg.radar.mount.height_m == 2.2
    assert cfg.radar.mount.elevation_tilt_deg == 15.0
    assert cfg.radar.frame_period_s == 0.1
    assert cfg.perception.source == "radar"
    assert realistic_config(base, RealisticCase("walk")).perception.source == base.perception.source
    kept = realistic_config(
        base,
        RealisticCase("walk", 2.2, 15.0, 0.1, "3dpt", "track"),
        set_period=False,
        set_source=False,
    )
    assert kept.radar.mount.height_m == 2.2
    assert kept.radar.frame_period_s == base.radar.frame_period_s
    assert kept.perception.source == base.perception.source


def _event(t_conf: float, kind: str = "fall") -> FallEvent:
    return FallEvent(0, t_conf - 2.0, t_conf, np.zeros(3), 1.0, {}, kind)  # type: ignore[arg-type]


def test_scoring_counts_late_and_early_events_as_they_are() -> None:
    fall = RealisticCase("fall_fast")
    assert score_events(fall, 10.0, [_event(12.0)]).caught
    assert math.isclose(score_events(fall, 10.0, [_event(12.0)]).latency_s, 2.0)
    assert not score_events(fall, 10.0, [_event(9.0)]).caught  # before the impact
    assert not score_events(fall, 10.0, [_event(12.0, "long_lie")]).caught
    walk = RealisticCase("walk")
    assert score_events(walk, float("nan"), [_event(5.0)]).false_alarm
    assert not score_events(walk, float("nan"), []).false_alarm


def test_every_activity_draws() -> None:
    for act in ALL_ACTIVITIES:
        rec = make_recording(RealisticCase(act, seed=0, frame_period_s=0.1))
        assert len(rec.frames) > 50
        assert math.isnan(rec.t_impact_s) == (act not in FALLS and act not in EXTRA_FALLS)


def test_lowpower_profile_is_sparse_but_keeps_a_lying_person() -> None:
    walk, lying = [], []
    for seed in range(4):
        rec = make_recording(RealisticCase("fall_fast", 1.7, 15.0, 0.1, "lowpower", seed=seed))
        pts = _world_points(rec, rec.case)
        for f, p in zip(rec.frames, pts, strict=True):
            if f.timestamp_s < rec.t_impact_s - 3.0:
                walk.append(p.shape[0])
            elif f.timestamp_s > rec.t_impact_s + 4.0:
                lying.append(p.shape[0])
    walk_a, lying_a = np.array(walk), np.array(lying)
    assert 1.0 < walk_a.mean() < 5.0  # 1-5 points a frame
    assert 0.7 < lying_a.mean() < 3.0  # still there, unlike 3dpt's fading
    assert (lying_a == 0).mean() < 0.45


def test_walking_fall_has_no_standing_pause_and_stays_out_of_the_default_grid() -> None:
    assert "fall_walking" in EXTRA_FALLS
    assert "fall_walking" not in ACTIVITIES
    assert ALL_ACTIVITIES[: len(ACTIVITIES)] == ACTIVITIES
    for seed in range(3):
        rec = make_recording(RealisticCase("fall_walking", 1.2, 0.0, 0.055, seed=seed))
        assert rec.case.is_fall
        t = np.array([f.timestamp_s for f in rec.frames])
        before = rec.height_m[(t > rec.t_impact_s - 3.5) & (t < rec.t_impact_s - 2.0)]
        # still at walking height (0.8 x standing, standing 1.35-1.70) up to the descent
        assert before.size
        assert before.max() < 0.8 * 1.70 + 0.01
        assert rec.height_m[t > rec.t_impact_s + 1.0].max() < 0.5
