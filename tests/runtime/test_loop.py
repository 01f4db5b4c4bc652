"""The loop with fakes: drops counted, back-pressure, alerts written first, second path."""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from emfall.actions import AlertDispatcher, AlertOutbox
from emfall.runtime.loop import Runtime, events_as_actions
from emfall.runtime.sources import SourceItem
from emfall.runtime.state import RuntimeState
from emfall.types import POINT_DTYPE, Action, FallEvent, RadarFrame, StepResult


def _frame(k: int) -> RadarFrame:
    return RadarFrame(frame_number=k, timestamp_s=k * 0.055, points=np.zeros(0, POINT_DTYPE))


class FakeSource:
    kind = "sim"

    def __init__(self, n: int, period_s: float = 0.0) -> None:
        self.n = n
        self.period_s = period_s
        self._stop = threading.Event()
        self.produced = 0
        self.closed = False

    def __iter__(self) -> Iterator[SourceItem]:
        for k in range(self.n):
            if self._stop.is_set():
                return
            if self.period_s:
                time.sleep(self.period_s)
            self.produced += 1
            yield SourceItem(_frame(k), None, new_scene=k == 0, t_in=time.perf_counter())

    def stop(self) -> None:
        self._stop.set()

    def close(self) -> None:
        self.closed = True


class FakePipeline:
    """Alerts on frame ``alert_at``; sleeps ``step_s`` per frame."""

    def __init__(self, step_s: float = 0.0, alert_at: int = -1) -> None:
        self.step_s = step_s
        self.alert_at = alert_at
        self.decision = object()  # has a decision stage: decisions are used as given
        self.seen: list[int] = []

    def reset(self) -> None: ...

    def step(self, frame: RadarFrame, robot_state: Any = None) -> StepResult:
        if self.step_s:
            time.sleep(self.step_s)
        self.seen.append(frame.frame_number)
        decisions: tuple[Action, ...] = ()
        if frame.frame_number == self.alert_at:
            decisions = (
                Action(
                    "alert",
                    frame.timestamp_s,
                    "fall",
                    track_id=1,
                    alert_id=f"fall-1-{frame.frame_number}",
                ),
            )
        return StepResult(decisions=decisions)


class RecordingSink:
    name = "rec"

    def __init__(self, outbox: AlertOutbox) -> None:
        self.outbox = outbox
        self.got: list[tuple[str, int]] = []

    def deliver(self, payload: dict[str, Any]) -> None:
        # The outbox already holds it when a sink sees it.
        self.got.append((str(payload["alert_id"]), len(self.outbox.alerts())))

    def publish_event(self, event: dict[str, Any]) -> None: ...

    def publish_status(self, status: dict[str, Any]) -> None: ...

    def close(self) -> None: ...


def _runtime(
    tmp_path: Path, source: FakeSource, pipeline: FakePipeline, *, paced: bool, q: int = 4
) -> tuple[Runtime, RecordingSink]:
    box = AlertOutbox(tmp_path / "o.sqlite")
    sink = RecordingSink(box)
    d = AlertDispatcher(box, [sink])
    rt = Runtime(
        pipeline,  # type: ignore[arg-type]
        source,
        d,
        RuntimeState(site="h", device="d"),
        session="S",
        max_queue_frames=q,
        paced=paced,
        status_period_s=0.05,
    )
    return rt, sink


def test_behind_a_paced_source_drops_are_counted(tmp_path: Path) -> None:
    source = FakeSource(60, period_s=0.001)
    rt, _ = _runtime(tmp_path, source, FakePipeline(step_s=0.01), paced=True, q=4)
    summary = rt.run()
    assert summary.dropped > 0
    assert summary.frames + summary.dropped == source.produced == 60
    assert rt.state.dropped == summary.dropped
    assert source.closed


def test_unpaced_source_is_back_pressured_not_dropped(tmp_path: Path) -> None:
    source = FakeSource(40)
    pipe = FakePipeline(step_s=0.002)
    rt, _ = _runtime(tmp_path, source, pipe, paced=False, q=2)
    summary = rt.run()
    assert summary.dropped == 0
    assert pipe.seen == list(range(40))


def test_alert_is_in_the_outbox_before_delivery_with_session_id(tmp_path: Path) -> None:
    rt, sink = _runtime(tmp_path, FakeSource(20), FakePipeline(alert_at=5), paced=False)
    summary = rt.run()
    assert [a["alert_id"] for a in summary.alerts] == ["h:d:S:fall-1-5"]
    assert sink.got == [("h:d:S:fall-1-5", 1)]
    assert summary.undelivered == 0
    assert "h:d:S:fall-1-5" in summary.alert_latency_s


def test_llm_annotation_is_delivered_but_not_a_new_alert(tmp_path: Path) -> None:
    class Annotating(FakePipeline):
        def step(self, frame: RadarFrame, robot_state: Any = None) -> StepResult:
            res = super().step(frame, robot_state)
            if frame.frame_number == 8:
                note = Action(
                    "alert",
                    frame.timestamp_s,
                    "llm note",
                    track_id=1,
                    alert_id="fall-1-5:llm",
                    policy="llm",
                    annotates="fall-1-5",
                )
                return StepResult(decisions=(note,))
            return res

    rt, sink = _runtime(tmp_path, FakeSource(20), Annotating(alert_at=5), paced=False)
    summary = rt.run()
    assert [g[0] for g in sink.got] == ["h:d:S:fall-1-5", "h:d:S:fall-1-5:llm"]
    assert summary.alerts[1]["annotates"] == "h:d:S:fall-1-5"
    assert rt.state.alerts_raised == 1
    assert rt.state.open_alert == "h:d:S:fall-1-5"


def test_stop_ends_the_loop_and_closes_the_source(tmp_path: Path) -> None:
    source = FakeSource(100000, period_s=0.001)
    rt, _ = _runtime(tmp_path, source, FakePipeline(), paced=True)
    threading.Timer(0.3, rt.stop).start()
    t0 = time.monotonic()
    summary = rt.run()
    assert time.monotonic() - t0 < 5.0
    assert 0 < summary.frames < 100000
    assert source.closed


def test_second_path_alerts_every_event() -> None:
    ev = FallEvent(
        track_id=3,
        t_drop_s=10.0,
        t_confirmed_s=12.0,
        position=np.zeros(3),
        score=0.9,
        evidence={},
        kind="fall",
    )
    lie = FallEvent(
        track_id=3,
        t_drop_s=10.0,
        t_confirmed_s=70.0,
        position=np.zeros(3),
        score=0.9,
        evidence={},
        kind="long_lie",
    )
    a, b = events_as_actions([ev, lie])
    assert (a.kind, a.alert_id) == ("alert", "fall-3-10000")
    assert (b.kind, b.alert_id) == ("escalate", "long_lie-3-10000")


def test_the_summary_keeps_only_the_latest_alerts(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A week-long run keeps flat memory: the summary holds the latest SUMMARY_ALERTS alerts
    (every alert stays in the outbox)."""
    import emfall.runtime.loop as loop

    class EveryFrame(FakePipeline):
        def step(self, frame: RadarFrame, robot_state: Any = None) -> StepResult:
            self.alert_at = frame.frame_number
            return super().step(frame, robot_state)

    monkeypatch.setattr(loop, "SUMMARY_ALERTS", 5)
    rt, sink = _runtime(tmp_path, FakeSource(12), EveryFrame(), paced=False)
    summary = rt.run()
    assert [a["alert_id"] for a in summary.alerts] == [f"h:d:S:fall-1-{k}" for k in range(7, 12)]
    assert len(summary.alert_latency_s) <= 6
    assert len(sink.got) == 12  # all delivered
    assert rt.state.alerts_raised == 12


def test_a_failing_delivery_hook_does_not_stop_delivery(tmp_path: Path) -> None:
    box = AlertOutbox(tmp_path / "o.sqlite")
    sink = RecordingSink(box)

    def broken(name: str, payload: dict[str, Any]) -> None:
        raise RuntimeError("hook bug")

    d = AlertDispatcher(box, [sink], on_delivered=broken)
    d.start()
    for k in range(3):
        d.submit({"alert_id": f"a{k}", "kind": "alert"})
    assert d.flush(10.0)
    assert [a for a, _ in sink.got] == ["a0", "a1", "a2"]
    d.close()
    box.close()
