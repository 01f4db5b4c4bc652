"""The caregivers' page in a real headless Chromium (Playwright; Debian's chromium)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from emfall.actions import AlertOutbox
from emfall.runtime.state import RuntimeState
from emfall.runtime.web import WebPage


def _page(tmp_path: Path, token: str = "") -> tuple[WebPage, AlertOutbox, list[tuple[str, str]]]:
    box = AlertOutbox(tmp_path / "o.sqlite")
    box.put(
        {
            "alert_id": "home:r1:S:fall-4-9000",
            "kind": "alert",
            "time": "2026-12-17T03:00:00+00:00",
            "message": "fall detected, track 4 <img src=x onerror=alert(1)>",
        },
        ["mqtt"],
    )
    state = RuntimeState(site="home", device="r1")
    state.open_alert = "home:r1:S:fall-4-9000"
    acks: list[tuple[str, str]] = []
    page = WebPage(state, box, port=0, token=token, on_ack=lambda a, b: acks.append((a, b)))
    page.start()
    return page, box, acks


def test_status_alert_list_and_acknowledge_button(tmp_path: Path, browser: Any) -> None:
    web, box, acks = _page(tmp_path)
    try:
        tab = browser.new_page()
        tab.goto(web.url)
        tab.wait_for_selector("#person[data-status=fallen]", timeout=10_000)
        row = tab.locator("tr[data-alert-id='home:r1:S:fall-4-9000']")
        assert "fall detected, track 4 <img" in row.inner_text()  # shown as text, not HTML
        assert tab.locator("img").count() == 0
        assert "mqtt …" in row.inner_text()
        row.locator("button.ack").click()
        tab.wait_for_selector("#person[data-status=acknowledged]", timeout=10_000)
        assert "by web" in row.inner_text()
        assert row.locator("button.ack").count() == 0
        assert acks == [("home:r1:S:fall-4-9000", "web")]
        assert box.alerts()[0]["ack"]["by"] == "web"
    finally:
        web.close()
        box.close()


def test_page_with_token_works_only_with_it(tmp_path: Path, browser: Any) -> None:
    web, box, _ = _page(tmp_path, token="t0k")
    try:
        tab = browser.new_page()
        resp = tab.goto(web.url)
        assert resp is not None
        assert resp.status == 401
        tab.goto(web.url + "?token=t0k")
        tab.wait_for_selector("#person[data-status=fallen]", timeout=10_000)
    finally:
        web.close()
        box.close()
