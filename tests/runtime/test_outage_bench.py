"""The broker-outage benchmark, test-sized: a 5 s mosquitto outage and a failing webhook while
``emfall run``'s loop raises alerts (``benchmarks/outage.py --quick``, about 20 s)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

from mosquitto_broker import require_mosquitto

SCRIPT = Path(__file__).resolve().parents[2] / "benchmarks" / "outage.py"


def test_alerts_raised_during_an_outage_are_all_delivered_in_order_once() -> None:
    require_mosquitto()
    res = subprocess.run(
        [sys.executable, str(SCRIPT), "--quick"],
        capture_output=True,
        text=True,
        timeout=180,
        check=False,
        env={**os.environ, "PYTHONWARNINGS": "error"},
    )
    assert res.returncode == 0, res.stderr[-2000:]
    r = json.loads(res.stdout)
    assert r["alerts_raised_before_during_after"]["during"] >= 1
    assert r["mqtt_missing_at_broker"] == 0
    assert r["subscriber_missing"] == 0
    # At least once: an alert in flight when the broker stops (its PUBACK, or the
    # subscriber's, lost) may arrive twice; receivers de-duplicate on alert_id. More than one
    # per side of the outage would be a bug.
    assert r["subscriber_duplicates"] <= 2
    assert r["subscriber_in_order_after_dedup"]
    assert r["webhook_missing"] == 0
    assert r["webhook_received_duplicates"] == 0
    assert r["webhook_in_order"]
    assert r["webhook_attempts_by_endpoint_mode"].get("500", 0) >= 1
    assert r["undelivered_at_end"] == 0
    assert r["drain_broker_up_to_last_puback_s"] is not None
