from __future__ import annotations

import threading
import time
from pathlib import Path
from typing import Any

from emfall.actions import AlertDispatcher, AlertOutbox, ConsoleAlertSink, retry_delay_s
from emfall.errors import DeliveryError


class FlakySink:
    """Fails while ``down`` is set; records what it delivered."""

    def __init__(self, name: str = "flaky") -> None:
        self.name = name
        self.down = threading.Event()
        self.got: list[str] = []
        self.attempts = 0

    def deliver(self, payload: dict[str, Any]) -> None:
        self.attempts += 1
        if self.down.is_set():
            raise DeliveryError("down")
        self.got.append(str(payload["alert_id"]))

    def publish_event(self, event: dict[str, Any]) -> None: ...

    def publish_status(self, status: dict[str, Any]) -> None: ...

    def close(self) -> None: ...


def _p(i: int) -> dict[str, Any]:
    return {"alert_id": f"id{i}", "kind": "alert", "message": f"m{i}"}


def test_retry_delay_doubles_and_caps() -> None:
    assert [retry_delay_s(n, 0.5, 3.0) for n in (1, 2, 3, 4, 10)] == [0.5, 1.0, 2.0, 3.0, 3.0]


def test_outage_keeps_order_and_loses_nothing(tmp_path: Path) -> None:
    box = AlertOutbox(tmp_path / "o.sqlite")
    sink = FlakySink()
    d = AlertDispatcher(box, [sink], retry_initial_s=0.05, retry_max_s=0.2)
    d.start()
    d.submit(_p(0))
    assert d.flush(5.0)
    sink.down.set()
    for i in range(1, 6):
        d.submit(_p(i))
    time.sleep(0.4)
    assert sink.got == ["id0"]
    assert d.pending() == 5
    assert sink.attempts >= 3  # retried while down, with backoff
    sink.down.clear()
    assert d.flush(5.0)
    assert sink.got == [f"id{i}" for i in range(6)]
    assert d.close() == 0
    box.close()


def test_a_failing_sink_does_not_hold_the_others(tmp_path: Path) -> None:
    box = AlertOutbox(tmp_path / "o.sqlite")
    bad, good = FlakySink("bad"), FlakySink("good")
    bad.down.set()
    d = AlertDispatcher(box, [bad, good], retry_initial_s=0.05, retry_max_s=0.1)
    d.start()
    for i in range(3):
        d.submit(_p(i))
    deadline = time.monotonic() + 5
    while len(good.got) < 3 and time.monotonic() < deadline:
        time.sleep(0.02)
    assert good.got == ["id0", "id1", "id2"]
    assert box.count_pending("bad") == 3
    assert d.close() == 3  # kept in the outbox for the next run
    restarted = AlertDispatcher(AlertOutbox(tmp_path / "o.sqlite"), [FlakySink("bad")])
    restarted.start()
    assert restarted.flush(5.0)
    assert restarted.sinks[0].got == ["id0", "id1", "id2"]  # type: ignore[attr-defined]
    restarted.close()


def test_console_sink_prints_one_line(tmp_path: Path) -> None:
    import io

    out = io.StringIO()
    box = AlertOutbox(":memory:")
    d = AlertDispatcher(box, [ConsoleAlertSink(out)])
    d.start()
    d.submit({**_p(7), "site": "home", "device": "r1", "time": "t", "track_id": 3})
    assert d.flush(5.0)
    d.close()
    assert out.getvalue().count("\n") == 1
    assert "ALERT ALERT [home/r1]" in out.getvalue()
    assert "id id7" in out.getvalue()


def test_a_broken_outbox_still_delivers_directly(tmp_path: Path) -> None:
    box = AlertOutbox(tmp_path / "o.sqlite")
    sink = FlakySink("direct")
    d = AlertDispatcher(box, [sink])
    box.close()  # every write now fails
    assert d.submit(_p(1))
    assert sink.got == ["id1"]


def test_flush_waits_while_a_delivered_mark_is_being_written(tmp_path: Path) -> None:
    """``pending`` never counts one sink's mark twice and so misses another sink's alert.

    The window is held open: sink "a"'s "delivered" mark is written and its worker paused
    before it forgets the seq; "b" is down. One alert is still owed to "b" throughout, so
    ``pending`` must say 1 (it said 0 before the mark lock, and ``flush`` returned True
    while "b" had nothing: a flaky disk-full test caught it).
    """
    box = AlertOutbox(tmp_path / "o.sqlite")
    a, b = FlakySink("a"), FlakySink("b")
    b.down.set()
    marked, go = threading.Event(), threading.Event()
    real_mark = box.mark_delivered

    def slow_mark(seq: int, sink: str) -> None:
        real_mark(seq, sink)
        if sink == "a":
            marked.set()
            go.wait(5.0)

    box.mark_delivered = slow_mark  # type: ignore[method-assign]
    d = AlertDispatcher(box, [a, b], retry_initial_s=5.0, retry_max_s=5.0)
    d.start()
    d.submit(_p(0))
    assert marked.wait(5.0)
    seen: list[int] = []
    reader = threading.Thread(target=lambda: seen.append(d.pending()))
    reader.start()
    reader.join(0.3)  # blocked on the mark lock, or (old code) already done with 0
    go.set()
    reader.join(5.0)
    assert seen == [1]
    assert a.got == ["id0"]
    assert b.got == []
    assert not d.flush(0.3)  # "b" still owes it
    b.down.clear()
    d.kick()
    assert d.flush(5.0)
    assert b.got == ["id0"]
    assert d.close() == 0
    box.close()
