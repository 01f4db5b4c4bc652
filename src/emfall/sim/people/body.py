"""An articulated human body as radar scatterers: capsules around the skeleton's bones.

The body is 15 capsules (head, torso, pelvis, upper arms, forearms, hands, thighs, shins,
feet) around the bones of the 20-joint skeleton of ``emfall.sim.people.skeleton`` (joints
``Joint``, pose parameters ``PoseParam``, ``BodyDims``, ``neutral_pose``) posed by
``emfall.sim.people.kinematics.forward_kinematics``.

Radar cross-section. Measured mean RCS of adults at 24 and 77 GHz is of the order of
−10…0 dBsm, strongly aspect- and posture-dependent (Fortuny-Guasch & Chareau, JRC report
EUR 25762, 2013); the simulator uses ``0.7 m²`` for a 1.75 m person seen from the front
(``RCS_FRONTAL_M2``), scaled with stature squared. Each segment gets a share proportional to
its projected area seen from the radar (a capsule of radius r and bone length L seen at
angle θ to its axis projects ``2 r L sin θ + π r²``): the physical-optics regime, where the
backscatter of a rough, body-sized object scales with its illuminated area. The radar model's
one calibration constant absorbs the absolute level, so only the shares matter for the
point-cloud statistics.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from emfall.sim.people.kinematics import forward_kinematics, joint_radii
from emfall.sim.people.skeleton import (
    BREATHING_SEGMENTS,
    N_SEGMENTS,
    SEGMENT_CANDIDATES,
    SEGMENT_DISTAL,
    SEGMENT_MASS_FRACTIONS,
    SEGMENT_PARTS,
    SEGMENT_PROXIMAL,
    BodyDims,
    neutral_pose,
)
from emfall.sim.radar.scatterers import ObjectKind, Scatterers

__all__ = ["RCS_FRONTAL_M2", "Body", "sample_capsules"]

F64 = NDArray[np.float64]

#: Whole-body RCS of a 1.75 m adult seen from the front (m²); see the module docstring.
RCS_FRONTAL_M2 = 0.7
_REF_STATURE_M = 1.75


def _cross(a: F64, b: F64) -> F64:
    """``np.cross`` of ``(N, 3)`` rows, the same products and differences in the same order
    (bit for bit), without its axis shuffling (a quarter of its time on small arrays)."""
    a0, a1, a2 = a[:, 0], a[:, 1], a[:, 2]
    b0, b1, b2 = b[:, 0], b[:, 1], b[:, 2]
    out = np.empty_like(a)
    np.subtract(a1 * b2, a2 * b1, out=out[:, 0])
    np.subtract(a2 * b0, a0 * b2, out=out[:, 1])
    np.subtract(a0 * b1, a1 * b0, out=out[:, 2])
    return out


def sample_capsules(
    a_now: F64,
    b_now: F64,
    a_prev: F64,
    b_prev: F64,
    radii_m: F64,
    candidate_segment: NDArray[np.intp],
    rcs_per_area_per_candidate: F64,
    inflate_now_m: F64 | float,
    inflate_prev_m: F64 | float,
    dt_s: float,
    dyaw_rad: float,
    radar_position_w: F64,
    rng: np.random.Generator,
    half_angle_rad: float,
) -> tuple[F64, F64, F64]:
    """Random surface points on the radar-facing side of capsules, with their velocities.

    Parameters
    ----------
    a_now, b_now, a_prev, b_prev
        ``(S, 3)`` bone end points (m, world) of ``S`` capsules at ``t`` and ``t - dt_s``.
    radii_m
        ``(S,)`` capsule radii.
    candidate_segment
        ``(N,)`` capsule index of every candidate.
    rcs_per_area_per_candidate
        ``(S,)`` RCS per m² of projected area divided by the capsule's candidate count.
    inflate_now_m, inflate_prev_m
        ``(N,)`` (or scalar) radius offsets at both times (breathing).
    dt_s, dyaw_rad
        Finite-difference step and the heading change over it (the surface turns with
        the body).
    radar_position_w
        ``(3,)`` radar position (m, world).
    rng
        Draws the positions along the bone and around the facing generatrix.
    half_angle_rad
        Angular spread around the generatrix facing the radar.

    Returns
    -------
    position_w, velocity_w, rcs_m2
        ``(N, 3)``, ``(N, 3)``, ``(N,)``.
    """
    seg = candidate_segment
    n = seg.shape[0]
    axis_now = b_now - a_now
    axis_prev = b_prev - a_prev
    len_now = np.sqrt((axis_now * axis_now).sum(1))
    u_now = axis_now / np.maximum(len_now, 1e-9)[:, None]
    u_prev = axis_prev / np.maximum(np.sqrt((axis_prev * axis_prev).sum(1)), 1e-9)[:, None]

    # Per capsule: the projected area toward the radar sets the RCS share.
    mid = 0.5 * (a_now + b_now)
    to_radar = radar_position_w - mid
    to_radar /= np.maximum(np.sqrt((to_radar * to_radar).sum(1)), 1e-9)[:, None]
    cos_t = np.clip((to_radar * u_now).sum(1), -1.0, 1.0)
    r = radii_m
    area = 2.0 * r * len_now * np.sqrt(1.0 - cos_t * cos_t) + np.pi * r * r
    rcs: F64 = (rcs_per_area_per_candidate * area)[seg]

    s = np.asarray(rng.random(n), dtype=np.float64)
    phi = (2.0 * np.asarray(rng.random(n), dtype=np.float64) - 1.0) * half_angle_rad
    c_now = a_now[seg] + s[:, None] * axis_now[seg]
    c_prev = a_prev[seg] + s[:, None] * axis_prev[seg]
    u = u_now[seg]
    d = radar_position_w - c_now
    n0 = d - (d * u).sum(1)[:, None] * u
    n0_len = np.sqrt((n0 * n0).sum(1))
    bad = n0_len < 1e-9  # looking straight down a bone: any perpendicular faces the radar
    if bad.any():
        alt = np.cross(u[bad], np.array([0.0, 0.0, 1.0]))
        alt[np.sqrt((alt * alt).sum(1)) < 1e-9] = np.array([1.0, 0.0, 0.0])
        n0[bad] = alt
        n0_len[bad] = np.sqrt((alt * alt).sum(1))
    n0 /= n0_len[:, None]
    b = _cross(u, n0)
    normal_now = np.cos(phi)[:, None] * n0 + np.sin(phi)[:, None] * b

    # The same material point at t - dt: turned back with the heading, re-projected.
    cy, sy = np.cos(dyaw_rad), np.sin(dyaw_rad)
    normal_prev = np.empty_like(normal_now)
    normal_prev[:, 0] = cy * normal_now[:, 0] + sy * normal_now[:, 1]
    normal_prev[:, 1] = -sy * normal_now[:, 0] + cy * normal_now[:, 1]
    normal_prev[:, 2] = normal_now[:, 2]
    up = u_prev[seg]
    normal_prev -= (normal_prev * up).sum(1)[:, None] * up
    normal_prev /= np.maximum(np.sqrt((normal_prev * normal_prev).sum(1)), 1e-9)[:, None]

    radius = r[seg]
    p_now: F64 = c_now + (radius + inflate_now_m)[:, None] * normal_now
    p_prev = c_prev + (radius + inflate_prev_m)[:, None] * normal_prev
    v: F64 = (p_now - p_prev) / dt_s
    return p_now, v, rcs


class Body:
    """Scattering model of one subject's body.

    Parameters
    ----------
    dims
        Segment dimensions.
    rcs_frontal_m2
        Whole-body RCS seen from the front in the neutral pose (m²); default
        ``RCS_FRONTAL_M2`` scaled by ``(stature / 1.75 m)²``.
    half_angle_rad
        Candidates are spread over ``±half_angle_rad`` around each capsule's radar-facing
        generatrix (the visible half-cylinder is ``±π/2``; grazing points are weak).
    """

    def __init__(
        self,
        dims: BodyDims,
        rcs_frontal_m2: float | None = None,
        half_angle_rad: float = 1.2,
    ) -> None:
        self.dims = dims
        if rcs_frontal_m2 is None:
            rcs_frontal_m2 = RCS_FRONTAL_M2 * (dims.stature_m / _REF_STATURE_M) ** 2
        if rcs_frontal_m2 <= 0:
            raise ValueError(f"Body.rcs_frontal_m2 must be > 0; got {rcs_frontal_m2}")
        self.radii_m = dims.radii_m
        self.joint_radii_m = joint_radii(dims)
        q = neutral_pose()[None, :]
        j = forward_kinematics(q, dims)[0]
        lengths = np.linalg.norm(j[SEGMENT_DISTAL] - j[SEGMENT_PROXIMAL], axis=1)
        frontal = 2.0 * self.radii_m * lengths + np.pi * self.radii_m**2
        self._rcs_per_area = rcs_frontal_m2 / float(frontal.sum())
        self._half_angle = half_angle_rad
        self.candidate_segment = np.repeat(np.arange(N_SEGMENTS), SEGMENT_CANDIDATES)
        self.candidate_part = np.repeat(np.array(SEGMENT_PARTS, dtype=np.uint8), SEGMENT_CANDIDATES)
        self._breathes = np.isin(self.candidate_segment, BREATHING_SEGMENTS)
        self._count = SEGMENT_CANDIDATES.astype(np.float64)

    @property
    def rcs_per_area(self) -> float:
        """RCS per m² of projected area (m²/m²) of this body's surface."""
        return self._rcs_per_area

    @property
    def n_candidates(self) -> int:
        """Scattering candidates per frame."""
        return int(self.candidate_segment.shape[0])

    def centre_of_mass(self, joints: F64) -> F64:
        """``(T, 3)`` centre of mass (m, world) of ``(T, N_JOINTS, 3)`` joint positions."""
        mid = 0.5 * (joints[:, SEGMENT_PROXIMAL] + joints[:, SEGMENT_DISTAL])
        com: F64 = (
            np.einsum("s,tsk->tk", SEGMENT_MASS_FRACTIONS, mid) / SEGMENT_MASS_FRACTIONS.sum()
        )
        return com

    def top_z(self, joints: F64) -> F64:
        """``(T,)`` height of the highest body surface point above the floor (m)."""
        top: F64 = (joints[:, :, 2] + self.joint_radii_m).max(axis=1)
        return top

    def scatterers(
        self,
        joints_now: F64,
        joints_prev: F64,
        dt_s: float,
        dyaw_rad: float,
        breath_now_m: float,
        breath_prev_m: float,
        radar_position_w: F64,
        rng: np.random.Generator,
        object_id: int,
    ) -> Scatterers:
        """Scattering candidates on the radar-facing side of every segment.

        Parameters
        ----------
        joints_now, joints_prev
            ``(N_JOINTS, 3)`` joint positions (m, world) at ``t`` and ``t - dt_s``.
        dt_s
            Time step of the finite difference (s).
        dyaw_rad
            Heading change from ``t - dt_s`` to ``t`` (rad): carries a turning body's
            surface points around with it.
        breath_now_m, breath_prev_m
            Chest-wall displacement at both times (m).
        radar_position_w
            ``(3,)`` radar antenna position (m, world).
        rng
            Draws the candidates' positions on the segments.
        object_id
            Label of every candidate.

        Returns
        -------
        Scatterers
            ``n_candidates`` scatterers; velocities are the material velocities of the
            sampled surface points, so swinging limbs carry their own micro-Doppler.
        """
        p_now, v, rcs = sample_capsules(
            joints_now[SEGMENT_PROXIMAL],
            joints_now[SEGMENT_DISTAL],
            joints_prev[SEGMENT_PROXIMAL],
            joints_prev[SEGMENT_DISTAL],
            self.radii_m,
            self.candidate_segment,
            self._rcs_per_area / self._count,
            np.where(self._breathes, breath_now_m, 0.0),
            np.where(self._breathes, breath_prev_m, 0.0),
            dt_s,
            dyaw_rad,
            radar_position_w,
            rng,
            self._half_angle,
        )
        n = p_now.shape[0]
        return Scatterers(
            position_w=p_now,
            velocity_w=v,
            rcs_m2=rcs,
            object_id=np.full(n, object_id, dtype=np.int32),
            kind=np.full(n, ObjectKind.PERSON, dtype=np.uint8),
            part=self.candidate_part.copy(),
        )
