"""Ego-motion: sensor points to the world frame (paper eq. 1) and Doppler compensation.

``T_WS(t) = T_WR(t) · T_RS``: ``T_RS`` is the mount (``emfall.geometry.RadarMount``) and
``T_WR(t)`` the odometry pose interpolated to the frame's timestamp (SE(3) geodesic between
the two samples around ``t``; past the newest sample it is extrapolated with the newest twist
and the frame is counted as degraded).

Doppler compensation removes the sensor's own velocity projected on each point's line of sight:
a point at unit direction ``u`` (sensor frame) moving at ``v_p`` reads ``(v_p − v_s) · u``;
adding ``v_s · u`` leaves ``v_p · u``, so static clutter reads ≈ 0 m/s while the robot walks.

Beyond the paper, :func:`ransac_ego_velocity` estimates the sensor velocity from the static
points' Doppler-versus-direction profile (static points satisfy ``d = −v_s · u``), so the
odometry's claim can be checked (a slipping humanoid's odometry lies).
"""

from __future__ import annotations

import bisect
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from emfall.geometry import (
    RadarMount,
    interpolate_transform,
    rot_z,
    sensor_velocity_world,
    yaw_of,
)
from emfall.types import RobotState

__all__ = [
    "EgoPose",
    "OdometryBuffer",
    "azimuth_spread_deg",
    "compensate_doppler",
    "ransac_ego_velocity",
]

F64 = NDArray[np.float64]


@dataclass(frozen=True, slots=True, eq=False)
class EgoPose:
    """The sensor's pose and velocity at one frame time.

    Attributes
    ----------
    T_WS
        ``(4, 4)`` sensor {S} → world {W} (eq. 1).
    v_sensor_w
        ``(3,)`` antenna velocity in {W} (m/s).
    extrapolated_s
        How far past the newest odometry sample the pose was extrapolated (0 = interpolated).
    """

    T_WS: F64
    v_sensor_w: F64
    extrapolated_s: float = 0.0


class OdometryBuffer:
    """Recent odometry samples; the pose at any time by interpolation.

    Parameters
    ----------
    mount
        The radar extrinsic ``T_RS``.
    capacity
        Samples kept (oldest dropped first).
    """

    def __init__(self, mount: RadarMount, capacity: int = 64) -> None:
        self.mount = mount
        self._T_RS = mount.T_RS
        self._lever = self._T_RS[:3, 3].copy()
        self.capacity = capacity
        self._times: list[float] = []
        self._states: list[RobotState] = []
        self.rejected = 0

    def __len__(self) -> int:
        return len(self._states)

    def clear(self) -> None:
        """Forget every sample."""
        self._times.clear()
        self._states.clear()

    def add(self, state: RobotState) -> bool:
        """Store one sample; returns False (and counts it) for a non-finite one."""
        t = float(state.timestamp_s)
        if not (np.isfinite(t) and np.all(np.isfinite(state.T_WR))):
            self.rejected += 1
            return False
        if not np.isfinite(state.vx + state.vy + state.wz):
            self.rejected += 1
            return False
        if self._times and t <= self._times[-1]:
            if t == self._times[-1]:
                self._states[-1] = state
                return True
            # an older sample arriving late: insert it in time order
            i = bisect.bisect_left(self._times, t)
            self._times.insert(i, t)
            self._states.insert(i, state)
        else:
            self._times.append(t)
            self._states.append(state)
        if len(self._times) > self.capacity:
            del self._times[0]
            del self._states[0]
        return True

    def robot_pose(self, t_s: float) -> tuple[F64, float, float, float, float]:
        """``(T_WR, vx, vy, wz, extrapolated_s)`` at ``t_s``.

        Raises
        ------
        LookupError
            When the buffer is empty.
        """
        if not self._states:
            raise LookupError("no odometry sample yet")
        times = self._times
        i = bisect.bisect_right(times, t_s)
        if i == 0:
            s = self._states[0]
            return np.asarray(s.T_WR), s.vx, s.vy, s.wz, 0.0
        if i == len(times):
            s = self._states[-1]
            dt = t_s - times[-1]
            T = np.asarray(s.T_WR)
            if dt > 0.0:
                T = _extrapolate(T, s.vx, s.vy, s.wz, dt)
            return T, s.vx, s.vy, s.wz, dt
        a, b = self._states[i - 1], self._states[i]
        alpha = (t_s - times[i - 1]) / (times[i] - times[i - 1])
        T = interpolate_transform(a.T_WR, b.T_WR, alpha)
        lerp = 1.0 - alpha
        return (
            T,
            lerp * a.vx + alpha * b.vx,
            lerp * a.vy + alpha * b.vy,
            lerp * a.wz + alpha * b.wz,
            0.0,
        )

    def pose(self, t_s: float) -> EgoPose:
        """The sensor pose and velocity at ``t_s`` (eq. 1)."""
        T_WR, vx, vy, wz, extra = self.robot_pose(t_s)
        v = sensor_velocity_world(T_WR, vx, vy, wz, self._lever)
        return EgoPose(T_WR @ self._T_RS, v, extra)


def _extrapolate(T_WR: F64, vx: float, vy: float, wz: float, dt: float) -> F64:
    """Planar constant-twist motion of ``T_WR`` over ``dt`` (midpoint yaw)."""
    yaw = yaw_of(T_WR)
    mid = yaw + 0.5 * wz * dt
    c, s = np.cos(mid), np.sin(mid)
    out = T_WR.copy()
    out[:3, :3] = rot_z(wz * dt) @ T_WR[:3, :3]
    out[0, 3] += (c * vx - s * vy) * dt
    out[1, 3] += (s * vx + c * vy) * dt
    return out


def compensate_doppler(xyz_s: F64, doppler: F64, v_sensor_s: F64, *, out: F64 | None = None) -> F64:
    """Radial Doppler with the sensor's own motion removed.

    Parameters
    ----------
    xyz_s
        ``(N, 3)`` point positions, sensor frame {S} (m).
    doppler
        ``(N,)`` measured radial Doppler (m/s, + = away).
    v_sensor_s
        ``(3,)`` sensor velocity expressed in {S} (m/s).

    Returns
    -------
    ``(N,)`` ``doppler + v_sensor · u`` with ``u`` each point's unit line of sight (points at
    the antenna keep their Doppler).
    """
    r = np.sqrt(np.einsum("ij,ij->i", xyz_s, xyz_s))
    proj = xyz_s @ v_sensor_s
    np.divide(proj, r, out=proj, where=r > 1e-6)
    proj[r <= 1e-6] = 0.0
    if out is None:
        return doppler + proj
    np.add(doppler, proj, out=out)
    return out


def ransac_ego_velocity(
    xyz_s: F64,
    doppler: F64,
    rng: np.random.Generator,
    *,
    iterations: int = 30,
    inlier_mps: float = 0.1,
    planar: bool = False,
    min_inliers: int = 6,
    min_spread_deg: float = 0.0,
) -> tuple[F64, int] | None:
    """Sensor velocity (sensor frame {S}) from static points' Doppler (RANSAC + least squares).

    Static points satisfy ``doppler_i = −u_i · v_s``; moving targets are the outliers.

    Parameters
    ----------
    xyz_s
        ``(N, 3)`` points in {S}.
    doppler
        ``(N,)`` measured Doppler (m/s).
    planar
        Solve only the two in-plane components (sensor x, y) when elevations carry no
        information (2-D clouds).
    min_spread_deg
        The inliers' azimuths (about the sensor's boresight) must spread at least this much
        (standard deviation, degrees), else ``None``: points that all look the same way are
        one body moving rigidly, whose Doppler fits a "sensor velocity" as well as the static
        scene's does. Only a fit across a wide view is a fit to the static scene.

    Returns
    -------
    ``(v_s (3,), inlier count)``, or ``None`` when fewer than ``min_inliers`` points agree
    (or they spread less than ``min_spread_deg``).
    """
    n = int(xyz_s.shape[0])
    k = 2 if planar else 3
    if n < max(min_inliers, k + 1) or iterations <= 0:
        return None
    r = np.linalg.norm(xyz_s, axis=1)
    ok = r > 1e-6
    U = xyz_s[ok] / r[ok, None]
    d = doppler[ok]
    if planar:
        U = U[:, :2]
    n = int(U.shape[0])
    if n < max(min_inliers, k + 1):
        return None
    best: NDArray[np.bool_] | None = None
    best_count = 0
    A = -U
    for _ in range(iterations):
        idx = rng.choice(n, size=k, replace=False)
        try:
            v = np.linalg.solve(A[idx], d[idx])
        except np.linalg.LinAlgError:
            continue
        inl = np.abs(A @ v - d) < inlier_mps
        c = int(inl.sum())
        if c > best_count:
            best, best_count = inl, c
    if best is None or best_count < min_inliers:
        return None
    if min_spread_deg > 0.0 and azimuth_spread_deg(U[best]) < min_spread_deg:
        return None
    v, *_ = np.linalg.lstsq(A[best], d[best], rcond=None)
    out = np.zeros(3)
    out[: v.shape[0]] = v
    return out, best_count


def azimuth_spread_deg(U: F64) -> float:
    """Standard deviation (degrees) of the azimuths of unit lines of sight ``U`` ``(N, ≥2)``.

    Azimuth is ``atan2(x, y)`` in the sensor frame (TI convention: y along the boresight),
    so the field of view (within ±90°) never wraps.
    """
    if U.shape[0] < 2:
        return 0.0
    az = np.arctan2(U[:, 0], U[:, 1])
    return float(np.degrees(np.std(az)))
