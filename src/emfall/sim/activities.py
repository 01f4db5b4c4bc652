"""Procedural human activities: pose-parameter trajectories as functions of time.

Every activity is a :class:`Clip`: a duration, a vectorised function from local time
``(T,)`` to pose parameters ``(T, N_PARAMS)`` (see ``emfall.sim.body.P``) and, for falls,
phase boundaries. Each builder starts exactly from the pose it is given (the end of the
previous clip), so a chain of clips is continuous in position; joint velocities follow by
finite differences of the pose. Falls are built in ``emfall.sim.falls``.

Numbers (radar-facts.md §4 and the literature it cites): walking 0.6–1.4 m/s at 1.8–2.0
steps/s with the swing foot reaching 3–4 m/s; sit down 1.5–2.5 s, stand up 1.7–2.3 s
(Arch Phys Med Rehabil 1993); lying down 2–5 s, on a bed the body ends at the mattress
(0.45–0.6 m), on the floor at 0.1–0.2 m; a 30 cm jump lands at about 2.4 m/s.

Height used for the calibration of table E (calibration.md): ``top_z``, the highest body
surface point above the floor (``emfall.sim.body.Body.top_z``, ``ObjectTruth.top_z``). Its
standing and settled levels match the table's radar-tracker heights (1.76 m standing, about
1.34 m seated, 0.73 m squatting, 1.03 m bent, 0.30 m lying after a fall);
:func:`measure_descent` computes the drop and the 10–90 % descent time the same way for
simulated and real series.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from emfall.sim.body import N_PARAMS, BodyDims, P, forward_kinematics, neutral_pose
from emfall.sim.truth import FallPhase

__all__ = [
    "Clip",
    "DescentStats",
    "FallTimes",
    "Keys",
    "Posture",
    "bend",
    "get_up",
    "hold",
    "jump",
    "lie",
    "lie_down",
    "measure_descent",
    "root_height",
    "seated_pose",
    "sit",
    "sit_down",
    "squat",
    "stand",
    "stand_up",
    "support_height",
    "turn",
    "walk",
]

F64 = NDArray[np.float64]
Posture = Literal["upright", "seated", "lying"]
PoseFn = Callable[[F64], F64]

_DEG = np.pi / 180.0


@dataclass(frozen=True, slots=True)
class FallTimes:
    """Event times of one fall (s, on the clock of whoever holds it: clip or script).

    ``t_loss_of_balance_s`` → ``t_drop_start_s`` is the pre-fall phase, ``t_drop_start_s``
    → ``t_impact_s`` the descent ("drop", the pelvis going down), ``t_impact_s`` →
    ``t_rest_s`` the impact (the upper body lands), then post-fall.
    """

    kind: str
    t_loss_of_balance_s: float
    t_drop_start_s: float
    t_impact_s: float
    t_rest_s: float
    pelvis_impact_speed_mps: float

    def shifted(self, dt_s: float) -> FallTimes:
        """The same fall with every time shifted by ``dt_s``."""
        return FallTimes(
            self.kind,
            self.t_loss_of_balance_s + dt_s,
            self.t_drop_start_s + dt_s,
            self.t_impact_s + dt_s,
            self.t_rest_s + dt_s,
            self.pelvis_impact_speed_mps,
        )


@dataclass(frozen=True, slots=True, eq=False)
class Clip:
    """One activity: ``params(t)`` for local times ``0 <= t <= duration_s``.

    Attributes
    ----------
    activity
        Name, e.g. ``"walk"``, ``"sit_down"``, ``"fall_forward"``.
    duration_s
        Length (s).
    fn
        Local times ``(T,)`` → pose parameters ``(T, N_PARAMS)``.
    posture_end
        Posture at the end (what the next activity may start from).
    phases
        ``(local start time, phase)`` pairs in time order; before the first, and when
        empty, the phase is ``default_phase``.
    default_phase
        Fall phase outside ``phases`` (``"post_fall"`` for a lie after a fall, …).
    fall
        Event times (local) when the clip is a fall.
    """

    activity: str
    duration_s: float
    fn: PoseFn
    posture_end: Posture
    phases: tuple[tuple[float, FallPhase], ...] = ()
    default_phase: FallPhase = "none"
    fall: FallTimes | None = None

    def params(self, t_s: F64) -> F64:
        """``(T, N_PARAMS)`` pose parameters at local times ``t_s`` ``(T,)`` (clipped)."""
        return self.fn(np.clip(np.asarray(t_s, dtype=np.float64), 0.0, self.duration_s))

    def end_pose(self) -> F64:
        """``(N_PARAMS,)`` pose at the end of the clip."""
        out: F64 = self.params(np.array([self.duration_s]))[0]
        return out

    def phase_at(self, t_s: float) -> FallPhase:
        """Fall phase at local time ``t_s``."""
        phase = self.default_phase
        for start, name in self.phases:
            if t_s >= start:
                phase = name
        return phase

    def with_default_phase(self, phase: FallPhase) -> Clip:
        """This clip labelled ``phase`` throughout (e.g. a lie after a fall)."""
        return Clip(self.activity, self.duration_s, self.fn, self.posture_end, (), phase)


class Keys:
    """Smooth interpolation through key poses (shape-preserving cubic Hermite).

    Slopes are zero at the first and last key (clips start and end at rest) and at local
    extrema, and the Fritsch–Carlson harmonic mean elsewhere, so the motion passes through
    intermediate keys without stopping and never overshoots them.

    Parameters
    ----------
    times_s
        ``(K,)`` strictly increasing key times (s).
    poses
        ``(K, N_PARAMS)`` key poses.
    """

    def __init__(self, times_s: F64 | list[float], poses: F64 | list[F64]) -> None:
        t = np.asarray(times_s, dtype=np.float64)
        v = np.asarray(poses, dtype=np.float64)
        if t.ndim != 1 or t.shape[0] < 2 or np.any(np.diff(t) <= 0):
            raise ValueError(f"Keys.times_s must be >= 2 strictly increasing times; got {t}")
        if v.shape != (t.shape[0], N_PARAMS):
            raise ValueError(
                f"Keys.poses must have shape ({t.shape[0]}, {N_PARAMS}); got {v.shape}"
            )
        h = np.diff(t)
        d = np.diff(v, axis=0) / h[:, None]
        m = np.zeros_like(v)
        if t.shape[0] > 2:
            d0, d1 = d[:-1], d[1:]
            w1 = (2.0 * h[1:] + h[:-1])[:, None]
            w2 = (h[1:] + 2.0 * h[:-1])[:, None]
            same = d0 * d1 > 0
            with np.errstate(divide="ignore", invalid="ignore"):
                hm = (w1 + w2) / (w1 / d0 + w2 / d1)
            m[1:-1] = np.where(same, hm, 0.0)
        self._t, self._v, self._m, self._h = t, v, m, h

    def __call__(self, t_s: F64) -> F64:
        t = np.clip(t_s, self._t[0], self._t[-1])
        i = np.clip(np.searchsorted(self._t, t, side="right") - 1, 0, self._h.shape[0] - 1)
        h = self._h[i][:, None]
        u = ((t - self._t[i]) / self._h[i])[:, None]
        u2, u3 = u * u, u * u * u
        h00 = 2 * u3 - 3 * u2 + 1
        h10 = u3 - 2 * u2 + u
        h01 = -2 * u3 + 3 * u2
        h11 = u3 - u2
        out: F64 = (
            h00 * self._v[i]
            + h10 * h * self._m[i]
            + h01 * self._v[i + 1]
            + h11 * h * self._m[i + 1]
        )
        return out


def minjerk(u: F64) -> F64:
    """Minimum-jerk blend ``0 → 1`` for ``u`` in ``[0, 1]`` (zero velocity and acceleration
    at both ends)."""
    u = np.clip(u, 0.0, 1.0)
    out: F64 = u * u * u * (10.0 - 15.0 * u + 6.0 * u * u)
    return out


def _bump(t: F64, t0: float, width_s: float) -> F64:
    """Smooth bump ``sin²`` from ``t0`` over ``width_s`` (0 outside), peak 1."""
    u = np.clip((t - t0) / width_s, 0.0, 1.0)
    out: F64 = np.sin(np.pi * u) ** 2
    return out


def _const(pose: F64) -> PoseFn:
    pose = pose.copy()

    def fn(t: F64) -> F64:
        return np.broadcast_to(pose, (t.shape[0], N_PARAMS)).copy()

    return fn


def _upright(start: F64) -> F64:
    """The neutral standing pose where ``start`` stands (keeps position and heading)."""
    return neutral_pose(start[P.X], start[P.Y], start[P.YAW])


def root_height(pose: F64, dims: BodyDims) -> float:
    """Root (hip-centre) height of one pose (m)."""
    return float(forward_kinematics(pose[None, :], dims)[0, 0, 2])


def support_height(pose: F64, dims: BodyDims) -> float:
    """Root height at which the lowest capsule of ``pose`` just touches the floor (m)."""
    q = pose.copy()
    q[P.GROUND], q[P.Z_ABS] = 0.0, -10.0
    return root_height(q, dims)


def _flat_feet(q: F64) -> None:
    """Set the ankles so the feet are level with the floor (body frame upright)."""
    q[P.ANKLE_L] = q[P.HIP_FLEX_L] - q[P.KNEE_L]
    q[P.ANKLE_R] = q[P.HIP_FLEX_R] - q[P.KNEE_R]


def _heading_xy(yaw: float) -> F64:
    return np.array([np.cos(yaw), np.sin(yaw)])


def _set_xy(q: F64, xy: F64) -> None:
    q[P.X], q[P.Y] = float(xy[0]), float(xy[1])


def seated_pose(seat_xy: F64, seat_height_m: float, facing_rad: float, dims: BodyDims) -> F64:
    """Sitting upright with the pelvis over ``seat_xy`` on a seat ``seat_height_m`` high."""
    q = neutral_pose(float(seat_xy[0]), float(seat_xy[1]), facing_rad)
    z = seat_height_m + 0.045 * dims.stature_m
    drop = z - dims.ankle_height_m
    beta = -np.arccos(np.clip(drop / dims.shin_m, -1.0, 1.0))  # shins tucked back
    q[P.GROUND], q[P.Z_ABS] = 0.0, z
    q[P.HIP_FLEX_L] = q[P.HIP_FLEX_R] = 0.5 * np.pi
    q[P.KNEE_L] = q[P.KNEE_R] = 0.5 * np.pi - beta
    _flat_feet(q)
    q[P.TRUNK_FLEX] = 6 * _DEG
    q[P.SH_FLEX_L] = q[P.SH_FLEX_R] = 25 * _DEG
    q[P.ELBOW_L] = q[P.ELBOW_R] = 55 * _DEG
    q[P.SH_ABD_L] = q[P.SH_ABD_R] = 8 * _DEG
    return q


def _supine_pose(xy: F64, yaw: float, surface_m: float, dims: BodyDims) -> F64:
    q = neutral_pose(float(xy[0]), float(xy[1]), yaw)
    q[P.GROUND] = 0.0
    q[P.PITCH] = -0.5 * np.pi + 4 * _DEG
    q[P.HIP_FLEX_L], q[P.HIP_FLEX_R] = 4 * _DEG, 6 * _DEG
    q[P.KNEE_L], q[P.KNEE_R] = 8 * _DEG, 12 * _DEG
    q[P.ANKLE_L] = q[P.ANKLE_R] = 35 * _DEG
    q[P.SH_ABD_L] = q[P.SH_ABD_R] = 14 * _DEG
    q[P.ELBOW_L] = q[P.ELBOW_R] = 20 * _DEG
    q[P.NECK_FLEX] = 15 * _DEG
    q[P.Z_ABS] = surface_m + support_height(q, dims)
    return q


# ------------------------------------------------------------------------------ holds


def hold(start: F64, duration_s: float, activity: str = "still") -> Clip:
    """Motionless (breathing is added by the script): a still stand, sit or lie."""
    posture: Posture = "upright" if start[P.GROUND] > 0.5 else "seated"
    if abs(start[P.PITCH]) > 0.7 or abs(start[P.ROLL]) > 0.7:
        posture = "lying"
    return Clip(activity, float(duration_s), _const(start), posture)


def stand(start: F64, duration_s: float, rng: np.random.Generator, *, fidget: bool = True) -> Clip:
    """Standing with postural sway (≤ 1 cm/s) and, if ``fidget``, an occasional gesture.

    Sway alone stays below one Doppler bin (0.09 m/s), so a person who only sways fades
    behind static-clutter removal; gestures (an arm, a weight shift, a head turn every
    1–5 s) are what real standing people show the radar: calibrated so that a standing
    person's cloud has calibration.md D's height statistics.
    """
    base = start.copy()
    f_sway = rng.uniform(0.15, 0.3)
    ph = rng.uniform(0, 2 * np.pi, 2)
    events: list[tuple[float, float, int, float]] = []
    if fidget:
        t = rng.uniform(0.3, 2.0)
        while t < duration_s - 0.8:
            width = rng.uniform(0.8, 1.6)
            events.append((t, width, int(rng.integers(0, 4)), rng.uniform(0.4, 1.0)))
            t += width + rng.uniform(0.8, 3.5)
    ramp = min(1.0, 0.5 * duration_s)

    def fn(t: F64) -> F64:
        q = np.broadcast_to(base, (t.shape[0], N_PARAMS)).copy()
        fade = minjerk(t / ramp) * minjerk((duration_s - t) / ramp)
        w = 2 * np.pi * f_sway * t
        q[:, P.PITCH] += 0.004 * fade * np.sin(w + ph[0])
        q[:, P.TRUNK_SIDE] += 0.003 * fade * np.sin(0.7 * w + ph[1])
        for t0, width, what, amp in events:
            b = _bump(t, t0, width)
            if what == 0:
                q[:, P.SH_FLEX_R] += 0.9 * amp * b
                q[:, P.ELBOW_R] += 0.8 * amp * b
            elif what == 1:
                q[:, P.SH_FLEX_L] += 0.7 * amp * b
                q[:, P.ELBOW_L] += 1.0 * amp * b
            elif what == 2:  # a weight shift: the trunk, the biggest reflector, moves
                q[:, P.TRUNK_SIDE] += 0.15 * amp * b
                q[:, P.PITCH] += 0.05 * amp * b
                q[:, P.KNEE_L] += 0.2 * amp * b
            else:
                q[:, P.NECK_FLEX] += 0.35 * amp * b
                q[:, P.TRUNK_FLEX] += 0.15 * amp * b
        return q

    return Clip("stand", float(duration_s), fn, "upright")


def sit(start: F64, duration_s: float, rng: np.random.Generator) -> Clip:
    """Seated, moving something every 1.5–5 s: an arm, the trunk, the head, a leg
    (stretching a knee) or a hand in the lap. Nearly half the movements are of the legs and
    lap, which is why real seated clouds sit low (calibration.md D: mean point height 0.91 m).
    """
    base = start.copy()
    events: list[tuple[float, float, int]] = []
    t = rng.uniform(0.5, 3.0)
    while t < duration_s - 1.0:
        width = rng.uniform(0.8, 1.5)
        kind = rng.choice(6, p=(0.25, 0.15, 0.15, 0.1, 0.1, 0.25))
        events.append((t, width, int(kind)))
        t += width + rng.uniform(1.5, 5.0)

    def fn(t: F64) -> F64:
        q = np.broadcast_to(base, (t.shape[0], N_PARAMS)).copy()
        for t0, width, what in events:
            b = _bump(t, t0, width)
            if what == 0:
                q[:, P.SH_FLEX_R] += 0.7 * b
                q[:, P.ELBOW_R] += 0.6 * b
            elif what == 1:
                q[:, P.TRUNK_FLEX] += 0.25 * b
            elif what == 2:
                q[:, P.NECK_FLEX] += 0.3 * b
            elif what == 3:
                q[:, P.KNEE_R] -= 0.7 * b  # stretch the right leg
            elif what == 4:
                q[:, P.KNEE_L] -= 0.5 * b
                q[:, P.ANKLE_L] += 0.3 * b
            else:
                q[:, P.ELBOW_L] += 0.5 * b  # a hand moving in the lap
        return q

    return Clip("sit", float(duration_s), fn, "seated")


def lie(start: F64, duration_s: float, rng: np.random.Generator, *, still: bool = True) -> Clip:
    """Lying: motionless apart from breathing if ``still``; else restless, moving something
    every 0.5–2.5 s: an arm, a leg, the head, or lifting the trunk a little (what people do
    after a fall, trying to get up or to reach something)."""
    if still:
        return Clip("lie", float(duration_s), _const(start), "lying")
    base = start.copy()
    events: list[tuple[float, float, int]] = []
    t = rng.uniform(0.2, 1.2)
    while t < duration_s - 1.0:
        width = rng.uniform(0.8, 2.0)
        events.append((t, width, int(rng.integers(0, 4))))
        t += width + rng.uniform(0.5, 2.5)

    def fn(t: F64) -> F64:
        q = np.broadcast_to(base, (t.shape[0], N_PARAMS)).copy()
        for t0, width, what in events:
            b = _bump(t, t0, width)
            if what == 0:
                q[:, P.SH_FLEX_L] += 0.8 * b
                q[:, P.ELBOW_L] += 0.6 * b
            elif what == 1:
                q[:, P.KNEE_R] += 0.7 * b
                q[:, P.HIP_FLEX_R] += 0.4 * b
            elif what == 2:
                q[:, P.NECK_FLEX] += 0.4 * b
            else:
                q[:, P.TRUNK_FLEX] += 0.3 * b
                q[:, P.NECK_FLEX] += 0.2 * b
        return q

    return Clip("lie", float(duration_s), fn, "lying")


# ------------------------------------------------------------------------------ walking


def _swing_table() -> tuple[F64, F64]:
    # Swing-foot progress with a flat-topped speed profile ∝ sin(πu)^0.5: peak speed 1.31×
    # the mean, so the foot peaks near 3.3× the walking speed (3–4 m/s at 1.0–1.2 m/s).
    u = np.linspace(0.0, 1.0, 401)
    speed = np.sqrt(np.sin(np.pi * u))
    w = np.concatenate([[0.0], np.cumsum(0.5 * (speed[1:] + speed[:-1]) * np.diff(u))])
    return u, w / w[-1]


_SWING_U, _SWING_W = _swing_table()
_STANCE = 0.6  # stance fraction of the gait cycle


def _leg_ik(x: F64, z: F64, thigh: float, shin: float) -> tuple[F64, F64]:
    """Hip flexion and knee angle putting the ankle at ``(x, z)`` from the hip (body
    sagittal plane, z < 0 below)."""
    d = np.clip(np.hypot(x, z), 0.2 * (thigh + shin), 0.9995 * (thigh + shin))
    alpha = np.arctan2(x, -z)
    knee = np.pi - np.arccos(np.clip((thigh**2 + shin**2 - d**2) / (2 * thigh * shin), -1, 1))
    delta = np.arccos(np.clip((thigh**2 + d**2 - shin**2) / (2 * thigh * d), -1, 1))
    return alpha + delta, knee


def walk(
    start: F64,
    goal_xy: F64,
    speed_mps: float,
    step_hz: float,
    dims: BodyDims,
    *,
    arm_swing_rad: float = 0.3,
) -> Clip:
    """Walk in a straight line from the start position to ``goal_xy`` (world, m).

    The body turns toward the goal during the first steps, speeds up and slows down
    over about 0.6 s, and the stance foot stays planted: stride length is
    ``speed / stride frequency`` (``step_hz / 2``), stance 60 % of the cycle.
    """
    p0 = np.array([start[P.X], start[P.Y]])
    delta = np.asarray(goal_xy, dtype=np.float64) - p0
    dist = float(np.hypot(*delta))
    if dist < 1e-6:
        return hold(start, 0.0, "walk")
    if not 0.1 <= speed_mps <= 3.0:
        raise ValueError(f"walk speed_mps must be in [0.1, 3.0]; got {speed_mps}")
    direction = delta / dist
    yaw0 = float(start[P.YAW])
    yaw_goal = float(np.arctan2(direction[1], direction[0]))
    yaw1 = yaw0 + float(np.angle(np.exp(1j * (yaw_goal - yaw0))))
    t_ramp = min(0.6, dist / speed_mps)
    duration = dist / speed_mps + t_ramp
    t_turn = min(duration, 0.3 + abs(yaw1 - yaw0) / 3.0)
    grid = np.linspace(0.0, duration, max(int(duration / 0.005), 8) + 1)
    v_rel = minjerk(grid / t_ramp) * minjerk((duration - grid) / t_ramp)
    s = np.concatenate([[0.0], np.cumsum(0.5 * (v_rel[1:] + v_rel[:-1]) * np.diff(grid))])
    s *= dist / s[-1]
    f_stride = 0.5 * step_hz
    stride = speed_mps / f_stride
    leg = dims.thigh_m + dims.shin_m
    stance_reach = 0.975 * leg
    lift = 0.06 * dims.stature_m
    base = _upright(start)
    base[P.TRUNK_FLEX] = 3 * _DEG

    def fn(t: F64) -> F64:
        q = np.broadcast_to(base, (t.shape[0], N_PARAMS)).copy()
        progress = np.interp(t, grid, s)
        q[:, P.X] = p0[0] + progress * direction[0]
        q[:, P.Y] = p0[1] + progress * direction[1]
        q[:, P.YAW] = yaw0 + (yaw1 - yaw0) * minjerk(t / t_turn)
        a = np.interp(t, grid, v_rel)
        cycle = f_stride * t
        for side, (hf, kn, an, sf, el) in enumerate(
            (
                (P.HIP_FLEX_L, P.KNEE_L, P.ANKLE_L, P.SH_FLEX_L, P.ELBOW_L),
                (P.HIP_FLEX_R, P.KNEE_R, P.ANKLE_R, P.SH_FLEX_R, P.ELBOW_R),
            )
        ):
            c = (cycle + 0.5 * side + 0.55) % 1.0
            in_stance = c < _STANCE
            u = np.clip((c - _STANCE) / (1 - _STANCE), 0.0, 1.0)
            # Foot position relative to the hip, in strides: stance sweeps +0.3 → −0.3,
            # swing returns with the world foot speed bell-shaped (zero at both ends).
            g_stance = 0.3 - c
            g_swing = -0.3 + np.interp(u, _SWING_U, _SWING_W) - 0.4 * u
            g = np.where(in_stance, g_stance, g_swing)
            z_lift = np.where(in_stance, 0.0, lift * np.sin(np.pi * u) ** 1.5)
            hip, knee = _leg_ik(
                a * stride * g, -stance_reach + a * z_lift, dims.thigh_m, dims.shin_m
            )
            q[:, hf], q[:, kn] = hip, knee
            toe_up = np.where(in_stance, 0.0, 0.25 * np.sin(np.pi * u))
            q[:, an] = hip - knee - a * toe_up
            q[:, sf] = -arm_swing_rad * a * (g / 0.3)
            q[:, el] = 0.3 + 0.15 * a * (1 + g / 0.3)
        q[:, P.LIFT] = 0.012 * a * np.cos(4 * np.pi * (cycle + 0.55 - 0.3))
        return q

    return Clip("walk", duration, fn, "upright")


def turn(start: F64, yaw_rad: float, *, rate_rad_s: float = 2.0) -> Clip:
    """Turn on the spot to face ``yaw_rad`` (shortest way), with small stepping knees."""
    yaw0 = float(start[P.YAW])
    yaw1 = yaw0 + float(np.angle(np.exp(1j * (yaw_rad - yaw0))))
    duration = 0.4 + abs(yaw1 - yaw0) / rate_rad_s
    base = _upright(start)
    keys = Keys([0.0, min(0.3, 0.5 * duration), duration], [start, base, base])

    def fn(t: F64) -> F64:
        q = keys(t)
        q[:, P.YAW] = yaw0 + (yaw1 - yaw0) * minjerk(t / duration)
        steps = np.sin(np.pi * np.clip(t / duration, 0, 1)) * np.sin(2 * np.pi * 1.6 * t)
        q[:, P.KNEE_L] += 0.25 * np.clip(steps, 0, None)
        q[:, P.KNEE_R] += 0.25 * np.clip(-steps, 0, None)
        q[:, P.HIP_FLEX_L] += 0.15 * np.clip(steps, 0, None)
        q[:, P.HIP_FLEX_R] += 0.15 * np.clip(-steps, 0, None)
        return q

    return Clip("turn", duration, fn, "upright")


# ------------------------------------------------------------------------------ transitions


def sit_down(
    start: F64,
    seat_xy: F64,
    seat_height_m: float,
    dims: BodyDims,
    duration_s: float,
    activity: str = "sit_down",
) -> Clip:
    """From standing in front of a seat, sit on it (pelvis ends over ``seat_xy``).

    The trunk leans forward (to about 35°) as the hips go back and down, then straightens
    on the seat; the root speed stays below 0.8 m/s for 1.5–2.5 s.
    """
    yaw = float(start[P.YAW])
    q0 = start.copy()
    q3 = seated_pose(seat_xy, seat_height_m, yaw, dims)
    q1 = _upright(start)
    q1[P.TRUNK_FLEX] = 32 * _DEG
    q1[P.HIP_FLEX_L] = q1[P.HIP_FLEX_R] = 40 * _DEG
    q1[P.KNEE_L] = q1[P.KNEE_R] = 55 * _DEG
    q1[P.SH_FLEX_L] = q1[P.SH_FLEX_R] = 30 * _DEG
    _flat_feet(q1)
    _set_xy(q1, 0.7 * np.array([q0[P.X], q0[P.Y]]) + 0.3 * np.asarray(seat_xy))
    q2 = q3.copy()
    q2[P.TRUNK_FLEX] = 28 * _DEG
    q2[P.GROUND], q2[P.Z_ABS] = 0.6, q3[P.Z_ABS] + 0.02
    q2[P.HIP_FLEX_L] = q2[P.HIP_FLEX_R] = 80 * _DEG
    _flat_feet(q2)
    _set_xy(q2, 0.1 * np.array([q0[P.X], q0[P.Y]]) + 0.9 * np.asarray(seat_xy))
    d = float(duration_s)
    keys = Keys([0.0, 0.42 * d, 0.78 * d, d], [q0, q1, q2, q3])
    return Clip(activity, d, keys, "seated")


def stand_up(start: F64, stand_xy: F64, dims: BodyDims, duration_s: float) -> Clip:
    """From sitting, stand up at ``stand_xy`` (1.7–2.3 s: lean forward, seat-off, rise)."""
    q0 = start.copy()
    q1 = start.copy()
    q1[P.TRUNK_FLEX] = 42 * _DEG
    q1[P.SH_FLEX_L] = q1[P.SH_FLEX_R] = 35 * _DEG
    q2 = _upright(start)
    _set_xy(q2, 0.45 * np.array([q0[P.X], q0[P.Y]]) + 0.55 * np.asarray(stand_xy))
    q2[P.TRUNK_FLEX] = 30 * _DEG
    q2[P.HIP_FLEX_L] = q2[P.HIP_FLEX_R] = 45 * _DEG
    q2[P.KNEE_L] = q2[P.KNEE_R] = 60 * _DEG
    _flat_feet(q2)
    q3 = _upright(start)
    _set_xy(q3, np.asarray(stand_xy))
    d = float(duration_s)
    keys = Keys([0.0, 0.35 * d, 0.62 * d, d], [q0, q1, q2, q3])
    return Clip("stand_up", d, keys, "upright")


def lie_down(
    start: F64,
    surface_xy: F64,
    surface_height_m: float,
    yaw_rad: float,
    dims: BodyDims,
    duration_s: float,
) -> Clip:
    """Lie down on the back with the pelvis ending over ``surface_xy``, feet toward
    ``yaw_rad``.

    On a bed (``surface_height_m`` > 0.1 m) the person sits on the edge first, then lies
    back while swinging the legs up; on the floor the person kneels, sits down and lies
    back. Takes 2–5 s.
    """
    q0 = start.copy()
    xy0 = np.array([q0[P.X], q0[P.Y]])
    target = np.asarray(surface_xy, dtype=np.float64)
    q_end = _supine_pose(target, yaw_rad, surface_height_m, dims)
    d = float(duration_s)
    if surface_height_m > 0.1:
        q1 = seated_pose(0.5 * (xy0 + target), surface_height_m, float(q0[P.YAW]), dims)
        q1[P.TRUNK_FLEX] = 20 * _DEG
        q2 = q_end.copy()
        q2[P.PITCH] = -50 * _DEG
        q2[P.HIP_FLEX_L] = q2[P.HIP_FLEX_R] = 70 * _DEG
        q2[P.KNEE_L] = q2[P.KNEE_R] = 60 * _DEG
        q2[P.YAW] = 0.5 * (q0[P.YAW] + yaw_rad)
        q2[P.Z_ABS] = surface_height_m + support_height(q2, dims)
        keys = Keys([0.0, 0.4 * d, 0.7 * d, d], [q0, q1, q2, q_end])
    else:
        q1 = _upright(start)
        q1[P.GROUND] = 0.0
        q1[P.HIP_FLEX_L], q1[P.KNEE_L] = 0.0, 95 * _DEG
        q1[P.HIP_FLEX_R], q1[P.KNEE_R] = 80 * _DEG, 85 * _DEG
        q1[P.TRUNK_FLEX] = 20 * _DEG
        _flat_feet(q1)
        q1[P.ANKLE_L] = 30 * _DEG
        q1[P.Z_ABS] = support_height(q1, dims)
        q2 = _upright(start)
        _set_xy(q2, 0.5 * (xy0 + target))
        q2[P.GROUND] = 0.0
        q2[P.HIP_FLEX_L] = q2[P.HIP_FLEX_R] = 85 * _DEG
        q2[P.KNEE_L] = q2[P.KNEE_R] = 70 * _DEG
        q2[P.TRUNK_FLEX] = 15 * _DEG
        q2[P.SH_FLEX_L] = q2[P.SH_FLEX_R] = -25 * _DEG
        q2[P.Z_ABS] = support_height(q2, dims)
        keys = Keys([0.0, 0.35 * d, 0.65 * d, d], [q0, q1, q2, q_end])
    return Clip("lie_down", d, keys, "lying")


def get_up(start: F64, dims: BodyDims, duration_s: float, surface_height_m: float) -> Clip:
    """From lying (on the back, front or side), get up to standing next to the pelvis.

    From a bed (``surface_height_m`` > 0.1 m): sit on the edge, then stand. From the
    floor: roll to hands and knees, come up through a crouch, stand.
    """
    q0 = start.copy()
    xy = np.array([q0[P.X], q0[P.Y]])
    yaw = float(q0[P.YAW])
    q_end = neutral_pose(xy[0], xy[1], yaw)
    d = float(duration_s)
    if surface_height_m > 0.1:
        q1 = seated_pose(xy, surface_height_m, yaw, dims)
        q1[P.TRUNK_FLEX] = 35 * _DEG
        keys = Keys([0.0, 0.55 * d, d], [q0, q1, q_end])
        return Clip("get_up", d, keys, "upright")
    q1 = neutral_pose(xy[0], xy[1], yaw)  # hands and knees
    q1[P.GROUND] = 0.0
    q1[P.TRUNK_FLEX] = 85 * _DEG
    q1[P.HIP_FLEX_L] = q1[P.HIP_FLEX_R] = 0.0
    q1[P.KNEE_L] = q1[P.KNEE_R] = 90 * _DEG
    q1[P.ANKLE_L] = q1[P.ANKLE_R] = 0.0
    q1[P.SH_FLEX_L] = q1[P.SH_FLEX_R] = 90 * _DEG
    q1[P.ELBOW_L] = q1[P.ELBOW_R] = 5 * _DEG
    q1[P.Z_ABS] = support_height(q1, dims)
    q2 = neutral_pose(xy[0], xy[1], yaw)  # crouch
    q2[P.TRUNK_FLEX] = 55 * _DEG
    q2[P.HIP_FLEX_L] = q2[P.HIP_FLEX_R] = 80 * _DEG
    q2[P.KNEE_L] = q2[P.KNEE_R] = 115 * _DEG
    q2[P.SH_FLEX_L] = q2[P.SH_FLEX_R] = 40 * _DEG
    _flat_feet(q2)
    keys = Keys([0.0, 0.4 * d, 0.72 * d, d], [q0, q1, q2, q_end])
    return Clip("get_up", d, keys, "upright")


def _down_hold_up(
    activity: str, start: F64, low: F64, down_s: float, hold_s: float, up_s: float
) -> Clip:
    d = down_s + hold_s + up_s
    back = _upright(start)
    keys = Keys([0.0, down_s, down_s + hold_s, d], [start, low, low, back])
    return Clip(activity, d, keys, "upright")


def squat(start: F64, down_s: float, hold_s: float, up_s: float) -> Clip:
    """A deep squat (knees ≈ 125°, trunk leaning ≈ 60°), held, and back up."""
    low = _upright(start)
    low[P.HIP_FLEX_L] = low[P.HIP_FLEX_R] = 100 * _DEG
    low[P.KNEE_L] = low[P.KNEE_R] = 125 * _DEG
    _flat_feet(low)
    low[P.TRUNK_FLEX] = 60 * _DEG
    low[P.NECK_FLEX] = 25 * _DEG
    low[P.SH_FLEX_L] = low[P.SH_FLEX_R] = 60 * _DEG
    low[P.ELBOW_L] = low[P.ELBOW_R] = 40 * _DEG
    return _down_hold_up("squat", start, low, down_s, hold_s, up_s)


def bend(start: F64, down_s: float, hold_s: float, up_s: float) -> Clip:
    """Bending forward at the hips to reach the floor (trunk ≈ 90°), held, and back up."""
    low = _upright(start)
    low[P.TRUNK_FLEX] = 88 * _DEG
    low[P.HIP_FLEX_L] = low[P.HIP_FLEX_R] = -6 * _DEG
    low[P.KNEE_L] = low[P.KNEE_R] = 14 * _DEG
    _flat_feet(low)
    low[P.NECK_FLEX] = 10 * _DEG
    low[P.SH_FLEX_L] = low[P.SH_FLEX_R] = 80 * _DEG
    low[P.ELBOW_L] = low[P.ELBOW_R] = 10 * _DEG
    return _down_hold_up("bend", start, low, down_s, hold_s, up_s)


def jump(start: F64, height_m: float) -> Clip:
    """A vertical countermovement jump of ``height_m`` (flight is ballistic, so it lands
    at ``sqrt(2 g h)``, 2.4 m/s for 0.3 m), cushioned, back to standing."""
    if not 0.02 <= height_m <= 0.6:
        raise ValueError(f"jump height_m must be in [0.02, 0.6] m; got {height_m}")
    g = 9.81
    v0 = float(np.sqrt(2 * g * height_m))
    t_flight = 2 * v0 / g
    t_crouch, t_push = 0.4, 0.25
    t_off = t_crouch + t_push
    t_land = t_off + t_flight
    t_absorb, t_recover = 0.22, 0.6
    d = t_land + t_absorb + t_recover
    up = _upright(start)
    crouch = up.copy()
    crouch[P.HIP_FLEX_L] = crouch[P.HIP_FLEX_R] = 45 * _DEG
    crouch[P.KNEE_L] = crouch[P.KNEE_R] = 70 * _DEG
    _flat_feet(crouch)
    crouch[P.TRUNK_FLEX] = 30 * _DEG
    crouch[P.SH_FLEX_L] = crouch[P.SH_FLEX_R] = -30 * _DEG
    air = up.copy()
    air[P.ANKLE_L] = air[P.ANKLE_R] = 30 * _DEG
    air[P.SH_FLEX_L] = air[P.SH_FLEX_R] = 50 * _DEG
    landed = crouch.copy()
    landed[P.SH_FLEX_L] = landed[P.SH_FLEX_R] = 40 * _DEG
    landed[P.KNEE_L] = landed[P.KNEE_R] = 55 * _DEG
    landed[P.HIP_FLEX_L] = landed[P.HIP_FLEX_R] = 35 * _DEG
    _flat_feet(landed)
    keys = Keys(
        [0.0, t_crouch, t_off, t_land - 0.04, t_land + t_absorb, d],
        [start, crouch, air, air, landed, up],
    )

    def fn(t: F64) -> F64:
        q = keys(t)
        tau = np.clip(t - t_off, 0.0, t_flight)
        q[:, P.LIFT] = np.maximum(v0 * tau - 0.5 * g * tau * tau, 0.0)
        return q

    return Clip("jump", d, fn, "upright")


# ------------------------------------------------------------------------------ measurement


@dataclass(frozen=True, slots=True)
class DescentStats:
    """Descent of a height series, as in calibration.md table E.

    ``before_m`` is the median height over the first ``baseline_s``; ``low_m`` the minimum;
    ``after_m`` the median over the last ``baseline_s``; ``drop_m = before_m − low_m``;
    ``descent_s`` the time from the last crossing of ``before − 10 % drop`` before the
    minimum to the first crossing of ``before − 90 % drop``; ``peak_down_mps`` the largest
    downward speed of the series (differenced, unsmoothed).
    """

    before_m: float
    low_m: float
    after_m: float
    drop_m: float
    descent_s: float
    peak_down_mps: float


def measure_descent(t_s: F64, height_m: F64, *, baseline_s: float = 0.5) -> DescentStats:
    """Drop and 10–90 % descent time of a height series ``(T,)`` sampled at ``t_s`` ``(T,)``.

    Use the same function on simulated ``top_z`` (or a radar centroid height) and on real
    tracker heights, so the comparison with table E is like for like.
    """
    t = np.asarray(t_s, dtype=np.float64)
    h = np.asarray(height_m, dtype=np.float64)
    if t.shape != h.shape or t.ndim != 1 or t.shape[0] < 4:
        raise ValueError(f"measure_descent needs two equal 1-D series of >= 4; got {t.shape}")
    before = float(np.median(h[t <= t[0] + baseline_s]))
    after = float(np.median(h[t >= t[-1] - baseline_s]))
    i_low = int(np.argmin(h))
    low = float(h[i_low])
    drop = before - low
    hi_level, lo_level = before - 0.1 * drop, before - 0.9 * drop
    above = np.nonzero(h[: i_low + 1] >= hi_level)[0]
    i10 = int(above[-1]) if above.size else 0
    below = np.nonzero(h[i10:] <= lo_level)[0]
    i90 = i10 + int(below[0]) if below.size else i_low
    descent = float(t[i90] - t[i10])
    v = np.diff(h) / np.diff(t)
    return DescentStats(before, low, after, drop, descent, float(max(0.0, -v.min())))
