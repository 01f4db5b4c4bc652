"""Closed loop in the radar simulator's apartment: radar frames → Pipeline → tracks →
FollowController → SimRobot; the robot follows the person through a doorway."""

from __future__ import annotations

import dataclasses

import numpy as np

from emfall.closed_loop import TrackFollowingHook, room_occupancy
from emfall.config import EmfallConfig
from emfall.eval.apartment_scene import apartment_scene, script_from_day
from emfall.eval.continuity_home import DaySchedule, Segment, default_apartment
from emfall.sim.scenes.scene import SceneSimulator


def test_robot_follows_through_the_doorway_and_stops_at_distance_d() -> None:
    cfg = EmfallConfig()
    start, goal = np.array([2.5, 2.3]), np.array([3.0, 6.0])
    wp = default_apartment().path(start, goal)  # through the living-bedroom door
    walk_s = float(np.sum(np.hypot(*np.diff(wp, axis=0).T))) / 0.9
    day = DaySchedule(
        (
            Segment(0.0, 3.0, "stand", start[None, :]),
            Segment(3.0, 3.0 + walk_s, "walk", wp, 0.9),
            Segment(3.0 + walk_s, 14.0 + walk_s, "stand", goal[None, :]),
        ),
        (),
    )
    script, subject = script_from_day(day, seed=4)
    scene = apartment_scene(
        cfg, script, subject, seed=4, radar="robot", robot_start=(2.5, 0.8, np.pi / 2)
    )
    hook = TrackFollowingHook(cfg, scene.room)
    run = SceneSimulator(dataclasses.replace(scene, controller=hook), seed=4).run()
    robot = np.array([f.truth.robot.T_WR[:2, 3] for f in run.frames])
    person = np.array([f.truth.objects[0].centre[:2] for f in run.frames])
    dist = np.hypot(*(robot - person).T)
    assert person[-1, 1] > 4.5  # the person is in the bedroom ...
    assert robot[-1, 1] > 4.1  # ... and so is the robot, through the doorway
    d, rho = cfg.control.follow_distance_m, cfg.control.capture_distance_m
    assert rho - 0.2 <= dist[-1] <= d + 0.6  # stopped about d from the standing person
    assert dist.min() >= rho - 0.3
    # never into a wall or the furniture (the map's clearance of the robot's centre)
    occ = room_occupancy(scene.room)
    assert float(occ.clearance(robot).min()) >= cfg.control.robot_radius_m - 0.05
    modes = {o.mode for o in hook.record.outputs}
    assert "follow" in modes
    assert "verify" not in modes  # nobody fell
