"""Hand-made decision inputs and tracks for the decision tests."""

from __future__ import annotations

import numpy as np

from emfall.decision import DecisionInput, FallInfo, PlanState, TargetState
from emfall.types import FallEvent, Track, empty_points


def target(
    speed: float = 0.0, *, human: bool = True, tid: int = 3, height: float | None = 1.7
) -> TargetState:
    return TargetState(
        track_id=tid,
        position_m=(2.5, -1.25, 0.9),
        velocity_mps=(speed, 0.0, 0.0),
        speed_mps=abs(speed),
        height_m=height,
        posture="upright" if height is not None and height >= 1.0 else "lying",
        is_human=human,
        confidence=0.8,
    )


def fall(kind: str = "fall", tid: int = 3) -> FallInfo:
    return FallInfo(
        event_id=f"{kind}-{tid}-12340",
        kind=kind,  # type: ignore[arg-type]
        track_id=tid,
        t_drop_s=12.34,
        t_confirmed_s=14.5 if kind == "fall" else 72.34,
        position_m=(2.6, -1.1, 0.2),
        score=0.93,
        evidence={"H_avg": 0.41, "W_max": 0.82, "R_h": 0.7, "p_drop": 0.93},
    )


def plan() -> PlanState:
    return PlanState(cmd_vel=(0.45, 0.0, -0.12), subgoal_xy=(1.1, -0.6), mode="follow", leader_id=3)


def inp(
    *,
    tgt: TargetState | None = None,
    fl: FallInfo | None = None,
    pl: PlanState | None = None,
    t: float = 20.0,
) -> DecisionInput:
    return DecisionInput(
        timestamp_s=t,
        target=tgt,
        distance_m=None if tgt is None else 2.8,
        relative_velocity_mps=None if tgt is None else (tgt.velocity_mps[0], 0.0),
        closing_speed_mps=None if tgt is None else -0.1,
        plan=pl,
        fall=fl,
    )


def track(
    tid: int = 3, *, x: float = 2.0, y: float = 0.5, vx: float = 0.0, human: bool = True
) -> Track:
    return Track(
        track_id=tid,
        state=np.array([x, y, 0.9, vx, 0.0, 0.0]),
        covariance=np.eye(6),
        points=empty_points(),
        is_human=human,
        confidence=0.9,
        age_s=5.0,
        status="confirmed",
        timestamp_s=0.0,
        height_m=1.7,
    )


def event(tid: int = 3, t_drop: float = 10.0, kind: str = "fall") -> FallEvent:
    return FallEvent(
        track_id=tid,
        t_drop_s=t_drop,
        t_confirmed_s=t_drop + 2.0,
        position=np.array([2.0, 0.5, 0.2]),
        score=0.9,
        evidence={"H_avg": 0.4, "W_max": 0.8, "R_h": 0.7, "p_drop": 0.9},
        kind=kind,  # type: ignore[arg-type]
    )
