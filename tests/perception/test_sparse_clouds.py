"""Perception on real-density clouds: about one point a frame, many frames empty."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from perception_fixtures import frame_from_world

from emfall.config import EmfallConfig, MountConfig, load_config_dict
from emfall.eval.sparse import SPARSE_LEVELS, thin_frame
from emfall.geometry import RadarMount
from emfall.perception.nonhuman import HumanVoter, visible_band
from emfall.pipeline import Pipeline
from emfall.types import Track


def _humans(tracks: tuple[Track, ...]) -> list[Track]:
    return [t for t in tracks if t.is_human and t.status in ("confirmed", "coasting")]


def _cfg(height_m: float = 1.7, tilt_deg: float = 8.0, period_s: float = 0.055) -> EmfallConfig:
    return load_config_dict(
        {
            "radar": {
                "frame_period_s": period_s,
                "mount": {"height_m": height_m, "elevation_tilt_deg": tilt_deg},
            }
        }
    )


def _sparse_walk(
    pipe: Pipeline,
    rng: np.random.Generator,
    k0: int,
    seconds: float,
    start: tuple[float, float],
    vel: tuple[float, float],
    period_s: float,
    empty_share: float = 0.3,
    z_range: tuple[float, float] = (0.3, 1.75),
) -> tuple[int, list[tuple[float, tuple[Track, ...]]]]:
    """One or two points of a walking body per frame, ``empty_share`` of frames empty."""
    T = pipe.perception.mount.T_RS
    out = []
    k = k0
    for j in range(int(seconds / period_s)):
        t = k * period_s
        c = np.asarray(start) + np.asarray(vel) * (j * period_s)
        n = 0 if rng.random() < empty_share else int(rng.integers(1, 3))
        xy = c + rng.normal(0.0, 0.12, (n, 2))
        pts = np.column_stack([xy, rng.uniform(*z_range, n)])
        v = np.tile([vel[0], vel[1], 0.0], (n, 1)) + rng.normal(0, 0.2, (n, 3))
        res = pipe.step(frame_from_world(k, t, pts, v, T))
        out.append((t, res.tracks))
        k += 1
    return k, out


@pytest.mark.parametrize("period_s", [0.055, 0.1])
def test_sparse_walker_becomes_a_confirmed_human_track_within_3_s(period_s: float) -> None:
    # the configuration keeps the 55 ms default; the frames say their own period
    pipe = Pipeline.from_config(_cfg(period_s=0.055))
    rng = np.random.default_rng(11)
    _, run = _sparse_walk(pipe, rng, 0, 8.0, (3.0, -1.0), (0.0, 0.4), period_s)
    first = next((t for t, trs in run if _humans(trs)), None)
    assert first is not None
    assert first <= 3.0
    # and it stays one human track from then on
    ids = {h.track_id for t, trs in run if t >= first + 0.5 for h in _humans(trs)}
    assert len(ids) == 1
    covered = np.mean([bool(_humans(trs)) for t, trs in run if t >= first])
    assert covered > 0.95


def test_fallen_person_keeps_the_same_track_through_half_empty_frames() -> None:
    period = 0.1
    pipe = Pipeline.from_config(_cfg(period_s=period))
    rng = np.random.default_rng(3)
    T = pipe.perception.mount.T_RS
    k, run = _sparse_walk(pipe, rng, 0, 6.0, (2.0, -1.0), (0.0, 0.4), period)
    (person,) = _humans(run[-1][1])
    tid = person.track_id
    lie_xy = np.array([2.0 + 0.6, -1.0 + 0.4 * 6.0])
    # the fall: 1 s, the points sink to the floor and move forward 0.6 m
    for j in range(10):
        c = lie_xy - [0.6 * (1 - j / 10), 0.0]
        top = 1.7 - 1.5 * j / 10
        pts = np.array([[c[0], c[1] + rng.normal(0, 0.1), rng.uniform(0.1, max(top, 0.3))]])
        run_res = pipe.step(frame_from_world(k, k * period, pts, [[0.6, 0.0, -1.5]], T))
        k += 1
    # 60 s lying: half the frames empty, one point of a limb or the chest otherwise
    for _ in range(600):
        if rng.random() < 0.5:
            pts = np.zeros((0, 3))
        else:
            along = rng.uniform(-0.8, 0.8)
            pts = np.array([[lie_xy[0] + along, lie_xy[1] + rng.normal(0, 0.1), 0.2]])
        v = np.tile([0.1, 0.0, 0.05], (pts.shape[0], 1))
        run_res = pipe.step(frame_from_world(k, k * period, pts, v, T))
        k += 1
        mine = [t for t in run_res.tracks if t.track_id == tid]
        assert mine
        assert mine[0].status != "deleted"
        assert mine[0].is_human
        assert np.hypot(*(mine[0].state[:2] - lie_xy)) < 0.6
    assert [h.track_id for h in _humans(run_res.tracks)] == [tid]


def test_person_under_a_low_tilted_radar_is_human_although_no_point_reaches_1_05_m() -> None:
    # 1.2 m, 15 deg down, +-20 deg: at 2 m the field of view ends 1.37 m above the floor
    # (1.35 m at the walker's 1.7 m) and its edge is weak: the body reads 0.2-1.0 m
    pipe = Pipeline.from_config(_cfg(height_m=1.2, tilt_deg=15.0))
    _, hi = visible_band(1.2, 15.0, 20.0, 2.0)
    assert hi == pytest.approx(1.2 + 2.0 * np.tan(np.radians(5.0)))
    rng = np.random.default_rng(5)
    _, run = _sparse_walk(pipe, rng, 0, 6.0, (1.6, -0.6), (0.0, 0.25), 0.055, z_range=(0.2, 1.0))
    assert any(_humans(trs) for t, trs in run if t <= 4.0)


def test_low_sparse_target_never_human() -> None:
    pipe = Pipeline.from_config(_cfg())
    rng = np.random.default_rng(7)
    _, run = _sparse_walk(pipe, rng, 0, 30.0, (2.5, -1.5), (0.0, 0.1), 0.055, z_range=(0.05, 0.5))
    assert not any(t.is_human for _, trs in run for t in trs)
    assert any(t.status == "confirmed" for _, trs in run for t in trs)  # tracked, not human


def test_too_few_points_abstain_instead_of_voting_not_human() -> None:
    v = HumanVoter(1.05, 0.8, 4, 2.0, 0.6, 1.5, min_votes=3)
    for i in range(3):
        v.vote(0.1 * i, 1.7, 1.1, 6)
    assert v.is_human
    # a stack of two points says nothing: the verdict holds
    for i in range(3, 20):
        assert v.vote(0.1 * i, 0.3, 0.2, 2)
    assert v.latched
    # a single tall vote is not enough for a fresh track
    w = HumanVoter(1.05, 0.8, 4, 2.0, 0.6, 1.5, min_votes=3)
    assert not w.vote(0.0, 1.7, 1.1, 6)


def test_frame_period_read_from_the_frames_sets_eq5_counts() -> None:
    pipe = Pipeline.from_config(_cfg(period_s=0.055))
    assert pipe.perception.params.s1 == 7  # 0.4 s at 55 ms
    rng = np.random.default_rng(1)
    _sparse_walk(pipe, rng, 0, 1.0, (2.0, 0.0), (0.0, 0.3), 0.1)
    assert pipe.perception.params.s1 == 4  # 0.4 s at 100 ms
    assert pipe.perception.params.s2 == 10


@pytest.mark.parametrize(("species", "room_name"), [("cat", "corridor"), ("medium_dog", "bedroom")])
def test_thinned_pet_never_becomes_human(species: str, room_name: str) -> None:
    from emfall.sim.home.standard_rooms import make_room
    from emfall.sim.pets.scripts import wandering_pet
    from emfall.sim.robot.platform import Platform
    from emfall.sim.scenes.scene import Scene, SceneSimulator

    base = EmfallConfig()
    cfg = dataclasses.replace(
        base,
        radar=dataclasses.replace(
            base.radar, mount=MountConfig(height_m=1.7, elevation_tilt_deg=8.0)
        ),
    )
    rng = np.random.default_rng(3)
    room = make_room(room_name, np.random.default_rng(7))
    pet = wandering_pet(1, species, room, 20.0, rng)
    x, y, _ = room.radar_pose_xy_yaw
    lx, ly, _ = room.size_m
    yaw = float(np.arctan2(ly / 2 - y, lx / 2 - x))
    scene = Scene(
        name="pet",
        room=room,
        actors=(pet,),
        platform=Platform.fixed(RadarMount(1.7, 0.0, 8.0), x, y, yaw),
        duration_s=20.0,
        frame_period_s=cfg.radar.frame_period_s,
        radar=cfg.sim.radar,
    )
    pipe = Pipeline.from_config(cfg)
    thin = np.random.default_rng(9)
    for sf in SceneSimulator(scene, seed=5):
        frame, _ = thin_frame(sf.frame, thin, SPARSE_LEVELS["1-5"])
        res = pipe.step(frame)
        assert not any(t.is_human for t in res.tracks), sf.truth.timestamp_s


def test_track_lost_mid_fall_settles_to_the_floor() -> None:
    # the cloud vanishes half-way down (static clutter removal takes the still body): the
    # coasting centre must not hang at the last points' height
    period = 0.055
    pipe = Pipeline.from_config(_cfg(period_s=period))
    rng = np.random.default_rng(21)
    T = pipe.perception.mount.T_RS
    k, run = _sparse_walk(pipe, rng, 0, 5.0, (2.5, -1.0), (0.0, 0.3), period, empty_share=0.1)
    (person,) = _humans(run[-1][1])
    c = np.array([2.5, -1.0 + 0.3 * 5.0])
    for j in range(8):  # the first 0.45 s of the descent: the centre from 1.0 m to 0.72 m
        z = 1.0 - 0.04 * j
        pts = np.column_stack([c + rng.normal(0, 0.1, (3, 2)), z + rng.uniform(-0.3, 0.3, 3)])
        res = pipe.step(frame_from_world(k, k * period, pts, np.tile([0, 0, -1.5], (3, 1)), T))
        k += 1
    for _ in range(int(5.0 / period)):
        res = pipe.step(frame_from_world(k, k * period, np.zeros((0, 3)), np.zeros((0, 3)), T))
        k += 1
    (lying,) = [t for t in res.tracks if t.track_id == person.track_id]
    assert lying.is_human
    assert lying.state[2] < 0.4
