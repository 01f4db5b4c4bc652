"""The deterministic decision policy: the safety path (paper §III-D, without the LLM).

Truth table (first matching row wins):

======================================  ============  ==============================
input                                   decision      message carries
======================================  ============  ==============================
``fall.kind == "fall"``                 ``alert``     track, position, drop and
                                                      confirmation times, score
``fall.kind == "long_lie"``             ``escalate``  track, position, time down
human target, speed > moving_speed_mps  ``follow``    distance, speed, planner command
                                                      and subgoal when a planner runs
anything else                           ``idle``      —
======================================  ============  ==============================

It is pure: the same input gives the same ``Action``, with no I/O and no waiting.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from emfall.config import DecisionConfig
from emfall.decision.state import DecisionInput
from emfall.types import Action, ActionKind

__all__ = ["DecisionPolicy", "RulePolicy", "rule_kind"]


class DecisionPolicy(Protocol):
    """What every policy offers: one input → one ``Action``."""

    name: str

    def decide(self, inp: DecisionInput) -> Action:
        """The decision for ``inp``."""
        ...


def rule_kind(inp: DecisionInput, moving_speed_mps: float) -> ActionKind:
    """The decision of the truth table above (also the reference the LLM is checked against)."""
    if inp.fall is not None:
        return "alert" if inp.fall.kind == "fall" else "escalate"
    t = inp.target
    if t is not None and t.is_human and t.speed_mps > moving_speed_mps:
        return "follow"
    return "idle"


def _xy(v: tuple[float, ...]) -> str:
    return f"({v[0]:.2f}, {v[1]:.2f}) m"


class RulePolicy:
    """The deterministic policy (see the module docstring).

    Parameters
    ----------
    config
        The ``[decision]`` section (moving threshold).
    """

    name = "rule"

    def __init__(self, config: DecisionConfig | None = None) -> None:
        self.config = config if config is not None else DecisionConfig()

    def decide(self, inp: DecisionInput) -> Action:
        """The truth-table decision with a templated message carrying the numbers."""
        kind = rule_kind(inp, self.config.moving_speed_mps)
        if kind in ("alert", "escalate"):
            return self._fall_action(inp, kind)
        if kind == "follow":
            return self._follow_action(inp)
        return Action(kind="idle", timestamp_s=inp.timestamp_s, message="No action needed.")

    def _fall_action(self, inp: DecisionInput, kind: ActionKind) -> Action:
        fall = inp.fall
        if fall is None:  # rule_kind guarantees it; keeps the type checker exact
            raise ValueError("a fall decision needs DecisionInput.fall")
        where = _xy(fall.position_m)
        if kind == "alert":
            message = (
                f"FALL ALERT: person {fall.track_id} fell at {where} "
                f"at t={fall.t_drop_s:.2f} s (confirmed at t={fall.t_confirmed_s:.2f} s, "
                f"score {fall.score:.2f}). Check on them now."
            )
        else:
            down_s = max(0.0, fall.t_confirmed_s - fall.t_drop_s)
            message = (
                f"ESCALATION: person {fall.track_id} has been down at {where} for "
                f"{down_s:.0f} s since t={fall.t_drop_s:.2f} s. Call for help."
            )
        evidence = dict(fall.evidence)
        evidence["score"] = fall.score
        evidence["t_drop_s"] = fall.t_drop_s
        evidence["t_confirmed_s"] = fall.t_confirmed_s
        return Action(
            kind=kind,
            timestamp_s=inp.timestamp_s,
            message=message,
            track_id=fall.track_id,
            alert_id=fall.event_id,
            position=np.asarray(fall.position_m, dtype=np.float64),
            evidence=evidence,
            policy=self.name,
        )

    def _follow_action(self, inp: DecisionInput) -> Action:
        t = inp.target
        if t is None:  # rule_kind guarantees it
            raise ValueError("a follow decision needs DecisionInput.target")
        dist = inp.distance_m if inp.distance_m is not None else 0.0
        parts = [
            f"Following person {t.track_id} at {_xy(t.position_m)}, {dist:.2f} m away, "
            f"moving at {t.speed_mps:.2f} m/s."
        ]
        cmd = None
        if inp.plan is not None:
            cmd = inp.plan.cmd_vel
            parts.append(
                f" Command vx={cmd[0]:.2f} m/s, vy={cmd[1]:.2f} m/s, wz={cmd[2]:.2f} rad/s"
            )
            if inp.plan.subgoal_xy is not None:
                parts.append(f" toward subgoal {_xy(inp.plan.subgoal_xy)}")
            parts.append(".")
        evidence = {"distance_m": dist, "speed_mps": t.speed_mps}
        return Action(
            kind="follow",
            timestamp_s=inp.timestamp_s,
            message="".join(parts),
            track_id=t.track_id,
            position=np.asarray(t.position_m, dtype=np.float64),
            cmd_vel=cmd,
            evidence=evidence,
            policy=self.name,
        )
