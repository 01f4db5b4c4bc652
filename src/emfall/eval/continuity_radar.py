"""The continuity experiment on the radar simulator with the real detector (issue 12 §4,
brief item 3): the same day in the simulated apartment seen by (a) one fixed radar in the
living room, (b) one fixed radar per room, (c) the robot following in closed loop, and (c')
the robot without active verification — every frame through ``Pipeline`` (perception and
fall inference), so a fall counts as detected only when the pipeline raised it.

Per setting: the share of frames the person is *tracked* (a confirmed human track of the
pipeline within ``TRACKED_M`` of the body's true position; for (b) any of the radars), falls
detected by the pipeline (a ``fall`` event whose drop lies in ``[loss of balance − 1 s,
rest + 3 s]`` of a true fall, within ``MATCH_M`` of where the body came to rest) over falls
occurred, the median latency from impact to confirmation, false alarms (fall events matching
no fall), the falls missed while out of view (fewer than ``VIEW_POINTS`` radar points of the
person from loss of balance to 2 s after rest), and for the robot the distance travelled and
the robot–person distances. The scripted person does not step around the robot here
(``emfall.eval.apartment_scene``). Fixed radars: ``FIXED_MOUNT`` (2.0 m, 15° down) at a
corner of each room, the pipeline configured with that mount; the robot carries
``[radar.mount]``. The tracks of the robot's pipeline are in its odometry frame, which drifts
from the world by centimetres over a day: the ``TRACKED_M`` and ``MATCH_M`` radii absorb it.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from emfall.closed_loop import TrackFollowingHook, room_walls
from emfall.config import EmfallConfig
from emfall.eval.apartment_scene import (
    FIXED_MOUNT,
    apartment_scene,
    room_radar_poses,
    script_from_day,
)
from emfall.eval.continuity import ContinuityResult, SettingResult
from emfall.eval.continuity_home import default_apartment, make_day
from emfall.pipeline import Pipeline
from emfall.sim.scenes.scene import SceneSimulator
from emfall.types import FallEvent

__all__ = ["run_continuity_radar"]

F64 = NDArray[np.float64]

#: A human track this close to the body's true position (m) counts as tracking the person.
TRACKED_M = 1.0
#: A fall event this close to where the body came to rest (m) is that fall's.
MATCH_M = 1.5
#: Radar points of the person around a fall below which it happened out of view.
VIEW_POINTS = 3


@dataclasses.dataclass(slots=True)
class _Run:
    tracked: NDArray[np.bool_]
    points: NDArray[np.int64]  # person's radar points per frame
    events: list[FallEvent]
    robot_xy: F64 | None = None
    person_xy: F64 | None = None


class _Recorder:
    """Per frame: whether a human track is on the person, their points, the fall events."""

    def __init__(self, n: int, robot: bool) -> None:
        self.k = 0
        self.tracked = np.zeros(n, dtype=bool)
        self.points = np.zeros(n, dtype=np.int64)
        self.events: list[FallEvent] = []
        self.robot_xy = np.zeros((n, 2)) if robot else None
        self.person_xy = np.zeros((n, 2))

    def __call__(self, sim_frame: Any, _odom: Any, result: Any, _control: Any = None) -> None:
        k = self.k
        if k >= self.tracked.shape[0]:
            return
        person = sim_frame.truth.objects[0]
        p = np.asarray(person.centre[:2], dtype=np.float64)
        self.person_xy[k] = p
        if self.robot_xy is not None:
            self.robot_xy[k] = sim_frame.truth.robot.T_WR[:2, 3]
        self.points[k] = int(np.sum(sim_frame.labels["object_id"] == 0))
        self.tracked[k] = any(
            tr.is_human
            and tr.status == "confirmed"
            and float(np.hypot(*(np.asarray(tr.state[:2]) - p))) <= TRACKED_M
            for tr in result.tracks
        )
        self.events.extend(e for e in result.events if e.kind == "fall")
        self.k += 1

    def run(self) -> _Run:
        return _Run(self.tracked, self.points, self.events, self.robot_xy, self.person_xy)


def _fixed_run(
    config: EmfallConfig,
    script: Any,
    subject: Any,
    pose: tuple[float, float, float],
    seed: int,
    duration_s: float,
) -> _Run:
    cfg = dataclasses.replace(config, radar=dataclasses.replace(config.radar, mount=FIXED_MOUNT))
    scene = apartment_scene(cfg, script, subject, seed=seed, radar=pose, duration_s=duration_s)
    pipe = Pipeline.from_config(cfg, room_walls(scene.room))
    rec = _Recorder(scene.num_frames, robot=False)
    for sim_frame, odom, _pose in SceneSimulator(scene, seed=seed).steps():
        rec(sim_frame, odom, pipe.step(sim_frame.frame, odom))
    return rec.run()


def _robot_run(
    config: EmfallConfig, script: Any, subject: Any, start: Any, seed: int, duration_s: float
) -> _Run:
    scene = apartment_scene(
        config,
        script,
        subject,
        seed=seed,
        radar="robot",
        robot_start=start,
        duration_s=duration_s,
    )
    rec = _Recorder(scene.num_frames, robot=True)
    hook = TrackFollowingHook(config, scene.room, observer=rec)
    for _step in SceneSimulator(dataclasses.replace(scene, controller=hook), seed=seed).steps():
        pass
    return rec.run()


def _score(
    name: str, run: _Run, falls: list[tuple[Any, F64]], dt: float, rho_m: float
) -> SettingResult:
    res = SettingResult(name, run.tracked.copy())
    res.falls = len(falls)
    used: set[int] = set()
    for ft, rest_xy in falls:
        hit = None
        for i, ev in enumerate(run.events):
            if i in used:
                continue
            near = float(np.hypot(*(np.asarray(ev.position[:2]) - rest_xy))) <= MATCH_M
            if near and ft.t_loss_of_balance_s - 1.0 <= ev.t_drop_s <= ft.t_rest_s + 3.0:
                hit = i
                break
        if hit is not None:
            used.add(hit)
            res.detected += 1
            res.latencies_s.append(float(run.events[hit].t_confirmed_s - ft.t_impact_s))
        else:
            k0 = int(max(ft.t_loss_of_balance_s / dt, 0))
            k1 = int((ft.t_rest_s + 2.0) / dt) + 1
            if int(run.points[k0:k1].sum()) < VIEW_POINTS:
                res.missed_out_of_view += 1
    res.false_alarms = float(len(run.events) - len(used))
    if run.robot_xy is not None and run.person_xy is not None:
        d = np.hypot(*(run.robot_xy - run.person_xy).T)
        res.distance_travelled_m = float(np.sum(np.hypot(*np.diff(run.robot_xy, axis=0).T)))
        res.min_person_distance_m = float(d.min())
        res.p5_person_distance_m = float(np.percentile(d, 5.0))
        res.inside_rho_share = float(np.mean(d < rho_m - 0.3))
    return res


def _merged(events: list[FallEvent]) -> list[FallEvent]:
    """Events of several radars with the same fall raised by two of them counted once (drops
    within 3 s and ``MATCH_M`` of each other)."""
    out: list[FallEvent] = []
    for ev in sorted(events, key=lambda e: e.t_drop_s):
        if not any(
            abs(ev.t_drop_s - o.t_drop_s) <= 3.0
            and float(np.hypot(*(np.asarray(ev.position[:2]) - np.asarray(o.position[:2]))))
            <= MATCH_M
            for o in out
        ):
            out.append(ev)
    return out


def run_continuity_radar(
    *,
    duration_s: float = 600.0,
    seed: int = 0,
    n_falls: int = 3,
    config: EmfallConfig | None = None,
    progress: Callable[[int], None] | None = None,
) -> ContinuityResult:
    """The four settings over one simulated day in the apartment (module docstring).

    ``progress`` is called with 1 after each of the six simulations: four fixed radars (the
    living-room one serves (a) and (b)), the robot with and without verification.
    """
    cfg = config or EmfallConfig()
    rng = np.random.default_rng(seed)
    day = make_day(default_apartment(), duration_s, rng, n_falls=n_falls, falls_on_time=True)
    script, subject = script_from_day(day, seed=seed)
    # The script runs on past the day's end (its last stay); a fall near the end keeps
    # the minute after it, for the confirmation and the long lie.
    scene_s = min(script.duration_s - 0.1, duration_s + 60.0)
    sim_seed = int(rng.integers(2**31))
    poses = room_radar_poses()
    fixed = {}
    for room_name, pose in poses.items():
        fixed[room_name] = _fixed_run(cfg, script, subject, pose, sim_seed, scene_s)
        if progress is not None:
            progress(1)
    first = day.segments[0].waypoints[0]
    start = (float(first[0]) - 1.5, float(first[1]), 0.0)
    robot = _robot_run(cfg, script, subject, start, sim_seed, scene_s)
    if progress is not None:
        progress(1)
    no_verify = dataclasses.replace(
        cfg, control=dataclasses.replace(cfg.control, active_verification=False)
    )
    robot0 = _robot_run(no_verify, script, subject, start, sim_seed, scene_s)
    if progress is not None:
        progress(1)
    # True falls: the script's, with where the body came to rest.
    from emfall.sim.people.person import Person

    body = Person(0, subject, script)
    falls = [
        (ft, np.asarray(body.truth(ft.t_rest_s).centre[:2]))
        for ft in script.events().falls
        if ft.t_rest_s < scene_s
    ]
    n = robot.tracked.shape[0]
    dt = cfg.radar.frame_period_s
    union = _Run(
        np.any([r.tracked[:n] for r in fixed.values()], axis=0),
        np.sum([r.points[:n] for r in fixed.values()], axis=0),
        _merged([e for r in fixed.values() for e in r.events]),
    )
    a = _score(
        "(a) one fixed radar, living room",
        fixed["living_room"],
        falls,
        dt,
        cfg.control.capture_distance_m,
    )
    b = _score("(b) one fixed radar per room", union, falls, dt, cfg.control.capture_distance_m)
    c = _score("(c) robot following", robot, falls, dt, cfg.control.capture_distance_m)
    c0 = _score(
        "(c') robot following, no active verification",
        robot0,
        falls,
        dt,
        cfg.control.capture_distance_m,
    )
    meta = {
        "duration_s": duration_s,
        "seed": seed,
        "n_falls": n_falls,
        "falls_in_script": len(falls),
        "model": "radar simulator + Pipeline (emfall.eval.continuity_radar)",
    }
    times = np.arange(n, dtype=np.float64) * dt
    return ContinuityResult.from_settings([a, b, c, c0], times, meta)
