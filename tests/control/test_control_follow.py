"""Closed loop: tracks → FollowController → SimRobot → Platform, on a two-room map.

The tracks are built from a scripted walk (the perception stage is tested on its own); the
robot is the simulator's platform with its acceleration limits, driven only through the
``Robot`` protocol.
"""

from __future__ import annotations

import numpy as np
from control_fixtures import (
    default_controller,
    distance_to_boxes,
    person_path,
    run_follow_loop,
    track,
    two_rooms,
)
from numpy.typing import NDArray

from emfall.config import ControlConfig, MountConfig
from emfall.control import FollowController, floor_view_distance_m, in_field_of_view
from emfall.types import Track

WALK = [(2.0, 1.5), (4.0, 2.2), (6.5, 2.25), (8.5, 1.5)]


def test_follows_a_walking_person_through_the_doorway_and_stops_at_d() -> None:
    occ = two_rooms()
    walk = person_path(WALK, 0.8, 1.0)

    def tracks_at(t: float, _robot: NDArray[np.float64]) -> list[Track]:
        xy, v = walk(t)
        return [track(1, xy, v, t_s=t), track(2, (3.0, 0.6), human=False, t_s=t)]

    ctl = default_controller(occ)
    log = run_follow_loop(ctl, (0.8, 1.0, 0.3), tracks_at, 26.0)
    pose, t = log["pose"], log["t"]
    person = np.array([walk(tk)[0] for tk in t])
    dist = np.hypot(*(person - pose[:, :2]).T)
    # Through the doorway into the second room, and standing d = 2 m from the person.
    assert pose[-1, 0] > 5.6
    assert abs(dist[-1] - 2.0) < 0.15
    assert np.all(np.abs(log["cmd"][-20:]) < 1e-6)
    # Never into a wall or the sofa; never closer than rho once outside it.
    assert min(distance_to_boxes(p[:2]) for p in pose) > 0.3
    assert dist[t > 2.0].min() > 1.5 - 0.05
    # The person stays inside the azimuth field of view while walking.
    mount = MountConfig()
    seen = [
        in_field_of_view(p, (*q, 1.0), mount, azimuth_fov_deg=60.0, elevation_fov_deg=90.0)
        for p, q in zip(pose[t > 3.0], person[t > 3.0], strict=True)
    ]
    assert np.mean(seen) > 0.95


def test_commands_in_the_loop_respect_the_acceleration_limits() -> None:
    walk = person_path([(3.0, 0.0), (3.0, 6.0), (-3.0, 6.0)], 1.0, 0.5)
    ctl = default_controller()
    log = run_follow_loop(ctl, (0.0, 0.0, 0.0), lambda t, _r: [track(1, *walk(t))], 15.0)
    cfg = ControlConfig()
    cmd, t = log["cmd"], log["t"]
    changed = np.flatnonzero(np.any(np.diff(cmd, axis=0) != 0.0, axis=1)) + 1
    # The first command starts from rest, one observation period after "the previous".
    assert np.hypot(*cmd[0, :2]) <= cfg.max_accel_mps2 * cfg.observation_period_s + 1e-9
    last_t, last = t[0], cmd[0]
    for k in changed:
        dt = t[k] - last_t
        assert np.hypot(*(cmd[k, :2] - last[:2])) <= cfg.max_accel_mps2 * dt + 1e-9
        assert abs(cmd[k, 2] - last[2]) <= cfg.max_yaw_accel_rps2 * dt + 1e-9
        last_t, last = t[k], cmd[k]
    assert np.all(np.hypot(cmd[:, 0], cmd[:, 1]) <= cfg.max_speed_mps + 1e-9)
    assert np.all(np.abs(cmd[:, 2]) <= cfg.max_yaw_rate_rps + 1e-9)


def test_does_not_follow_the_pet_when_the_person_vanishes() -> None:
    walk = person_path([(3.0, 0.0), (5.0, 0.0)], 0.8, 0.0)

    def tracks_at(t: float, _robot: NDArray[np.float64]) -> list[Track]:
        pet = track(5, (4.0 + 0.3 * t, -1.0), (0.3, 0.0), human=False, t_s=t)
        if t < 3.0:
            return [track(1, *walk(t), t_s=t), pet]
        return [pet]  # the person walked out of view; the pet keeps moving

    ctl = default_controller()
    run_follow_loop(ctl, (0.0, 0.0, 0.0), tracks_at, 10.0)
    out = ctl.last_output
    assert out is not None
    assert out.leader_id is None
    assert out.mode in ("search", "scan")
    assert ctl.selector.last_seen is not None
    assert ctl.selector.last_seen.track_id == 1


def test_lost_upright_goes_toward_the_last_seen_position_then_scans() -> None:
    def tracks_at(t: float, _robot: NDArray[np.float64]) -> list[Track]:
        return [track(1, (4.0, 1.0), t_s=t)] if t < 1.0 else []

    ctl = default_controller()
    log = run_follow_loop(ctl, (0.0, 0.0, 0.0), tracks_at, 14.0)
    out = ctl.last_output
    assert out is not None
    assert out.mode == "scan"
    # Stopped just outside the capture circle around the last seen position (rho + 0.4 m).
    d = np.hypot(log["pose"][:, 0] - 4.0, log["pose"][:, 1] - 1.0)
    assert 1.5 <= d[-1] < 1.9 + 0.25
    assert d.min() >= 1.5 - 0.05
    assert abs(out.command.wz) > 0.1


def test_vanished_low_moves_to_a_viewpoint_that_sees_the_floor_never_closer_than_rho() -> None:
    # The person walks 1.6 m ahead of the robot, falls and vanishes: with a 1.1 m mount and a
    # ±20° elevation field of view the floor there is out of view; the robot backs away.
    def tracks_at(t: float, _robot: NDArray[np.float64]) -> list[Track]:
        if t < 2.0:
            return [track(1, (2.2, 0.0), t_s=t)]
        if t < 2.5:
            return [track(1, (2.2, 0.0), height_m=0.4, z_m=0.2, t_s=t)]
        return []

    mount = MountConfig()
    ctl = FollowController(ControlConfig(), mount=mount)
    log = run_follow_loop(ctl, (0.0, 0.0, 0.0), tracks_at, 14.0, mount=mount)
    pose = log["pose"]
    out = ctl.last_output
    assert out is not None
    assert out.mode == "verify"
    assert ctl.verification is not None
    assert ctl.verification[3] == "vanished low"
    d_final = np.hypot(pose[-1, 0] - 2.2, pose[-1, 1])
    need = floor_view_distance_m(mount, 20.0) + mount.x_m
    assert d_final >= need
    assert out.target_in_view
    assert np.hypot(pose[:, 0] - 2.2, pose[:, 1]).min() >= 1.5 - 0.05


def test_notified_drop_is_verified_and_ends_when_the_person_stands_up() -> None:
    def tracks_at(t: float, _robot: NDArray[np.float64]) -> list[Track]:
        h = 0.5 if 1.0 <= t < 8.0 else 1.7
        return [track(1, (3.5, 0.0), height_m=h, z_m=h / 2, t_s=t)]

    ctl = default_controller()
    modes: list[str | None] = []

    # The drop notice arrives from the fall detector at about 1.5 s.
    def with_notice(t: float, robot: NDArray[np.float64]) -> list[Track]:
        if abs(t - 1.54) < 0.03:
            ctl.notify_drop((3.5, 0.0), t)
        out = ctl.last_output
        modes.append(None if out is None else out.mode)
        return tracks_at(t, robot)

    run_follow_loop(ctl, (0.0, 0.0, 0.0), with_notice, 12.0)
    assert "verify" in modes
    out = ctl.last_output
    assert out is not None
    assert out.mode == "follow"


def test_an_upright_ghost_elsewhere_neither_ends_verification_nor_moves_its_target() -> None:
    # The person lies at (3.5, 0) from 1 s; from 3 s an upright "human" ghost (of the moving
    # robot, say) is the only track, 2.5 m from the spot; the person gets up at 9 s.
    def tracks_at(t: float, _robot: NDArray[np.float64]) -> list[Track]:
        if t < 1.0:
            return [track(1, (3.5, 0.0), t_s=t)]
        if t < 3.0:
            return [track(1, (3.5, 0.0), height_m=0.4, z_m=0.2, t_s=t)]
        if t < 9.0:
            return [track(7, (3.5, 2.5), t_s=t)]
        return [track(1, (3.5, 0.0), t_s=t)]

    ctl = default_controller()
    modes: list[str] = []
    targets: list[NDArray[np.float64]] = []

    def logged(t: float, robot: NDArray[np.float64]) -> list[Track]:
        out = ctl.last_output
        modes.append("" if out is None else str(out.mode))
        v = ctl.verification
        if 4.0 <= t < 9.0 and v is not None:
            targets.append(v[0])
        return tracks_at(t, robot)

    run_follow_loop(ctl, (0.0, 0.0, 0.0), logged, 14.0)
    k_ghost = slice(int(4.0 / 0.055), int(9.0 / 0.055))
    assert set(modes[k_ghost]) == {"verify"}
    assert targets
    assert all(np.hypot(*(x - (3.5, 0.0))) < 0.01 for x in targets)
    # Upright at the spot for VERIFY_UPRIGHT_S (2 s): verification ends, following resumes.
    assert "verify" in modes[int(9.0 / 0.055) : int(10.9 / 0.055)]
    out = ctl.last_output
    assert out is not None
    assert out.mode == "follow"
