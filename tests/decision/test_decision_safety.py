"""The safety invariant: a fall is alerted in its own step whatever the LLM does."""

from __future__ import annotations

import time

import pytest
from decision_fixtures import event, track
from llm_fakes import GarbageBackend, HangingBackend, LyingBackend, OracleBackend

from emfall.config import load_config_dict
from emfall.decision import DecisionStage, LLMAdvisor, LLMPolicy
from emfall.types import Action

#: The decision step's budget in these tests. The rule path takes microseconds; the bound
#: leaves room for a heavily loaded machine and stays far below the LLM deadline (2 s), so a
#: step that waited on the model would fail it.
BUDGET_S = 0.25


def _stage(backend: object, timeout_s: float = 2.0) -> DecisionStage:
    cfg = load_config_dict(
        {"decision": {"policy": "llm", "llm": {"timeout_s": timeout_s}}}
    ).decision
    advisor = LLMAdvisor(LLMPolicy(backend, cfg), cfg.llm.queue_size)  # type: ignore[arg-type]
    return DecisionStage(cfg, advisor=advisor)


def _run(stage: DecisionStage, frames: int, fall_at: int) -> tuple[list[Action], float, int]:
    """Frames of a moving person; a fall event at ``fall_at``. Returns actions, slowest step
    and the frame at which the alert came out."""
    out: list[Action] = []
    slowest, alert_frame = 0.0, -1
    for k in range(frames):
        t = k * 0.055
        events = (event(3, 1.0),) if k == fall_at else ()
        t0 = time.perf_counter()
        acts = stage.step(t, (track(3, vx=0.0 if k >= fall_at else 0.8),), events)
        slowest = max(slowest, time.perf_counter() - t0)
        if any(a.kind == "alert" and a.policy == "rule" for a in acts):
            alert_frame = k
        out.extend(acts)
    return out, slowest, alert_frame


@pytest.mark.parametrize(
    "backend", [HangingBackend(), LyingBackend(), GarbageBackend()], ids=lambda b: b.name
)
def test_a_bad_llm_never_delays_or_cancels_the_alert(backend: object) -> None:
    stage = _stage(backend)
    try:
        actions, slowest, alert_frame = _run(stage, 30, fall_at=10)
        assert alert_frame == 10
        assert slowest < BUDGET_S
        alerts = [a for a in actions if a.kind == "alert"]
        assert len(alerts) == 1
        assert alerts[0].policy == "rule"
        assert alerts[0].alert_id == "fall-3-1000"
        # let the worker finish (the hang times out after 2 s): nothing from the model gets
        # through, and the rejection is counted
        deadline = time.monotonic() + 10.0
        while stage.stats()["llm_fallbacks"] < 1 and time.monotonic() < deadline:
            time.sleep(0.05)
        assert stage.stats()["llm_fallbacks"] >= 1
        assert stage.step(5.0, (), ()) == ()
        assert not any(a.policy == "llm" for a in actions)
    finally:
        if isinstance(backend, HangingBackend):
            backend.release.set()
        stage.close()


def test_a_good_llm_annotates_after_the_alert() -> None:
    stage = _stage(OracleBackend())
    try:
        actions, _slowest, alert_frame = _run(stage, 12, fall_at=10)
        assert alert_frame == 10
        deadline = time.monotonic() + 5.0
        notes: list[Action] = []
        while not notes and time.monotonic() < deadline:
            time.sleep(0.01)
            notes = [a for a in stage.step(1.0, (), ()) if a.annotates == "fall-3-1000"]
        assert len(notes) == 1
        note = notes[0]
        assert (note.kind, note.policy, note.alert_id) == ("alert", "llm", "fall-3-1000:llm")
        assert note.message == "The person needs attention: decision alert."
        # the alert itself came from the rule, in its own step, before any annotation
        rule_alerts = [a for a in actions if a.kind == "alert" and a.policy == "rule"]
        assert len(rule_alerts) == 1
        assert stage.stats()["llm_accepted"] >= 1
    finally:
        stage.close()


def test_a_full_queue_drops_old_requests_but_never_alerts() -> None:
    hang = HangingBackend()
    stage = _stage(hang, timeout_s=5.0)
    try:
        for k in range(40):  # alerts pile up behind a stuck model
            acts = stage.step(k * 0.1, (), (event(k, k * 0.1),))
            assert [a.kind for a in acts] == ["alert"]
        assert stage.advisor is not None
        assert stage.advisor.pending() <= 8
        assert stage.advisor.dropped >= 40 - 8 - 1
    finally:
        hang.release.set()
        stage.close()
