"""The caregivers' web page: the person's status, the alert list, an acknowledge button.

A stdlib ``ThreadingHTTPServer`` on ``127.0.0.1`` by default. Bound to any other address it
refuses to start without a token; with a token every request must carry it (``?token=`` in
the page's URL, which the page passes on, or ``Authorization: Bearer <token>``).

Routes::

    GET  /            the page (plain HTML + a little JavaScript that polls /api/state)
    GET  /api/state   {"status": {...}, "person": "fallen"|..., "alerts": [...]}
    POST /api/ack     {"alert_id": "...", "by": "..."} → recorded in the outbox, sent on MQTT

``POST`` requires ``Content-Type: application/json``, which a cross-site form cannot send
without a CORS preflight this server never answers. Nothing the page shows is inserted as
HTML (``textContent`` only).
"""

from __future__ import annotations

import hmac
import http.server
import ipaddress
import json
import logging
import threading
import urllib.parse
from collections.abc import Callable
from typing import Any

from emfall.actions import AlertOutbox
from emfall.errors import ConfigError
from emfall.runtime.sources import SourceItem
from emfall.runtime.state import RuntimeState
from emfall.types import StepResult

__all__ = ["WebPage", "is_loopback"]

log = logging.getLogger(__name__)

AckHook = Callable[[str, str], None]


def is_loopback(host: str) -> bool:
    """True for 127.0.0.0/8, ::1 and ``localhost``."""
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


PAGE = """<!doctype html>
<html lang="en"><head><meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<title>emfall</title>
<style>
body { font-family: system-ui, sans-serif; margin: 1.5em; max-width: 60em; }
#person { font-size: 2em; padding: .5em; border-radius: .3em; background: #dfe; }
#person.fallen { background: #f44; color: #fff; }
#person.acknowledged { background: #fc6; }
table { border-collapse: collapse; width: 100%; margin-top: 1em; }
td, th { border-bottom: 1px solid #ccc; padding: .3em; text-align: left; }
button { font-size: 1em; }
#meta { color: #555; }
</style></head>
<body>
<h1>emfall <span id="where"></span></h1>
<div id="person" data-status="">…</div>
<p id="meta"></p>
<h2>Alerts</h2>
<table><thead><tr><th>time</th><th>kind</th><th>message</th><th>delivered</th>
<th>acknowledged</th><th></th></tr></thead><tbody id="alerts"></tbody></table>
<script>
const token = new URLSearchParams(location.search).get("token") || "";
const q = token ? "?token=" + encodeURIComponent(token) : "";
function cell(tr, text) {
  const td = document.createElement("td"); td.textContent = text; tr.appendChild(td); return td;
}
async function ack(id) {
  await fetch("/api/ack" + q, {method: "POST", headers: {"Content-Type": "application/json"},
    body: JSON.stringify({alert_id: id, by: "web"})});
  refresh();
}
async function refresh() {
  let r;
  try { r = await fetch("/api/state" + q); }
  catch (e) { document.getElementById("meta").textContent = "offline"; return; }
  if (!r.ok) { document.getElementById("meta").textContent = "error " + r.status; return; }
  const s = await r.json();
  const p = document.getElementById("person");
  p.textContent = "Person: " + s.person;
  p.className = s.person;
  p.dataset.status = s.person;
  document.getElementById("where").textContent = s.status.site + " / " + s.status.device;
  document.getElementById("meta").textContent =
    s.status.fps + " frames/s, " + s.status.people_in_view + " in view, last event: " +
    (s.status.last_event || "-");
  const body = document.getElementById("alerts");
  body.replaceChildren();
  for (const a of s.alerts) {
    const tr = document.createElement("tr");
    tr.dataset.alertId = a.alert_id;
    cell(tr, a.time); cell(tr, a.kind); cell(tr, a.message);
    cell(tr, Object.entries(a.delivered).map(([k, v]) => k + (v ? " ✓" : " …")).join(", "));
    cell(tr, a.ack ? "by " + a.ack.by : "no");
    const td = cell(tr, "");
    if (!a.ack) { const b = document.createElement("button"); b.textContent = "Acknowledge";
      b.className = "ack"; b.onclick = () => ack(a.alert_id); td.appendChild(b); }
    body.appendChild(tr);
  }
}
refresh(); setInterval(refresh, 1000);
</script></body></html>
"""


class WebPage:
    """Serve the page for ``state`` and ``outbox`` (see the module docstring).

    Parameters
    ----------
    host, port
        Where to listen (``port=0``: any free port; see ``port`` after ``start``).
    token
        Required on every request when non-empty; mandatory off loopback.
    on_ack
        Called with ``(alert_id, by)`` after an acknowledgement was recorded (MQTT).

    Raises
    ------
    ConfigError
        A non-loopback address without a token.
    """

    def __init__(
        self,
        state: RuntimeState,
        outbox: AlertOutbox,
        *,
        host: str = "127.0.0.1",
        port: int = 8765,
        token: str = "",
        on_ack: AckHook | None = None,
    ) -> None:
        if not is_loopback(host) and not token:
            raise ConfigError(
                f"web page on {host}: serving beyond 127.0.0.1 needs a token; set the "
                "environment variable named by [runtime] web_token_env"
            )
        self.state = state
        self.outbox = outbox
        self.host = host
        self.token = token
        self.on_ack = on_ack
        page = self

        class Handler(http.server.BaseHTTPRequestHandler):
            server_version = "emfall"

            def do_GET(self) -> None:
                page._get(self)

            def do_POST(self) -> None:
                page._post(self)

            def log_message(self, format: str, *args: Any) -> None:
                log.debug("web: " + format, *args)  # never the query string: it holds the token

        try:
            self._server = http.server.ThreadingHTTPServer((host, port), Handler)
        except OSError as exc:
            raise ConfigError(f"web page cannot listen on {host}:{port}: {exc.strerror}") from None
        self._server.daemon_threads = True
        self.port = int(self._server.server_address[1])
        self._thread: threading.Thread | None = None

    @property
    def url(self) -> str:
        host = f"[{self.host}]" if ":" in self.host else self.host
        return f"http://{host}:{self.port}/"

    def start(self) -> None:
        self._thread = threading.Thread(target=self._server.serve_forever, name="web", daemon=True)
        self._thread.start()

    # observer interface: the page reads the shared state, nothing to do per frame
    def on_step(self, item: SourceItem, result: StepResult) -> None:
        return None

    def on_alert(self, payload: dict[str, Any]) -> None:
        return None

    def close(self) -> None:
        self._server.shutdown()
        self._server.server_close()

    # ------------------------------------------------------------------ handlers

    def _authorised(self, req: http.server.BaseHTTPRequestHandler) -> bool:
        if not self.token:
            return True
        query = urllib.parse.parse_qs(urllib.parse.urlsplit(req.path).query)
        given = query.get("token", [""])[0]
        auth = req.headers.get("Authorization", "")
        if auth.startswith("Bearer "):
            given = auth.removeprefix("Bearer ")
        return hmac.compare_digest(given.encode(), self.token.encode())

    def _send(
        self, req: http.server.BaseHTTPRequestHandler, code: int, body: bytes, ctype: str
    ) -> None:
        req.send_response(code)
        req.send_header("Content-Type", ctype)
        req.send_header("Content-Length", str(len(body)))
        req.send_header("Cache-Control", "no-store")
        req.send_header("X-Content-Type-Options", "nosniff")
        req.send_header("Content-Security-Policy", "default-src 'self' 'unsafe-inline'")
        req.end_headers()
        req.wfile.write(body)

    def _json(self, req: http.server.BaseHTTPRequestHandler, code: int, obj: Any) -> None:
        self._send(req, code, json.dumps(obj).encode(), "application/json")

    def state_json(self) -> dict[str, Any]:
        alerts = self.outbox.alerts(limit=50)
        open_id = self.state.open_alert
        acked = any(a["alert_id"] == open_id and a["ack"] for a in alerts)
        return {
            "status": self.state.snapshot(),
            "person": self.state.person_status(acked),
            "alerts": alerts,
        }

    def _get(self, req: http.server.BaseHTTPRequestHandler) -> None:
        if not self._authorised(req):
            self._json(req, 401, {"error": "token required"})
            return
        path = urllib.parse.urlsplit(req.path).path
        if path == "/":
            self._send(req, 200, PAGE.encode(), "text/html; charset=utf-8")
        elif path == "/api/state":
            self._json(req, 200, self.state_json())
        else:
            self._json(req, 404, {"error": "not found"})

    def _post(self, req: http.server.BaseHTTPRequestHandler) -> None:
        if not self._authorised(req):
            self._json(req, 401, {"error": "token required"})
            return
        if urllib.parse.urlsplit(req.path).path != "/api/ack":
            self._json(req, 404, {"error": "not found"})
            return
        if req.headers.get("Content-Type", "").split(";")[0].strip() != "application/json":
            self._json(req, 415, {"error": "expected Content-Type: application/json"})
            return
        try:
            length = min(int(req.headers.get("Content-Length", "0")), 10_000)
            data = json.loads(req.rfile.read(length))
            alert_id = str(data["alert_id"])
            by = str(data.get("by", "web"))[:100]
        except (ValueError, KeyError, TypeError):
            self._json(req, 400, {"error": 'expected {"alert_id": ...}'})
            return
        if not self.outbox.record_ack(alert_id, by):
            known = any(a["alert_id"] == alert_id for a in self.outbox.alerts(limit=1000))
            self._json(req, 200 if known else 404, {"ok": known, "already": known})
            return
        log.info("alert acknowledged", extra={"event": "ack", "alert_id": alert_id, "by": by})
        if self.on_ack is not None:
            self.on_ack(alert_id, by)
        self._json(req, 200, {"ok": True})
