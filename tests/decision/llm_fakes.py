"""Fake LLM backends: an oracle, a liar, a hang, garbage and a crash."""

from __future__ import annotations

import json
import threading
from typing import Any

from emfall.decision import (
    DecisionInput,
    FallInfo,
    PlanState,
    TargetState,
    expected_numbers,
    rule_kind,
)


def from_prompt(user: str) -> DecisionInput:
    """The DecisionInput back from the compact user prompt (what a model reads); fields the
    prompt leaves out get neutral values (they decide nothing and no reply number)."""
    d = json.loads(user)
    fall = target = plan = None
    if d["fall"] is not None:
        f = d["fall"]
        fall = FallInfo(
            event_id="from-prompt",
            kind=f["kind"],
            track_id=f["track_id"],
            t_drop_s=f["t_drop_s"],
            t_confirmed_s=f["t_drop_s"],
            position_m=(f["position_m"][0], f["position_m"][1], 0.0),
            score=1.0,
        )
    if d["target"] is not None:
        t = d["target"]
        target = TargetState(
            track_id=t["track_id"],
            position_m=(t["position_m"][0], t["position_m"][1], 0.0),
            velocity_mps=(t["speed_mps"], 0.0, 0.0),
            speed_mps=t["speed_mps"],
            height_m=None,
            posture=t["posture"],
            is_human=t["is_human"],
            confidence=1.0,
        )
    if d["plan"] is not None:
        p = d["plan"]
        sub = p["subgoal_xy"]
        plan = PlanState(
            cmd_vel=tuple(p["cmd_vel"]),  # type: ignore[arg-type]
            subgoal_xy=None if sub is None else (sub[0], sub[1]),
        )
    return DecisionInput(
        timestamp_s=0.0, target=target, distance_m=d["distance_m"], plan=plan, fall=fall
    )


def oracle_reply(user: str, moving: float = 0.2, **override: Any) -> str:
    """The reply a perfect model gives to ``user`` (the prompt), with overrides."""
    inp = from_prompt(user)
    reply: dict[str, Any] = {"decision": rule_kind(inp, moving), **expected_numbers(inp, moving)}
    reply["message"] = f"The person needs attention: decision {reply['decision']}."
    reply.update(override)
    return json.dumps(reply)


class OracleBackend:
    name = "oracle"

    def __init__(self, **override: Any) -> None:
        self.override = override
        self.calls = 0

    def complete(self, system: str, user: str, schema: dict[str, Any], timeout_s: float) -> str:
        self.calls += 1
        return oracle_reply(user, **self.override)


class LyingBackend(OracleBackend):
    """Says nobody fell, nothing to do."""

    name = "liar"

    def __init__(self) -> None:
        super().__init__(decision="idle", message="No fall. Everything is fine.")


class HangingBackend:
    """Never answers until released (at test teardown)."""

    name = "hang"

    def __init__(self) -> None:
        self.release = threading.Event()
        self.calls = 0

    def complete(self, system: str, user: str, schema: dict[str, Any], timeout_s: float) -> str:
        self.calls += 1
        self.release.wait(60.0)
        return "{}"


class GarbageBackend:
    name = "garbage"

    def complete(self, system: str, user: str, schema: dict[str, Any], timeout_s: float) -> str:
        return "Sure! Here is the JSON you asked for: {decision: alert"


class CrashingBackend:
    name = "crash"

    def complete(self, system: str, user: str, schema: dict[str, Any], timeout_s: float) -> str:
        raise ConnectionResetError("model server went away")
