from __future__ import annotations

import numpy as np
from perception_fixtures import frame_from_world, person_points

from emfall.config import load_config_dict
from emfall.pipeline import Pipeline
from emfall.types import Track

DT = 0.055


def _human_tracks(tracks: tuple[Track, ...]) -> list[Track]:
    return [t for t in tracks if t.is_human and t.status in ("confirmed", "coasting")]


def _walker(pipe: Pipeline, rng: np.random.Generator, k0: int, seconds: float, start, vel):
    """Feed a walking person; returns the last frame index and result."""
    mount_T = pipe.perception.mount.T_RS
    res = None
    k = k0
    for _ in range(int(seconds / DT)):
        t = k * DT
        c = np.asarray(start) + np.asarray(vel) * (t - k0 * DT)
        if rng.random() < 0.23:
            pts = np.zeros((0, 3))
        else:
            pts = person_points(c, rng, n=int(rng.integers(3, 8)))
        v = np.tile([vel[0], vel[1], 0.0], (pts.shape[0], 1)) + rng.normal(
            0, 0.2, (pts.shape[0], 3)
        )
        res = pipe.step(frame_from_world(k, t, pts, v, mount_T))
        k += 1
    return k, res


def test_fallen_motionless_person_kept_60_s_and_reacquired() -> None:
    cfg = load_config_dict({"radar": {"mount": {"height_m": 1.5, "elevation_tilt_deg": 10.0}}})
    pipe = Pipeline.from_config(cfg)
    rng = np.random.default_rng(4)
    mount_T = pipe.perception.mount.T_RS
    k, res = _walker(pipe, rng, 0, 6.0, (1.5, 0.5), (0.5, 0.0))
    assert res is not None
    humans = _human_tracks(res.tracks)
    assert len(humans) == 1
    tid = humans[0].track_id
    fall_xy = np.array([1.5 + 0.5 * 6.0, 0.5])
    # the fall: 1 s in which the cloud drops from 1.7 m to 0.3 m and widens on the floor
    for j in range(int(1.0 / DT)):
        t = k * DT
        top = 1.7 - 1.4 * j * DT
        pts = person_points(fall_xy + np.array([0.3 * j * DT, 0.0]), rng, n=4, top_m=max(top, 0.35))
        v = np.tile([0.3, 0.0, -1.5], (4, 1))
        res = pipe.step(frame_from_world(k, t, pts, v, mount_T))
        k += 1
    # 60 s motionless: no points at all
    for j in range(int(60.0 / DT)):
        res = pipe.step(frame_from_world(k, k * DT, np.zeros((0, 3)), np.zeros((0, 3)), mount_T))
        k += 1
        kept = [t for t in res.tracks if t.track_id == tid]
        assert kept
        assert kept[0].is_human
        assert kept[0].status == ("coasting" if j * DT > 0.4 else kept[0].status)
    lying = kept[0]
    assert np.hypot(*(lying.state[:2] - fall_xy - [0.3, 0])) < 0.6  # no drift
    assert abs(lying.state[3]) < 1e-3
    assert abs(lying.state[4]) < 1e-3
    assert lying.time_since_update_s > 59.0
    assert lying.stacked_points.shape[0] == 0
    assert np.isfinite(lying.height_m)
    # points come back 0.8 m away (limbs moving): same id, no new human track
    for _ in range(10):
        pts = np.array([[fall_xy[0] + 0.3, fall_xy[1] + 0.8, 0.3]])
        res = pipe.step(frame_from_world(k, k * DT, pts, np.array([[0.2, 0.0, 0.0]]), mount_T))
        k += 1
    humans = _human_tracks(res.tracks)
    assert [t.track_id for t in humans] == [tid]
    assert humans[0].status == "confirmed"


def test_crossing_pair_keeps_ids() -> None:
    pipe = Pipeline.from_config(load_config_dict({}))
    rng = np.random.default_rng(2)
    mount_T = pipe.perception.mount.T_RS
    ids_a, ids_b = [], []
    for k in range(int(8.0 / DT)):
        t = k * DT
        # boresight is world +x; a walks right to left, b left to right, 0.3 m apart in range
        a = np.array([3.0, -2.0 + 0.5 * t])
        b = np.array([3.3, 2.0 - 0.5 * t])
        pts = np.vstack([person_points(a, rng, 6), person_points(b, rng, 6)])
        vel = np.vstack([np.tile([0, 0.5, 0], (6, 1)), np.tile([0, -0.5, 0], (6, 1))])
        res = pipe.step(frame_from_world(k, t, pts, vel, mount_T))
        if t > 1.5 and np.hypot(*(a - b)) > 1.0:
            for tr in _human_tracks(res.tracks):
                if np.hypot(*(tr.state[:2] - a)) < 0.4:
                    ids_a.append(tr.track_id)
                elif np.hypot(*(tr.state[:2] - b)) < 0.4:
                    ids_b.append(tr.track_id)
    assert len(set(ids_a)) == 1
    assert len(set(ids_b)) == 1
    assert ids_a[0] != ids_b[0]
    assert len(ids_a) > 60
    assert len(ids_b) > 60


def test_low_small_target_never_human() -> None:
    pipe = Pipeline.from_config(load_config_dict({}))
    rng = np.random.default_rng(5)
    mount_T = pipe.perception.mount.T_RS
    for k in range(int(20.0 / DT)):
        t = k * DT
        c = np.array([2.5 + 0.3 * np.sin(t), 1.0 + 0.3 * np.cos(t)])
        pts = np.column_stack([c + rng.normal(0, 0.08, (3, 2)), rng.uniform(0.05, 0.4, 3)])
        res = pipe.step(frame_from_world(k, t, pts, np.tile([0.3, 0.3, 0], (3, 1)), mount_T))
        assert not any(tr.is_human for tr in res.tracks)


def test_track_fields_are_filled() -> None:
    pipe = Pipeline.from_config(load_config_dict({}))
    rng = np.random.default_rng(1)
    _, res = _walker(pipe, rng, 0, 3.0, (2.0, 0.0), (0.0, 0.3))
    assert res is not None
    (tr,) = _human_tracks(res.tracks)
    assert tr.source == "points"
    assert tr.timestamp_s == res.tracks[0].timestamp_s
    assert 1.2 < tr.height_m < 1.8
    assert tr.stacked_points.shape[0] >= tr.points.shape[0]
    assert tr.covariance.shape == (6, 6)
    assert tr.age_s > 2.0
    assert not tr.state.flags.writeable
    assert not tr.stacked_points.flags.writeable
    assert 0.0 <= tr.confidence <= 1.0


def test_pet_passing_a_fallen_person_does_not_take_the_track() -> None:
    pipe = Pipeline.from_config(load_config_dict({}))
    rng = np.random.default_rng(8)
    mount_T = pipe.perception.mount.T_RS
    k, res = _walker(pipe, rng, 0, 5.0, (1.5, -0.5), (0.0, 0.3))
    assert res is not None
    (person,) = _human_tracks(res.tracks)
    lying_xy = person.state[:2].copy()
    # the person drops and lies still: 10 s without points
    for _ in range(int(10.0 / DT)):
        res = pipe.step(frame_from_world(k, k * DT, np.zeros((0, 3)), np.zeros((0, 3)), mount_T))
        k += 1
    # a cat walks past 0.6 m away and on, 3 m in 6 s
    for j in range(int(6.0 / DT)):
        c = lying_xy + np.array([-1.5 + 0.5 * j * DT, 0.6])
        pts = np.column_stack([c + rng.normal(0, 0.08, (3, 2)), rng.uniform(0.05, 0.35, 3)])
        res = pipe.step(frame_from_world(k, k * DT, pts, np.tile([0.5, 0, 0], (3, 1)), mount_T))
        k += 1
        assert all(not t.is_human or t.track_id == person.track_id for t in res.tracks)
    kept = [t for t in res.tracks if t.track_id == person.track_id]
    assert kept
    assert kept[0].is_human
    assert np.hypot(*(kept[0].state[:2] - lying_xy)) <= 1.0  # anchored where the person lies


def test_human_is_reported_only_once_the_verdict_has_held_human_report_s() -> None:
    first: dict[float, float] = {}
    for report_s in (0.0, 0.5):
        pipe = Pipeline.from_config(load_config_dict({"perception": {"human_report_s": report_s}}))
        rng = np.random.default_rng(1)
        mount_T = pipe.perception.mount.T_RS
        for k in range(int(4.0 / DT)):
            t = k * DT
            c = np.array([2.0, 0.3 * t])
            pts = person_points(c, rng, n=int(rng.integers(3, 8)))
            v = np.tile([0.0, 0.3, 0.0], (pts.shape[0], 1))
            res = pipe.step(frame_from_world(k, t, pts, v, mount_T))
            if _human_tracks(res.tracks):
                first.setdefault(report_s, t)
    assert set(first) == {0.0, 0.5}  # reported in the end (latched at the latest)
    # the verdict cannot start before the first frame: held 0.5 s means t >= 0.5 s
    assert first[0.5] >= 0.5 > first[0.0]
