"""Scripted event sequences: one fall or one fall-like daily activity in a scene.

A sequence is what the paper's dataset holds: a 3 s event window (Sec. IV-A, "each motion
sequence lasts 3 seconds") plus context before and after, so detectors with history and the
post-fall stage have the frames they need. The person walks to the event spot, the event
happens, and the scene continues. The radar is on the robot, parked or walking toward the
person; occlusion scenes put an occluder between them; pet scenes add a pet.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from emfall.config import EmfallConfig, MountConfig
from emfall.sim.home.materials import MATERIALS
from emfall.sim.home.room import Room
from emfall.sim.home.room_parts import Box
from emfall.sim.home.standard_rooms import make_room
from emfall.sim.people.falls import FALL_KINDS
from emfall.sim.people.person import Person
from emfall.sim.people.script import Script
from emfall.sim.people.subject import Subject
from emfall.sim.robot.platform import Platform
from emfall.sim.scenes.scenarios import SceneFamily, scene_family
from emfall.sim.scenes.scene import Actor, Scene
from emfall.sim.scenes.setups import RadarSetup, with_module

__all__ = [
    "EVENT_WINDOW_S",
    "NON_FALL_ACTIVITIES",
    "SequenceSpec",
    "build_sequence",
    "facing_into_room",
    "occluder_between",
    "place_radar",
]

#: Length of the labelled event window (s), as in the paper's dataset.
EVENT_WINDOW_S = 3.0
#: Context kept before the window and after it (s).
PRE_CONTEXT_S = 2.5
POST_CONTEXT_S = 2.5

#: Non-fall classes of the paper (jump, walk, lie, squat, sit) plus fall-like hard cases:
#: lying down on the floor on purpose, dropping onto a sofa, bending to the floor, sitting
#: on a sofa, lying down on a sofa.
NON_FALL_ACTIVITIES: tuple[str, ...] = (
    "walk",
    "jump",
    "lie_bed",
    "lie_floor",
    "squat",
    "sit_chair",
    "sit_sofa_fast",
    "bend",
    "sit_sofa",
    "lie_sofa",
)

F64 = NDArray[np.float64]
RobotMotion = Literal["parked", "approach"]


@dataclass(frozen=True, slots=True)
class SequenceSpec:
    """Everything that decides one sequence (deterministic given ``seed``).

    ``activity`` is a fall kind (``emfall.sim.people.falls.FALL_KINDS``) for falls, one of
    ``NON_FALL_ACTIVITIES`` otherwise. ``setup`` is the radar of the sequence (None: the
    config's mount, frame period and profile). ``fall_style`` varies how a fall is done:
    ``"controlled"`` (a slow, controlled 1.5–2 s descent) or ``"against_furniture"`` (the
    person falls toward a piece of furniture and ends lying against it).
    """

    seq_id: str
    label: Literal["fall", "non_fall"]
    activity: str
    scene: str
    subject: Subject
    room_variant: int
    robot_motion: RobotMotion
    seed: int
    fall_outcome: Literal["get_up", "long_lie"] = "long_lie"
    extra: dict[str, Any] = field(default_factory=dict)
    setup: RadarSetup | None = None
    fall_style: Literal["normal", "controlled", "against_furniture"] = "normal"


def facing_into_room(room: Room, box: Box) -> float:
    """Heading (rad) of someone sitting on ``box``: from its nearest wall toward the room."""
    c = box.centre_m[:2]
    Lx, Ly, _ = room.size_m
    gaps = {0.0: c[0], np.pi: Lx - c[0], np.pi / 2: c[1], -np.pi / 2: Ly - c[1]}
    return float(min(gaps, key=lambda k: gaps[k]))


def _free(room: Room, xy: F64, margin_m: float) -> bool:
    return bool(room.is_free_xy(xy.reshape(1, 2), margin_m)[0])


def place_radar(
    room: Room,
    target_xy: F64,
    rng: np.random.Generator,
    *,
    d_min: float = 1.8,
    d_max: float = 4.0,
) -> tuple[F64, float]:
    """A free robot position 1.8–4 m from ``target_xy`` and the yaw that faces it."""
    for _ in range(200):
        d = rng.uniform(d_min, d_max)
        a = rng.uniform(-np.pi, np.pi)
        xy = target_xy + d * np.array([np.cos(a), np.sin(a)])
        if _free(room, xy, 0.35):
            yaw = float(np.arctan2(*(target_xy - xy)[::-1]))
            return xy, yaw
    x, y, _ = room.radar_pose_xy_yaw
    xy = np.array([x, y])
    return xy, float(np.arctan2(*(target_xy - xy)[::-1]))


def occluder_between(kind: str, radar_xy: F64, target_xy: F64, rng: np.random.Generator) -> Box:
    """An axis-aligned occluder 0.5–0.9 m in front of the target, across the line of sight.

    ``kind``: ``"sofa_back"`` (upholstery, 0.9 m high), ``"curtain"`` (fabric, 2 m high) or
    ``"cabinet"`` (wood, 1.0 m high).
    """
    specs = {
        "sofa_back": ("upholstery", 0.9, 0.3),
        "curtain": ("fabric", 2.0, 0.04),
        "cabinet": ("wood", 1.0, 0.45),
    }
    material, height, depth = specs[kind]
    line = radar_xy - target_xy
    dist = float(np.hypot(*line))
    u = line / max(dist, 1e-6)
    centre = target_xy + min(rng.uniform(0.5, 0.9), 0.6 * dist) * u
    half_w = 0.9
    if abs(u[0]) >= abs(u[1]):  # line of sight mostly along x: the occluder spans y
        lo = (centre[0] - depth / 2, centre[1] - half_w, 0.0)
        hi = (centre[0] + depth / 2, centre[1] + half_w, height)
    else:
        lo = (centre[0] - half_w, centre[1] - depth / 2, 0.0)
        hi = (centre[0] + half_w, centre[1] + depth / 2, height)
    return Box(f"occluder_{kind}", kind, lo, hi, MATERIALS[material])


def _event_spot(room: Room, rng: np.random.Generator) -> tuple[F64, float]:
    """A free floor spot with ~1.6 m of free floor in some direction (room to fall)."""
    for _ in range(300):
        xy = room.random_free_xy(rng, margin_m=0.45)
        for heading in rng.permutation(np.linspace(-np.pi, np.pi, 8, endpoint=False)):
            ahead = xy + 1.5 * np.array([np.cos(heading), np.sin(heading)])
            if _free(room, ahead, 0.25):
                return xy, float(heading)
    return room.random_free_xy(rng, margin_m=0.3), 0.0


#: Furniture a fall can end against (tall enough to stop a falling body).
_STOPPING_FURNITURE = ("sofa", "bed", "armchair", "cabinet", "table", "wardrobe", "fridge")


def _spot_before_furniture(
    room: Room, reach_m: float, rng: np.random.Generator
) -> tuple[F64, float, Box] | None:
    """A free spot ``reach_m`` in front of a furniture face and the heading toward it: a
    forward fall from there ends with the head and hands against the furniture."""
    boxes = [b for b in room.furniture if b.kind in _STOPPING_FURNITURE and b.max_m[2] >= 0.35]
    for _ in range(60):
        if not boxes:
            return None
        box = boxes[int(rng.integers(len(boxes)))]
        lo, hi = np.array(box.min_m[:2]), np.array(box.max_m[:2])
        axis = int(rng.integers(2))
        sign = 1.0 if rng.random() < 0.5 else -1.0
        face = np.empty(2)
        face[axis] = hi[axis] if sign > 0 else lo[axis]
        other = 1 - axis
        face[other] = rng.uniform(
            lo[other] + 0.15 * (hi[other] - lo[other]), hi[other] - 0.15 * (hi[other] - lo[other])
        )
        normal = np.zeros(2)
        normal[axis] = sign
        xy = face + reach_m * normal
        # The whole path of the fall (start to just before the face) must be free floor.
        path = face[None, :] + np.linspace(0.35, reach_m, 5)[:, None] * normal[None, :]
        if bool(room.is_free_xy(path, 0.25).all()):
            return xy, float(np.arctan2(-normal[1], -normal[0])), box
    return None


def _start_spot(room: Room, event_xy: F64, rng: np.random.Generator) -> F64:
    best = room.random_free_xy(rng, margin_m=0.3)
    for _ in range(100):
        xy = room.random_free_xy(rng, margin_m=0.3)
        if np.hypot(*(xy - event_xy)) > max(2.2, np.hypot(*(best - event_xy))):
            best = xy
        if np.hypot(*(best - event_xy)) > 2.2:
            break
    return best


def _pad(script: Script, until_s: float, rng: np.random.Generator) -> None:
    """Extend the script to ``until_s`` in whatever posture it ends."""
    rest = until_s - script.duration_s
    if rest <= 0:
        return
    if script.posture == "upright":
        script.stand(rest + 0.1)
    elif script.posture == "seated":
        script.sit(rest + 0.1)
    else:
        script.lie(rest + 0.1, still=bool(rng.random() < 0.7))


def _seat(room: Room, kinds: tuple[str, ...]) -> Box | None:
    for kind in kinds:
        boxes = [b for b in room.boxes(kind) if b.surface_z_m is not None]
        if boxes:
            return boxes[0]
    return None


def _script_event(
    spec: SequenceSpec, room: Room, rng: np.random.Generator
) -> tuple[Script, float, F64, dict[str, Any]]:
    """The person's script, the event window start, the event spot and event metadata."""
    subject = spec.subject
    event_xy, heading = _event_spot(room, rng)
    act = spec.activity
    meta: dict[str, Any] = {}
    if spec.label == "fall" and spec.fall_style == "against_furniture":
        # Forward-falling kinds pitch toward the furniture, a backward fall away from it;
        # the head ends ~5 cm short of the face (0.42 H of pelvis travel plus 0.47 H of
        # trunk and head).
        reach = 0.92 * subject.stature_m
        found = _spot_before_furniture(room, reach, rng)
        if found is None:
            meta["substituted"] = "normal fall (no furniture to fall against)"
        else:
            event_xy, heading, box = found
            if act == "backward":
                heading = float(np.angle(np.exp(1j * (heading + np.pi))))
            meta["ends_against"] = box.kind
    seat = None
    if act in ("from_sitting", "sit_chair"):
        seat = _seat(room, ("chair", "armchair", "sofa", "toilet"))
    elif act in ("sit_sofa_fast", "sit_sofa"):
        seat = _seat(room, ("sofa", "armchair", "chair", "toilet"))
    bed = None
    if act == "lie_bed":
        bed = _seat(room, ("bed",))
    elif act == "lie_sofa":
        bed = _seat(room, ("sofa", "bed"))
    if seat is not None:
        event_xy = seat.usable_centre_xy_m + 0.6 * np.array(
            [np.cos(facing_into_room(room, seat)), np.sin(facing_into_room(room, seat))]
        )
    elif bed is not None:
        event_xy = bed.usable_centre_xy_m
    start = _start_spot(room, event_xy, rng)
    walk_heading = float(np.arctan2(*(event_xy - start)[::-1]))
    script = Script(start, walk_heading, subject=subject, seed=spec.seed)
    if np.hypot(*(event_xy - start)) < 2.0:
        script.stand(float(rng.uniform(0.8, 1.5)))

    if act == "walk":
        # The window sits in the middle of a walk across the room (with a turn).
        via = room.random_free_xy(rng, margin_m=0.4)
        script.walk_to(event_xy).walk_to(via)
        t0 = max(PRE_CONTEXT_S, 0.5 * script.duration_s - 0.5 * EVENT_WINDOW_S)
        script.walk_to(start)
        return script, t0, event_xy, meta

    if seat is None and bed is None:
        script.walk_to(event_xy).turn_to(heading).stand(float(rng.uniform(0.3, 1.0)))
    elif bed is not None:
        away = start - bed.usable_centre_xy_m
        script.walk_to(bed.usable_centre_xy_m + 0.6 * away / max(np.hypot(*away), 1e-6))
        script.stand(float(rng.uniform(0.3, 0.8)))
    if spec.label == "fall" and act == "from_sitting":
        if seat is None:
            raise ValueError(f"room {room.name} has no seat for a fall from sitting")
        script.sit_down(
            seat.usable_centre_xy_m, float(seat.surface_z_m or 0.45), facing_into_room(room, seat)
        )
        script.sit(float(rng.uniform(1.0, 2.0)))
    t_event = script.duration_s

    if spec.label == "fall":
        speed = "controlled" if spec.fall_style == "controlled" else None
        script.fall(spec.activity, speed=speed)  # type: ignore[arg-type]
        fall = script.events().falls[-1]
        t0 = fall.t_loss_of_balance_s - float(rng.uniform(0.3, 0.8))
        meta["fall"] = {
            "kind": fall.kind,
            "t_loss_of_balance_s": round(fall.t_loss_of_balance_s, 4),
            "t_drop_start_s": round(fall.t_drop_start_s, 4),
            "t_impact_s": round(fall.t_impact_s, 4),
            "t_rest_s": round(fall.t_rest_s, 4),
            "pelvis_impact_speed_mps": round(fall.pelvis_impact_speed_mps, 3),
            "pelvis_impact_speed_target_mps": round(fall.pelvis_impact_speed_target_mps, 3),
            "outcome": spec.fall_outcome,
            "style": spec.fall_style,
        }
        lie_s = float(rng.uniform(2.0, 3.5)) if spec.fall_outcome == "get_up" else 8.0
        script.lie(lie_s, still=bool(rng.random() < 0.6))
        if spec.fall_outcome == "get_up":
            script.get_up()
        return script, t0, event_xy, meta

    t0 = t_event - float(rng.uniform(0.2, 0.6))
    if act == "jump":
        script.jump()
        if rng.random() < 0.5:
            script.stand(float(rng.uniform(0.3, 0.6))).jump()
    elif act == "squat":
        script.squat()
    elif act == "bend":
        script.bend()
    elif act == "lie_floor":
        script.lie_down(
            event_xy + 0.3 * np.array([np.cos(heading), np.sin(heading)]), 0.0, kind="floor"
        )
        script.lie(4.0, still=bool(rng.random() < 0.5))
    elif act in ("lie_bed", "lie_sofa"):
        if bed is None:
            script.lie_down(event_xy, 0.0, kind="floor")
            meta["substituted"] = f"floor (room has no {'bed' if act == 'lie_bed' else 'sofa'})"
        else:
            script.lie_down(bed.usable_centre_xy_m, float(bed.surface_z_m or 0.55), kind="bed")
        script.lie(4.0, still=bool(rng.random() < 0.5))
    elif act in ("sit_chair", "sit_sofa_fast", "sit_sofa"):
        if seat is None:
            script.squat(hold_s=2.0)
            meta["substituted"] = "squat (room has no seat)"
        else:
            before = script.duration_s
            script.sit_down(
                seat.usable_centre_xy_m,
                float(seat.surface_z_m or 0.45),
                facing_into_room(room, seat),
            )
            t0 = max(before, script.duration_s - 2.4) - float(rng.uniform(0.1, 0.4))
            script.sit(4.0)
    else:
        raise ValueError(f"unknown non-fall activity {act!r}; allowed: {NON_FALL_ACTIVITIES}")
    return script, t0, event_xy, meta


def build_sequence(spec: SequenceSpec, config: EmfallConfig) -> tuple[Scene, dict[str, Any]]:
    """The scene of one sequence and its manifest metadata (event window, fall times …)."""
    if spec.label == "fall" and spec.activity not in FALL_KINDS:
        raise ValueError(f"fall activity must be one of {FALL_KINDS}; got {spec.activity!r}")
    family: SceneFamily = scene_family(spec.scene)
    rng = np.random.default_rng(spec.seed)
    room = make_room(family.room, np.random.default_rng([spec.seed, spec.room_variant]))
    if family.dark:
        # Low light changes behaviour, not radar physics: people move more cautiously.
        spec = dataclasses.replace(
            spec,
            subject=dataclasses.replace(
                spec.subject,
                walk_speed_mps=max(0.6, 0.8 * spec.subject.walk_speed_mps),
                tempo=min(2.0, 1.15 * spec.subject.tempo),
            ),
        )
    script, t0, event_xy, meta = _script_event(spec, room, rng)
    t0 = max(t0, 0.0)
    if t0 < PRE_CONTEXT_S:
        shift = PRE_CONTEXT_S - t0
        meta["context_shortfall_s"] = round(shift, 3)
    duration = t0 + EVENT_WINDOW_S + POST_CONTEXT_S
    _pad(script, duration + 0.2, rng)
    person = Person(0, spec.subject, script)

    radar_xy, yaw = place_radar(room, event_xy, rng)
    if family.occluder is not None:
        occ = occluder_between(family.occluder, radar_xy, event_xy, rng)
        room = dataclasses.replace(room, furniture=(*room.furniture, occ))
    mount = config.radar.mount
    frame_period_s = config.radar.frame_period_s
    radar = config.sim.radar
    setup = spec.setup
    if setup is not None:
        mount = MountConfig(
            height_m=setup.height_m,
            azimuth_tilt_deg=mount.azimuth_tilt_deg,
            elevation_tilt_deg=setup.tilt_deg,
            x_m=mount.x_m,
            y_m=mount.y_m,
        )
        frame_period_s = setup.frame_period_s
        radar = with_module(radar.with_profile(setup.profile), setup.module)
    if spec.robot_motion == "parked" or (setup is not None and setup.platform == "fixed"):
        platform = Platform.fixed(mount, float(radar_xy[0]), float(radar_xy[1]), yaw)
    else:
        back = radar_xy - 1.2 * np.array([np.cos(yaw), np.sin(yaw)])
        if not _free(room, back, 0.3):
            back = radar_xy - 0.4 * np.array([np.cos(yaw), np.sin(yaw)])
        speed = float(rng.uniform(0.25, 0.5))
        platform = Platform.on_path(
            mount, np.array([back, radar_xy]), speed, rng=np.random.default_rng(spec.seed + 1)
        )
    actors: list[Actor] = [person]
    pet = _pet(family, room, duration, rng)
    if pet is not None:
        actors.append(pet)
    scene = Scene(
        name=spec.seq_id,
        room=room,
        actors=tuple(actors),
        platform=platform,
        duration_s=duration,
        frame_period_s=frame_period_s,
        radar=radar,
        camera_visible=not family.dark,
        meta={"scene": family.name, "room": room.name},
    )
    meta.update(
        {
            "event_window_s": [round(t0, 4), round(t0 + EVENT_WINDOW_S, 4)],
            "event_xy": [round(float(v), 3) for v in event_xy],
            "radar_xy_yaw": [
                round(float(radar_xy[0]), 3),
                round(float(radar_xy[1]), 3),
                round(yaw, 4),
            ],
            "range_to_event_m": round(float(np.hypot(*(event_xy - radar_xy))), 3),
            "setup": {
                "platform": "robot" if setup is None else setup.platform,
                "height_m": round(mount.height_m, 3),
                "tilt_deg": round(mount.elevation_tilt_deg, 2),
                "frame_period_s": frame_period_s,
                "profile": radar.profile,
                "module": "isk" if setup is None else setup.module,
            },
            "occluder": family.occluder,
            "pet": family.pet if pet is not None else None,
            "dark": family.dark,
        }
    )
    return scene, meta


def _pet(
    family: SceneFamily, room: Room, duration_s: float, rng: np.random.Generator
) -> Actor | None:
    """The family's pet wandering about (None without one)."""
    if family.pet is None:
        return None
    from emfall.sim.pets.scripts import wandering_pet

    return wandering_pet(1, family.pet, room, duration_s, rng)
