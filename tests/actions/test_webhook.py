from __future__ import annotations

import hashlib
import hmac
import http.server
import json
import threading
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from emfall.actions import AlertDispatcher, AlertOutbox, WebhookAlertSink
from emfall.actions.webhook import SIGNATURE_HEADER
from emfall.errors import DeliveryError

KEY = b"s3cret"


class Receiver(http.server.ThreadingHTTPServer):
    fail_next = 0
    bodies: list[tuple[dict[str, Any], bool]]


class Handler(http.server.BaseHTTPRequestHandler):
    server: Receiver

    def do_POST(self) -> None:
        body = self.rfile.read(int(self.headers["Content-Length"]))
        if self.server.fail_next > 0:
            self.server.fail_next -= 1
            self.send_response(503)
            self.end_headers()
            return
        expected = "sha256=" + hmac.new(KEY, body, hashlib.sha256).hexdigest()
        ok = hmac.compare_digest(expected, self.headers.get(SIGNATURE_HEADER, ""))
        self.server.bodies.append((json.loads(body), ok))
        self.send_response(204)
        self.end_headers()

    def log_message(self, format: str, *args: Any) -> None:
        return None


@pytest.fixture
def receiver() -> Iterator[Receiver]:
    srv = Receiver(("127.0.0.1", 0), Handler)
    srv.bodies = []
    t = threading.Thread(target=srv.serve_forever, daemon=True)
    t.start()
    yield srv
    srv.shutdown()
    srv.server_close()


def _url(srv: Receiver) -> str:
    return f"http://127.0.0.1:{srv.server_address[1]}/hook"


def test_signed_post_verifies(receiver: Receiver) -> None:
    sink = WebhookAlertSink(_url(receiver), secret=KEY)
    sink.deliver({"alert_id": "x1", "kind": "alert", "message": "fall"})
    assert receiver.bodies == [({"alert_id": "x1", "kind": "alert", "message": "fall"}, True)]


def test_wrong_key_fails_verification(receiver: Receiver) -> None:
    WebhookAlertSink(_url(receiver), secret=b"other").deliver({"alert_id": "x"})
    assert receiver.bodies[0][1] is False


def test_http_error_and_refused_raise_delivery_error(receiver: Receiver) -> None:
    receiver.fail_next = 1
    with pytest.raises(DeliveryError, match="answered HTTP 503"):
        WebhookAlertSink(_url(receiver)).deliver({"alert_id": "x"})
    from mosquitto_broker import free_port

    with pytest.raises(DeliveryError, match="unreachable"):
        WebhookAlertSink(f"http://127.0.0.1:{free_port()}/", timeout_s=1).deliver({"alert_id": "x"})


def test_retries_with_backoff_until_delivered(tmp_path: Path, receiver: Receiver) -> None:
    receiver.fail_next = 3
    box = AlertOutbox(tmp_path / "o.sqlite")
    d = AlertDispatcher(
        box, [WebhookAlertSink(_url(receiver), secret=KEY)], retry_initial_s=0.05, retry_max_s=0.2
    )
    d.start()
    for i in range(3):
        d.submit({"alert_id": f"w{i}", "kind": "alert"})
    assert d.flush(10.0)
    d.close()
    assert [b["alert_id"] for b, ok in receiver.bodies] == ["w0", "w1", "w2"]
    assert all(ok for _b, ok in receiver.bodies)
    assert receiver.fail_next == 0
