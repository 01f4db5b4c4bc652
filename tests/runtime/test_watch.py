"""emfall alerts watch: each alert id shown once, numbered; 'ack N' reaches the device topic."""

from __future__ import annotations

import io
import json
import threading
import time

import paho.mqtt.client as mqtt
from paho.mqtt.enums import CallbackAPIVersion

from emfall.runtime.watch import AlertWatcher
from mosquitto_broker import MosquittoBroker, Subscriber


def test_dedup_numbering_and_ack(broker: MosquittoBroker) -> None:
    out = io.StringIO()
    watcher = AlertWatcher(broker.url, out=out, stdin=io.StringIO(""), by="desk")
    t = threading.Thread(target=watcher.run, kwargs={"timeout_s": 30.0}, daemon=True)
    t.start()
    acks = Subscriber(broker.url, "emfall/+/+/ack", client_id="ack-sub")
    pub = mqtt.Client(CallbackAPIVersion.VERSION2)
    pub.connect("127.0.0.1", broker.port)
    pub.loop_start()
    deadline = time.monotonic() + 5
    while not watcher._subscribed.is_set() and time.monotonic() < deadline:
        time.sleep(0.02)
    alert = {
        "alert_id": "anna:kitchen:S:fall-1-10",
        "site": "anna",
        "device": "kitchen",
        "kind": "alert",
        "message": "fall",
        "time": "t",
    }
    for _ in range(2):  # at-least-once: the same alert twice
        pub.publish("emfall/anna/kitchen/alerts", json.dumps(alert), qos=1).wait_for_publish(5)
    other = {**alert, "alert_id": "bob:hall:S:fall-2-20", "site": "bob", "device": "hall"}
    pub.publish("emfall/bob/hall/alerts", json.dumps(other), qos=1).wait_for_publish(5)
    deadline = time.monotonic() + 5
    while len(watcher.order) < 2 and time.monotonic() < deadline:
        time.sleep(0.02)
    assert watcher.order == ["anna:kitchen:S:fall-1-10", "bob:hall:S:fall-2-20"]
    assert watcher.acknowledge("2") == "bob:hall:S:fall-2-20"
    (msg,) = acks.wait_for(1)[:1]
    assert msg == ("emfall/bob/hall/ack", {"alert_id": "bob:hall:S:fall-2-20", "by": "desk"})
    deadline = time.monotonic() + 5
    while "acknowledged by desk" not in out.getvalue() and time.monotonic() < deadline:
        time.sleep(0.02)
    text = out.getvalue()
    assert text.count("fall-1-10") == 1
    assert "[2]" in text
    assert "[2] acknowledged by desk" in text
    watcher.stop()
    t.join(10)
    pub.loop_stop()
    pub.disconnect()
    acks.close()
