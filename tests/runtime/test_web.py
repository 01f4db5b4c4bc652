"""The caregivers' page: loopback by default, token rules, acknowledge, JSON API."""

from __future__ import annotations

import json
import urllib.error
import urllib.request
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from emfall.actions import AlertOutbox
from emfall.errors import ConfigError
from emfall.runtime.state import RuntimeState
from emfall.runtime.web import WebPage, is_loopback


@pytest.fixture
def outbox(tmp_path: Path) -> Iterator[AlertOutbox]:
    box = AlertOutbox(tmp_path / "o.sqlite")
    box.put(
        {"alert_id": "h:d:S:fall-1-100", "kind": "alert", "message": "fall <b>x</b>", "time": "t"},
        ["mqtt"],
    )
    yield box
    box.close()


def _req(
    url: str,
    data: dict[str, Any] | None = None,
    ctype: str = "application/json",
    headers: dict[str, str] | None = None,
) -> tuple[int, Any]:
    body = None if data is None else json.dumps(data).encode()
    req = urllib.request.Request(url, data=body, headers={"Content-Type": ctype, **(headers or {})})
    try:
        with urllib.request.urlopen(req, timeout=5) as r:
            return r.status, json.loads(r.read()) if "json" in r.headers["Content-Type"] else None
    except urllib.error.HTTPError as exc:
        return exc.code, json.loads(exc.read())


def test_loopback_detection() -> None:
    assert is_loopback("127.0.0.1")
    assert is_loopback("::1")
    assert is_loopback("localhost")
    assert not is_loopback("0.0.0.0")
    assert not is_loopback("192.168.1.4")


def test_beyond_loopback_needs_a_token(outbox: AlertOutbox) -> None:
    with pytest.raises(ConfigError, match="needs a token"):
        WebPage(RuntimeState(), outbox, host="0.0.0.0", port=0)


def test_token_is_required_when_set(outbox: AlertOutbox) -> None:
    page = WebPage(RuntimeState(site="h", device="d"), outbox, port=0, token="tok")
    page.start()
    try:
        assert _req(page.url + "api/state")[0] == 401
        assert _req(page.url + "api/state?token=wrong")[0] == 401
        code, state = _req(page.url + "api/state?token=tok")
        assert code == 200
        assert state["alerts"][0]["alert_id"] == "h:d:S:fall-1-100"
        code, _ = _req(page.url + "api/state", headers={"Authorization": "Bearer tok"})
        assert code == 200
    finally:
        page.close()


def test_acknowledge_records_once_and_calls_back(outbox: AlertOutbox) -> None:
    acks: list[tuple[str, str]] = []
    state = RuntimeState(site="h", device="d")
    state.open_alert = "h:d:S:fall-1-100"
    page = WebPage(state, outbox, port=0, on_ack=lambda a, b: acks.append((a, b)))
    page.start()
    try:
        assert _req(page.url + "api/state")[1]["person"] == "fallen"
        assert (
            _req(page.url + "api/ack", {"alert_id": "h:d:S:fall-1-100"}, ctype="text/plain")[0]
            == 415
        )
        assert _req(page.url + "api/ack", {"nope": 1})[0] == 400
        assert _req(page.url + "api/ack", {"alert_id": "unknown"})[0] == 404
        assert _req(page.url + "api/ack", {"alert_id": "h:d:S:fall-1-100", "by": "anna"}) == (
            200,
            {"ok": True},
        )
        assert _req(page.url + "api/ack", {"alert_id": "h:d:S:fall-1-100"})[1]["already"]
        assert acks == [("h:d:S:fall-1-100", "anna")]
        assert _req(page.url + "api/state")[1]["person"] == "acknowledged"
    finally:
        page.close()
