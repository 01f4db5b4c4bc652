"""Build :class:`DecisionInput` values from the pipeline's tracks, events and planner state."""

from __future__ import annotations

import math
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
    out = np.zeros(n)
    v = np.asarray(values, dtype=np.float64).ravel()[:n]
    out[: v.size] = np.where(np.isfinite(v), v, 0.0)
    return tuple(float(x) for x in out)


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


def _robot_motion(robot_state: RobotState | None) -> tuple[np.ndarray, np.ndarray]:
    """Robot planar position and velocity in {W}; a fixed radar sits at the origin, still."""
    if robot_state is None:
        return np.zeros(2), np.zeros(2)
    T = np.asarray(robot_state.T_WR, dtype=np.float64)
    v_w = T[:2, :2] @ np.array([robot_state.vx, robot_state.vy], dtype=np.float64)
    if not (np.all(np.isfinite(T[:2, 3])) and np.all(np.isfinite(v_w))):
        return np.zeros(2), np.zeros(2)
    return T[:2, 3].copy(), v_w


def _relative(
    target: TargetState, robot_state: RobotState | None
) -> tuple[float, tuple[float, float], float]:
    robot_xy, robot_v = _robot_motion(robot_state)
    d = np.array(target.position_m[:2]) - robot_xy
    rel_v = np.array(target.velocity_mps[:2]) - robot_v
    dist = float(np.hypot(d[0], d[1]))
    closing = -float(d @ rel_v) / dist if dist > 1e-9 else 0.0
    return dist, (float(rel_v[0]), float(rel_v[1])), closing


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
    return max(humans, key=lambda t: (float(np.nan_to_num(t.confidence)), -t.track_id))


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
