"""Build :class:`DecisionInput` values from the pipeline's tracks, events and planner state."""

from __future__ import annotations

import math
import sys
from collections.abc import Sequence

import numpy as np

from emfall.config import DecisionConfig
from emfall.decision.state import DecisionInput, FallInfo, PlanState, Posture, TargetState
from emfall.types import FallEvent, RobotState, Track

__all__ = ["build_inputs", "event_id_of", "posture_of", "target_state"]


def posture_of(height_m: float, config: DecisionConfig) -> Posture:
    """``upright`` / ``low`` / ``lying`` from the top-of-body height (m); NaN → ``unknown``."""
    if not math.isfinite(height_m):
        return "unknown"
    if height_m >= config.upright_min_height_m:
        return "upright"
    if height_m <= config.lying_max_height_m:
        return "lying"
    return "low"


def event_id_of(event: FallEvent, prefix: str = "") -> str:
    """The stable id of a fall event: the ``alert_id`` of the alert that answers it.

    Built from what identifies the event and nothing else (kind, track id, drop time in ms), so
    the same recording gives the same ids on every run and a re-sent alert keeps its id.
    """
    t_ms = round(float(event.t_drop_s) * 1000.0) if math.isfinite(event.t_drop_s) else -1
    return f"{prefix}{event.kind}-{event.track_id}-{t_ms}"


def _finite(values: np.ndarray, n: int) -> tuple[float, ...]:
    """The first ``n`` values as floats, non-finite ones 0.0, zero-padded to ``n``.

    Plain Python on the handful of values (numpy's per-call cost was most of a step's
    decision time); the same floats as ``np.where(np.isfinite(v), v, 0.0)``.
    """
    v = np.asarray(values, dtype=np.float64).ravel()[:n].tolist()
    out = [x if math.isfinite(x) else 0.0 for x in v]
    if len(out) < n:
        out += [0.0] * (n - len(out))
    return tuple(out)


def target_state(track: Track, config: DecisionConfig) -> TargetState:
    """The fused state of ``track`` as a :class:`TargetState` (non-finite values read 0)."""
    pos = _finite(track.state[:3], 3)
    vel = _finite(track.state[3:6], 3)
    height = float(track.height_m)
    conf = float(track.confidence) if math.isfinite(track.confidence) else 0.0
    return TargetState(
        track_id=int(track.track_id),
        position_m=(pos[0], pos[1], pos[2]),
        velocity_mps=(vel[0], vel[1], vel[2]),
        speed_mps=math.hypot(vel[0], vel[1]),
        height_m=height if math.isfinite(height) else None,
        posture=posture_of(height, config),
        is_human=bool(track.is_human),
        confidence=conf,
    )


def _robot_motion(
    robot_state: RobotState | None,
) -> tuple[tuple[float, float], tuple[float, float]]:
    """Robot planar position and velocity in {W}; a fixed radar sits at the origin, still."""
    if robot_state is None:
        return (0.0, 0.0), (0.0, 0.0)
    T = np.asarray(robot_state.T_WR, dtype=np.float64)
    # the rotation as numpy applies it (the same float as before, whatever BLAS does)
    vx, vy = (T[:2, :2] @ np.array([robot_state.vx, robot_state.vy], dtype=np.float64)).tolist()
    x, y = float(T[0, 3]), float(T[1, 3])
    isfinite = math.isfinite
    if not (isfinite(x) and isfinite(y) and isfinite(vx) and isfinite(vy)):
        return (0.0, 0.0), (0.0, 0.0)
    return (x, y), (vx, vy)


def _relative(
    target: TargetState, robot_state: RobotState | None
) -> tuple[float, tuple[float, float], float]:
    (rx, ry), (rvx, rvy) = _robot_motion(robot_state)
    dx, dy = target.position_m[0] - rx, target.position_m[1] - ry
    vx, vy = target.velocity_mps[0] - rvx, target.velocity_mps[1] - rvy
    dist = float(np.hypot(dx, dy))  # libm's hypot, as before (math.hypot rounds its own way)
    closing = -(dx * vx + dy * vy) / dist if dist > 1e-9 else 0.0
    return dist, (vx, vy), closing


def _nan_to_num(x: float) -> float:
    """``np.nan_to_num`` of one float: NaN -> 0.0, +-inf -> +-the largest float."""
    if x != x:
        return 0.0
    if x == math.inf:
        return sys.float_info.max
    if x == -math.inf:
        return -sys.float_info.max
    return x


def _watched(tracks: Sequence[Track], plan: PlanState | None) -> Track | None:
    """The planner's leader when it has one in view, else the most confident human track."""
    live = [t for t in tracks if t.status in ("confirmed", "coasting")]
    if plan is not None and plan.leader_id is not None:
        for t in live:
            if t.track_id == plan.leader_id:
                return t
    humans = [t for t in live if t.is_human]
    if not humans:
        return None
    return max(humans, key=lambda t: (_nan_to_num(float(t.confidence)), -t.track_id))


def build_inputs(
    timestamp_s: float,
    tracks: Sequence[Track],
    events: Sequence[FallEvent],
    config: DecisionConfig,
    robot_state: RobotState | None = None,
    plan: PlanState | None = None,
) -> tuple[DecisionInput, ...]:
    """The decision inputs of one step: one per fall event, else one for the watched person.

    Parameters
    ----------
    timestamp_s
        The frame's time (s).
    tracks
        This step's perception tracks ({W}).
    events
        This step's fall events; each yields its own input (and so exactly one alert or
        escalation).
    config
        The ``[decision]`` section.
    robot_state
        The robot's odometry; ``None`` for a fixed radar (robot at the world origin, still).
    plan
        The latest planner outputs, ``None`` when no planner runs.

    Returns
    -------
    tuple of DecisionInput
        Empty when there is no event and no human to watch.
    """
    by_id = {t.track_id: t for t in tracks}
    out: list[DecisionInput] = []
    for ev in events:
        pos = _finite(ev.position, 3)
        fall = FallInfo(
            event_id=event_id_of(ev, config.alert_id_prefix),
            kind=ev.kind,
            track_id=int(ev.track_id),
            t_drop_s=float(ev.t_drop_s),
            t_confirmed_s=float(ev.t_confirmed_s),
            position_m=(pos[0], pos[1], pos[2]),
            score=float(ev.score) if math.isfinite(ev.score) else 0.0,
            evidence={k: float(v) for k, v in ev.evidence.items() if math.isfinite(v)},
        )
        track = by_id.get(ev.track_id)
        out.append(_with_target(timestamp_s, track, config, robot_state, plan, fall))
    if out:
        return tuple(out)
    watched = _watched(tracks, plan)
    if watched is None:
        return ()
    return (_with_target(timestamp_s, watched, config, robot_state, plan, None),)


def _with_target(
    timestamp_s: float,
    track: Track | None,
    config: DecisionConfig,
    robot_state: RobotState | None,
    plan: PlanState | None,
    fall: FallInfo | None,
) -> DecisionInput:
    if track is None:
        return DecisionInput(timestamp_s=float(timestamp_s), plan=plan, fall=fall)
    target = target_state(track, config)
    dist, rel_v, closing = _relative(target, robot_state)
    return DecisionInput(
        timestamp_s=float(timestamp_s),
        target=target,
        distance_m=dist,
        relative_velocity_mps=rel_v,
        closing_speed_mps=closing,
        plan=plan,
        fall=fall,
    )
