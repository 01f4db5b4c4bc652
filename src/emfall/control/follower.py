"""The embodied-monitoring controller: leader → subgoal → local planner, with search and
active verification.

``FollowController.step(t_s, robot_state, tracks)`` runs at the observation rate of paper
Fig. 3 (it may be called every radar frame; between observations it returns the command in
force) and goes through these modes:

``follow``
    A leader is tracked (``LeaderSelector``): subgoal ``d`` behind it (eq. 2, held over the
    0.5 s horizon), speed cap eq. 3, the planner reaches the subgoal facing the leader (viewpoint
    keeping: the boresight on the person keeps them inside the azimuth field of view, ``d`` in
    the range sweet spot) and never closer than ρ to it.
``search``
    The leader was lost upright: a walker is looked for 1.5 s of walking beyond where they
    were last seen (out through a doorway, say); a still person at the last seen position,
    stopping ``search_arrive_m`` outside the ρ circle around it (a person standing still
    fades from the tracker and may still be there). Goals behind walls are reached along the
    map's shortest route.
``scan``
    Arrived (or stuck) without re-acquiring, having faced the spot until ``search_hold_s``
    after the loss, or after ``search_timeout_s`` of searching, or when nobody was tracked
    in the first ``search_hold_s``: turn in place to sweep the field of view until someone
    is tracked.
``verify``
    A drop was reported (``notify_drop``, e.g. from the fall detector), the leader vanished
    low (last top-of-body height below ``low_height_m``), or the leader has stayed low for
    a second: go to the nearest viewpoint from which the floor at the person's position is
    inside the elevation field of view (never closer than ρ), face the spot and watch.
    Verification ends when the leader is tracked upright again within ``VERIFY_RELEASE_M``
    of the target for ``VERIFY_UPRIGHT_S`` (the person got up); an upright track elsewhere
    neither ends it nor moves the target.
``idle``
    At start-up, for ``search_hold_s`` before anybody was tracked: stand still.

Every command is the planner's (or a braking / turning ramp) and respects the robot limits
relative to the previous command; a blocked planner brakes.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from emfall.config import ControlConfig, EmfallConfig, MountConfig
from emfall.control.leader import LastSeen, LeaderSelector
from emfall.control.occupancy import OccupancyMap
from emfall.control.people_planner import SubgoalScheduler
from emfall.control.planner import DynamicWindowPlanner, RobotLimits, VelocityCommand
from emfall.control.viewpoint import in_field_of_view, verification_viewpoint
from emfall.geometry import yaw_of
from emfall.types import RobotState, Track

__all__ = ["ControlMode", "ControlOutput", "FollowController"]

F64 = NDArray[np.float64]

ControlMode = Literal["idle", "follow", "search", "scan", "verify"]

#: Radius given to other moving objects (pets, other people) as obstacles (m).
OBJECT_RADIUS_M = 0.3
#: A goal closer than this counts as reached (m): the robot holds still rather than chase
#: the decimetre noise of the tracked position.
GOAL_TOLERANCE_M = 0.15
#: Verification ends only when an upright leader is tracked this close to the target (m):
#: the person got up there. An upright track elsewhere (a ghost, another person) does not
#: end it, nor does it move the target.
VERIFY_RELEASE_M = 1.0
#: ... and upright there for this long without a break (s): a lying person's track height
#: flickers above ``low_height_m`` for a frame or two (a raised arm, a multipath point).
VERIFY_UPRIGHT_S = 2.0


@dataclass(frozen=True, slots=True, eq=False)
class ControlOutput:
    """What one control step decided (also what the decision module reports, paper §III-D).

    Attributes
    ----------
    t_s
        Time of the decision (s).
    command
        Velocity command in the robot frame.
    mode
        The controller's mode.
    leader_id
        Track id followed, ``None`` without a leader.
    goal_xy
        ``(2,)`` goal of the planner (subgoal, last seen position or viewpoint), world frame;
        ``None`` when idle or scanning.
    look_at_xy
        ``(2,)`` point the boresight is turned to, ``None`` when facing the goal.
    v_max_mps
        Speed cap in force (eq. 3 while following, v-bar otherwise).
    distance_m
        Robot–leader (or robot–verification target) distance (m), NaN without one.
    blocked
        The planner found no admissible velocity and braked.
    target_in_view
        In ``verify``: the floor at the target is inside the radar's field of view.
    decided
        Whether this step made a new decision (``False``: the held command of an earlier one).
    """

    t_s: float
    command: VelocityCommand
    mode: ControlMode
    leader_id: int | None = None
    goal_xy: F64 | None = None
    look_at_xy: F64 | None = None
    v_max_mps: float = 0.0
    distance_m: float = float("nan")
    blocked: bool = False
    target_in_view: bool = False
    decided: bool = True


@dataclass(slots=True)
class _Verification:
    target_xy: F64
    since_s: float
    viewpoint_xy: F64 | None
    reason: str
    reached_s: float | None = None
    upright_since_s: float | None = None


class FollowController:
    """Leader selection, people-as-planner subgoal, dynamic-window planner, search and
    verification (see the module docstring).

    Parameters
    ----------
    config
        The ``[control]`` section.
    mount
        The radar mount (``[radar.mount]``): the viewpoint geometry uses its height and tilt.
    occupancy
        Static map of the home; ``None`` plans without one (only tracked objects avoided).
    sight
        What blocks the radar's line of sight when choosing a verification viewpoint (the
        walls); ``None`` = ``occupancy`` (then furniture blocks it too).
    """

    def __init__(
        self,
        config: ControlConfig | None = None,
        *,
        mount: MountConfig | None = None,
        occupancy: OccupancyMap | None = None,
        sight: OccupancyMap | None = None,
    ) -> None:
        self.config = cfg = config if config is not None else ControlConfig()
        self.mount = mount if mount is not None else MountConfig()
        self.occupancy = occupancy if occupancy is not None else OccupancyMap.empty()
        #: What blocks the radar's line of sight (walls; low furniture does not).
        self.sight = sight if sight is not None else self.occupancy
        self.limits = RobotLimits.from_config(cfg)
        self.planner = DynamicWindowPlanner.from_config(cfg)
        self.selector = LeaderSelector(
            min_confidence=cfg.leader_min_confidence,
            lost_after_s=cfg.leader_lost_after_s,
            reacquire_radius_m=cfg.reacquire_radius_m,
            reacquire_growth_mps=cfg.reacquire_growth_mps,
            reacquire_wait_s=cfg.reacquire_wait_s,
            plausible=None if self.occupancy.is_empty else self._plausible,
        )
        self.scheduler = SubgoalScheduler(
            d_m=cfg.follow_distance_m,
            rho_m=cfg.capture_distance_m,
            k_v_per_s=cfg.speed_gain_per_s,
            v_bar_mps=cfg.speed_cap_mps,
            observation_period_s=cfg.observation_period_s,
            horizon_s=cfg.subgoal_horizon_s,
        )
        self.reset()

    @classmethod
    def from_config(
        cls,
        config: EmfallConfig,
        *,
        occupancy: OccupancyMap | None = None,
        sight: OccupancyMap | None = None,
    ) -> FollowController:
        """A controller for the whole config (``[control]`` and ``[radar.mount]``)."""
        return cls(config.control, mount=config.radar.mount, occupancy=occupancy, sight=sight)

    def reset(self) -> None:
        """Back to the start: no leader, no command, idle."""
        self.selector.reset()
        self.scheduler.reset()
        self._cmd = VelocityCommand()
        self._t_cmd: float | None = None
        self._last: ControlOutput | None = None
        self._verify: _Verification | None = None
        self._verified_loss: float | None = None  # last_seen.t_s of the loss already verified
        self._low_since: float | None = None
        self._search_arrived = False
        self._stuck_since: float | None = None
        self._route: tuple[float, F64, F64] | None = None
        self._t_start: float | None = None

    @property
    def last_output(self) -> ControlOutput | None:
        """The latest decision."""
        return self._last

    # ------------------------------------------------------------------ inputs

    def notify_drop(self, position_xy: ArrayLike, t_s: float) -> None:
        """A drop (fall) was detected at ``position_xy`` ``(2,)`` (m, world): verify it."""
        self._start_verify(np.asarray(position_xy, dtype=np.float64)[:2].copy(), t_s, "drop")

    def _plausible(self, xy: F64) -> bool:
        # Within 0.5 m of free space: a person on a bed or sofa is plausible, a multipath
        # ghost mirrored behind a wall usually is not.
        offsets = np.array([[0.0, 0.0], [0.5, 0.0], [-0.5, 0.0], [0.0, 0.5], [0.0, -0.5]])
        return bool(np.any(self.occupancy.clearance(xy[None, :2] + offsets) > 0.0))

    def _start_verify(self, target: F64, t_s: float, reason: str) -> None:
        if not self.config.active_verification:
            return
        self._verify = _Verification(
            target_xy=target, since_s=t_s, viewpoint_xy=None, reason=reason
        )
        self._stuck_since = None

    # ------------------------------------------------------------------ step

    def step(self, t_s: float, robot: RobotState, tracks: Sequence[Track]) -> ControlOutput:
        """One control step at time ``t_s`` (s) from the robot's odometry and this frame's
        tracks (world frame, the same odometry-anchored frame as ``robot``)."""
        cfg = self.config
        if (
            self._last is not None
            and self._t_cmd is not None
            and t_s - self._t_cmd < cfg.observation_period_s - 1e-6
        ):
            return _held(self._last)
        if self._t_start is None:
            self._t_start = t_s
        dt = cfg.observation_period_s if self._t_cmd is None else t_s - self._t_cmd
        dt = float(min(max(dt, 1e-3), 2.0 * cfg.observation_period_s))
        T = robot.T_WR
        pose = np.array([T[0, 3], T[1, 3], yaw_of(T)])
        leader = self.selector.update(tracks, t_s, pose[:2])
        obstacles = self._obstacles(tracks, leader)
        out = self._decide(t_s, dt, pose, leader, obstacles)
        self._cmd = out.command
        self._t_cmd = t_s
        self._last = out
        return out

    def _obstacles(self, tracks: Sequence[Track], leader: Track | None) -> F64:
        rows = [
            (float(tr.state[0]), float(tr.state[1]), OBJECT_RADIUS_M)
            for tr in tracks
            if (leader is None or tr.track_id != leader.track_id)
            and tr.status in ("confirmed", "coasting")
            and tr.time_since_update_s <= self.config.leader_lost_after_s
            # a ghost (low confidence human) is not a body in the way
            and (not tr.is_human or tr.confidence >= self.config.leader_min_confidence)
        ]
        return np.array(rows, dtype=np.float64).reshape(-1, 3)

    def _decide(
        self, t_s: float, dt: float, pose: F64, leader: Track | None, obstacles: F64
    ) -> ControlOutput:
        cfg = self.config
        last = self.selector.last_seen
        if leader is not None:
            self._search_arrived = False
            top = float(leader.height_m) if np.isfinite(leader.height_m) else 2.0 * leader.state[2]
            if top < cfg.low_height_m:
                self._low_since = t_s if self._low_since is None else self._low_since
                if self._verify is not None:
                    self._verify.upright_since_s = None
            else:
                self._low_since = None
                v = self._verify
                if v is not None and _near(leader, v.target_xy):
                    v.upright_since_s = t_s if v.upright_since_s is None else v.upright_since_s
                    if t_s - v.since_s > 1.0 and t_s - v.upright_since_s >= VERIFY_UPRIGHT_S:
                        self._verify = None  # tracked upright again: back to following
                elif v is not None:
                    v.upright_since_s = None
            if (
                self._verify is None
                and self._low_since is not None
                and t_s - self._low_since >= 1.0
            ):
                self._start_verify(
                    np.asarray(leader.state[:2], dtype=np.float64).copy(), t_s, "low"
                )
        elif (
            self._verify is None
            and last is not None
            and last.top_m < cfg.low_height_m
            and self._verified_loss != last.t_s
        ):
            self._verified_loss = last.t_s
            self._start_verify(last.xy.copy(), t_s, "vanished low")
        if self._verify is not None:
            return self._do_verify(self._verify, t_s, dt, pose, leader, obstacles)
        if leader is not None:
            return self._do_follow(t_s, dt, pose, leader, obstacles)
        if last is None:
            if self._t_start is not None and t_s - self._t_start < cfg.search_hold_s:
                # Give the tracker time to confirm whoever is in front before looking around.
                return self._ramp_out(t_s, dt, "idle", VelocityCommand())
            return self._ramp_out(
                t_s, dt, "scan", VelocityCommand(0.0, 0.0, cfg.search_yaw_rate_rps)
            )
        return self._do_search(t_s, dt, pose, last, obstacles)

    def _plan(
        self,
        t_s: float,
        dt: float,
        pose: F64,
        goal: F64,
        *,
        mode: ControlMode,
        v_cap: float,
        look_at: F64 | None,
        keep_out: tuple[float, float, float] | None,
        obstacles: F64,
        leader_id: int | None = None,
        distance_m: float = float("nan"),
        target_in_view: bool = False,
    ) -> ControlOutput:
        if float(np.hypot(*(goal - pose[:2]))) < GOAL_TOLERANCE_M:
            goal = pose[:2].copy()  # arrived: hold still instead of chasing tracking noise
        goal, look_at = self._local_goal(t_s, pose, goal, look_at)
        res = self.planner.plan(
            pose,
            self._cmd,
            goal,
            dt_s=dt,
            v_cap_mps=v_cap,
            look_at_xy=look_at,
            occupancy=self.occupancy,
            keep_out=keep_out,
            obstacles=obstacles,
        )
        return ControlOutput(
            t_s=t_s,
            command=res.command,
            mode=mode,
            leader_id=leader_id,
            goal_xy=goal,
            look_at_xy=look_at,
            v_max_mps=v_cap,
            distance_m=distance_m,
            blocked=res.blocked,
            target_in_view=target_in_view,
        )

    def _local_goal(
        self, t_s: float, pose: F64, goal: F64, look_at: F64 | None
    ) -> tuple[F64, F64 | None]:
        """The goal itself when the robot's body fits along the straight line to it
        (``_body_fits``); otherwise a waypoint up to 2 m along the shortest route (through
        doorways), facing the way.

        The dynamic window is local: a goal in the next room, behind a wall, would leave it
        in a dead end. The route is recomputed when the goal moved by 0.3 m or after 1 s.
        """
        occ = self.occupancy
        if occ.is_empty or self._body_fits(pose[:2], goal):
            self._route = None
            return goal, look_at
        cached = self._route
        if cached is None or t_s - cached[0] > 1.0 or float(np.hypot(*(cached[1] - goal))) > 0.3:
            path = occ.route(pose[:2], goal, clearance_m=self.config.robot_radius_m)
            self._route = None if path is None else (t_s, goal.copy(), path)
            cached = self._route
        if cached is None:
            return goal, look_at
        path = cached[2]
        seg = np.hypot(*np.diff(path, axis=0).T)
        along = np.concatenate([[0.0], np.cumsum(seg)])
        # Nearest route point to the robot, then the farthest visible one within 2 m ahead.
        k0 = int(np.argmin(np.hypot(*(path - pose[:2]).T)))
        best = path[min(k0 + 1, path.shape[0] - 1)]
        for k in range(k0 + 1, path.shape[0]):
            if along[k] - along[k0] > 2.0:
                break
            if self._body_fits(pose[:2], path[k]):
                best = path[k]
        return np.asarray(best, dtype=np.float64), None

    def _body_fits(self, a: F64, b: F64) -> bool:
        """Whether the robot's body fits along the straight segment ``a → b``: every point of
        it (every 5 cm) at least ``robot_radius_m`` from an obstacle, or no closer than at
        ``a`` (a robot already near a table may drive away from it). A thin line of sight
        is not enough: a straight line grazing a table corner left the dynamic window in a
        local minimum, stopped in front of it."""
        n = max(int(np.ceil(float(np.hypot(*(b - a))) / 0.05)), 1)
        pts = a[None, :] + (b - a)[None, :] * np.linspace(0.0, 1.0, n + 1)[:, None]
        clear = self.occupancy.clearance(pts)
        need = min(self.config.robot_radius_m, float(clear[0]))
        return bool(np.all(clear[1:] >= need - 1e-9))

    def _do_follow(
        self, t_s: float, dt: float, pose: F64, leader: Track, obstacles: F64
    ) -> ControlOutput:
        cfg = self.config
        p_h = np.asarray(leader.state[:2], dtype=np.float64)
        sub = self.scheduler.update(t_s, pose[:2], p_h, leader.state[3:5], leader.track_id)
        # Eq. 3 caps the pursuit: inside rho with a still person it is 0, so a robot that the
        # person walked up to could not back away (a doorway standoff). Closer than d, the
        # robot may retreat at k_v per metre short of d (beyond the paper).
        short = cfg.follow_distance_m - sub.distance_m
        v_cap = max(sub.v_max_mps, min(cfg.speed_cap_mps, cfg.speed_gain_per_s * max(short, 0.0)))
        return self._plan(
            t_s,
            dt,
            pose,
            sub.goal_xy,
            mode="follow",
            v_cap=v_cap,
            look_at=p_h,
            keep_out=(float(p_h[0]), float(p_h[1]), cfg.capture_distance_m),
            obstacles=obstacles,
            leader_id=leader.track_id,
            distance_m=float(np.hypot(*(p_h - pose[:2]))),
        )

    def _do_search(
        self, t_s: float, dt: float, pose: F64, last: LastSeen, obstacles: F64
    ) -> ControlOutput:
        cfg = self.config
        self.scheduler.reset()
        lost_for = t_s - last.t_s
        if lost_for > cfg.search_timeout_s:
            # Searching has failed: stay put and keep sweeping the field of view, so whoever
            # comes into view (in this room or through a doorway) is picked up.
            self._search_arrived = True
        # A walker was last seen heading somewhere (out through a doorway, say): look where
        # they went, 1.5 s of walking further. A still person may still stand there unseen
        # (a still person fades from the tracker): approach no closer than rho.
        walking = float(np.hypot(*last.velocity_xy)) > 0.3
        spot = last.xy
        if walking:
            ahead = last.xy + 1.5 * last.velocity_xy
            if self.occupancy.is_empty or self.occupancy.is_free(ahead, cfg.robot_radius_m):
                spot = ahead
        dist = float(np.hypot(*(spot - pose[:2])))
        arrive = cfg.search_arrive_m if walking else cfg.capture_distance_m + cfg.search_arrive_m
        keep = None if walking else (float(spot[0]), float(spot[1]), cfg.capture_distance_m)
        if not self._search_arrived and dist > arrive:
            out = self._plan(
                t_s,
                dt,
                pose,
                spot,
                mode="search",
                v_cap=cfg.speed_cap_mps,
                look_at=spot if not walking else None,
                keep_out=keep,
                obstacles=obstacles,
                distance_m=dist,
            )
            slow = out.command.speed_mps < 0.05 and abs(out.command.wz) < 0.05
            if out.blocked or slow:
                self._stuck_since = t_s if self._stuck_since is None else self._stuck_since
                if t_s - self._stuck_since > 2.0:
                    self._search_arrived = True
            else:
                self._stuck_since = None
            return out
        self._search_arrived = True
        if lost_for < cfg.search_hold_s:
            # Watch the spot first: a person standing still reappears when they move again.
            return self._plan(
                t_s,
                dt,
                pose,
                pose[:2].copy(),
                mode="search",
                v_cap=cfg.speed_cap_mps,
                look_at=spot,
                keep_out=keep,
                obstacles=obstacles,
                distance_m=dist,
            )
        return self._ramp_out(t_s, dt, "scan", VelocityCommand(0.0, 0.0, cfg.search_yaw_rate_rps))

    def _do_verify(
        self,
        v: _Verification,
        t_s: float,
        dt: float,
        pose: F64,
        leader: Track | None,
        obstacles: F64,
    ) -> ControlOutput:
        cfg = self.config
        self.scheduler.reset()
        if leader is not None and _near(leader, v.target_xy):
            # The person moving on the floor (or getting up) drags the target along; another
            # track picked as leader meanwhile (a ghost of the moving robot, say) does not.
            v.target_xy = np.asarray(leader.state[:2], dtype=np.float64).copy()
        if v.viewpoint_xy is None or (
            self._stuck_since is not None and t_s - self._stuck_since > 2.0
        ):
            v.viewpoint_xy = verification_viewpoint(
                pose[:2],
                v.target_xy,
                mount=self.mount,
                elevation_fov_deg=cfg.elevation_fov_deg,
                min_distance_m=cfg.capture_distance_m,
                margin_m=cfg.verify_margin_m,
                occupancy=self.occupancy,
                clearance_m=cfg.robot_radius_m + cfg.clearance_margin_m,
                sight=self.sight,
            )
            self._stuck_since = None
        goal = v.viewpoint_xy if v.viewpoint_xy is not None else pose[:2].copy()
        target_xyz = np.array([v.target_xy[0], v.target_xy[1], 0.0])
        in_view = in_field_of_view(
            pose,
            target_xyz,
            self.mount,
            azimuth_fov_deg=cfg.azimuth_fov_deg,
            elevation_fov_deg=cfg.elevation_fov_deg,
        )
        dist_goal = float(np.hypot(*(goal - pose[:2])))
        if dist_goal < cfg.verify_arrive_m and v.reached_s is None:
            v.reached_s = t_s
        out = self._plan(
            t_s,
            dt,
            pose,
            goal,
            mode="verify",
            v_cap=cfg.speed_cap_mps,
            look_at=v.target_xy,
            keep_out=(float(v.target_xy[0]), float(v.target_xy[1]), cfg.capture_distance_m),
            obstacles=obstacles,
            leader_id=None if leader is None else leader.track_id,
            distance_m=float(np.hypot(*(v.target_xy - pose[:2]))),
            target_in_view=in_view,
        )
        if out.blocked or (dist_goal > cfg.verify_arrive_m and out.command.speed_mps < 0.02):
            self._stuck_since = t_s if self._stuck_since is None else self._stuck_since
        else:
            self._stuck_since = None
        return out

    @property
    def verification(self) -> tuple[F64, float, float | None, str] | None:
        """``(target_xy, since_s, viewpoint_reached_s, reason)`` while verifying, else ``None``."""
        v = self._verify
        if v is None:
            return None
        return v.target_xy.copy(), v.since_s, v.reached_s, v.reason

    def _ramp_out(
        self, t_s: float, dt: float, mode: ControlMode, target: VelocityCommand
    ) -> ControlOutput:
        cmd = ramp_toward(self._cmd, target, dt, self.limits)
        return ControlOutput(t_s=t_s, command=cmd, mode=mode, v_max_mps=0.0)


def ramp_toward(
    current: VelocityCommand, target: VelocityCommand, dt_s: float, limits: RobotLimits
) -> VelocityCommand:
    """The command one step from ``current`` toward ``target`` within the limits."""
    c = np.array([current.vx, current.vy])
    d = np.array([target.vx, target.vy]) - c
    n = float(np.hypot(d[0], d[1]))
    dv = limits.max_accel_mps2 * dt_s
    if n > dv:
        d *= dv / n
    v = c + d
    dw = limits.max_yaw_accel_rps2 * dt_s
    w = current.wz + float(np.clip(target.wz - current.wz, -dw, dw))
    w = float(np.clip(w, -limits.max_yaw_rate_rps, limits.max_yaw_rate_rps))
    return VelocityCommand(float(v[0]), float(v[1]), w)


def _near(track: Track, xy: F64) -> bool:
    """Whether ``track`` is within ``VERIFY_RELEASE_M`` of the verification target ``xy``."""
    return float(np.hypot(*(np.asarray(track.state[:2], dtype=np.float64) - xy))) <= (
        VERIFY_RELEASE_M
    )


def _held(out: ControlOutput) -> ControlOutput:
    return replace(out, decided=False)
