"""The decision stage inside ``Pipeline.step``: inputs → policy → ``Action``s.

The rule policy decides every input synchronously (microseconds, no I/O): every fall event
yields exactly one ``alert`` (``long_lie``: ``escalate``) whose ``alert_id`` is the event's
stable id. ``follow`` decisions are rate-limited to one per ``follow_period_s``; ``idle``
decisions are not emitted.

With ``policy = "llm"`` the same rule actions are returned at once and each is also handed to
an :class:`~emfall.decision.advisor.LLMAdvisor` (a worker thread); validated LLM answers come
back as annotations in a later step's result (see ``emfall.decision.advisor``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from emfall.config import DecisionConfig
from emfall.decision.advisor import LLMAdvisor
from emfall.decision.build import build_inputs, event_id_of
from emfall.decision.llm import LLMPolicy, backend_from_config
from emfall.decision.rule import RulePolicy
from emfall.decision.state import DecisionInput, PlanState
from emfall.types import Action, ActionKind, FallEvent, RobotState, Track

__all__ = ["DecisionStage", "emergency_actions"]


def emergency_actions(
    events: Sequence[FallEvent], timestamp_s: float, prefix: str = ""
) -> tuple[Action, ...]:
    """The second path: one plain alert per event, built from the event alone.

    ``Pipeline.step`` uses it when the decision stage itself failed (a bug), so that a fall is
    never silently lost. Same ``alert_id`` as the normal path, so sinks de-duplicate.
    """
    out = []
    for ev in events:
        kind: ActionKind = "alert" if ev.kind == "fall" else "escalate"
        pos = np.asarray(ev.position, dtype=np.float64)
        out.append(
            Action(
                kind=kind,
                timestamp_s=float(timestamp_s),
                message=(
                    f"FALL ALERT: person {ev.track_id} fell at t={ev.t_drop_s:.2f} s."
                    if kind == "alert"
                    else f"ESCALATION: person {ev.track_id} is still down since "
                    f"t={ev.t_drop_s:.2f} s."
                ),
                track_id=int(ev.track_id),
                alert_id=event_id_of(ev, prefix),
                position=pos,
                evidence={k: float(v) for k, v in ev.evidence.items()},
                policy="rule",
            )
        )
    return tuple(out)


class DecisionStage:
    """Builds the inputs, runs the rule policy and emits the actions (module docstring).

    Parameters
    ----------
    config
        The ``[decision]`` section.
    """

    def __init__(self, config: DecisionConfig, advisor: LLMAdvisor | None = None) -> None:
        self.config = config
        self.rule = RulePolicy(config)
        if advisor is None and config.policy == "llm":
            policy = LLMPolicy(backend_from_config(config.llm), config)
            advisor = LLMAdvisor(policy, config.llm.queue_size)
        #: The LLM on its worker thread (``policy = "llm"``), else ``None``.
        self.advisor = advisor
        self.plan: PlanState | None = None
        self._last_follow_s = -math.inf
        #: The inputs of the last step (for logs and the decision-capacity experiment).
        self.last_inputs: tuple[DecisionInput, ...] = ()
        #: Decisions emitted, by kind.
        self.counts: dict[str, int] = {"alert": 0, "escalate": 0, "follow": 0}

    def reset(self) -> None:
        """Forget the planner state and the follow rate limit."""
        self.plan = None
        self._last_follow_s = -math.inf
        if self.advisor is not None:
            self.advisor.reset()

    def close(self) -> None:
        """Stop the LLM worker, if any."""
        if self.advisor is not None:
            self.advisor.close()

    def stats(self) -> dict[str, float]:
        """Decision counters (and the LLM's, with ``policy = "llm"``)."""
        out = {f"decisions_{k}": float(v) for k, v in self.counts.items()}
        if self.advisor is not None:
            out |= self.advisor.policy.stats.as_dict()
            out["llm_dropped"] = float(self.advisor.dropped)
        return out

    def set_plan(self, plan: PlanState | None) -> None:
        """The latest planner outputs (``None``: no planner runs), used from the next step."""
        self.plan = plan

    def step(
        self,
        timestamp_s: float,
        tracks: Sequence[Track],
        events: Sequence[FallEvent],
        robot_state: RobotState | None = None,
    ) -> tuple[Action, ...]:
        """The actions of one step (fall alerts first, in event order)."""
        inputs = build_inputs(timestamp_s, tracks, events, self.config, robot_state, self.plan)
        self.last_inputs = inputs
        actions: list[Action] = []
        for inp in inputs:
            action = self.rule.decide(inp)
            if action.kind == "idle":
                continue
            if action.kind == "follow":
                if timestamp_s < self._last_follow_s:  # the clock went back: restart the limit
                    self._last_follow_s = -math.inf
                if timestamp_s - self._last_follow_s < self.config.follow_period_s:
                    continue
                self._last_follow_s = timestamp_s
            self.counts[action.kind] += 1
            actions.append(action)
            if self.advisor is not None:
                self.advisor.submit(inp, action)
        # Belt and braces: every event has its alert, whatever the inputs looked like.
        answered = {a.alert_id for a in actions}
        missing = [
            ev for ev in events if event_id_of(ev, self.config.alert_id_prefix) not in answered
        ]
        if missing:
            actions[:0] = emergency_actions(missing, timestamp_s, self.config.alert_id_prefix)
        if self.advisor is not None:
            actions.extend(self.advisor.drain())
        return tuple(actions)
