"""Fake LLM backends: an oracle, a liar, a hang, garbage and a crash."""

from __future__ import annotations

import json
import threading
from typing import Any

from emfall.decision import SCHEMA_VERSION, DecisionInput, expected_numbers, rule_kind


def from_prompt(user: str) -> DecisionInput:
    """The DecisionInput back from the compact user prompt (what a model reads)."""
    d = json.loads(user)
    d["schema"] = SCHEMA_VERSION
    d["relative_velocity_mps"] = None
    if d["target"] is not None:
        d["target"]["velocity_mps"] = [d["target"]["speed_mps"], 0.0, 0.0]
    if d["fall"] is not None:
        d["fall"]["event_id"] = "from-prompt"
    return DecisionInput.from_dict(d)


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
