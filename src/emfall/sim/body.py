"""An articulated human body: skeleton, forward kinematics and radar scattering centres.

The body is 15 capsules (head, torso, pelvis, upper arms, forearms, hands, thighs, shins,
feet) around the bones of a 20-joint skeleton. A pose is a vector of ``N_PARAMS`` pose
parameters (``P``: root position, heading, whole-body pitch and roll, trunk flexion, joint
angles, breathing); :func:`forward_kinematics` turns ``(T, N_PARAMS)`` parameters into
``(T, N_JOINTS, 3)`` joint positions in the world frame {W} (z up, floor at z = 0), fully
vectorised over time.

Proportions are Winter's segment-length fractions of stature ``H`` (D. A. Winter,
*Biomechanics and Motor Control of Human Movement*, 4th ed., 2009, fig. 4.1, after Drillis &
Contini): hip (greater trochanter) 0.530 H, knee 0.285 H, ankle 0.039 H, shoulder 0.818 H,
upper arm 0.186 H, forearm 0.146 H, hand 0.108 H, foot 0.152 H, shoulder width 0.259 H,
hip width 0.191 H. Segment masses (centre of mass) are Winter's table 4.1 fractions.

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

from dataclasses import dataclass
from enum import IntEnum

import numpy as np
from numpy.typing import NDArray

from emfall.sim.scatterers import BodyPart, ObjectKind, Scatterers

__all__ = [
    "N_JOINTS",
    "N_PARAMS",
    "RCS_FRONTAL_M2",
    "SEGMENT_PARTS",
    "Body",
    "BodyDims",
    "J",
    "P",
    "forward_kinematics",
    "neutral_pose",
    "sample_capsules",
]

F64 = NDArray[np.float64]

#: Whole-body RCS of a 1.75 m adult seen from the front (m²); see the module docstring.
RCS_FRONTAL_M2 = 0.7
_REF_STATURE_M = 1.75


class J(IntEnum):
    """Skeleton joints (rows of the ``(T, N_JOINTS, 3)`` pose array)."""

    PELVIS = 0  # hip-joint centre: the root
    WAIST = 1
    NECK = 2
    HEAD_END = 3  # centre of the top hemisphere of the head capsule
    SHOULDER_L = 4
    SHOULDER_R = 5
    ELBOW_L = 6
    ELBOW_R = 7
    WRIST_L = 8
    WRIST_R = 9
    HAND_L = 10
    HAND_R = 11
    HIP_L = 12
    HIP_R = 13
    KNEE_L = 14
    KNEE_R = 15
    ANKLE_L = 16
    ANKLE_R = 17
    TOE_L = 18
    TOE_R = 19


N_JOINTS = len(J)


class P(IntEnum):
    """Pose parameters (columns of the ``(T, N_PARAMS)`` parameter array).

    Angles in rad. Body frame: x forward, y left, z up. ``PITCH`` > 0 tips the whole body
    forward (face down), ``ROLL`` > 0 tips it to its right. Flexions are positive forward
    (hip, shoulder, trunk, neck) or positive bent (knee, elbow); ``ANKLE`` > 0 points the
    toes down relative to the shin. Hip and shoulder angles are measured from the body's
    vertical axis, not from the trunk.

    The root height is ``GROUND * (contact + LIFT) + (1 - GROUND) * Z_ABS``: with
    ``GROUND = 1`` the feet stand on the floor (``LIFT`` raises the body, e.g. in a jump's
    flight), with ``GROUND = 0`` the pelvis is at ``Z_ABS`` (sitting, lying, falling). In
    both cases the body is lifted if any capsule would go below the floor.
    ``BREATH`` (m) inflates the torso and pelvis capsules (chest-wall motion).
    """

    X = 0
    Y = 1
    Z_ABS = 2
    GROUND = 3
    LIFT = 4
    YAW = 5
    PITCH = 6
    ROLL = 7
    TRUNK_FLEX = 8
    TRUNK_SIDE = 9
    NECK_FLEX = 10
    HIP_FLEX_L = 11
    HIP_FLEX_R = 12
    HIP_ABD_L = 13
    HIP_ABD_R = 14
    KNEE_L = 15
    KNEE_R = 16
    ANKLE_L = 17
    ANKLE_R = 18
    SH_FLEX_L = 19
    SH_FLEX_R = 20
    SH_ABD_L = 21
    SH_ABD_R = 22
    ELBOW_L = 23
    ELBOW_R = 24
    BREATH = 25


N_PARAMS = len(P)

# Segments: (proximal joint, distal joint, radius as a fraction of H, part, candidates).
_SEGMENTS: tuple[tuple[J, J, float, BodyPart, int], ...] = (
    (J.NECK, J.HEAD_END, 0.055, BodyPart.HEAD, 6),
    (J.WAIST, J.NECK, 0.075, BodyPart.TORSO, 12),
    (J.PELVIS, J.WAIST, 0.075, BodyPart.PELVIS, 8),
    (J.SHOULDER_L, J.ELBOW_L, 0.025, BodyPart.UPPER_ARM, 5),
    (J.SHOULDER_R, J.ELBOW_R, 0.025, BodyPart.UPPER_ARM, 5),
    (J.ELBOW_L, J.WRIST_L, 0.020, BodyPart.FOREARM, 4),
    (J.ELBOW_R, J.WRIST_R, 0.020, BodyPart.FOREARM, 4),
    (J.WRIST_L, J.HAND_L, 0.015, BodyPart.HAND, 2),
    (J.WRIST_R, J.HAND_R, 0.015, BodyPart.HAND, 2),
    (J.HIP_L, J.KNEE_L, 0.040, BodyPart.THIGH, 7),
    (J.HIP_R, J.KNEE_R, 0.040, BodyPart.THIGH, 7),
    (J.KNEE_L, J.ANKLE_L, 0.028, BodyPart.SHIN, 6),
    (J.KNEE_R, J.ANKLE_R, 0.028, BodyPart.SHIN, 6),
    (J.ANKLE_L, J.TOE_L, 0.020, BodyPart.FOOT, 4),
    (J.ANKLE_R, J.TOE_R, 0.020, BodyPart.FOOT, 4),
)
#: Body part of each segment, in segment order.
SEGMENT_PARTS: tuple[BodyPart, ...] = tuple(s[3] for s in _SEGMENTS)
_SEG_A = np.array([s[0] for s in _SEGMENTS], dtype=np.intp)
_SEG_B = np.array([s[1] for s in _SEGMENTS], dtype=np.intp)
_SEG_R_FRAC = np.array([s[2] for s in _SEGMENTS])
_SEG_COUNT = np.array([s[4] for s in _SEGMENTS], dtype=np.intp)
_BREATHING_SEGMENTS = np.array([1, 2], dtype=np.intp)  # torso, pelvis

# Winter (2009) table 4.1 mass fractions per segment (head+neck, thorax+abdomen, pelvis,
# upper arm, forearm, hand, thigh, leg, foot); each segment's mass sits at its bone centre.
_SEG_MASS = np.array(
    [
        0.081,
        0.355,
        0.142,
        0.028,
        0.028,
        0.016,
        0.016,
        0.006,
        0.006,
        0.100,
        0.100,
        0.0465,
        0.0465,
        0.0145,
        0.0145,
    ]
)


@dataclass(frozen=True, slots=True)
class BodyDims:
    """Segment lengths and radii of one subject (m), from stature and Winter's fractions.

    Parameters
    ----------
    stature_m
        Standing height, floor to vertex (m).
    leg_scale, arm_scale
        Multiplicative individual deviations of leg and arm lengths from Winter's
        fractions (1 = average proportions); the trunk absorbs the leg deviation so the
        stature stays exact.
    girth_scale
        Multiplicative deviation of the segment radii (body build).
    """

    stature_m: float
    leg_scale: float = 1.0
    arm_scale: float = 1.0
    girth_scale: float = 1.0

    def __post_init__(self) -> None:
        if not 0.5 <= self.stature_m <= 2.3:
            raise ValueError(f"BodyDims.stature_m must be in [0.5, 2.3] m; got {self.stature_m}")
        for name in ("leg_scale", "arm_scale", "girth_scale"):
            value = getattr(self, name)
            if not 0.7 <= value <= 1.3:
                raise ValueError(f"BodyDims.{name} must be in [0.7, 1.3]; got {value}")

    @property
    def thigh_m(self) -> float:
        """Hip to knee (Winter: 0.530 H − 0.285 H)."""
        return 0.245 * self.stature_m * self.leg_scale

    @property
    def shin_m(self) -> float:
        """Knee to ankle (Winter: 0.285 H − 0.039 H)."""
        return 0.246 * self.stature_m * self.leg_scale

    @property
    def ankle_height_m(self) -> float:
        """Ankle joint above the sole (Winter: 0.039 H)."""
        return 0.039 * self.stature_m

    @property
    def foot_length_m(self) -> float:
        """Ankle to toe-tip bone, horizontal (about 0.11 H of Winter's 0.152 H foot)."""
        return 0.11 * self.stature_m

    @property
    def hip_half_width_m(self) -> float:
        """Half the distance between the hip-joint centres (about half of 0.191 H, inset)."""
        return 0.052 * self.stature_m

    @property
    def pelvis_m(self) -> float:
        """Hip-joint centre to waist."""
        return 0.10 * self.stature_m

    @property
    def torso_m(self) -> float:
        """Waist to neck base (the trunk absorbs the leg-length deviation)."""
        return 0.83 * self.stature_m - self.standing_pelvis_height_m - self.pelvis_m

    @property
    def head_m(self) -> float:
        """Neck base to the centre of the head's top hemisphere."""
        return (1.0 - 0.83 - 0.055 * self.girth_scale) * self.stature_m

    @property
    def shoulder_half_width_m(self) -> float:
        """Half the distance between the shoulder-joint centres (inset from 0.259 H / 2)."""
        return 0.105 * self.stature_m

    @property
    def shoulder_drop_m(self) -> float:
        """Shoulder joints below the neck base."""
        return 0.012 * self.stature_m

    @property
    def upper_arm_m(self) -> float:
        """Shoulder to elbow (Winter: 0.186 H)."""
        return 0.186 * self.stature_m * self.arm_scale

    @property
    def forearm_m(self) -> float:
        """Elbow to wrist (Winter: 0.146 H)."""
        return 0.146 * self.stature_m * self.arm_scale

    @property
    def hand_m(self) -> float:
        """Wrist to the hand's distal capsule centre (about 0.08 H of Winter's 0.108 H)."""
        return 0.08 * self.stature_m * self.arm_scale

    @property
    def radii_m(self) -> F64:
        """``(n_segments,)`` capsule radii (m), in segment order."""
        r: F64 = _SEG_R_FRAC * self.stature_m * self.girth_scale
        return r

    @property
    def foot_radius_m(self) -> float:
        """Radius of the foot capsule (m)."""
        return float(self.radii_m[13])

    @property
    def standing_pelvis_height_m(self) -> float:
        """Root height of the neutral standing pose (legs straight)."""
        return self.thigh_m + self.shin_m + self.ankle_height_m


def neutral_pose(x_m: float = 0.0, y_m: float = 0.0, yaw_rad: float = 0.0) -> F64:
    """``(N_PARAMS,)`` relaxed standing pose at ``(x_m, y_m)`` facing ``yaw_rad`` (world)."""
    p = np.zeros(N_PARAMS)
    p[P.X], p[P.Y], p[P.YAW] = x_m, y_m, yaw_rad
    p[P.GROUND] = 1.0
    p[P.KNEE_L] = p[P.KNEE_R] = np.deg2rad(3.0)
    p[P.HIP_FLEX_L] = p[P.HIP_FLEX_R] = np.deg2rad(1.5)
    p[P.ANKLE_L] = p[P.ANKLE_R] = np.deg2rad(-1.5)
    p[P.SH_ABD_L] = p[P.SH_ABD_R] = np.deg2rad(6.0)
    p[P.ELBOW_L] = p[P.ELBOW_R] = np.deg2rad(12.0)
    return p


def _limb(length_m: float, flex: F64, abd: F64, side: float) -> F64:
    """``(T, 3)`` limb vectors: ``(0, 0, -L)`` abducted by ``abd`` then flexed by ``flex``."""
    ca = np.cos(abd)
    return length_m * np.stack([ca * np.sin(flex), side * np.sin(abd), -ca * np.cos(flex)], -1)


def _body_rotations(q: F64) -> tuple[F64, F64]:
    """``(T, 3, 3)`` rotations body→world and trunk→world from the pose parameters."""
    yaw, pitch, roll = q[:, P.YAW], q[:, P.PITCH], q[:, P.ROLL]
    cy, sy = np.cos(yaw), np.sin(yaw)
    cp, sp = np.cos(pitch), np.sin(pitch)
    cr, sr = np.cos(roll), np.sin(roll)
    T = q.shape[0]
    # R_body = Rz(yaw) @ Ry(pitch) @ Rx(roll)
    R = np.empty((T, 3, 3))
    R[:, 0, 0] = cy * cp
    R[:, 0, 1] = cy * sp * sr - sy * cr
    R[:, 0, 2] = cy * sp * cr + sy * sr
    R[:, 1, 0] = sy * cp
    R[:, 1, 1] = sy * sp * sr + cy * cr
    R[:, 1, 2] = sy * sp * cr - cy * sr
    R[:, 2, 0] = -sp
    R[:, 2, 1] = cp * sr
    R[:, 2, 2] = cp * cr
    # R_trunk = Ry(flex) @ Rx(side)
    cf, sf = np.cos(q[:, P.TRUNK_FLEX]), np.sin(q[:, P.TRUNK_FLEX])
    cs, ss = np.cos(q[:, P.TRUNK_SIDE]), np.sin(q[:, P.TRUNK_SIDE])
    Rt = np.zeros((T, 3, 3))
    Rt[:, 0, 0] = cf
    Rt[:, 0, 1] = sf * ss
    Rt[:, 0, 2] = sf * cs
    Rt[:, 1, 1] = cs
    Rt[:, 1, 2] = -ss
    Rt[:, 2, 0] = -sf
    Rt[:, 2, 1] = cf * ss
    Rt[:, 2, 2] = cf * cs
    return R, R @ Rt


# Radius of the capsule surface around each joint, used by the floor-contact check.
def _joint_radii(dims: BodyDims) -> F64:
    r = np.zeros(N_JOINTS)
    radii = dims.radii_m
    for a, b, rr in zip(_SEG_A, _SEG_B, radii, strict=True):
        r[a] = max(r[a], rr)
        r[b] = max(r[b], rr)
    return r


def forward_kinematics(params: F64, dims: BodyDims) -> F64:
    """Joint positions for a sequence of poses.

    Parameters
    ----------
    params
        ``(T, N_PARAMS)`` pose parameters (see ``P``).
    dims
        The subject's segment dimensions.

    Returns
    -------
    ndarray
        ``(T, N_JOINTS, 3)`` joint positions (m), world frame {W}.
    """
    q = np.atleast_2d(np.asarray(params, dtype=np.float64))
    T = q.shape[0]
    R_body, R_up = _body_rotations(q)

    # Legs in the body frame (origin at the root).
    legs = np.zeros((T, 8, 3))  # hip L/R, knee L/R, ankle L/R, toe L/R
    for side_i, (side, hf, ha, kn, an) in enumerate(
        (
            (1.0, P.HIP_FLEX_L, P.HIP_ABD_L, P.KNEE_L, P.ANKLE_L),
            (-1.0, P.HIP_FLEX_R, P.HIP_ABD_R, P.KNEE_R, P.ANKLE_R),
        )
    ):
        flex, abd = q[:, hf], q[:, ha]
        shin_angle = flex - q[:, kn]
        hip = np.zeros((T, 3))
        hip[:, 1] = side * dims.hip_half_width_m
        knee = hip + _limb(dims.thigh_m, flex, abd, side)
        ankle = knee + _limb(dims.shin_m, shin_angle, abd, side)
        g = shin_angle - q[:, an]  # foot pitch: > 0 toes up
        dz = dims.ankle_height_m - dims.foot_radius_m
        toe = ankle.copy()
        toe[:, 0] += dims.foot_length_m * np.cos(g) + dz * np.sin(g)
        toe[:, 2] += dims.foot_length_m * np.sin(g) - dz * np.cos(g)
        legs[:, side_i] = hip
        legs[:, 2 + side_i] = knee
        legs[:, 4 + side_i] = ankle
        legs[:, 6 + side_i] = toe

    # Upper body in the trunk frame (origin at the root).
    up = np.zeros((T, 12, 3))  # waist, neck, head, sh L/R, elbow L/R, wrist L/R, hand L/R
    up[:, 0, 2] = dims.pelvis_m
    up[:, 1, 2] = dims.pelvis_m + dims.torso_m
    nf = q[:, P.NECK_FLEX]
    up[:, 2, 0] = up[:, 1, 0] + dims.head_m * np.sin(nf)
    up[:, 2, 2] = up[:, 1, 2] + dims.head_m * np.cos(nf)
    for side_i, (side, sfx, sab, el) in enumerate(
        (
            (1.0, P.SH_FLEX_L, P.SH_ABD_L, P.ELBOW_L),
            (-1.0, P.SH_FLEX_R, P.SH_ABD_R, P.ELBOW_R),
        )
    ):
        sh = up[:, 1].copy()
        sh[:, 1] = side * dims.shoulder_half_width_m
        sh[:, 2] -= dims.shoulder_drop_m
        f, b = q[:, sfx], q[:, sab]
        elbow = sh + _limb(dims.upper_arm_m, f, b, side)
        fdir = _limb(1.0, f + q[:, el], b, side)
        wrist = elbow + dims.forearm_m * fdir
        hand = wrist + dims.hand_m * fdir
        up[:, 3 + side_i] = sh
        up[:, 5 + side_i] = elbow
        up[:, 7 + side_i] = wrist
        up[:, 9 + side_i] = hand

    leg_w = legs @ R_body.transpose(0, 2, 1)
    up_w = up @ R_up.transpose(0, 2, 1)
    joints = np.empty((T, N_JOINTS, 3))
    joints[:, 0] = 0.0
    joints[:, 1:4] = up_w[:, 0:3]
    joints[:, 4:12] = up_w[:, 3:11]
    joints[:, 12:20] = leg_w

    # Root height: feet on the floor and/or an absolute height, never below the floor.
    foot_low = np.minimum(
        joints[:, [J.ANKLE_L, J.ANKLE_R], 2] - dims.ankle_height_m,
        joints[:, [J.TOE_L, J.TOE_R], 2] - dims.foot_radius_m,
    ).min(axis=1)
    g = q[:, P.GROUND]
    z = g * (q[:, P.LIFT] - foot_low) + (1.0 - g) * q[:, P.Z_ABS]
    support = -(joints[:, :, 2] - _joint_radii_cached(dims)).min(axis=1)
    z = np.maximum(z, support)
    joints[:, :, 0] += q[:, None, P.X]
    joints[:, :, 1] += q[:, None, P.Y]
    joints[:, :, 2] += z[:, None]
    return joints


_RADII_CACHE: dict[BodyDims, F64] = {}


def _joint_radii_cached(dims: BodyDims) -> F64:
    r = _RADII_CACHE.get(dims)
    if r is None:
        if len(_RADII_CACHE) > 256:
            _RADII_CACHE.clear()
        r = _joint_radii(dims)
        _RADII_CACHE[dims] = r
    return r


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
    b = np.cross(u, n0)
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
        self.joint_radii_m = _joint_radii_cached(dims)
        q = neutral_pose()[None, :]
        j = forward_kinematics(q, dims)[0]
        lengths = np.linalg.norm(j[_SEG_B] - j[_SEG_A], axis=1)
        frontal = 2.0 * self.radii_m * lengths + np.pi * self.radii_m**2
        self._rcs_per_area = rcs_frontal_m2 / float(frontal.sum())
        self._half_angle = half_angle_rad
        self.candidate_segment = np.repeat(np.arange(len(_SEGMENTS)), _SEG_COUNT)
        self.candidate_part = np.repeat(np.array(SEGMENT_PARTS, dtype=np.uint8), _SEG_COUNT)
        self._breathes = np.isin(self.candidate_segment, _BREATHING_SEGMENTS)
        self._count = _SEG_COUNT.astype(np.float64)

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
        mid = 0.5 * (joints[:, _SEG_A] + joints[:, _SEG_B])
        com: F64 = np.einsum("s,tsk->tk", _SEG_MASS, mid) / _SEG_MASS.sum()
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
            joints_now[_SEG_A],
            joints_now[_SEG_B],
            joints_prev[_SEG_A],
            joints_prev[_SEG_B],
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
