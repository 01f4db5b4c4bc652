"""RulePolicy: the truth table, the messages' numbers, purity."""

from __future__ import annotations

import re

import pytest
from decision_fixtures import fall, inp, plan, target

from emfall.config import DecisionConfig
from emfall.decision import RulePolicy, rule_kind

# (fall kind, target speed m/s or None, human, plan) -> expected decision
TRUTH_TABLE = [
    ("fall", None, True, False, "alert"),
    ("fall", 1.0, True, True, "alert"),  # a fall wins over motion
    ("fall", 0.0, False, False, "alert"),  # the event is the evidence, not the target
    ("long_lie", None, True, False, "escalate"),
    ("long_lie", 1.0, True, True, "escalate"),
    (None, 0.5, True, True, "follow"),
    (None, 0.5, True, False, "follow"),
    (None, -0.5, True, False, "follow"),  # speed, not signed velocity
    (None, 0.5, False, True, "idle"),  # a pet or a moving object is never followed
    (None, 0.1, True, True, "idle"),  # below moving_speed_mps = 0.2
    (None, 0.2, True, True, "idle"),  # the threshold itself is not "moving"
    (None, None, True, True, "idle"),  # nobody tracked
    (None, None, True, False, "idle"),
]


@pytest.mark.parametrize(("fall_kind", "speed", "human", "with_plan", "expected"), TRUTH_TABLE)
def test_truth_table(
    fall_kind: str | None, speed: float | None, human: bool, with_plan: bool, expected: str
) -> None:
    x = inp(
        tgt=None if speed is None else target(speed, human=human),
        fl=None if fall_kind is None else fall(fall_kind),
        pl=plan() if with_plan else None,
    )
    action = RulePolicy().decide(x)
    assert action.kind == expected
    assert rule_kind(x, 0.2) == expected
    assert action.policy == "rule"
    assert action.fallback is False
    assert action.timestamp_s == 20.0
    if expected in ("alert", "escalate"):
        assert action.alert_id == f"{fall_kind}-3-12340"
        assert action.track_id == 3
        assert action.position is not None
        assert list(action.position) == [2.6, -1.1, 0.2]
    else:
        assert action.alert_id is None


def test_alert_message_carries_the_numbers() -> None:
    a = RulePolicy().decide(inp(fl=fall("fall")))
    assert a.message.startswith("FALL ALERT")
    for number in ("(2.60, -1.10) m", "t=12.34 s", "t=14.50 s", "0.93"):
        assert number in a.message
    assert a.evidence["H_avg"] == 0.41
    assert a.evidence["score"] == 0.93


def test_escalation_message_says_how_long() -> None:
    a = RulePolicy().decide(inp(fl=fall("long_lie")))
    assert a.message.startswith("ESCALATION")
    assert "for 60 s since t=12.34 s" in a.message


def test_follow_carries_the_planner_command() -> None:
    a = RulePolicy().decide(inp(tgt=target(0.8), pl=plan()))
    assert a.cmd_vel == (0.45, 0.0, -0.12)
    nums = re.findall(r"-?\d+\.\d+", a.message)
    for n in ("2.50", "-1.25", "2.80", "0.80", "0.45", "-0.12", "1.10", "-0.60"):
        assert n in nums
    no_plan = RulePolicy().decide(inp(tgt=target(0.8)))
    assert no_plan.cmd_vel is None
    assert "Command" not in no_plan.message


def test_threshold_comes_from_the_config() -> None:
    x = inp(tgt=target(0.5))
    assert RulePolicy(DecisionConfig(moving_speed_mps=0.6)).decide(x).kind == "idle"
    assert RulePolicy(DecisionConfig(moving_speed_mps=0.4)).decide(x).kind == "follow"


def test_same_input_same_action() -> None:
    x = inp(tgt=target(0.8), fl=fall(), pl=plan())
    a, b = RulePolicy().decide(x), RulePolicy().decide(x)
    assert (a.kind, a.message, a.alert_id, a.evidence) == (
        b.kind,
        b.message,
        b.alert_id,
        b.evidence,
    )
