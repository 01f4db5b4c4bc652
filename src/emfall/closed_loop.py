"""The simulator in closed loop with the product: radar frames → ``Pipeline`` → tracks →
``FollowController`` → ``SimRobot`` → the simulated platform.

This replaces the simulator's truth-based follower for embodied runs: the robot follows what
perception tracks, not the ground truth. ``TrackFollowingHook`` is a
``emfall.sim.scenes.scene.Controller`` (called after every frame); it feeds the frame and the
robot's drifting odometry to the pipeline, passes any fall event to the controller as a drop
to verify, steps the controller and sends its command through the ``Robot`` protocol.

The occupancy map of a room (``room_occupancy``) is in the simulator's world frame; the
pipeline's world frame is the odometry frame, which starts equal to it and drifts slowly
(``OdometryDrift``): the planner's clearance margin absorbs the drift of a scene.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from emfall.config import EmfallConfig
from emfall.control import ControlOutput, FollowController, OccupancyMap
from emfall.decision import PlanState
from emfall.pipeline import Pipeline
from emfall.sim.home.room import Room
from emfall.sim.robot.platform import Platform
from emfall.sim.robot.sim_robot import SimRobot, room_footprints
from emfall.sim.scenes.truth import SimFrame
from emfall.types import RobotState, StepResult

#: ``(sim_frame, odometry, step_result, control_output)`` after each frame of the loop.
Observer = Callable[[SimFrame, RobotState, StepResult, ControlOutput], None]

__all__ = [
    "LoopRecord",
    "Observer",
    "TrackFollowingHook",
    "plan_state",
    "room_occupancy",
    "room_walls",
]


def plan_state(out: ControlOutput) -> PlanState:
    """The planner outputs of a control step as the decision stage's ``PlanState``."""
    c = out.command
    goal = None if out.goal_xy is None else (float(out.goal_xy[0]), float(out.goal_xy[1]))
    return PlanState(
        cmd_vel=(float(c.vx), float(c.vy), float(c.wz)),
        subgoal_xy=goal,
        mode=str(out.mode),
        leader_id=out.leader_id,
    )


def room_occupancy(room: Room, resolution_m: float = 0.05) -> OccupancyMap:
    """The occupancy map of a room: its walls and its furniture footprints."""
    bounds, boxes = room_footprints(room)
    return OccupancyMap.from_boxes(bounds, boxes, resolution_m=resolution_m)


def room_walls(room: Room) -> NDArray[np.float64]:
    """``(K, 4)`` wall segments ``[ax, ay, bx, by]`` of a room (for perception's ghost rule):
    the four outer walls, then the long faces of interior walls (boxes of kind ``"wall"``,
    as in ``emfall.sim.home.apartment``)."""
    lx, ly, _ = room.size_m
    rows = [[0, 0, lx, 0], [lx, 0, lx, ly], [lx, ly, 0, ly], [0, ly, 0, 0]]
    for b in room.furniture:
        if b.kind != "wall":
            continue
        (x0, y0, _z0), (x1, y1, _z1) = b.min_m, b.max_m
        if x1 - x0 <= y1 - y0:  # along y
            rows += [[x0, y0, x0, y1], [x1, y0, x1, y1]]
        else:
            rows += [[x0, y0, x1, y0], [x0, y1, x1, y1]]
    return np.array(rows, dtype=np.float64)


def room_sight(room: Room, resolution_m: float = 0.05) -> OccupancyMap:
    """What blocks the radar's line of sight in a room, for the controller: its outer walls
    and its interior walls (boxes of kind ``"wall"``); furniture does not."""
    bounds, _boxes = room_footprints(room)
    walls = [
        (b.min_m[0], b.max_m[0], b.min_m[1], b.max_m[1]) for b in room.furniture if b.kind == "wall"
    ]
    return OccupancyMap.from_boxes(bounds, walls, resolution_m=resolution_m)


@dataclass(slots=True)
class LoopRecord:
    """Per decision of the loop: time, control output and the pipeline's result."""

    t_s: list[float] = field(default_factory=list)
    outputs: list[ControlOutput] = field(default_factory=list)
    results: list[StepResult] = field(default_factory=list)


class TrackFollowingHook:
    """Scene controller: pipeline + follow controller + simulated robot (module docstring).

    Parameters
    ----------
    config
        The whole configuration (``[perception]``, ``[control]``, ``[radar.mount]``...).
    room
        The scene's room: its walls feed perception's ghost rule and its footprints the
        planner's map. ``None``: no map.
    pipeline, controller
        Ready-made stages (default: built from ``config``).
    keep_results
        Keep every ``StepResult`` in ``record`` (memory grows with the scene).
    observer
        Called after every frame with ``(sim_frame, odometry, step_result, control_output)``
        (the demo's timeline and recording).
    """

    def __init__(
        self,
        config: EmfallConfig,
        room: Room | None = None,
        *,
        pipeline: Pipeline | None = None,
        controller: FollowController | None = None,
        keep_results: bool = False,
        observer: Observer | None = None,
    ) -> None:
        walls = None if room is None else room_walls(room)
        self.pipeline = pipeline if pipeline is not None else Pipeline.from_config(config, walls)
        occ = sight = None
        if room is not None:
            occ = room_occupancy(room, config.control.map_resolution_m)
            sight = room_sight(room, config.control.map_resolution_m)
        self.controller = (
            controller
            if controller is not None
            else FollowController.from_config(config, occupancy=occ, sight=sight)
        )
        self.keep_results = keep_results
        self.observer = observer
        self.record = LoopRecord()
        self._robot: SimRobot | None = None

    def __call__(self, platform: Platform, frame: SimFrame) -> None:
        if self._robot is None or self._robot.platform is not platform:
            # A new run of the scene (the simulator drives a fresh copy of the platform).
            self.pipeline.reset()
            self.controller.reset()
            self.record = LoopRecord()
            self._robot = SimRobot(platform)
            self._robot.open()
        robot = self._robot
        odom = robot.read_odometry()
        result = self.pipeline.step(frame.frame, odom)
        for ev in result.events:
            self.controller.notify_drop(ev.position[:2], ev.t_confirmed_s)
        out = self.controller.step(frame.frame.timestamp_s, odom, result.tracks)
        c = out.command
        robot.send_velocity(c.vx, c.vy, c.wz)
        self.pipeline.set_plan(plan_state(out))  # the decision stage sees it from the next frame
        if out.decided:
            self.record.t_s.append(out.t_s)
            self.record.outputs.append(out)
        if self.keep_results:
            self.record.results.append(result)
        if self.observer is not None:
            self.observer(frame, odom, result, out)
