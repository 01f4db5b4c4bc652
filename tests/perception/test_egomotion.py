from __future__ import annotations

import numpy as np
from perception_fixtures import frame_from_world

from emfall.config import EmfallConfig, load_config_dict
from emfall.geometry import RadarMount, interpolate_transform, se2_transform, yaw_of
from emfall.perception.egomotion import OdometryBuffer, ransac_ego_velocity
from emfall.perception.stage import PerceptionStage
from emfall.types import RobotState


def test_interpolation_halfway_between_two_samples() -> None:
    mount = RadarMount(height_m=1.0, x_m=0.0)
    buf = OdometryBuffer(mount)
    buf.add(RobotState(0.0, se2_transform(0.0, 0.0, 0.0)))
    buf.add(RobotState(1.0, se2_transform(2.0, 0.0, np.pi / 2)))
    T, *_ = buf.robot_pose(0.5)
    np.testing.assert_allclose(T[:3, 3], [1.0, 0.0, 0.0], atol=1e-12)
    assert abs(yaw_of(T) - np.pi / 4) < 1e-12  # geodesic, not nearest sample
    T, *_rest, extra = buf.robot_pose(1.2)
    assert abs(extra - 0.2) < 1e-12


def test_slerp_keeps_a_pure_yaw_planar() -> None:
    T = interpolate_transform(se2_transform(0, 0, -3.0), se2_transform(0, 0, 3.0), 0.5)
    # the short way round passes through pi, not through 0
    assert abs(abs(yaw_of(T)) - np.pi) < 1e-9
    np.testing.assert_allclose(T[2, :3], [0, 0, 1], atol=1e-12)


def test_walking_robot_static_wall_reads_zero_doppler() -> None:
    cfg = load_config_dict({"radar": {"mount": {"height_m": 1.2, "x_m": 0.1}}})
    stage = PerceptionStage(cfg)
    mount = stage.mount
    rng = np.random.default_rng(0)
    wall = np.column_stack([np.full(40, 4.0), rng.uniform(-2, 2, 40), rng.uniform(0.2, 2.0, 40)])
    raw, comp = [], []
    for k in range(20):
        t = 0.055 * k
        vx, wz = 0.6, 0.3
        yaw = wz * t
        # exact planar motion for the pose (a slow arc); odometry is exact here
        T_WR = se2_transform(vx * t, 0.0, yaw)
        state = RobotState(t, T_WR, vx=vx, vy=0.0, wz=wz)
        pose_T_WS = T_WR @ mount.T_RS
        lever = T_WR[:3, :3] @ mount.T_RS[:3, 3]
        v_s = T_WR[:3, :3] @ np.array([vx, 0, 0]) + np.cross([0, 0, wz], lever)
        frame = frame_from_world(k, t, wall, np.zeros_like(wall), pose_T_WS, v_s)
        _, world = stage._world_points(frame.points, stage._pose(t, state))
        raw.append(np.abs(frame.points["doppler"]).mean())
        comp.append(stage.health.static_points)
        assert world.shape[0] == 0  # every wall point was static after compensation
    assert min(raw) > 0.3  # the wall did move in the raw Doppler
    assert stage.health.static_points == 20 * 40
    # and the RANSAC ego-velocity agrees with odometry
    assert stage.health.ego_velocity_checks > 0
    assert stage.health.ego_velocity_disagreement_mps < 0.02


def test_a_still_robot_does_not_fit_its_velocity_to_a_walking_person() -> None:
    """Standing still, the radar has removed the static world: the points left are a
    walking person's, whose coherent Doppler a RANSAC fit takes for the sensor's velocity.
    That must neither replace odometry (the person's Doppler would be compensated away) nor
    be reported as odometry disagreeing with the points."""
    cfg = load_config_dict({"radar": {"mount": {"height_m": 1.2, "x_m": 0.1}}})
    stage = PerceptionStage(cfg)
    rng = np.random.default_rng(1)
    for k in range(20):
        t = 0.055 * k
        body = np.column_stack(
            [rng.normal(3.0, 0.15, 30), rng.normal(0.0, 0.15, 30), rng.uniform(0.2, 1.7, 30)]
        )
        vel = np.tile([-0.8, 0.0, 0.0], (30, 1))  # walking towards the robot
        state = RobotState(t, se2_transform(0.0, 0.0, 0.0), vx=0.01, vy=0.0, wz=0.0)
        pose = stage._pose(t, state)
        frame = frame_from_world(k, t, body, vel, pose.T_WS, pose.v_sensor_w)
        _, world = stage._world_points(frame.points, pose)
        assert world.shape[0] == 30  # the person's points kept their Doppler
    assert stage.health.ego_velocity_conflicts == 0
    assert stage.health.ego_velocity_from_points == 0


def test_ransac_recovers_velocity_with_movers() -> None:
    rng = np.random.default_rng(3)
    xyz = rng.uniform([-3, 1, -0.5], [3, 6, 1.5], (60, 3))
    v = np.array([0.2, -0.7, 0.05])
    u = xyz / np.linalg.norm(xyz, axis=1)[:, None]
    d = -u @ v
    d[:15] += rng.uniform(0.5, 2.0, 15)  # people, not static
    est = ransac_ego_velocity(xyz, d, rng, iterations=50)
    assert est is not None
    np.testing.assert_allclose(est[0], v, atol=1e-6)
    assert est[1] == 45


def test_fixed_radar_world_is_floor_under_mount() -> None:
    cfg = load_config_dict({"radar": {"mount": {"height_m": 2.0, "elevation_tilt_deg": 15.0}}})
    stage = PerceptionStage(cfg)
    pose = stage._pose(0.0, None)
    # the antenna sits 2 m above the world's floor
    np.testing.assert_allclose(pose.T_WS[:3, 3], [0.05, 0.0, 2.0])
    assert EmfallConfig().perception.source == "auto"


def _still_robot_stage() -> PerceptionStage:
    cfg = load_config_dict({"radar": {"mount": {"height_m": 1.2, "x_m": 0.1}}})
    return PerceptionStage(cfg)


def test_a_still_robot_keeps_a_slow_walkers_doppler_in_an_empty_room() -> None:
    """A person walking slowly (0.2 m/s, inside the 0.3 m/s band) towards a robot whose
    odometry reads still, the static world already gone: a RANSAC fit to the one body agrees
    with odometry within the band, yet it is the person's motion, not the sensor's. Its
    inliers all look the same way (one body spans a few degrees), so it must not be used."""
    stage = _still_robot_stage()
    rng = np.random.default_rng(5)
    n = 30
    for k in range(20):
        t = 0.055 * k
        body = np.column_stack(
            [rng.normal(3.0, 0.12, n), rng.normal(0.0, 0.12, n), rng.uniform(0.2, 1.7, n)]
        )
        vel = np.tile([-0.2, 0.0, 0.0], (n, 1))
        state = RobotState(t, se2_transform(0.0, 0.0, 0.0), vx=0.01, vy=0.0, wz=0.0)
        pose = stage._pose(t, state)
        frame = frame_from_world(k, t, body, vel, pose.T_WS, pose.v_sensor_w)
        _, world = stage._world_points(frame.points, pose)
        assert world.shape[0] == n  # not compensated away as static
        assert np.all(world["doppler"] < -0.1)  # still approaching at ~0.2 m/s
    assert stage.health.ego_velocity_from_points == 0
    assert stage.health.ego_velocity_conflicts == 0


def test_a_swaying_still_robot_still_fits_its_velocity_to_the_static_scene() -> None:
    """Odometry reads still but the sensor sways at 0.15 m/s: the static scene (wide in
    azimuth) is fitted and compensated to ≈ 0 m/s, with a slow walker in it kept."""
    stage = _still_robot_stage()
    mount = stage.mount
    rng = np.random.default_rng(6)
    sway = np.array([0.0, 0.15, 0.0])
    for k in range(20):
        t = 0.055 * k
        wall = np.column_stack(
            [rng.uniform(2.0, 5.0, 40), rng.uniform(-3.0, 3.0, 40), rng.uniform(0.2, 2.0, 40)]
        )
        body = np.column_stack(
            [rng.normal(3.0, 0.12, 10), rng.normal(0.5, 0.12, 10), rng.uniform(0.2, 1.7, 10)]
        )
        xyz = np.vstack([wall, body])
        vel = np.vstack([np.zeros((40, 3)), np.tile([-0.2, 0.0, 0.0], (10, 1))])
        state = RobotState(t, se2_transform(0.0, 0.0, 0.0), vx=0.01, vy=0.0, wz=0.0)
        pose = stage._pose(t, state)
        T_WS = se2_transform(0.0, 0.0, 0.0) @ mount.T_RS
        frame = frame_from_world(k, t, xyz, vel, T_WS, sway)
        _, world = stage._world_points(frame.points, pose)
        assert world.shape[0] == 10  # the wall read static, the walker did not
    assert stage.health.ego_velocity_from_points == 20


def test_the_human_latch_waits_longer_on_a_robot_than_on_a_fixed_radar() -> None:
    """human_latch_s (1.0 s) on a fixed radar, human_latch_robot_s (1.5 s) once frames come
    with odometry: a robot's residual ego-motion clutter must not latch as fast."""
    rng = np.random.default_rng(7)
    latches = {}
    for on_robot in (False, True):
        stage = _still_robot_stage()
        for k in range(10):
            t = 0.055 * k
            body = np.column_stack(
                [rng.normal(3.0, 0.1, 12), rng.normal(0.0, 0.1, 12), rng.uniform(0.3, 1.7, 12)]
            )
            vel = np.tile([-0.8, 0.0, 0.0], (12, 1))
            state = RobotState(t, se2_transform(0.0, 0.0, 0.0)) if on_robot else None
            pose = stage._pose(t, state)
            stage.step(frame_from_world(k, t, body, vel, pose.T_WS), state)
        assert stage.tracker.on_robot is on_robot
        (tr,) = stage.tracker._tracks
        latches[on_robot] = tr.voter.latch_s
    assert latches == {False: 1.0, True: 1.5}
