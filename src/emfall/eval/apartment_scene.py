"""Scenes in the radar simulator's four-room apartment (``emfall.sim.home.apartment``): a
person whose day (``emfall.eval.continuity_home.make_day``) is played by a scripted body
through the doorways, a cat in the living room, and a radar on a fixed wall mount or on the
robot following in closed loop (``emfall.closed_loop.TrackFollowingHook``).

The day's segments become ``Script`` activities: a walk → ``walk_to`` each door-route
waypoint; standing → ``stand``; sitting → ``sit_down`` on a seat of chair height at the
place (the seat itself is not simulated); the bed → ``lie_down`` on the bed; a fall → the
walk cut where it strikes, ``fall`` and ``lie`` still for the day's lie, then ``get_up``.
A scripted body keeps its own tempo (transitions take the subject's time), so the script's
clock drifts from the schedule's by seconds; the script's own fall events are the truth.
The simulated person does not step around the robot (``Script`` has no such reaction).
"""

from __future__ import annotations

import itertools
from dataclasses import replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from emfall.config import EmfallConfig, MountConfig
from emfall.eval.continuity_home import DaySchedule
from emfall.sim.home.apartment import APARTMENT_PLAN, apartment_room
from emfall.sim.home.room import Room
from emfall.sim.people.person import Person
from emfall.sim.people.script import Script
from emfall.sim.people.subject import sample_subject
from emfall.sim.pets.scripts import wandering_pet
from emfall.sim.robot.platform import Platform
from emfall.sim.scenes.scene import Scene

__all__ = ["FIXED_MOUNT", "apartment_scene", "room_radar_poses", "script_from_day"]

F64 = NDArray[np.float64]

#: Fixed wall mount of the continuity experiment: 2.0 m up, tilted down 15°.
FIXED_MOUNT = MountConfig(height_m=2.0, elevation_tilt_deg=15.0, x_m=0.0)
#: Seat height used for the day's "sit" places (m).
SEAT_HEIGHT_M = 0.45


def _cut(wp: F64, length_m: float) -> F64:
    """The polyline ``wp`` ``(K, 2)`` up to ``length_m`` along it."""
    out = [wp[0]]
    acc = 0.0
    for a, b in itertools.pairwise(wp):
        seg = float(np.hypot(*(b - a)))
        if acc + seg >= length_m:
            out.append(a + (b - a) * (length_m - acc) / max(seg, 1e-9))
            return np.array(out)
        out.append(b)
        acc += seg
    return np.array(out)


def script_from_day(day: DaySchedule, *, seed: int) -> tuple[Script, Any]:
    """The day as a ``Script`` for a sampled subject (module docstring); ``(script, subject)``."""
    subject = sample_subject(np.random.default_rng([seed, 11]), "apartment")
    first = day.segments[0].waypoints[0]
    script = Script(np.asarray(first, dtype=np.float64), 0.0, subject=subject, seed=seed)
    bed = next(f for f in APARTMENT_PLAN.furniture if f.kind == "bed")
    bx0, bx1, by0, by1 = bed.footprint
    segs = day.segments
    for i, seg in enumerate(segs):
        dur = seg.t1_s - seg.t0_s
        nxt = segs[i + 1] if i + 1 < len(segs) else None
        if seg.kind == "walk":
            wp = seg.waypoints
            if nxt is not None and nxt.kind == "floor":
                wp = _cut(wp, seg.speed_mps * dur)
            for p in wp[1:]:
                if float(np.hypot(*(p - script.end_xy))) > 0.1:
                    script.walk_to(p, speed_mps=seg.speed_mps)
        elif seg.kind == "stand":
            script.stand(max(dur, 0.5))
        elif seg.kind == "sit":
            xy = seg.waypoints[0]
            script.sit_down(xy, SEAT_HEIGHT_M, script.end_heading_rad)
            script.sit(max(dur - 4.0, 1.0)).stand_up()
        elif seg.kind == "bed":
            centre = np.array([0.5 * (bx0 + bx1), 0.5 * (by0 + by1)])
            script.lie_down(centre, float(bed.surface_z_m or 0.5), "bed")
            script.lie(max(dur - 8.0, 1.0), still=False).get_up()
        elif seg.kind == "floor":
            script.fall(("forward", "backward", "sideways")[i % 3])
            script.lie(max(dur - 3.0, 1.0), still=True).get_up()
    return script, subject


def room_radar_poses(room: Room | None = None) -> dict[str, tuple[float, float, float]]:
    """One wall-radar pose ``(x, y, yaw)`` per room of the plan: a corner looking in."""
    out = {}
    for name, (x0, x1, y0, y1) in APARTMENT_PLAN.rooms.items():
        corner = np.array([x0 + 0.15, y0 + 0.15])
        centre = np.array([(x0 + x1) / 2, (y0 + y1) / 2])
        out[name] = (
            float(corner[0]),
            float(corner[1]),
            float(np.arctan2(*(centre - corner)[::-1])),
        )
    return out


def _pet_room() -> Room:
    """The living room alone, for the cat's choice of spots (it stays in there)."""
    room = apartment_room()
    x0, x1, y0, y1 = APARTMENT_PLAN.rooms["living_room"]
    keep = tuple(b for b in room.furniture if b.max_m[0] <= x1 and b.max_m[1] <= y1)
    return replace(room, size_m=(x1 - x0, y1 - y0, room.size_m[2]), furniture=keep)


def apartment_scene(
    config: EmfallConfig,
    script: Script,
    subject: Any,
    *,
    seed: int,
    radar: str | tuple[float, float, float] = "robot",
    duration_s: float | None = None,
    pet: bool = True,
    robot_start: tuple[float, float, float] | None = None,
) -> Scene:
    """A scene in the apartment: the scripted person (id 0), a cat (id 1) and a radar.

    ``radar="robot"``: a platform in command mode at ``robot_start`` (default: 1.5 m behind
    the person's start, facing them) carrying ``config.radar.mount``, for a controller to
    drive; a pose ``(x, y, yaw)``: a fixed radar on ``FIXED_MOUNT`` there (run the pipeline
    with that mount in its config).
    """
    room = apartment_room()
    duration = script.duration_s - 0.1 if duration_s is None else float(duration_s)
    actors: list[Any] = [Person(0, subject, script)]
    if pet:
        rng = np.random.default_rng([seed, 5])
        actors.append(wandering_pet(1, "cat", _pet_room(), duration + 1.0, rng))
    if radar == "robot":
        if robot_start is None:
            start_xy = np.asarray(actors[0].truth(0.0).centre[:2], dtype=np.float64)
            robot_start = (float(start_xy[0]) - 1.5, float(start_xy[1]), 0.0)
        x, y, yaw = robot_start
        platform = Platform(
            config.radar.mount,
            x_m=x,
            y_m=y,
            yaw_rad=yaw,
            mode="command",
            rng=np.random.default_rng([seed, 3]),
        )
    else:
        if isinstance(radar, str):
            raise ValueError(f"radar must be 'robot' or a pose (x, y, yaw); got {radar!r}")
        x, y, yaw = radar
        platform = Platform.fixed(FIXED_MOUNT, x, y, yaw)
    return Scene(
        name="apartment",
        room=room,
        actors=tuple(actors),
        platform=platform,
        duration_s=duration,
        frame_period_s=config.radar.frame_period_s,
        radar=config.sim.radar,
        meta={"scene": "apartment", "radar": "robot" if radar == "robot" else list(radar)},
    )
