"""The radar's platform: a fixed stand or a walking humanoid carrying it.

A ``Platform`` owns the robot's planar pose in the world frame {W} and its twist in the
robot frame {R} (REP-103), the radar mount ``T_RS`` and, on a walking robot, a vertical gait
bob of the mount and a drifting odometry. It moves in one of three ways:

- fixed (a stand or a robot parked): pose constant, no bob, odometry = truth;
- along a path: waypoints walked at constant speed, turning in place at each corner
  (a time-parameterised path; the pose at any time is exact, not integrated);
- by velocity commands (``command_velocity(vx, vy, wz)``): the hook a following controller
  drives in closed loop; the twist tracks the command within acceleration limits and speed
  caps and the pose is integrated (midpoint rule, 5 ms sub-steps). A command given to a
  platform on a path takes over from the current pose and twist.

Time only moves forward, and only when asked: ``advance_to(t)`` (or ``step(dt)``) integrates
the bob phase, the commanded motion and the odometry up to ``t``. The queries (``state``,
``odometry``, ``T_WR``, ``T_WS``, ``bob_m``, ``sensor_velocity_w``) describe the platform at
its clock ``t_s`` and change nothing, so asking twice gives the same answer.

Unitree G1 limits (estimates, stated as such): a walk capped at 1.0 m/s indoors (the maker
quotes up to 2 m/s), 1.0 m/s² acceleration, 1.5 rad/s yaw rate. Gait bob: ±1–3 cm at
1.5–2 Hz while walking, zero standing (radar-facts.md §3).

The limits, bob and drift parameters live in ``emfall.sim.robot.platform_params`` and the
path in ``emfall.sim.robot.trajectory``.
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from emfall.config import MountConfig
from emfall.errors import ConfigError
from emfall.geometry import RadarMount, make_transform, rot_z, se2_transform
from emfall.sim.robot.platform_params import GaitBob, OdometryDrift, PlatformLimits
from emfall.sim.robot.trajectory import PathTrajectory
from emfall.types import RobotState

__all__ = ["Platform"]

F64 = NDArray[np.float64]

#: Integration sub-step (s).
SUBSTEP_S = 0.005


def _wrap(a: float) -> float:
    """``a`` wrapped into [-pi, pi) (the scalar form of ``wrap_angle``)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


Mode = Literal["fixed", "path", "command"]


class Platform:
    """A radar on a fixed stand or on a walking robot (see the module docstring).

    Parameters
    ----------
    mount
        The radar extrinsic on the robot (``MountConfig`` or ``RadarMount``).
    x_m, y_m, yaw_rad
        Initial planar pose of the robot base in the world frame.
    mode
        ``"fixed"`` (never moves), ``"command"`` (starts still, driven by
        ``command_velocity``) or ``"path"`` (needs ``path``).
    path
        The trajectory for ``mode="path"``; its first waypoint overrides ``x_m``, ``y_m``.
    limits, bob, drift
        Robot limits, gait bob (``None``: no bob) and odometry errors (``None``: exact).
        A fixed platform has neither bob nor drift.
    rng
        Random source of the odometry noise.
    t0_s
        The platform's clock at construction.
    """

    def __init__(
        self,
        mount: MountConfig | RadarMount,
        *,
        x_m: float = 0.0,
        y_m: float = 0.0,
        yaw_rad: float = 0.0,
        mode: Mode = "command",
        path: PathTrajectory | None = None,
        limits: PlatformLimits | None = None,
        bob: GaitBob | None = None,
        drift: OdometryDrift | None = None,
        rng: np.random.Generator | None = None,
        t0_s: float = 0.0,
    ) -> None:
        if isinstance(mount, MountConfig):
            mount = RadarMount(
                height_m=mount.height_m,
                azimuth_tilt_deg=mount.azimuth_tilt_deg,
                elevation_tilt_deg=mount.elevation_tilt_deg,
                x_m=mount.x_m,
                y_m=mount.y_m,
            )
        if mode not in ("fixed", "path", "command"):
            raise ConfigError(
                f"platform mode must be one of 'fixed', 'path', 'command'; got {mode!r}"
            )
        if mode == "path" and path is None:
            raise ConfigError("platform mode 'path' needs a PathTrajectory; got path=None")
        self.mount = mount
        self._T_RS = mount.T_RS
        self.mode: Mode = mode
        self.path = path
        self.limits = limits if limits is not None else PlatformLimits()
        self.bob = None if mode == "fixed" else (bob if bob is not None else GaitBob())
        self.drift = None if mode == "fixed" else (drift if drift is not None else OdometryDrift())
        self.rng = rng if rng is not None else np.random.default_rng(0)
        self._t = float(t0_s)
        if path is not None and mode == "path":
            x_m, y_m, yaw_rad, vx, vy, wz = path.pose_twist(self._t)
        else:
            vx = vy = wz = 0.0
        self._pose = np.array([x_m, y_m, yaw_rad], dtype=np.float64)
        self._twist = np.array([vx, vy, wz], dtype=np.float64)
        self._cmd = np.zeros(3)
        self._odom = self._pose.copy()
        self._bob_phase = 0.0
        self._bob_amp = 0.0
        self._bob_omega = 0.0

    # ------------------------------------------------------------------ construction

    @classmethod
    def fixed(
        cls, mount: MountConfig | RadarMount, x_m: float, y_m: float, yaw_rad: float
    ) -> Platform:
        """A radar on a stand (or a parked robot) at a fixed pose."""
        return cls(mount, x_m=x_m, y_m=y_m, yaw_rad=yaw_rad, mode="fixed")

    @classmethod
    def on_path(
        cls,
        mount: MountConfig | RadarMount,
        waypoints_xy: ArrayLike,
        speed_mps: float,
        *,
        t_start_s: float = 0.0,
        rng: np.random.Generator | None = None,
        limits: PlatformLimits | None = None,
        bob: GaitBob | None = None,
        drift: OdometryDrift | None = None,
    ) -> Platform:
        """A robot walking through ``waypoints_xy`` ``(K, 2)`` at ``speed_mps``.

        The speed is capped at ``limits.max_speed_mps`` and corners are turned in place at
        ``limits.max_yaw_rate_rps``.
        """
        lim = limits if limits is not None else PlatformLimits()
        path = PathTrajectory(
            np.asarray(waypoints_xy, dtype=np.float64),
            min(speed_mps, lim.max_speed_mps),
            turn_rate_rps=lim.max_yaw_rate_rps,
            t_start_s=t_start_s,
        )
        return cls(mount, mode="path", path=path, limits=lim, bob=bob, drift=drift, rng=rng)

    # ------------------------------------------------------------------ driving

    def command_velocity(self, vx: float, vy: float, wz: float) -> None:
        """Velocity command in the robot frame (m/s forward, m/s left, rad/s).

        Tracked from the next step on within the acceleration limits; speeds are capped.
        A platform on a path switches to command mode from its current pose and twist.

        Raises
        ------
        ConfigError
            On a fixed platform.
        """
        if self.mode == "fixed":
            raise ConfigError("platform is fixed; command_velocity needs mode 'command' or 'path'")
        lim = self.limits
        cmd = np.array([vx, vy, wz], dtype=np.float64)
        if not np.all(np.isfinite(cmd)):
            raise ValueError(f"velocity command must be finite; got {(vx, vy, wz)}")
        cmd[1] = np.clip(cmd[1], -lim.max_lateral_mps, lim.max_lateral_mps)
        speed = float(np.hypot(cmd[0], cmd[1]))
        if speed > lim.max_speed_mps:
            cmd[:2] *= lim.max_speed_mps / speed
        cmd[2] = np.clip(cmd[2], -lim.max_yaw_rate_rps, lim.max_yaw_rate_rps)
        self._cmd = cmd
        self.mode = "command"

    def stop(self) -> None:
        """Command zero velocity (the robot decelerates within its limits)."""
        if self.mode != "fixed":
            self.command_velocity(0.0, 0.0, 0.0)

    @property
    def t_s(self) -> float:
        """The platform's clock (s)."""
        return self._t

    def step(self, dt_s: float) -> None:
        """Advance the clock by ``dt_s`` (s)."""
        if dt_s < 0.0:
            raise ValueError(f"step dt_s must be >= 0; got {dt_s}")
        self.advance_to(self._t + dt_s)

    def advance_to(self, t_s: float) -> None:
        """Integrate motion, bob and odometry up to ``t_s``.

        Raises
        ------
        ValueError
            When ``t_s`` lies before the platform's clock.
        """
        if t_s < self._t - 1e-9:
            raise ValueError(f"platform time cannot go back: at {self._t} s, asked for {t_s} s")
        if self.mode == "fixed":
            self._t = max(self._t, float(t_s))
            return
        while self._t < t_s - 1e-9:
            dt = min(SUBSTEP_S, t_s - self._t)
            self._substep(dt)

    def _substep(self, dt: float) -> None:
        # Scalar float arithmetic (math, not numpy): called every 5 ms of simulated time.
        t_new = self._t + dt
        if self.mode == "path" and self.path is not None:
            x, y, yaw, vx, vy, wz = self.path.pose_twist(t_new)
            self._pose[:] = (x, y, yaw)
            self._twist[:] = (vx, vy, wz)
            ux, uy, uw = float(vx), float(vy), float(wz)
        else:
            lim = self.limits
            tx, ty, tw = float(self._twist[0]), float(self._twist[1]), float(self._twist[2])
            dvx = float(self._cmd[0]) - tx
            dvy = float(self._cmd[1]) - ty
            n = math.hypot(dvx, dvy)
            max_dv = lim.max_accel_mps2 * dt
            if n > max_dv:
                f = max_dv / n
                dvx *= f
                dvy *= f
            a = lim.max_yaw_accel_rps2 * dt
            dw = min(max(float(self._cmd[2]) - tw, -a), a)
            nx, ny, nw = tx + dvx, ty + dvy, tw + dw
            self._twist[0], self._twist[1], self._twist[2] = nx, ny, nw
            ux, uy, uw = 0.5 * (tx + nx), 0.5 * (ty + ny), 0.5 * (tw + nw)
            px, py, pyaw = float(self._pose[0]), float(self._pose[1]), float(self._pose[2])
            yaw_mid = pyaw + 0.5 * uw * dt
            c, s = math.cos(yaw_mid), math.sin(yaw_mid)
            self._pose[0] = px + (c * ux - s * uy) * dt
            self._pose[1] = py + (s * ux + c * uy) * dt
            self._pose[2] = _wrap(pyaw + uw * dt)
        self._t = t_new
        if self.bob is not None:
            speed = math.hypot(float(self._twist[0]), float(self._twist[1]))
            amp, freq = self.bob.amplitude_and_freq(speed)
            self._bob_amp = amp
            self._bob_omega = 2.0 * math.pi * freq
            self._bob_phase = (self._bob_phase + self._bob_omega * dt) % (2.0 * math.pi)
        if math.hypot(ux, uy) > 1e-6 or abs(uw) > 1e-6:
            d = self.drift
            vx_o, vy_o, vw_o = ux, uy, uw
            if d is not None:
                noise = self.rng.normal(0.0, d.linear_noise_mps, 2)
                vx_o = vx_o * (1.0 + d.linear_scale_error) + float(noise[0])
                vy_o = vy_o * (1.0 + d.linear_scale_error) + float(noise[1])
                vw_o += d.yaw_rate_bias_rps + float(self.rng.normal(0.0, d.yaw_rate_noise_rps))
            ox, oy, oyaw = float(self._odom[0]), float(self._odom[1]), float(self._odom[2])
            yaw_mid = oyaw + 0.5 * vw_o * dt
            c, s = math.cos(yaw_mid), math.sin(yaw_mid)
            self._odom[0] = ox + (c * vx_o - s * vy_o) * dt
            self._odom[1] = oy + (s * vx_o + c * vy_o) * dt
            self._odom[2] = _wrap(oyaw + vw_o * dt)

    # ------------------------------------------------------------------ outputs

    def state(self) -> RobotState:
        """Ground-truth pose ``T_WR`` and twist (robot frame) at the platform's clock."""
        x, y, yaw = self._pose
        return RobotState(
            timestamp_s=self._t,
            T_WR=se2_transform(float(x), float(y), float(yaw)),
            vx=float(self._twist[0]),
            vy=float(self._twist[1]),
            wz=float(self._twist[2]),
        )

    def odometry(self) -> RobotState:
        """The robot's own odometry estimate (drifts while moving; exact when fixed)."""
        x, y, yaw = self._odom
        return RobotState(
            timestamp_s=self._t,
            T_WR=se2_transform(float(x), float(y), float(yaw)),
            vx=float(
                self._twist[0] * (1.0 + (self.drift.linear_scale_error if self.drift else 0.0))
            ),
            vy=float(
                self._twist[1] * (1.0 + (self.drift.linear_scale_error if self.drift else 0.0))
            ),
            wz=float(self._twist[2] + (self.drift.yaw_rate_bias_rps if self.drift else 0.0)),
        )

    def bob_m(self) -> float:
        """Vertical offset of the mount from the gait bob (m)."""
        return float(self._bob_amp * np.sin(self._bob_phase))

    def T_WR(self) -> F64:
        """``(4, 4)`` robot {R} → world {W} (truth, no bob)."""
        x, y, yaw = self._pose
        return se2_transform(float(x), float(y), float(yaw))

    def T_WS(self) -> F64:
        """``(4, 4)`` sensor {S} → world {W}: ``T_WR`` with the bob, times ``T_RS``."""
        x, y, yaw = self._pose
        T_WR = make_transform(rot_z(float(yaw)), [float(x), float(y), self.bob_m()])
        out: F64 = T_WR @ self._T_RS
        return out

    def sensor_velocity_w(self) -> F64:
        """``(3,)`` antenna velocity in the world frame (m/s).

        Base velocity, plus the yaw-rate lever arm ``ω × r`` of the mount offset, plus the
        bob's vertical velocity ``A ω cos(phase)`` (the slow change of ``A`` is neglected).
        """
        yaw = float(self._pose[2])
        c, s = np.cos(yaw), np.sin(yaw)
        vx, vy, wz = self._twist
        v = np.array([c * vx - s * vy, s * vx + c * vy, 0.0])
        rx = c * self.mount.x_m - s * self.mount.y_m
        ry = s * self.mount.x_m + c * self.mount.y_m
        v[0] += -wz * ry
        v[1] += wz * rx
        v[2] = self._bob_amp * self._bob_omega * np.cos(self._bob_phase)
        return v
