"""Recordings with the statistics of real radars, drawn from tables, not from the simulator.

The physics simulator (:mod:`emfall.sim`) is the product's default data source, but a
detector tuned on it learns its shortcomings too (calibration.md table H: its fall is fainter
than a real one). This module is a second, independent yardstick: it draws fixed-radar
recordings whose *measured* statistics are those of real TI recordings, straight from the
tables in ``docs/calibration.md``, at any mount height, down-tilt, frame period and density:

- posture heights of the person's points (table D: mean point height standing 1.66 m, walking
  1.29, sitting 0.91, lying 0.22; per-point spread that makes a sparse cloud's per-frame mean
  jump by about 0.2 m while standing, with a heavy upper tail from elevation errors);
- descent kinematics (table E: a fall drops ≈ 88 % of the standing height in 0.8–1.6 s, 10–90 %;
  squats end at ≈ 0.73 m, bends at ≈ 1.03 m, a sit at ≈ 1.34 m of tracker height; tumbles of
  ≈ 0.5 s and slow, controlled falls of ≈ 2 s as the table's other sources report);
- the fall as the cloud sees it (table H: 3D People Tracking keeps 1.2–1.7 points a frame with
  about half the frames empty for two seconds after the drop, then a still person fades; TI's
  pose-and-fall firmware, ``profile="pose"``, keeps 4–5 points a frame on a lying person and
  gives more during the drop than standing);
- point rates while walking and sitting (table A: 4.3 points a frame walking with 23 % empty
  frames, 2.7 sitting with 33 % empty), Doppler never below one bin on 3D People Tracking,
  SNR 7–11 dB, 0.2 multipath points a frame near the person, and an empty room's false points
  at the leakage range and in the last range bins (table B);
- the radar's geometry: points are put in the sensor frame of the configured mount and their
  elevation is clipped at the field of view (±20° by default, caveat G), so a radar mounted high
  with no tilt cannot see a person lying near it, as a real one cannot;
- a track-only log (``source="track"``): TI's tracker output alone (TLV 1010 centroid position
  and velocity with a short lag, TLV 1012 ``max_z`` / ``min_z`` following table E's tracker
  heights), no points; a fallen person's target is kept for a random 3–40 s, as gtrack's static
  state does.

What this is not: a radar model. Nothing here comes from the simulator's scattering, so the
same numbers on both yardsticks mean something; and nothing is tuned on real recordings (the
tables are published aggregate statistics). Activities: :data:`FALLS` (fast, slow, tumble) and
:data:`NEGATIVES` (sit on a chair, drop onto a sofa, squat, bend, lie down in bed, lie down on
the floor on purpose, walk). Every recording is a pure function of its :class:`RealisticCase`.

``benchmarks/realistic.py`` runs ``Pipeline`` over a grid of them, as the contract calls it.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from emfall.config import EmfallConfig
from emfall.geometry import RadarMount, invert_transform
from emfall.types import (
    HEIGHT_DTYPE,
    POINT_DTYPE,
    TRACK_DTYPE,
    FallEvent,
    RadarFrame,
    readonly,
)

__all__ = [
    "ACTIVITIES",
    "ALL_ACTIVITIES",
    "EXTRA_FALLS",
    "FALLS",
    "NEGATIVES",
    "CaseResult",
    "RealisticCase",
    "Recording",
    "make_recording",
    "realistic_config",
    "run_case",
    "score_events",
]

F64 = NDArray[np.float64]
Profile = Literal["3dpt", "pose", "lowpower"]
Source = Literal["points", "track"]

#: Fall activities (10–90 % descent time range in s).
FALLS: dict[str, tuple[float, float]] = {
    "fall_fast": (0.8, 1.6),
    "fall_tumble": (0.4, 0.7),
    "fall_slow": (1.7, 2.4),
}
#: Non-fall activities, hard ones included.
NEGATIVES: tuple[str, ...] = (
    "sit_chair",
    "sit_sofa",
    "squat",
    "bend",
    "lie_bed",
    "lie_floor",
    "walk",
)
ACTIVITIES: tuple[str, ...] = (*FALLS, *NEGATIVES)
#: Opt-in extra falls (kept out of :data:`ACTIVITIES` so the default grid stays as it was):
#: a fall in mid-stride, with no standing pause before it.
EXTRA_FALLS: dict[str, tuple[float, float]] = {"fall_walking": (0.6, 1.3)}
ALL_ACTIVITIES: tuple[str, ...] = (*ACTIVITIES, *EXTRA_FALLS)

#: An event confirmed this long before the impact is not a detection of it (s).
EARLY_SLACK_S = 0.5

# Point rates (mean points a frame, share of empty frames) per profile and phase.
_RATES: dict[str, dict[str, tuple[float, float]]] = {
    "3dpt": {
        "walk": (4.3, 0.23),
        "stand": (1.3, 0.40),
        "move": (2.7, 0.33),  # sitting down, squatting, bending: the body moving in place
        "drop": (1.8, 0.30),  # during a fall: no dip (table H)
        "settle": (1.4, 0.50),  # 0.3-2.3 s after the drop (table H: 1.16-1.66, ~50 % empty)
        "still": (0.25, 0.85),  # a still person fades (table A: <= 1 a frame after 2 s)
    },
    "pose": {
        "walk": (7.5, 0.02),
        "stand": (6.7, 0.02),
        "move": (7.0, 0.02),
        "drop": (9.8, 0.01),
        "settle": (4.5, 0.01),
        "still": (4.4, 0.01),
    },
    # An IWRL6432 in its low-power people-tracking configuration: 1-5 points a frame, but
    # slow and still targets are kept as in the pose-and-fall firmware (no Doppler-bin cut).
    "lowpower": {
        "walk": (3.0, 0.08),
        "stand": (2.2, 0.15),
        "move": (2.5, 0.12),
        "drop": (3.4, 0.08),
        "settle": (1.8, 0.20),
        "still": (1.4, 0.25),
    },
}


@dataclass(frozen=True, slots=True)
class RealisticCase:
    """One recording: an activity seen by a fixed radar.

    Attributes
    ----------
    activity
        One of :data:`ALL_ACTIVITIES` (:data:`ACTIVITIES` plus :data:`EXTRA_FALLS`).
    height_m, tilt_deg
        Radar mount height above the floor and down-tilt.
    frame_period_s
        Frame period (s).
    profile
        ``"3dpt"`` (IWR6843 3D People Tracking, sparse), ``"pose"`` (IWRL6432 pose-and-fall,
        a lying person stays visible) or ``"lowpower"`` (IWRL6432 at 1-5 points a frame,
        still people kept).
    source
        ``"points"`` (the point cloud, no radar tracks) or ``"track"`` (TLV 1010/1012 only).
    seed
        Everything random about the person, the place and the noise.
    elevation_fov_deg
        Half elevation field of view; points beyond it are reported at its edge.
    """

    activity: str
    height_m: float = 1.7
    tilt_deg: float = 8.0
    frame_period_s: float = 0.055
    profile: Profile = "3dpt"
    source: Source = "points"
    seed: int = 0
    elevation_fov_deg: float = 20.0

    @property
    def is_fall(self) -> bool:
        return self.activity in FALLS or self.activity in EXTRA_FALLS

    @property
    def name(self) -> str:
        return (
            f"{self.activity}-h{self.height_m:g}-t{self.tilt_deg:g}-p{self.frame_period_s:g}"
            f"-{self.profile}-{self.source}-s{self.seed}"
        )


@dataclass(frozen=True, slots=True)
class Recording:
    """The frames of one case and its ground truth."""

    case: RealisticCase
    frames: tuple[RadarFrame, ...]
    #: Impact time (s): the end of the descent (NaN for a non-fall).
    t_impact_s: float
    #: Truth per frame: mean point height the person was drawn with (m).
    height_m: F64


@dataclass(frozen=True, slots=True)
class CaseResult:
    """What the pipeline made of one recording."""

    case: RealisticCase
    caught: bool
    false_alarm: bool
    events: int
    latency_s: float


# ----------------------------------------------------------------------------- trajectories


def _smoothstep(u: F64) -> F64:
    u = np.clip(u, 0.0, 1.0)
    return u * u * (3.0 - 2.0 * u)


@dataclass(slots=True)
class _Segment:
    """A change of posture from ``t0`` over ``dur`` seconds."""

    t0: float
    dur: float
    h_to: float  # mean point height at the end (m)
    top_to: float  # tracker top height at the end (m)
    phase: str  # rate phase during the change
    hold_phase: str  # rate phase after it


def _profile(
    t: F64, start_h: float, start_top: float, segments: Sequence[_Segment]
) -> tuple[F64, F64, F64]:
    """Mean point height, tracker top height and d(height)/dt at ``t``."""
    h = np.full_like(t, start_h)
    top = np.full_like(t, start_top)
    h_prev, top_prev = start_h, start_top
    for seg in segments:
        s = _smoothstep((t - seg.t0) / seg.dur)
        h = np.where(t >= seg.t0, h_prev + (seg.h_to - h_prev) * s, h)
        top = np.where(t >= seg.t0, top_prev + (seg.top_to - top_prev) * s, top)
        h_prev, top_prev = seg.h_to, seg.top_to
    dh = np.gradient(h, t) if t.size > 1 else np.zeros_like(t)
    return h, top, dh


def _down_hold_up(
    segments: list[_Segment],
    h_stand: float,
    top_stand: float,
    t0: float,
    down_s: float,
    h_to: float,
    top_to: float,
    down_phase: str,
    up_after_s: float,
    rise_s: float,
) -> float:
    """Append "go down over ``down_s``, get up ``up_after_s`` after ``t0`` over ``rise_s``"
    (sit, squat, bend) to ``segments``; returns the recording's end, 4 s after standing."""
    segments.append(_Segment(t0, down_s, h_to, top_to, down_phase, "hold"))
    t_up = t0 + up_after_s
    segments.append(_Segment(t_up, rise_s, h_stand, top_stand, "move", "stand"))
    return t_up + 4.0


def _phase_of(
    t: F64, walk_end: float, segments: Sequence[_Segment], still_after: float
) -> list[str]:
    """The point-rate phase of every frame."""
    out: list[str] = []
    for ti in t:
        if ti < walk_end:
            out.append("walk")
            continue
        phase = "stand"
        since = ti - walk_end
        for seg in segments:
            if ti >= seg.t0 + seg.dur:
                phase = seg.hold_phase
                since = ti - (seg.t0 + seg.dur)
            elif ti >= seg.t0:
                phase = seg.phase
                since = 0.0
        if (phase == "settle" and since > 2.0) or (
            phase in ("stand", "hold") and since > still_after
        ):
            phase = "still"
        elif phase == "hold":
            phase = "move"
        out.append(phase)
    return out


# ----------------------------------------------------------------------------- the recording


def make_recording(case: RealisticCase) -> Recording:
    """Draw the frames of ``case`` (deterministic for the case)."""
    if case.activity not in ALL_ACTIVITIES:
        raise ValueError(f"unknown activity {case.activity!r}; expected one of {ALL_ACTIVITIES}")
    key = [
        case.seed,
        ALL_ACTIVITIES.index(case.activity),
        round(case.height_m * 100),
        round(case.tilt_deg * 10),
        round(case.frame_period_s * 1000),
        {"3dpt": 0, "pose": 1, "lowpower": 2}[case.profile],
    ]
    rng = np.random.default_rng(key)
    dt = case.frame_period_s

    # The person: standing mean point height, head (tracker top) and lying heights.
    h_stand = rng.uniform(1.35, 1.70)
    top_stand = min(h_stand + rng.uniform(0.08, 0.22), 1.85)
    h_walk = 0.80 * h_stand
    h_lie = rng.uniform(0.15, 0.32)

    # The place: the activity spot 2-4.5 m out, within +-35 deg of boresight; walk in from
    # farther away.
    r_spot = rng.uniform(2.0, 4.5)
    az_spot = math.radians(rng.uniform(-35.0, 35.0))
    spot = np.array([r_spot * math.cos(az_spot), r_spot * math.sin(az_spot)])
    heading = rng.uniform(-math.pi, math.pi)
    walk_speed = rng.uniform(0.7, 1.2)
    walk_s = rng.uniform(2.5, 4.0)
    start = spot - walk_speed * walk_s * np.array([math.cos(heading), math.sin(heading)])
    # keep the walk-in inside 1.2-6 m range
    rs = float(np.hypot(*start))
    if rs > 6.0 or rs < 1.2:
        start = spot * (1.0 + walk_speed * walk_s / max(r_spot, 1e-6))
        if float(np.hypot(*start)) > 6.0:
            start = spot * (6.0 / float(np.hypot(*start)))
    t_walk_end = walk_s
    t_act = t_walk_end + rng.uniform(1.5, 3.0)
    if case.activity in EXTRA_FALLS:  # falling in mid-stride: no standing pause
        t_act = t_walk_end

    segments: list[_Segment] = []
    fall_dir = rng.uniform(-math.pi, math.pi)
    travel = 0.0  # horizontal travel of the centroid during the activity (m)
    t_impact = float("nan")
    lying_axis = None
    if case.is_fall:
        lo, hi = {**FALLS, **EXTRA_FALLS}[case.activity]
        t1090 = rng.uniform(lo, hi)
        dur = t1090 / 0.608  # smoothstep: 10-90 % takes 0.608 of the whole change
        segments.append(
            _Segment(t_act, dur, h_lie, h_lie + rng.uniform(0.08, 0.18), "drop", "settle")
        )
        t_impact = t_act + dur
        travel = rng.uniform(0.4, 0.9)
        lying_axis = fall_dir
        t_end = t_impact + rng.uniform(10.0, 14.0)
        if rng.random() < 0.25:  # some get up again after a while
            t_up = t_impact + rng.uniform(6.0, 9.0)
            segments.append(
                _Segment(t_up, rng.uniform(2.0, 3.5), h_stand, top_stand, "move", "stand")
            )
            t_end = t_up + 7.0
    else:
        act = case.activity
        if act == "sit_chair":
            t_end = _down_hold_up(
                segments,
                h_stand,
                top_stand,
                t_act,
                0.86 / 0.608,
                0.91 * h_stand / 1.66,
                1.34 * top_stand / 1.76,
                "move",
                1.4 + rng.uniform(4.0, 8.0),
                1.6,
            )
        elif act == "sit_sofa":  # dropping onto a low sofa: fast and deep
            t_end = _down_hold_up(
                segments,
                h_stand,
                top_stand,
                t_act,
                rng.uniform(0.45, 0.7) / 0.608,
                rng.uniform(0.62, 0.78),
                rng.uniform(1.05, 1.2),
                "drop",
                1.0 + rng.uniform(5.0, 8.0),
                1.8,
            )
        elif act == "squat":
            t_end = _down_hold_up(
                segments,
                h_stand,
                top_stand,
                t_act,
                1.09 / 0.608,
                rng.uniform(0.50, 0.70),
                0.73 * top_stand / 1.72,
                "move",
                1.8 + rng.uniform(1.0, 4.0),
                1.5,
            )
        elif act == "bend":
            t_end = _down_hold_up(
                segments,
                h_stand,
                top_stand,
                t_act,
                0.92 / 0.608,
                rng.uniform(0.85, 1.05),
                1.03 * top_stand / 1.72,
                "move",
                1.5 + rng.uniform(1.0, 3.0),
                1.4,
            )
        elif act == "lie_bed":  # sit on the bed's edge, then lie back on it
            segments.append(
                _Segment(
                    t_act, 1.4, rng.uniform(0.78, 0.92), rng.uniform(1.15, 1.3), "move", "hold"
                )
            )
            t_lie = t_act + 1.4 + rng.uniform(1.5, 3.0)
            segments.append(
                _Segment(
                    t_lie,
                    rng.uniform(1.8, 2.8),
                    rng.uniform(0.52, 0.68),
                    rng.uniform(0.65, 0.8),
                    "move",
                    "hold",
                )
            )
            travel = rng.uniform(0.3, 0.7)
            lying_axis = fall_dir
            t_end = t_lie + rng.uniform(10.0, 14.0)
        elif act == "lie_floor":  # kneel, hands and knees, lie down: staged and slow
            segments.append(
                _Segment(
                    t_act,
                    rng.uniform(1.3, 2.0),
                    rng.uniform(0.55, 0.7),
                    rng.uniform(0.85, 1.0),
                    "move",
                    "hold",
                )
            )
            t2 = t_act + 2.0 + rng.uniform(0.8, 1.5)
            segments.append(
                _Segment(
                    t2,
                    rng.uniform(1.2, 1.8),
                    rng.uniform(0.35, 0.45),
                    rng.uniform(0.5, 0.65),
                    "move",
                    "hold",
                )
            )
            t3 = t2 + 1.8 + rng.uniform(0.5, 1.2)
            segments.append(
                _Segment(t3, rng.uniform(1.2, 2.0), h_lie, h_lie + 0.12, "move", "hold")
            )
            travel = rng.uniform(0.4, 0.8)
            lying_axis = fall_dir
            t_end = t3 + 2.0 + rng.uniform(8.0, 12.0)
        elif act == "walk":
            t_end = t_act + rng.uniform(10.0, 14.0)
        else:  # pragma: no cover - guarded above
            raise ValueError(act)

    t = np.arange(0.0, t_end, dt)
    n = t.size
    h, top, dh = _profile(t, h_stand, top_stand, segments)
    # walking: the heights of a walking person, then standing before the activity
    walking = t < t_walk_end
    if case.activity == "walk":
        walking = walking | (t >= t_act)
    blend = np.clip((t - t_walk_end) / 0.6, 0.0, 1.0)
    h = np.where(walking, h_walk, h_walk + (h - h_walk) * blend)
    dh = np.gradient(h, t) if n > 1 else np.zeros(n)
    phases = _phase_of(t, t_walk_end, segments, still_after=rng.uniform(3.0, 6.0))

    # Horizontal centre of the person.
    centre = np.zeros((n, 2))
    u = np.clip(t / t_walk_end, 0.0, 1.0)
    centre[:] = start + (spot - start) * u[:, None]
    if case.activity == "walk":
        # keep walking: waypoints around the room
        pts = [spot]
        for _ in range(6):
            r = rng.uniform(1.5, 5.0)
            a = math.radians(rng.uniform(-40.0, 40.0))
            pts.append(np.array([r * math.cos(a), r * math.sin(a)]))
        pos = spot.copy()
        k = 1
        for j in np.nonzero(t >= t_act)[0]:
            d = pts[k] - pos
            dist = float(np.hypot(*d))
            step = walk_speed * dt
            if dist < step:
                k = k + 1 if k + 1 < len(pts) else 1
            else:
                pos = pos + d / dist * step
            centre[j] = pos
        phases = ["walk" if w else p for w, p in zip(walking, phases, strict=True)]
    if travel > 0.0 and segments:
        first = segments[0]
        frac = _smoothstep(
            (t - first.t0) / (first.dur if case.is_fall else sum(s.dur for s in segments))
        )
        centre = centre + travel * frac[:, None] * np.array(
            [math.cos(fall_dir), math.sin(fall_dir)]
        )
    # gentle sway while standing / sitting
    centre = centre + rng.normal(0.0, 0.02, size=(n, 2))
    vel_xy: F64 = np.asarray(np.gradient(centre, t, axis=0)) if n > 1 else np.zeros((n, 2))
    # lying along the fall direction: low on the floor, or on the bed once lying back
    lying = h < 0.45
    if case.activity == "lie_bed":
        lying = lying | (t >= segments[-1].t0 + 0.5 * segments[-1].dur)

    mount = RadarMount(height_m=case.height_m, elevation_tilt_deg=case.tilt_deg)
    T_SW = invert_transform(mount.T_RS)
    rates = _RATES[case.profile]
    fov = math.radians(case.elevation_fov_deg)

    frames: list[RadarFrame] = []
    track_z = float(h[0])
    track_xy = centre[0].copy()
    keep_track_s = rng.uniform(3.0, 40.0)
    track_alloc_t = rng.uniform(0.4, 1.0)
    for i in range(n):
        mean, empty = rates[phases[i]]
        pts_w = _person_points(rng, mean, empty, centre[i], h[i], lying[i], lying_axis)
        vel = np.array([vel_xy[i, 0], vel_xy[i, 1], dh[i]])
        walking_now = phases[i] == "walk"
        if case.source == "points":
            xyz_s = _to_sensor(pts_w, T_SW)
            xyz_s = _clip_elevation(xyz_s, fov)
            los = xyz_s / np.maximum(np.linalg.norm(xyz_s, axis=1, keepdims=True), 1e-6)
            v_s = T_SW[:3, :3] @ vel
            dop = los @ v_s + rng.normal(0.0, 0.5 if walking_now else 0.12, size=los.shape[0])
            extra = _clutter(rng, centre[i])
            xyz_c = (
                _clip_elevation(_to_sensor(extra[0], T_SW), fov)
                if extra[0].size
                else np.zeros((0, 3))
            )
            frames.append(
                _points_frame(rng, i, t[i], dt, xyz_s, dop, xyz_c, extra[1], case.profile)
            )
        else:
            # TI's tracker: a lagged centroid, allocated shortly after the person shows up,
            # kept a while after a fall; one target.
            alpha = min(1.0, dt / 0.15)
            track_z += alpha * (float(h[i]) - track_z)
            track_xy += alpha * (centre[i] - track_xy)
            present = t[i] >= track_alloc_t
            if case.is_fall and t[i] > t_impact + keep_track_s and h[i] < 0.6:
                present = False
            if present:
                p_w = np.array([track_xy[0], track_xy[1], track_z]) + rng.normal(0.0, 0.03, 3)
                frames.append(
                    _track_frame(
                        i,
                        t[i],
                        dt,
                        T_SW,
                        p_w,
                        vel,
                        top[i] + rng.normal(0.0, 0.05),
                        max(0.0, 0.15 * h[i] + rng.normal(0.0, 0.05)),
                    )
                )
            else:
                frames.append(_track_frame(i, t[i], dt, T_SW, None, vel, 0.0, 0.0))
    return Recording(case, tuple(frames), t_impact, h)


def _person_points(
    rng: np.random.Generator,
    mean: float,
    empty: float,
    centre: F64,
    h: float,
    lying: bool,
    axis: float | None,
) -> F64:
    """World points of the person this frame (table D spreads, table A/H rates)."""
    if rng.random() < empty:
        return np.zeros((0, 3))
    lam = max(mean / (1.0 - empty) - 1.0, 0.0)
    k = 1 + int(rng.poisson(lam))
    # vertical spread: 0.08 m lying .. 0.40 m standing, plus a heavy upper tail
    sigma = 0.08 + 0.32 * min(max((h - 0.2) / 1.45, 0.0), 1.0)
    z = h + rng.normal(0.0, sigma, k)
    tail = rng.random(k) < 0.06
    z[tail] += np.abs(rng.normal(0.0, 0.6, int(tail.sum())))
    z = np.clip(z, 0.0, 2.6)
    if lying and axis is not None:
        along = rng.uniform(-0.8, 0.8, k)
        across = rng.normal(0.0, 0.12, k)
        ca, sa = math.cos(axis), math.sin(axis)
        x = centre[0] + along * ca - across * sa
        y = centre[1] + along * sa + across * ca
    else:
        x = centre[0] + rng.normal(0.0, 0.15, k)
        y = centre[1] + rng.normal(0.0, 0.15, k)
    return np.stack([x, y, z], axis=1)


def _clutter(rng: np.random.Generator, centre: F64) -> tuple[F64, int]:
    """Multipath near the person (table A) and an empty room's false points (table B).

    Returns the multipath points in the world frame and the number of leakage / far-bin
    points to add in the sensor frame.
    """
    m = int(rng.poisson(0.2))
    if m:
        ang = rng.uniform(-math.pi, math.pi, m)
        r = rng.uniform(1.0, 2.0, m)
        pts = np.stack(
            [centre[0] + r * np.cos(ang), centre[1] + r * np.sin(ang), rng.uniform(0.0, 2.2, m)],
            axis=1,
        )
    else:
        pts = np.zeros((0, 3))
    return pts, int(rng.poisson(1.2))


def _to_sensor(pts_w: F64, T_SW: F64) -> F64:
    if pts_w.shape[0] == 0:
        return np.zeros((0, 3))
    out: F64 = pts_w @ T_SW[:3, :3].T + T_SW[:3, 3]
    return out


def _clip_elevation(xyz: F64, fov: float) -> F64:
    """Points beyond the elevation field of view are reported at its edge (caveat G)."""
    if xyz.shape[0] == 0:
        return xyz
    r = np.linalg.norm(xyz, axis=1)
    horiz = np.hypot(xyz[:, 0], xyz[:, 1])
    el = np.arctan2(xyz[:, 2], horiz)
    az = np.arctan2(xyz[:, 0], xyz[:, 1])
    el = np.clip(el, -fov, fov)
    out = np.empty_like(xyz)
    out[:, 0] = r * np.cos(el) * np.sin(az)
    out[:, 1] = r * np.cos(el) * np.cos(az)
    out[:, 2] = r * np.sin(el)
    return out


def _points_frame(
    rng: np.random.Generator,
    i: int,
    t: float,
    dt: float,
    xyz: F64,
    dop: F64,
    xyz_clutter: F64,
    n_false: int,
    profile: str,
) -> RadarFrame:
    k = xyz.shape[0]
    m = xyz_clutter.shape[0]
    pts = np.zeros(k + m + n_false, dtype=POINT_DTYPE)
    if k:
        if profile == "3dpt":  # no point slower than one Doppler bin survives clutter removal
            small = np.abs(dop) < 0.07
            dop = np.where(small, np.where(dop < 0, -1.0, 1.0) * rng.uniform(0.07, 0.15, k), dop)
        pts["x"][:k], pts["y"][:k], pts["z"][:k] = xyz[:, 0], xyz[:, 1], xyz[:, 2]
        pts["doppler"][:k] = dop
        pts["snr"][:k] = np.maximum(rng.normal(9.0, 2.0, k), 5.2)
    if m:
        sl = slice(k, k + m)
        pts["x"][sl], pts["y"][sl], pts["z"][sl] = (
            xyz_clutter[:, 0],
            xyz_clutter[:, 1],
            xyz_clutter[:, 2],
        )
        cdop = np.asarray(rng.normal(0.0, 0.6, m), dtype=np.float64)
        if profile == "3dpt":
            cdop = np.where(np.abs(cdop) < 0.07, np.where(cdop < 0, -0.07, 0.07), cdop)
        pts["doppler"][sl] = cdop
        pts["snr"][sl] = rng.uniform(5.2, 8.0, m)
    if n_false:
        sl = slice(k + m, k + m + n_false)
        near = rng.random(n_false) < 0.5
        r = np.where(near, rng.uniform(0.2, 0.32, n_false), rng.uniform(6.9, 7.15, n_false))
        az = rng.uniform(-1.0, 1.0, n_false)
        el = rng.uniform(-0.3, 0.3, n_false)
        pts["x"][sl] = r * np.cos(el) * np.sin(az)
        pts["y"][sl] = r * np.cos(el) * np.cos(az)
        pts["z"][sl] = r * np.sin(el)
        speed = 0.07 + np.abs(rng.normal(2.1, 0.8, n_false))
        pts["doppler"][sl] = rng.choice([-1.0, 1.0], n_false) * speed
        pts["snr"][sl] = np.maximum(rng.normal(5.3, 0.3, n_false), 5.0)
    pts["noise"] = np.nan
    pts["track_id"] = -1
    return RadarFrame(frame_number=i, timestamp_s=float(t), points=pts, frame_period_s=dt)


def _track_frame(
    i: int,
    t: float,
    dt: float,
    T_SW: F64,
    p_w: F64 | None,
    v_w: F64,
    max_z: float,
    min_z: float,
) -> RadarFrame:
    if p_w is None:
        return RadarFrame(frame_number=i, timestamp_s=float(t), frame_period_s=dt)
    rows = np.zeros(1, dtype=TRACK_DTYPE)
    p = T_SW[:3, :3] @ p_w + T_SW[:3, 3]
    v = T_SW[:3, :3] @ v_w
    rows["tid"] = 0
    rows["x"], rows["y"], rows["z"] = p
    rows["vx"], rows["vy"], rows["vz"] = v
    rows["confidence"] = 1.0
    hts = np.zeros(1, dtype=HEIGHT_DTYPE)
    hts[0] = (0, max(max_z, 0.05), max(min_z, 0.0))
    return RadarFrame(
        frame_number=i,
        timestamp_s=float(t),
        tracks=readonly(rows),
        heights=readonly(hts),
        frame_period_s=dt,
    )


# ----------------------------------------------------------------------------- running it


def realistic_config(
    base: EmfallConfig,
    case: RealisticCase,
    *,
    set_period: bool = True,
    set_source: bool = True,
) -> EmfallConfig:
    """``base`` with the case's fixed mount, frame period and (track-only) source set, as a
    user of a fixed radar sets them.

    ``set_period=False`` keeps ``base``'s frame period and ``set_source=False`` its
    perception source (the default ``auto``): a user who only enters the mount.
    """
    mount = dataclasses.replace(
        base.radar.mount,
        height_m=case.height_m,
        elevation_tilt_deg=case.tilt_deg,
        azimuth_tilt_deg=0.0,
        x_m=0.0,
        y_m=0.0,
    )
    period = case.frame_period_s if set_period else base.radar.frame_period_s
    radar = dataclasses.replace(base.radar, mount=mount, frame_period_s=period)
    cfg = dataclasses.replace(base, radar=radar)
    if case.source == "track" and set_source:
        cfg = dataclasses.replace(
            cfg, perception=dataclasses.replace(cfg.perception, source="radar")
        )
    return cfg


def score_events(case: RealisticCase, t_impact_s: float, events: Iterable[FallEvent]) -> CaseResult:
    """Caught / false alarm / latency of one recording's fall events."""
    falls = [e for e in events if e.kind == "fall"]
    if case.is_fall:
        hits = [e for e in falls if e.t_confirmed_s >= t_impact_s - EARLY_SLACK_S]
        lat = hits[0].t_confirmed_s - t_impact_s if hits else float("nan")
        return CaseResult(case, bool(hits), False, len(falls), float(lat))
    return CaseResult(case, False, bool(falls), len(falls), float("nan"))


def run_case(
    case: RealisticCase,
    base: EmfallConfig,
    *,
    set_period: bool = True,
    set_source: bool = True,
) -> CaseResult:
    """Draw ``case`` and run it through ``Pipeline`` as the contract calls it.

    With ``set_period=False`` the frames carry no frame period (as decoded TI frames do not)
    and the config keeps ``base``'s; ``set_source`` as in :func:`realistic_config`.
    """
    from emfall.pipeline import Pipeline

    rec = make_recording(case)
    pipe = Pipeline.from_config(
        realistic_config(base, case, set_period=set_period, set_source=set_source)
    )
    events: list[FallEvent] = []
    for frame in rec.frames:
        if not set_period:
            frame = dataclasses.replace(frame, frame_period_s=None)
        events.extend(pipe.step(frame, None).events)
    return score_events(case, rec.t_impact_s, events)
