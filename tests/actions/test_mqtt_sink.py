from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from emfall.actions import AlertDispatcher, AlertOutbox
from emfall.actions.mqtt import MqttAlertSink, parse_mqtt_url
from emfall.errors import ConfigError, DeliveryError
from mosquitto_broker import MosquittoBroker, Subscriber

SRC = str(Path(__file__).resolve().parents[2] / "src")


def _p(i: int) -> dict[str, object]:
    return {"alert_id": f"id{i:03d}", "kind": "alert", "message": f"fall {i}"}


def _dedup_ids(messages: list[tuple[str, dict[str, object]]]) -> list[str]:
    seen: list[str] = []
    for _topic, m in messages:
        if m["alert_id"] not in seen:
            seen.append(str(m["alert_id"]))
    return seen


def test_url_parsing() -> None:
    assert parse_mqtt_url("mqtt://h").port == 1883
    e = parse_mqtt_url("mqtts://broker.example:9999")
    assert (e.host, e.port, e.tls) == ("broker.example", 9999, True)
    with pytest.raises(ConfigError, match="expected mqtt://HOST:PORT"):
        parse_mqtt_url("http://h:1")
    with pytest.raises(ConfigError, match="no credentials in the URL"):
        parse_mqtt_url("mqtt://u:pw@h:1")


def test_topics_status_retained_and_ack_in(broker: MosquittoBroker) -> None:
    acks: list[tuple[str, str]] = []
    sink = MqttAlertSink(
        broker.url, site="s1", device="d1", on_ack=lambda a, b: acks.append((a, b))
    )
    assert sink.wait_connected(10)
    sink.deliver(_p(1))
    sub = Subscriber(broker.url, "emfall/#", client_id="late")
    msgs = sub.wait_for(1)
    assert ("emfall/s1/d1/status", {"state": "online", "site": "s1", "device": "d1"}) in msgs
    sub.client.publish("emfall/s1/d1/ack", json.dumps({"alert_id": "id001", "by": "nurse"}), 1)
    deadline = time.monotonic() + 5
    while not acks and time.monotonic() < deadline:
        time.sleep(0.02)
    assert acks == [("id001", "nurse")]
    sink.close()
    msgs = sub.wait_for(3)
    assert msgs[-1][0] == "emfall/s1/d1/status"
    assert msgs[-1][1]["state"] == "offline"
    sub.close()


def test_broker_outage_queues_then_delivers_all_in_order(
    tmp_path: Path, broker: MosquittoBroker
) -> None:
    sub = Subscriber(broker.url, "emfall/+/+/alerts", client_id="outage-sub")
    box = AlertOutbox(tmp_path / "o.sqlite")
    sink = MqttAlertSink(broker.url, site="home", device="r1", timeout_s=2.0)
    d = AlertDispatcher(box, [sink], retry_initial_s=0.1, retry_max_s=0.5)
    d.start()
    for i in range(3):
        d.submit(_p(i))
    assert d.flush(10)
    broker.stop()
    time.sleep(0.3)
    for i in range(3, 10):
        d.submit(_p(i))
    time.sleep(1.0)
    assert d.pending() == 7  # queued in the outbox while the broker is away
    assert box.pending("mqtt")[0].attempts >= 1
    broker.start()  # same port, same persistence: the subscriber's session is back
    assert d.flush(20)
    got = _dedup_ids(sub.wait_for(10))
    assert got == [f"id{i:03d}" for i in range(10)]
    d.close()
    sub.close()


CHILD = """
import sys, time
from emfall.actions import AlertDispatcher, AlertOutbox
from emfall.actions.mqtt import MqttAlertSink
box = AlertOutbox(sys.argv[1])
n = int(sys.argv[3])
for i in range(n):
    box.put({"alert_id": f"id{i:03d}", "kind": "alert", "message": "m"}, ["mqtt"])
print("queued", flush=True)
d = AlertDispatcher(box, [MqttAlertSink(sys.argv[2], site="home", device="r1")],
                    retry_initial_s=0.1, retry_max_s=0.5)
d.start()
if sys.argv[4] == "flush":
    assert d.flush(20)
    d.close()
    print("flushed", flush=True)
else:
    time.sleep(60)
"""


def _child(outbox: Path, url: str, n: int, mode: str) -> subprocess.Popen[str]:
    env = {**os.environ, "PYTHONPATH": SRC}
    return subprocess.Popen(
        [sys.executable, "-c", CHILD, str(outbox), url, str(n), mode],
        stdout=subprocess.PIPE,
        text=True,
        env=env,
    )


def test_killed_mid_delivery_delivers_the_rest_after_restart(
    tmp_path: Path, broker: MosquittoBroker
) -> None:
    n = 150
    sub = Subscriber(broker.url, "emfall/+/+/alerts", client_id="kill-sub")
    outbox = tmp_path / "o.sqlite"
    child = _child(outbox, broker.url, n, "sleep")
    assert child.stdout is not None
    assert child.stdout.readline().strip() == "queued"
    sub.wait_for(3)
    child.send_signal(signal.SIGKILL)
    child.wait()
    child.stdout.close()
    first = len(sub.wait_for(0))
    box = AlertOutbox(outbox)
    left = box.count_pending("mqtt")
    box.close()
    assert 0 < left < n, f"the kill should land mid-delivery (delivered {first} of {n})"
    again = _child(outbox, broker.url, n, "flush")
    out, _ = again.communicate(timeout=60)
    assert "flushed" in out
    got = _dedup_ids(sub.wait_for(n))
    assert got == [f"id{i:03d}" for i in range(n)]  # none lost, in order after de-dup
    sub.close()


def test_password_file_auth(tmp_path: Path) -> None:
    (tmp_path / "b").mkdir()
    b = MosquittoBroker(tmp_path / "b", users={"robot": "pa55"}).start()
    try:
        wrong = MqttAlertSink(b.url, site="h", device="d", username="robot", password="nope")
        assert not wrong.wait_connected(2.0)
        with pytest.raises(DeliveryError, match="not connected: broker refused"):
            wrong.deliver(_p(0))
        wrong.close()
        sub = Subscriber(b.url, "emfall/#", client_id="auth-sub", auth=("robot", "pa55"))
        good = MqttAlertSink(b.url, site="h", device="d", username="robot", password="pa55")
        assert good.wait_connected(10)
        good.deliver(_p(1))
        assert any(t == "emfall/h/d/alerts" for t, _m in sub.wait_for(2))
        good.close()
        sub.close()
    finally:
        b.stop()


def _tls_files(d: Path) -> tuple[Path, Path, Path]:
    """A throw-away CA and a server certificate for 127.0.0.1 (openssl CLI)."""
    import shutil

    if shutil.which("openssl") is None:
        pytest.skip("openssl is not installed")
    ca_key, ca, key, csr, crt = (
        d / n for n in ("ca.key", "ca.pem", "srv.key", "srv.csr", "srv.pem")
    )
    ext = d / "ext.cnf"
    ext.write_text("subjectAltName=IP:127.0.0.1\n")
    run = lambda *a: subprocess.run(["openssl", *a], check=True, capture_output=True)  # noqa: E731
    run(
        "req",
        "-x509",
        "-newkey",
        "rsa:2048",
        "-nodes",
        "-keyout",
        str(ca_key),
        "-out",
        str(ca),
        "-days",
        "1",
        "-subj",
        "/CN=emfall test CA",
    )
    run(
        "req",
        "-newkey",
        "rsa:2048",
        "-nodes",
        "-keyout",
        str(key),
        "-out",
        str(csr),
        "-subj",
        "/CN=127.0.0.1",
    )
    run(
        "x509",
        "-req",
        "-in",
        str(csr),
        "-CA",
        str(ca),
        "-CAkey",
        str(ca_key),
        "-CAcreateserial",
        "-out",
        str(crt),
        "-days",
        "1",
        "-extfile",
        str(ext),
    )
    return ca, crt, key


# paho leaves the socket of a refused TLS handshake to the garbage collector.
@pytest.mark.filterwarnings("ignore::pytest.PytestUnraisableExceptionWarning")
@pytest.mark.filterwarnings("ignore::ResourceWarning")
def test_tls_with_password(tmp_path: Path) -> None:
    (tmp_path / "b").mkdir()
    ca, crt, key = _tls_files(tmp_path)
    b = MosquittoBroker(tmp_path / "b", users={"robot": "pa55"})
    b.conf.write_text(b.conf.read_text() + f"cafile {ca}\ncertfile {crt}\nkeyfile {key}\n")
    b.start()
    try:
        url = f"mqtts://127.0.0.1:{b.port}"
        untrusted = MqttAlertSink(url, site="h", device="d", username="robot", password="pa55")
        assert not untrusted.wait_connected(2.0)  # the system CAs do not know our test CA
        untrusted.close()
        import gc

        gc.collect()
        sink = MqttAlertSink(
            url, site="h", device="d", username="robot", password="pa55", tls_ca=str(ca)
        )
        assert sink.wait_connected(10)
        sink.deliver(_p(1))  # returns only after the broker's PUBACK over TLS
        sink.close()
    finally:
        b.stop()
