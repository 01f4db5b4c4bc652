from __future__ import annotations

import sqlite3
from pathlib import Path

import numpy as np
import pytest

from emfall.actions import AlertOutbox, alert_payload, encode_payload
from emfall.errors import OutboxError
from emfall.types import Action


def _payload(i: int) -> dict[str, object]:
    action = Action(
        "alert",
        timestamp_s=float(i),
        message=f"fall {i}",
        track_id=i,
        alert_id=f"a{i}",
        position=np.array([1.0, 2.0, 0.2]),
        evidence={"H_avg": 0.3, "bad": float("nan")},
    )
    return alert_payload(action, site="home", device="r1", wall_time_s=1.7e9 + i)


def test_payload_is_json_with_id_time_zone_and_finite_evidence() -> None:
    p = _payload(3)
    assert p["alert_id"] == "a3"
    assert p["position_m"] == [1.0, 2.0, 0.2]
    assert p["evidence"] == {"H_avg": 0.3, "bad": None}
    assert str(p["time"])[-6] in "+-"  # an explicit UTC offset
    encode_payload(p)  # allow_nan=False: raises if anything is not JSON


def test_missing_alert_id_gets_a_stable_one() -> None:
    a = Action("escalate", timestamp_s=5.0, track_id=2)
    p1 = alert_payload(a, site="s", device="d", wall_time_s=1.0)
    p2 = alert_payload(a, site="s", device="d", wall_time_s=2.0)
    assert p1["alert_id"] == p2["alert_id"]
    other = alert_payload(a, site="s", device="other", wall_time_s=1.0)
    assert other["alert_id"] != p1["alert_id"]


def test_put_is_idempotent_and_pending_in_order(tmp_path: Path) -> None:
    box = AlertOutbox(tmp_path / "o.sqlite")
    for i in (1, 2, 3):
        assert box.put(_payload(i), ["mqtt", "console"])
    assert not box.put(_payload(2), ["mqtt", "console"])
    assert [p.alert_id for p in box.pending("mqtt")] == ["a1", "a2", "a3"]
    box.mark_delivered(box.pending("mqtt")[0].seq, "mqtt")
    assert [p.alert_id for p in box.pending("mqtt")] == ["a2", "a3"]
    assert box.count_pending() == 5
    box.close()


def test_wal_mode_and_survives_reopen(tmp_path: Path) -> None:
    path = tmp_path / "o.sqlite"
    box = AlertOutbox(path)
    box.put(_payload(1), ["mqtt"])
    seq = box.pending("mqtt")[0].seq
    box.mark_failed(seq, "mqtt", "broker down", retry_in_s=30.0)
    # no close(): what a killed process leaves behind
    with sqlite3.connect(path) as db:
        assert db.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
    again = AlertOutbox(path)
    (item,) = again.pending("mqtt")
    assert item.alert_id == "a1"
    assert item.attempts == 1
    assert item.payload["message"] == "fall 1"
    again.close()
    box.close()


def test_acks_recorded_once_and_listed(tmp_path: Path) -> None:
    box = AlertOutbox(tmp_path / "o.sqlite")
    box.put(_payload(1), ["console"])
    box.put(_payload(2), ["console"])
    assert box.record_ack("a1", by="anna")
    assert not box.record_ack("a1", by="bob")
    assert not box.record_ack("unknown")
    listed = box.alerts()
    assert [a["alert_id"] for a in listed] == ["a2", "a1"]
    assert listed[1]["ack"]["by"] == "anna"
    assert listed[0]["ack"] is None
    assert listed[0]["delivered"] == {"console": False}
    box.close()


def test_unopenable_outbox_is_one_clear_error(tmp_path: Path) -> None:
    with pytest.raises(OutboxError, match=r"cannot open alert outbox .*nope"):
        AlertOutbox(tmp_path / "missing" / "nope.sqlite")
    bad = tmp_path / "bad.sqlite"
    bad.write_bytes(b"this is not a database" * 100)
    with pytest.raises(OutboxError, match="cannot open alert outbox"):
        AlertOutbox(bad)


def test_session_namespaces_the_event_id() -> None:
    a = Action("alert", timestamp_s=1.0, alert_id="fall-3-1000")
    p = alert_payload(a, site="home", device="r1", wall_time_s=0.0, session="S1")
    assert p["alert_id"] == "home:r1:S1:fall-3-1000"
    assert p["event_id"] == "fall-3-1000"


def test_llm_annotation_points_at_the_global_id_of_its_alert() -> None:
    a = Action(
        "alert", 1.0, "LLM says", alert_id="fall-3-1000:llm", policy="llm", annotates="fall-3-1000"
    )
    p = alert_payload(a, site="h", device="d", wall_time_s=0.0, session="S")
    assert p["alert_id"] == "h:d:S:fall-3-1000:llm"
    assert p["annotates"] == "h:d:S:fall-3-1000"
    plain = alert_payload(Action("alert", 1.0, alert_id="x"), site="h", device="d", wall_time_s=0.0)
    assert plain["annotates"] is None
