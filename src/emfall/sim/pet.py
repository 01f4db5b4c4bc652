"""Simulated pets: a quadruped (cat, small dog, medium dog) that walks, trots, sits, lies
and jumps off furniture.

Sizes and speeds are from radar-facts.md §3: cat 0.20–0.30 m at the shoulder and
0.40–0.50 m long, small dog 0.25–0.40 m, medium dog 0.45–0.60 m high and 0.7–0.9 m long;
walk 0.3–1.0 m/s, trot 1–2.5 m/s. A jump off a seat is ballistic: from 0.45 m the body
lands at about 3 m/s, a fall-like burst but small and low (the body stays below 0.6 m).

The body is 7 capsules (trunk, head, tail, four legs) whose scattering candidates are
sampled like the person's (``emfall.sim.body.sample_capsules``). RCS is area-based with the
person's RCS per projected area times ``FUR_FACTOR`` (calibrated for detectability, see
below), so a cat returns roughly a tenth of a person's RCS and a medium dog about 40 %.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from emfall.sim.activities import minjerk
from emfall.sim.body import Body, BodyDims
from emfall.sim.body import sample_capsules as _sample_capsules
from emfall.sim.scatterers import BodyPart, ObjectKind, Scatterers
from emfall.sim.truth import ObjectTruth

__all__ = ["PET_MAX_HEIGHT_M", "SPECIES", "Pet", "PetScript", "Species", "SpeciesSize"]

F64 = NDArray[np.float64]
Species = Literal["cat", "small_dog", "medium_dog"]

#: Pets on the floor stay below this height (m), and jump off surfaces no higher.
PET_MAX_HEIGHT_M = 0.6
#: RCS per projected area of a pet relative to a clothed person. Set so that, with the
#: calibrated radar, a walking / trotting pet at 2-6 m gives points in about 25 % (cat),
#: 35 % (small dog) and 60 % (medium dog) of frames: small animals are detected, but
#: unreliably (radar-facts.md section 3: 46 % sensitivity in one study). An engineering
#: calibration, not a measured RCS.
FUR_FACTOR = 2.0


@dataclass(frozen=True, slots=True)
class SpeciesSize:
    """Body dimensions of a species (m) and its gait frequencies (strides/s)."""

    shoulder_m: float
    body_length_m: float
    body_radius_m: float
    head_length_m: float
    tail_length_m: float
    walk_stride_hz: float
    trot_stride_hz: float
    head_pitch_rad: float = 0.35


SPECIES: dict[str, SpeciesSize] = {
    "cat": SpeciesSize(0.25, 0.32, 0.06, 0.12, 0.25, 1.3, 2.6),
    "small_dog": SpeciesSize(0.32, 0.36, 0.075, 0.14, 0.15, 1.4, 2.6),
    "medium_dog": SpeciesSize(0.45, 0.55, 0.11, 0.2, 0.25, 1.1, 2.2, 0.15),
}

# Joints: 0 hip (rear trunk end), 1 shoulder (front), 2 head end, 3 tail end,
# 4-7 leg tops (FL, FR, RL, RR), 8-11 paws.
_SEG_A = np.array([0, 1, 0, 4, 5, 6, 7], dtype=np.intp)
_SEG_B = np.array([1, 2, 3, 8, 9, 10, 11], dtype=np.intp)
_SEG_PART = np.array(
    [BodyPart.PET_BODY, BodyPart.PET_HEAD, BodyPart.PET_BODY, *([BodyPart.PET_LEG] * 4)],
    dtype=np.uint8,
)
_SEG_COUNT = np.array([10, 4, 2, 3, 3, 3, 3], dtype=np.intp)
_G = 9.81

# Pose columns: x, y, z (trunk centre), yaw, pitch (nose up), head pitch, tail angle,
# four leg swing angles (+ forward), four leg folds (0 straight .. 1 tucked), breath.
_X, _Y, _Z, _YAW, _PITCH, _HEAD, _TAIL = range(7)
_SWING = slice(7, 11)
_FOLD = slice(11, 15)
_BREATH = 15
_NQ = 16
# Leg phase offsets (fraction of the stride): lateral-sequence walk and diagonal trot.
_WALK_PHASE = np.array([0.25, 0.75, 0.0, 0.5])
_TROT_PHASE = np.array([0.0, 0.5, 0.5, 0.0])


def _pet_fk(q: F64, size: SpeciesSize) -> F64:
    """``(T, 12, 3)`` pet joints (m, world) from ``(T, _NQ)`` pose columns."""
    T = q.shape[0]
    yaw, pitch = q[:, _YAW], q[:, _PITCH]
    cy, sy, cp, sp = np.cos(yaw), np.sin(yaw), np.cos(pitch), np.sin(pitch)
    fwd = np.stack([cy * cp, sy * cp, sp], -1)
    left = np.stack([-sy, cy, np.zeros(T)], -1)
    centre = q[:, 0:3]
    half = 0.5 * size.body_length_m
    j = np.empty((T, 12, 3))
    j[:, 0] = centre - half * fwd
    j[:, 1] = centre + half * fwd
    hp = q[:, _HEAD]
    j[:, 2] = j[:, 1] + size.head_length_m * np.stack(
        [cy * np.cos(hp), sy * np.cos(hp), np.sin(hp)], -1
    )
    ta = q[:, _TAIL]
    j[:, 3] = j[:, 0] - size.tail_length_m * np.stack(
        [cy * np.cos(ta), sy * np.cos(ta), -np.sin(ta)], -1
    )
    w = 0.7 * size.body_radius_m
    drop = np.array([0.0, 0.0, 0.5 * size.body_radius_m])
    tops = (j[:, 1] + w * left, j[:, 1] - w * left, j[:, 0] + w * left, j[:, 0] - w * left)
    leg = size.shoulder_m - 1.5 * size.body_radius_m
    for k, top in enumerate(tops):
        swing, fold = q[:, 7 + k], q[:, 11 + k]
        # A folding leg shortens and swings its paw under the trunk (back for the front
        # legs when lying, forward for the hind legs when sitting).
        length = leg * (1.0 - 0.45 * fold)
        angle = swing + fold * (1.3 if k < 2 else -1.3)
        horiz = length * np.sin(angle)
        j[:, 4 + k] = top - drop
        j[:, 8 + k] = j[:, 4 + k] + horiz[:, None] * np.stack([cy, sy, np.zeros(T)], -1)
        j[:, 8 + k, 2] -= length * np.cos(angle)
    # Nothing goes below the floor (paws have a small radius).
    low = (j[:, :, 2]).min(axis=1) - 0.02
    j[:, :, 2] -= np.minimum(low, 0.0)[:, None]
    return j


def _standing(size: SpeciesSize, xy: F64, yaw: float) -> F64:
    q = np.zeros(_NQ)
    q[_X], q[_Y], q[_YAW] = xy[0], xy[1], yaw
    q[_Z] = size.shoulder_m - size.body_radius_m  # the withers are the top of the trunk
    q[_HEAD] = size.head_pitch_rad
    q[_TAIL] = 0.3
    return q


PetFn = Callable[[F64], F64]


@dataclass(frozen=True, slots=True, eq=False)
class _PetClip:
    activity: str
    duration_s: float
    fn: PetFn


class PetScript:
    """A pet's timeline (methods return the script; positions are continuous).

    Parameters
    ----------
    species
        ``"cat"``, ``"small_dog"`` or ``"medium_dog"``.
    start_xy, heading_rad
        Start on the floor (m, rad, world), or on a surface ``start_surface_m`` high.
    seed
        Seeds the small random details (head and tail movements, sizes).
    """

    def __init__(
        self,
        species: Species,
        start_xy: ArrayLike,
        heading_rad: float,
        *,
        start_surface_m: float = 0.0,
        seed: int = 0,
    ) -> None:
        if species not in SPECIES:
            raise ValueError(f"PetScript species must be one of {tuple(SPECIES)}; got {species!r}")
        self.species: Species = species
        self._rng = np.random.default_rng(seed)
        base = SPECIES[species]
        k = float(self._rng.uniform(0.95, 1.05))
        self.size = SpeciesSize(
            base.shoulder_m * k,
            base.body_length_m * k,
            base.body_radius_m * k,
            base.head_length_m * k,
            base.tail_length_m,
            base.walk_stride_hz,
            base.trot_stride_hz,
            base.head_pitch_rad,
        )
        self._surface = float(start_surface_m)
        self._check_height(self._surface, "start_surface_m")
        self._pose = _standing(self.size, np.asarray(start_xy, dtype=np.float64), heading_rad)
        self._pose[_Z] += self._surface
        self._clips: list[tuple[float, _PetClip]] = []
        self.duration_s = 0.0
        self._breath_hz = float(self._rng.uniform(0.4, 0.8))

    def _check_height(self, surface_m: float, what: str) -> None:
        if not 0.0 <= surface_m <= PET_MAX_HEIGHT_M:
            raise ValueError(
                f"PetScript {what} must be in [0, {PET_MAX_HEIGHT_M}] m; got {surface_m}"
            )

    def _add(self, clip: _PetClip) -> PetScript:
        if clip.duration_s <= 0:
            return self
        start = self._pose
        offset = start - clip.fn(np.zeros(1))[0]
        fn0 = clip.fn
        width = max(min(0.3, 0.5 * clip.duration_s), 1e-3)

        def fn(t: F64) -> F64:
            out: F64 = fn0(t) + (1.0 - minjerk(t / width))[:, None] * offset
            return out

        clip = _PetClip(clip.activity, clip.duration_s, fn)
        self._clips.append((self.duration_s, clip))
        self.duration_s += clip.duration_s
        self._pose = clip.fn(np.array([clip.duration_s]))[0]
        return self

    def _need_floor(self, method: str) -> None:
        if self._surface > 0:
            raise ValueError(
                f"PetScript.{method}() needs the pet on the floor; it is on a surface "
                f"{self._surface:.2f} m high (use jump_off first)"
            )

    def _gait(self, goal_xy: ArrayLike, speed_mps: float, trot: bool) -> PetScript:
        name = "trot" if trot else "walk"
        lo, hi = (1.0, 2.5) if trot else (0.3, 1.0)
        if not lo <= speed_mps <= hi:
            raise ValueError(
                f"PetScript.{name}_to speed_mps must be in [{lo}, {hi}]; got {speed_mps}"
            )
        self._need_floor(f"{name}_to")
        p0 = self._pose[[_X, _Y]].copy()
        delta = np.asarray(goal_xy, dtype=np.float64) - p0
        dist = float(np.hypot(*delta))
        if dist < 1e-6:
            return self
        direction = delta / dist
        yaw0 = float(self._pose[_YAW])
        yaw1 = yaw0 + float(np.angle(np.exp(1j * (np.arctan2(direction[1], direction[0]) - yaw0))))
        t_ramp = min(0.4, dist / speed_mps)
        duration = dist / speed_mps + t_ramp
        grid = np.linspace(0.0, duration, max(int(duration / 0.005), 8) + 1)
        v_rel = minjerk(grid / t_ramp) * minjerk((duration - grid) / t_ramp)
        s = np.concatenate([[0.0], np.cumsum(0.5 * (v_rel[1:] + v_rel[:-1]) * np.diff(grid))])
        s *= dist / s[-1]
        size = self.size
        f = size.trot_stride_hz if trot else size.walk_stride_hz
        f *= (speed_mps / (1.7 if trot else 0.6)) ** 0.4
        stride = speed_mps / f
        stance = 0.5 if trot else 0.65
        phases = _TROT_PHASE if trot else _WALK_PHASE
        leg = size.shoulder_m - 1.5 * size.body_radius_m
        base = _standing(size, p0, yaw1)
        t_turn = min(duration, 0.2 + abs(yaw1 - yaw0) / 4.0)

        def fn(t: F64) -> F64:
            q = np.broadcast_to(base, (t.shape[0], _NQ)).copy()
            prog = np.interp(t, grid, s)
            q[:, _X] = p0[0] + prog * direction[0]
            q[:, _Y] = p0[1] + prog * direction[1]
            q[:, _YAW] = yaw0 + (yaw1 - yaw0) * minjerk(t / t_turn)
            a = np.interp(t, grid, v_rel)
            c = (f * t[:, None] + phases[None, :]) % 1.0
            in_stance = c < stance
            u = np.clip((c - stance) / (1.0 - stance), 0.0, 1.0)
            half = 0.5 * stance
            g = np.where(in_stance, half - c, -half + minjerk(u) - (1.0 - stance) * u)
            q[:, _SWING] = np.arcsin(np.clip(a[:, None] * stride * g / leg, -0.9, 0.9))
            q[:, _FOLD] = np.where(in_stance, 0.0, 0.35 * np.sin(np.pi * u)) * a[:, None]
            q[:, _Z] += 0.01 * a * np.cos(4 * np.pi * f * t)
            q[:, _TAIL] += 0.2 * a * np.sin(2 * np.pi * f * t)
            return q

        return self._add(_PetClip(name, duration, fn))

    def walk_to(self, xy: ArrayLike, speed_mps: float = 0.6) -> PetScript:
        """Walk to ``xy`` (0.3–1.0 m/s)."""
        return self._gait(xy, speed_mps, trot=False)

    def trot_to(self, xy: ArrayLike, speed_mps: float = 1.6) -> PetScript:
        """Trot to ``xy`` (1–2.5 m/s)."""
        return self._gait(xy, speed_mps, trot=True)

    def _posture(self, name: str, duration_s: float, target: F64, t_move: float) -> PetScript:
        start = self._pose.copy()
        wag = float(self._rng.uniform(0.0, 0.25))
        head_t = float(self._rng.uniform(0.5, 3.0))

        def fn(t: F64) -> F64:
            w = minjerk(t / t_move)[:, None]
            q = start + (target - start) * w
            q[:, _HEAD] += 0.3 * np.sin(np.pi * np.clip((t - head_t) / 1.0, 0, 1)) ** 2
            q[:, _TAIL] += wag * np.sin(2 * np.pi * 1.5 * t)
            return q

        return self._add(_PetClip(name, t_move + float(duration_s), fn))

    def stand(self, duration_s: float) -> PetScript:
        """Stand (head and tail move a little)."""
        target = _standing(self.size, self._pose[[_X, _Y]], float(self._pose[_YAW]))
        target[_Z] += self._surface
        return self._posture("stand", duration_s, target, 0.3)

    def sit(self, duration_s: float) -> PetScript:
        """Sit on the haunches (hind legs tucked, trunk pitched up)."""
        target = _standing(self.size, self._pose[[_X, _Y]], float(self._pose[_YAW]))
        target[_PITCH] = 0.6
        target[_FOLD][2:] = 1.0
        target[_SWING][:2] = -0.15
        target[_Z] = self._surface + 0.5 * self.size.shoulder_m + 0.02
        target[_HEAD] = 0.2
        return self._posture("sit", duration_s, target, 0.6)

    def lie(self, duration_s: float) -> PetScript:
        """Lie down (all legs tucked, trunk on the surface)."""
        target = _standing(self.size, self._pose[[_X, _Y]], float(self._pose[_YAW]))
        target[_FOLD] = 1.0
        target[_Z] = self._surface + self.size.body_radius_m
        target[_HEAD] = 0.15
        return self._posture("lie", duration_s, target, 1.0)

    def jump_off(self, landing_xy: ArrayLike) -> PetScript:
        """Jump from the current surface to the floor at ``landing_xy``: ballistic, landing
        at ``sqrt(v0z² + 2 g h)`` (3.0 m/s from a 0.45 m seat, 3.1 m/s from a 0.5 m bed),
        then absorb."""
        if self._surface <= 0:
            raise ValueError("PetScript.jump_off() needs the pet on a surface; it is on the floor")
        start = self._pose.copy()
        stand_z = _standing(self.size, start[[_X, _Y]], 0.0)[_Z]
        z0, z1 = float(start[_Z]), float(stand_z)
        apex = (
            PET_MAX_HEIGHT_M
            - (self.size.shoulder_m - float(stand_z))
            - 0.5 * self.size.body_radius_m
        )
        v0z = float(np.sqrt(2 * _G * max(apex - z0, 0.0))) * 0.8
        # z0 + v0z t − g t²/2 = z1
        t_f = (v0z + np.sqrt(v0z**2 + 2 * _G * (z0 - z1))) / _G
        goal = np.asarray(landing_xy, dtype=np.float64)
        xy0 = start[[_X, _Y]]
        crouch, absorb = 0.25, 0.35
        yaw = float(np.arctan2(*(goal - xy0)[::-1])) if np.hypot(*(goal - xy0)) > 1e-6 else 0.0
        end = _standing(self.size, goal, yaw)

        def fn(t: F64) -> F64:
            q = np.broadcast_to(start, (t.shape[0], _NQ)).copy()
            tau = np.clip(t - crouch, 0.0, t_f)
            u = tau / t_f
            q[:, _X] = xy0[0] + (goal[0] - xy0[0]) * u
            q[:, _Y] = xy0[1] + (goal[1] - xy0[1]) * u
            q[:, _YAW] = start[_YAW] + (yaw - start[_YAW]) * minjerk(t / crouch)
            q[:, _Z] = z0 + v0z * tau - 0.5 * _G * tau * tau
            pre = t < crouch
            q[pre, _Z] = z0 - 0.03 * np.sin(np.pi * t[pre] / crouch)
            q[:, _SWING] = np.where(
                (t >= crouch)[:, None],
                np.array([0.6, 0.6, -0.5, -0.5]) * np.sin(np.pi * u)[:, None],
                0.0,
            )
            land = t >= crouch + t_f
            if land.any():
                w = np.clip((t[land] - crouch - t_f) / absorb, 0.0, 1.0)
                q[land] = end
                q[land, _Z] = z1 - 0.35 * (z1 - self.size.body_radius_m) * np.sin(np.pi * w)
                q[land, 11:15] = 0.5 * np.sin(np.pi * w)[:, None]
            return q

        self._surface = 0.0
        return self._add(_PetClip("jump_off", crouch + t_f + absorb, fn))

    def jump_on(self, surface_xy: ArrayLike, surface_height_m: float) -> PetScript:
        """Jump from the floor onto a surface ``surface_height_m`` high at ``surface_xy``."""
        self._need_floor("jump_on")
        self._check_height(surface_height_m, "surface_height_m")
        start = self._pose.copy()
        goal = np.asarray(surface_xy, dtype=np.float64)
        end = _standing(self.size, goal, float(start[_YAW]))
        end[_Z] += surface_height_m
        d = 0.25 + 0.45

        def fn(t: F64) -> F64:
            w = minjerk((t - 0.25) / 0.45)[:, None]
            q = start + (end - start) * w
            q[:, _Z] += 0.08 * np.sin(np.pi * np.clip((t - 0.25) / 0.45, 0, 1))
            return q

        self._surface = float(surface_height_m)
        return self._add(_PetClip("jump_on", d, fn))

    # ---------------------------------------------------------------- evaluation

    def params(self, t_s: ArrayLike) -> F64:
        """``(T, 16)`` pet pose columns at times ``t_s`` (held outside the script)."""
        t = np.atleast_1d(np.asarray(t_s, dtype=np.float64))
        out = np.empty((t.shape[0], _NQ))
        if not self._clips:
            out[:] = self._pose
        else:
            starts = np.array([t0 for t0, _ in self._clips])
            idx = np.clip(np.searchsorted(starts, t, side="right") - 1, 0, len(starts) - 1)
            for i in np.unique(idx):
                t0, clip = self._clips[int(i)]
                sel = idx == i
                out[sel] = clip.fn(np.clip(t[sel] - t0, 0.0, clip.duration_s))
        out[:, _BREATH] = 0.002 * np.sin(2 * np.pi * self._breath_hz * t)
        return out

    def activity(self, t_s: float) -> str:
        """Activity name at ``t_s``."""
        if not self._clips:
            return "stand"
        starts = [t0 for t0, _ in self._clips]
        i = max(0, int(np.searchsorted(starts, t_s, side="right")) - 1)
        return self._clips[i][1].activity


# RCS per m² of projected area of a clothed person (emfall.sim.body).
_PER_AREA_HUMAN = Body(BodyDims(1.75)).rcs_per_area


class Pet:
    """A simulated pet following a ``PetScript``.

    Parameters
    ----------
    object_id
        Id carried by the truth and by every scatterer.
    species
        Must match the script's species.
    script
        The timeline.
    dt_s
        Finite-difference step for velocities (s).
    """

    def __init__(self, object_id: int, species: Species, script: PetScript, *, dt_s: float = 0.005):
        if script.species != species:
            raise ValueError(
                f"Pet {object_id}: the script is for a {script.species!r}, not {species!r}"
            )
        self.object_id = int(object_id)
        self.species = species
        self.script = script
        self.dt_s = float(dt_s)
        size = script.size
        self._radii = np.array(
            [size.body_radius_m, 0.55 * size.body_radius_m, 0.12 * size.body_radius_m]
            + [0.22 * size.body_radius_m] * 4
        )
        self._segment = np.repeat(np.arange(7), _SEG_COUNT)
        self._part = np.repeat(_SEG_PART, _SEG_COUNT)
        per_area = _PER_AREA_HUMAN * FUR_FACTOR
        self._rcs_per_area_cand = per_area / _SEG_COUNT.astype(np.float64)
        self._breathes = self._segment == 0
        self._cache: dict[float, tuple[F64, F64]] = {}

    @property
    def duration_s(self) -> float:
        """Length of the script (s)."""
        return self.script.duration_s

    def joints(self, t_s: ArrayLike) -> F64:
        """``(T, 12, 3)`` pet joints (m, world)."""
        return _pet_fk(self.script.params(t_s), self.script.size)

    def truths(self, t_s: ArrayLike) -> list[ObjectTruth]:
        """Ground truth at many times."""
        t = np.atleast_1d(np.asarray(t_s, dtype=np.float64))
        n = t.shape[0]
        q = self.script.params(np.concatenate([t - self.dt_s, t]))
        j = _pet_fk(q, self.script.size)
        centre = 0.5 * (j[:, 0] + j[:, 1])
        vel = (centre[n:] - centre[:n]) / self.dt_s
        za, zb = j[n:, _SEG_A, 2], j[n:, _SEG_B, 2]
        top = (np.maximum(za, zb) + self._radii).max(axis=1)
        return [
            ObjectTruth(
                object_id=self.object_id,
                kind="pet",
                activity=self.script.activity(float(t[k])),
                fall_phase="none",
                centre=centre[n + k],
                velocity=vel[k],
                top_z=float(top[k]),
                heading_rad=float(q[n + k, _YAW]),
                subject_id=self.species,
            )
            for k in range(n)
        ]

    def _pair(self, t_s: float) -> tuple[F64, F64]:
        hit = self._cache.get(t_s)
        if hit is None:
            q = self.script.params(np.array([t_s - self.dt_s, t_s]))
            hit = (q, _pet_fk(q, self.script.size))
            if len(self._cache) >= 4:
                self._cache.pop(next(iter(self._cache)))
            self._cache[t_s] = hit
        return hit

    def truth(self, t_s: float) -> ObjectTruth:
        """Ground truth at ``t_s`` (shares the pose cache with ``scatterers``)."""
        q, j = self._pair(float(t_s))
        centre = 0.5 * (j[:, 0] + j[:, 1])
        top = (np.maximum(j[1, _SEG_A, 2], j[1, _SEG_B, 2]) + self._radii).max()
        return ObjectTruth(
            object_id=self.object_id,
            kind="pet",
            activity=self.script.activity(float(t_s)),
            fall_phase="none",
            centre=centre[1],
            velocity=(centre[1] - centre[0]) / self.dt_s,
            top_z=float(top),
            heading_rad=float(q[1, _YAW]),
            subject_id=self.species,
        )

    def scatterers(
        self, t_s: float, radar_position_w: ArrayLike, rng: np.random.Generator
    ) -> Scatterers:
        """Scattering candidates at ``t_s`` on the side facing ``radar_position_w``."""
        q, j = self._pair(float(t_s))
        pos, vel, rcs = _sample_capsules(
            j[1, _SEG_A],
            j[1, _SEG_B],
            j[0, _SEG_A],
            j[0, _SEG_B],
            self._radii,
            self._segment,
            self._rcs_per_area_cand,
            np.where(self._breathes, q[1, _BREATH], 0.0),
            np.where(self._breathes, q[0, _BREATH], 0.0),
            self.dt_s,
            float(q[1, _YAW] - q[0, _YAW]),
            np.asarray(radar_position_w, dtype=np.float64),
            rng,
            1.2,
        )
        n = pos.shape[0]
        return Scatterers(
            position_w=pos,
            velocity_w=vel,
            rcs_m2=rcs,
            object_id=np.full(n, self.object_id, dtype=np.int32),
            kind=np.full(n, ObjectKind.PET, dtype=np.uint8),
            part=self._part.copy(),
        )
