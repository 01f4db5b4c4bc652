"""The compact reply (what the shipped 135M model is asked for): prompt, parsing, validation,
and LLMPolicy's choice of form, with fake backends (no model needed)."""

from __future__ import annotations

import json
import re
from typing import Any

import pytest
from decision_fixtures import fall, inp, plan, target

from emfall.config import load_config_dict
from emfall.decision import LLMPolicy
from emfall.decision.reply import (
    COMPACT_REPLY_SCHEMA,
    REPLY_SCHEMA,
    ReplyError,
    compact_system_prompt,
    compact_user_prompt,
    parse_compact_reply,
    validate_compact_reply,
)

FALL = inp(tgt=target(0.0, height=0.3), fl=fall("fall"))
MOVE = inp(tgt=target(0.8), pl=plan())
STILL = inp(tgt=target(0.05))


def _reply(decision: str, tid: Any = 3, x: Any = 2.6, y: Any = -1.1, msg: str = "ok") -> str:
    return json.dumps({"id": tid, "x": x, "y": y, "message": msg, "decision": decision})


def _check(text: str, x: Any = FALL) -> Any:
    return validate_compact_reply(text, x, moving_speed_mps=0.2, tolerance=0.05)


def test_user_prompt_is_one_sentence_with_what_the_person_does_and_where() -> None:
    assert compact_user_prompt(FALL, 0.2) == "Person 3 has fallen at x=2.60 y=-1.10."
    assert compact_user_prompt(MOVE, 0.2) == "Person 3 is walking at 0.80 m/s at x=2.50 y=-1.25."
    # the same speed below the moving threshold is "standing still"
    assert compact_user_prompt(MOVE, 1.0) == "Person 3 is standing still at x=2.50 y=-1.25."
    assert "still lying" in compact_user_prompt(inp(fl=fall("long_lie")), 0.2)
    assert "not a person" in compact_user_prompt(inp(tgt=target(0.8, human=False)), 0.2)
    assert compact_user_prompt(inp(), 0.2) == "Nobody is in view."


def test_system_prompt_examples_are_valid_compact_replies_of_their_sentences() -> None:
    lines = [ln for ln in compact_system_prompt().splitlines() if " => " in ln]
    assert len(lines) >= 4
    seen = set()
    for line in lines:
        sentence, reply = line.split(" => ")
        parsed = parse_compact_reply(reply)
        nums = [float(v) for v in re.findall(r"=(-?\d+\.\d+)", sentence)]
        assert list(parsed.position_m or ()) == pytest.approx(nums[-2:])
        seen.add(parsed.decision)
    assert seen == {"alert", "escalate", "follow", "idle"}


@pytest.mark.parametrize(
    ("x", "reply"),
    [
        (FALL, _reply("alert")),
        (MOVE, _reply("follow", x=2.5, y=-1.25)),
        (STILL, _reply("idle", x=2.52, y=-1.24)),
        (inp(fl=fall("long_lie")), _reply("escalate")),
        (inp(), _reply("idle", tid=None, x=None, y=None)),
    ],
)
def test_a_correct_compact_reply_validates(x: Any, reply: str) -> None:
    assert _check(reply, x).message == "ok"


@pytest.mark.parametrize(
    ("text", "match"),
    [
        (_reply("idle"), r"decision 'idle' disagrees with the input \('alert'\)"),
        (_reply("alert", tid=4), r"track_id: got 4, input says 3"),
        (_reply("alert", x=2.7), r"position_m: got \[2\.7, -1\.1\], input says \[2\.6, -1\.1\]"),
        (_reply("alert", x=None), r"'x' and 'y' must both be numbers or both null"),
        (_reply("alert", tid=None, x=None, y=None), r"track_id: got None"),
        (_reply("alert", msg="  "), r"message is missing"),
        (_reply("alert", tid=True), r"'id' must be an integer"),
        (_reply("panic"), r"decision must be one of"),
        ("{id: 3", r"not JSON"),
        ("[1, 2]", r"must be a JSON object"),
    ],
)
def test_wrong_compact_replies_are_caught(text: str, match: str) -> None:
    with pytest.raises(ReplyError, match=match):
        _check(text)


def test_compact_schema_keys_are_what_the_parser_reads() -> None:
    assert COMPACT_REPLY_SCHEMA["required"] == ["id", "x", "y", "message", "decision"]
    assert set(COMPACT_REPLY_SCHEMA["properties"]) == set(COMPACT_REPLY_SCHEMA["required"])


class _Recorder:
    """Answers like a perfect small model and records what it was asked."""

    name = "recorder"

    def __init__(self, shipped: bool) -> None:
        self.shipped = shipped
        self.asked: list[tuple[str, str, dict[str, Any]]] = []

    def complete(self, system: str, user: str, schema: dict[str, Any], timeout_s: float) -> str:
        self.asked.append((system, user, schema))
        if schema is COMPACT_REPLY_SCHEMA:
            return _reply("alert", msg="Person 3 fell at (2.60, -1.10) m.")
        return "{}"


def test_auto_asks_the_shipped_model_for_the_compact_reply_and_others_for_the_full() -> None:
    cfg = load_config_dict({"decision": {"llm": {"timeout_s": 5.0}}}).decision
    small = _Recorder(shipped=True)
    policy = LLMPolicy(small, cfg)
    out = policy.ask(FALL)
    assert policy.reply_mode == "compact"
    assert small.asked[0][1] == "Person 3 has fallen at x=2.60 y=-1.10."
    assert small.asked[0][2] is COMPACT_REPLY_SCHEMA
    assert not out.action.fallback
    assert out.action.policy == "llm"
    assert out.action.message == "Person 3 fell at (2.60, -1.10) m."
    big = _Recorder(shipped=False)
    full = LLMPolicy(big, cfg)
    assert full.reply_mode == "full"
    assert full.ask(FALL).action.fallback  # "{}" is no valid full reply
    assert big.asked[0][2] is REPLY_SCHEMA
    forced = load_config_dict({"decision": {"llm": {"reply": "full"}}}).decision
    assert LLMPolicy(_Recorder(shipped=True), forced).reply_mode == "full"


def test_a_compact_reply_that_overrules_the_rule_falls_back_to_it() -> None:
    cfg = load_config_dict({"decision": {"llm": {"timeout_s": 5.0}}}).decision
    policy = LLMPolicy(_Recorder(shipped=True), cfg)
    action = policy.decide(MOVE)  # the recorder says "alert" to a walking person
    assert action.kind == "follow"
    assert action.fallback
    assert policy.stats.invalid == 1
