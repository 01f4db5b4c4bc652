"""Reply validation and LLMPolicy's fallback, with fake backends (no model needed)."""

from __future__ import annotations

import json
import socket
import time

import pytest
from decision_fixtures import fall, inp, plan, target
from llm_fakes import (
    CrashingBackend,
    GarbageBackend,
    HangingBackend,
    LyingBackend,
    OracleBackend,
    oracle_reply,
)

from emfall.config import load_config_dict
from emfall.decision import (
    REPLY_SCHEMA,
    LLMPolicy,
    OpenAIServerBackend,
    ReplyError,
    parse_reply,
    user_prompt,
    validate_reply,
)

FALL = inp(tgt=target(0.0, height=0.3), fl=fall("fall"))
MOVE = inp(tgt=target(0.8), pl=plan())


def _check(text: str, x=FALL):  # type: ignore[no-untyped-def]
    return validate_reply(text, x, moving_speed_mps=0.2, tolerance=0.05)


@pytest.mark.parametrize("x", [FALL, MOVE, inp(fl=fall("long_lie")), inp(tgt=target(0.05))])
def test_a_correct_reply_validates(x) -> None:  # type: ignore[no-untyped-def]
    reply = _check(oracle_reply(user_prompt(x)), x)
    assert reply.message


def test_numbers_within_tolerance_pass_and_beyond_fail() -> None:
    ok = oracle_reply(user_prompt(FALL), position_m=[2.63, -1.08])
    assert _check(ok).position_m == (2.63, -1.08)
    bad = oracle_reply(user_prompt(FALL), position_m=[2.7, -1.1])
    with pytest.raises(
        ReplyError, match=r"position_m: got \[2\.7, -1\.1\], input says \[2\.6, -1\.1\]"
    ):
        _check(bad)


@pytest.mark.parametrize(
    ("override", "match"),
    [
        ({"t_drop_s": 13.0}, r"t_drop_s: got 13\.0, input says 12\.34"),
        ({"track_id": 4}, r"track_id: got 4, input says 3"),
        ({"distance_m": None}, r"distance_m: got None"),
        ({"cmd_vel": [0.0, 0.0, 0.0]}, r"cmd_vel: got \[0\.0, 0\.0, 0\.0\], input says None"),
    ],
)
def test_wrong_numbers_are_caught(override: dict[str, object], match: str) -> None:
    with pytest.raises(ReplyError, match=match):
        _check(oracle_reply(user_prompt(FALL), **override))


def test_missing_subgoal_in_a_move_is_caught() -> None:
    with pytest.raises(ReplyError, match=r"subgoal_xy: got None, input says \[1\.1, -0\.6\]"):
        _check(oracle_reply(user_prompt(MOVE), subgoal_xy=None), MOVE)


@pytest.mark.parametrize(
    ("decision", "match"),
    [
        ("idle", r"reply decision 'idle' disagrees with the input \('alert'\)"),
        ("follow", r"reply decision 'follow' disagrees"),
        ("panic", r"reply decision must be one of"),
    ],
)
def test_wrong_decisions_are_caught(decision: str, match: str) -> None:
    with pytest.raises(ReplyError, match=match):
        _check(oracle_reply(user_prompt(FALL), decision=decision))


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("not json at all", r"reply is not JSON"),
        ("[1, 2]", r"reply must be a JSON object"),
        (json.dumps({"decision": "alert", "message": "  "}), r"message is missing or empty"),
        (json.dumps({"decision": "alert"}), r"message is missing or empty"),
        (json.dumps({"decision": "alert", "message": "x" * 700}), r"at most 600"),
        (json.dumps({"decision": "alert", "message": "m", "position_m": [1]}), r"array of 2"),
        (json.dumps({"decision": "alert", "message": "m", "track_id": 2.5}), r"integer or null"),
    ],
)
def test_malformed_replies_are_caught(text: str, match: str) -> None:
    with pytest.raises(ReplyError, match=match):
        parse_reply(text)


def test_code_fences_around_the_object_are_tolerated() -> None:
    text = "```json\n" + oracle_reply(user_prompt(FALL)) + "\n```"
    assert _check(text).decision == "alert"


def test_reply_schema_names_every_field_validation_reads() -> None:
    assert set(REPLY_SCHEMA["required"]) == {
        "decision", "track_id", "position_m", "distance_m", "t_drop_s", "cmd_vel",
        "subgoal_xy", "message",
    }  # fmt: skip


def _policy(backend: object, timeout_s: float = 0.3) -> LLMPolicy:
    cfg = load_config_dict({"decision": {"llm": {"timeout_s": timeout_s}}}).decision
    return LLMPolicy(backend, cfg)  # type: ignore[arg-type]


def test_accepted_reply_keeps_the_rule_decision_and_ids() -> None:
    p = _policy(OracleBackend())
    a = p.decide(FALL)
    assert (a.kind, a.policy, a.fallback, a.alert_id) == ("alert", "llm", False, "fall-3-12340")
    assert a.message == "The person needs attention: decision alert."
    assert p.stats.accepted == 1
    assert p.stats.fallbacks == 0


@pytest.mark.parametrize(
    ("backend", "counter"),
    [
        (LyingBackend(), "invalid"),
        (GarbageBackend(), "invalid"),
        (CrashingBackend(), "failed"),
        (OracleBackend(position_m=[0.0, 0.0]), "invalid"),
    ],
)
def test_bad_backends_fall_back_to_the_rule(backend: object, counter: str) -> None:
    p = _policy(backend)
    a = p.decide(FALL)
    assert (a.kind, a.policy, a.fallback, a.alert_id) == ("alert", "rule", True, "fall-3-12340")
    assert a.message.startswith("FALL ALERT")
    assert getattr(p.stats, counter) == 1
    assert p.stats.fallbacks == 1
    assert p.stats.last_error


def test_a_hanging_backend_times_out_and_later_calls_do_too() -> None:
    hang = HangingBackend()
    p = _policy(hang, timeout_s=0.2)
    try:
        for _ in range(2):
            t0 = time.perf_counter()
            a = p.decide(FALL)
            assert time.perf_counter() - t0 < 0.6
            assert a.fallback
            assert a.kind == "alert"
        assert p.stats.late == 2
        assert hang.calls == 1  # the second call never reached the stuck model
    finally:
        hang.release.set()


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def test_unreachable_server_is_a_counted_failure() -> None:
    backend = OpenAIServerBackend(f"http://127.0.0.1:{_free_port()}/v1")
    cfg = load_config_dict({"decision": {"llm": {"timeout_s": 2.0}}}).decision
    policy = LLMPolicy(backend, cfg)
    action = policy.decide(FALL)
    assert (action.kind, action.fallback, action.policy) == ("alert", True, "rule")
    assert policy.stats.failed == 1
    assert "unreachable" in policy.stats.last_error


def test_branched_schema_is_the_reply_schema_split_by_decision() -> None:
    from emfall.decision.reply import BRANCHED_REPLY_SCHEMA
    from emfall.types import ACTION_KINDS

    branches = BRANCHED_REPLY_SCHEMA["anyOf"]
    seen: list[str] = []
    for b in branches:
        assert b["required"] == REPLY_SCHEMA["required"]
        assert set(b["properties"]) == set(REPLY_SCHEMA["properties"])
        seen += b["properties"]["decision"]["enum"]
    assert sorted(seen) == sorted(ACTION_KINDS)
    alert, follow, idle = branches
    assert alert["properties"]["cmd_vel"] == {"type": "null"}
    assert alert["properties"]["t_drop_s"] == {"type": "number"}
    assert follow["properties"]["t_drop_s"] == {"type": "null"}
    assert idle["properties"]["subgoal_xy"] == {"type": "null"}
    # what validation expects for every decision fits its branch: nulls where it is null
    for x, b in ((FALL, alert), (MOVE, follow)):
        reply = json.loads(oracle_reply(user_prompt(x)))
        for key, spec in b["properties"].items():
            if spec == {"type": "null"}:
                assert reply[key] is None, key
