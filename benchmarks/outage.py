"""Alert delivery through outages, with falls happening: MQTT broker down, webhook failing.

One ``emfall run`` runtime (``Runtime`` with the real ``Pipeline``) on the simulator (scene
family S5, a scripted fall in every 120 s scene, fixed radar) paced at ``--speed`` × real
time, delivering to two sinks at once:

- **MQTT**: a real mosquitto on 127.0.0.1 (persistence on, so a QoS-1 subscriber's session
  survives the restart). It is stopped (SIGTERM) ``--before-s`` wall seconds into the run and
  started again on the same port ``--outage-s`` later. A QoS-1 subscriber with a persistent
  session (``clean_session=False``) records every message it gets, duplicates included.
- **Webhook**: a local HTTP server that answers 500 for ``--webhook-500-s`` from the same
  moment, then holds each request past the sink's timeout for ``--webhook-timeout-s`` (the
  sink gives up after ``deliver_timeout_s``), then answers 204. Every attempt is recorded.

Besides the pipeline's own fall alerts, a probe alert is raised every ``--probe-s`` source
seconds (after the real ``Pipeline.step``), so order and loss are checked on many alerts.

Figures (JSON on stdout): alerts raised before / during / after the outage, delivered to
the broker (PUBACK) and to the subscriber — missing, duplicates, in order after
de-duplication by ``alert_id``; the time from the broker's return to the last PUBACK and to
the subscriber holding everything; for the webhook: attempts per phase, the delays between
attempts (the backoff), time from its recovery to the last delivery. ``--plot PNG`` draws
raise time vs delivery time per sink with the outages shaded, and the webhook's backoff.

    python benchmarks/outage.py                      # 10-minute outage (about 13 min wall)
    python benchmarks/outage.py --quick              # 5 s outage, about 20 s (the CI test)
"""

from __future__ import annotations

import argparse
import contextlib
import getpass
import http.server
import itertools
import json
import logging
import os
import resource
import shutil
import socket
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

from emfall.actions import AlertDispatcher, AlertOutbox, WebhookAlertSink
from emfall.actions.mqtt import MqttAlertSink
from emfall.config import EmfallConfig, config_to_dict, load_config_dict
from emfall.pipeline import Pipeline
from emfall.runtime.loop import Runtime
from emfall.runtime.sources import SimFrameSource
from emfall.runtime.state import RuntimeState
from emfall.types import Action, StepResult


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class Broker:
    """mosquitto on a fixed loopback port with persistence in ``workdir``."""

    def __init__(self, workdir: Path) -> None:
        self.exe = shutil.which("mosquitto") or "/usr/sbin/mosquitto"
        self.port = _free_port()
        self.conf = workdir / "mosquitto.conf"
        self.conf.write_text(
            f"user {getpass.getuser()}\nlistener {self.port} 127.0.0.1\nallow_anonymous true\n"
            f"persistence true\npersistence_location {workdir}/\nautosave_interval 1\n"
        )
        self.url = f"mqtt://127.0.0.1:{self.port}"
        self.proc: subprocess.Popen[bytes] | None = None

    def start(self) -> None:
        self.proc = subprocess.Popen(
            [self.exe, "-c", str(self.conf)], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
        )
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline:
            try:
                with socket.create_connection(("127.0.0.1", self.port), timeout=0.2):
                    return
            except OSError:
                time.sleep(0.05)
        raise RuntimeError("mosquitto did not start")

    def stop(self) -> None:
        if self.proc is not None:
            self.proc.terminate()
            self.proc.wait(10)
            self.proc = None


class Subscriber:
    """QoS-1 subscriber with a persistent session: every receipt, duplicates included."""

    def __init__(self, port: int) -> None:
        import paho.mqtt.client as mqtt
        from paho.mqtt.enums import CallbackAPIVersion

        self.got: list[tuple[str, float]] = []
        self.lock = threading.Lock()
        self.ready = threading.Event()
        c = mqtt.Client(
            CallbackAPIVersion.VERSION2,
            client_id="outage-sub",
            clean_session=False,
            protocol=mqtt.MQTTv311,
        )

        def on_connect(client: Any, u: Any, f: Any, r: Any, p: Any) -> None:
            client.subscribe("emfall/+/+/alerts", qos=1)

        def on_subscribe(client: Any, u: Any, mid: Any, r: Any, p: Any) -> None:
            self.ready.set()

        def on_message(client: Any, u: Any, msg: Any) -> None:
            with self.lock:
                self.got.append((json.loads(msg.payload)["alert_id"], time.time()))

        c.on_connect, c.on_subscribe, c.on_message = on_connect, on_subscribe, on_message
        c.reconnect_delay_set(min_delay=1, max_delay=1)
        c.connect_async("127.0.0.1", port, 30)
        c.loop_start()
        self.client = c
        if not self.ready.wait(10):
            raise RuntimeError("subscriber did not subscribe")

    def close(self) -> None:
        self.client.disconnect()
        self.client.loop_stop()


class Webhook:
    """An HTTP endpoint whose behaviour follows a wall-clock schedule."""

    def __init__(self, hold_s: float) -> None:
        self.mode = "ok"
        self.hold_s = hold_s
        self.attempts: list[tuple[float, str, str]] = []  # (wall time, alert id, mode)
        self.accepted: list[tuple[str, float]] = []
        outer = self

        class Handler(http.server.BaseHTTPRequestHandler):
            def do_POST(self) -> None:
                body = self.rfile.read(int(self.headers.get("Content-Length", 0)))
                alert_id = json.loads(body)["alert_id"]
                mode = outer.mode
                outer.attempts.append((time.time(), alert_id, mode))
                if mode == "timeout":
                    time.sleep(outer.hold_s)  # the sink has given up by now
                if mode == "500":
                    self.send_response(500)
                    self.end_headers()
                    return
                if mode == "ok":
                    outer.accepted.append((alert_id, time.time()))
                self.send_response(204)
                self.end_headers()

            def log_message(self, format: str, *args: Any) -> None:
                return None

        self.server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        self.server.daemon_threads = True
        self.url = f"http://127.0.0.1:{self.server.server_address[1]}/alerts"
        threading.Thread(target=self.server.serve_forever, daemon=True).start()

    def close(self) -> None:
        self.server.shutdown()
        self.server.server_close()


class ProbePipeline:
    """The real pipeline; every ``every``-th frame it adds one probe alert."""

    def __init__(self, inner: Pipeline, every: int) -> None:
        self.inner = inner
        self.decision = getattr(inner, "decision", None)
        self.every = every
        self.k = 0

    def reset(self) -> None:
        self.inner.reset()

    def step(self, frame: Any, robot_state: Any = None) -> StepResult:
        res = self.inner.step(frame, robot_state)
        self.k += 1
        if self.k % self.every:
            return res
        probe = Action("alert", frame.timestamp_s, "probe", alert_id=f"probe-{self.k}")
        return StepResult(res.tracks, res.events, (*res.decisions, probe), res.timing_s)


def _config() -> EmfallConfig:
    data = config_to_dict(EmfallConfig())
    data["runtime"].update(sim_scene_s=120.0, sim_fall_probability=1.0)
    return load_config_dict(data)


def _in_order(seen: list[str], raised: list[str]) -> bool:
    """First receipts of each id in the order the alerts were raised."""
    first: list[str] = []
    known: set[str] = set()
    for a in seen:
        if a not in known:
            known.add(a)
            first.append(a)
    rank = {a: i for i, a in enumerate(raised)}
    ranks = [rank[a] for a in first if a in rank]
    return ranks == sorted(ranks)


def run(args: argparse.Namespace, tmp: Path) -> dict[str, Any]:
    config = _config()
    period = config.radar.frame_period_s
    broker = Broker(tmp)
    broker.start()
    sub = Subscriber(broker.port)
    hook = Webhook(hold_s=config.alerts.deliver_timeout_s + 1.0)
    total_wall = args.before_s + args.outage_s + args.after_s
    src = SimFrameSource(
        "S5",
        config,
        robot=False,
        seed=args.seed,
        speed=args.speed,
        duration_s=total_wall * args.speed,
    )
    box = AlertOutbox(tmp / "outbox.sqlite")
    mqtt_sink = MqttAlertSink(
        broker.url, site="bench", device="outage", timeout_s=config.alerts.deliver_timeout_s
    )
    mqtt_sink.wait_connected(10)
    hook_sink = WebhookAlertSink(hook.url, timeout_s=config.alerts.deliver_timeout_s)
    delivered: dict[str, dict[str, float]] = {"mqtt": {}, "webhook": {}}
    d = AlertDispatcher(
        box,
        [mqtt_sink, hook_sink],
        retry_initial_s=config.alerts.retry_initial_s,
        retry_max_s=config.alerts.retry_max_s,
    )
    state = RuntimeState(site="bench", device="outage")
    rt = Runtime(
        ProbePipeline(Pipeline.from_config(config), every=max(1, round(args.probe_s / period))),  # type: ignore[arg-type]
        src,
        d,
        state,
        session="O",
        paced=False,  # the source paces itself; a loaded machine slows it, nothing is dropped
        flush_timeout_s=args.flush_s,
    )
    orig_delivered = rt._delivered

    def on_delivered(sink: str, payload: dict[str, Any]) -> None:
        delivered[sink].setdefault(str(payload["alert_id"]), time.time())
        orig_delivered(sink, payload)

    marks: dict[str, float] = {}
    pending_trace: list[tuple[float, int, int]] = []
    stop = threading.Event()

    def schedule() -> None:
        t0 = time.time()
        marks["start"] = t0
        if stop.wait(args.before_s):
            return
        broker.stop()
        marks["broker_down"] = time.time()
        hook.mode = "500"
        marks["webhook_500"] = time.time()
        w5 = args.webhook_500_s
        wt = args.webhook_timeout_s
        events = sorted(
            [
                (args.outage_s, "broker_up"),
                (w5, "webhook_timeout"),
                (w5 + wt, "webhook_ok"),
            ]
        )
        t_down = time.monotonic()
        for at, what in events:
            if stop.wait(max(0.0, t_down + at - time.monotonic())):
                return
            if what == "broker_up":
                broker.start()
            elif what == "webhook_timeout":
                hook.mode = "timeout"
            else:
                hook.mode = "ok"
            marks[what] = time.time()

    def trace() -> None:
        while not stop.wait(0.5):
            with contextlib.suppress(Exception):  # the outbox closing at the end
                pending_trace.append(
                    (time.time(), box.count_pending("mqtt"), box.count_pending("webhook"))
                )

    threading.Thread(target=schedule, daemon=True).start()
    threading.Thread(target=trace, daemon=True).start()
    # A loaded machine slows the source: the run still ends on the wall-clock schedule.
    timer = threading.Timer(total_wall, rt.stop)
    timer.daemon = True
    timer.start()
    rusage0 = resource.getrusage(resource.RUSAGE_SELF)
    summary = rt.run()  # runs the source to its end, then flushes up to --flush-s
    d.on_delivered = on_delivered  # (replaced by run(); kept for the flush below)
    marks["source_end"] = time.time()
    stop.set()
    time.sleep(1.0)  # the subscriber's last messages
    cpu_s = resource.getrusage(resource.RUSAGE_SELF).ru_utime - rusage0.ru_utime
    # Deliveries as the outbox saw them (the on_delivered hook above is set late): use the
    # outbox's delivered_s, which is the wall time of the PUBACK / 2xx.
    rows = box._db.execute(
        "SELECT a.alert_id, a.created_s, d.sink, d.delivered_s, d.attempts FROM alerts a "
        "JOIN deliveries d ON d.seq = a.seq ORDER BY a.seq"
    ).fetchall()
    box.close()
    sub.close()
    hook.close()
    broker.stop()
    raised = [str(p["alert_id"]) for p in summary.alerts]
    created = {r[0]: r[1] for r in rows}
    at_broker = {r[0]: r[3] for r in rows if r[2] == "mqtt" and r[3] is not None}
    at_hook = {r[0]: r[3] for r in rows if r[2] == "webhook" and r[3] is not None}
    with sub.lock:
        got = list(sub.got)
    seen = [a for a, _ in got]
    first_seen: dict[str, float] = {}
    for a, t in got:
        first_seen.setdefault(a, t)
    down, up = marks.get("broker_down", 0.0), marks.get("broker_up", 0.0)

    def phase(t: float) -> str:
        if t < down:
            return "before"
        return "during" if t < up else "after"

    by_phase = {"before": 0, "during": 0, "after": 0}
    for a in raised:
        by_phase[phase(created[a])] += 1
    falls = [a for a in raised if ":probe-" not in a]
    during_ids = [a for a in raised if phase(created[a]) == "during"]
    last_puback = max((at_broker[a] for a in during_ids if a in at_broker), default=None)
    last_sub = max((first_seen[a] for a in during_ids if a in first_seen), default=None)
    hook_ok = marks.get("webhook_ok", 0.0)
    hook_failed_ids = [a for a in raised if created[a] < hook_ok]
    last_hook = max((at_hook[a] for a in hook_failed_ids if a in at_hook), default=None)
    # Backoff: gaps between attempts on the same (blocked, head-of-line) alert.
    per_alert: dict[str, list[float]] = {}
    for t, a, _mode in hook.attempts:
        per_alert.setdefault(a, []).append(t)
    head = max(per_alert.values(), key=len) if per_alert else []
    gaps = [round(b - a, 2) for a, b in itertools.pairwise(head)]
    attempts_by_mode: dict[str, int] = {}
    for _t, _a, mode in hook.attempts:
        attempts_by_mode[mode] = attempts_by_mode.get(mode, 0) + 1
    scripted = sum(
        1
        for _s, t0, meta in src.scenes
        for e in meta.get("person_events", [])
        if e.get("fall_phase") == "impact"
    )
    out: dict[str, Any] = {
        "speed": args.speed,
        "outage_s": round(up - down, 1) if up else None,
        "webhook_500_s": args.webhook_500_s,
        "webhook_timeout_s": args.webhook_timeout_s,
        "frames": summary.frames,
        "dropped_frames": summary.dropped,
        "source_s": round(summary.frames * period, 1),
        "scripted_falls": scripted,
        "alerts_raised": len(raised),
        "fall_alerts_raised": len(falls),
        "fall_alerts_raised_during_outage": len(
            [a for a in falls if phase(created[a]) == "during"]
        ),
        "alerts_raised_before_during_after": by_phase,
        "mqtt_delivered_puback": len(at_broker),
        "mqtt_missing_at_broker": len([a for a in raised if a not in at_broker]),
        "subscriber_messages": len(seen),
        "subscriber_unique": len(set(seen)),
        "subscriber_duplicates": len(seen) - len(set(seen)),
        "subscriber_missing": len([a for a in raised if a not in first_seen]),
        "subscriber_in_order_after_dedup": _in_order(seen, raised),
        "drain_broker_up_to_last_puback_s": (
            round(last_puback - up, 2) if last_puback and up else None
        ),
        "drain_broker_up_to_subscriber_has_all_s": (
            round(last_sub - up, 2) if last_sub and up else None
        ),
        "webhook_attempts_by_endpoint_mode": attempts_by_mode,
        "webhook_delivered": len(at_hook),
        "webhook_missing": len([a for a in raised if a not in at_hook]),
        "webhook_received_duplicates": len(hook.accepted) - len({a for a, _ in hook.accepted}),
        "webhook_in_order": _in_order([a for a, _ in hook.accepted], raised),
        "webhook_backoff_gaps_s": gaps,
        "drain_webhook_ok_to_last_delivery_s": (
            round(last_hook - hook_ok, 2) if last_hook and hook_ok else None
        ),
        "undelivered_at_end": summary.undelivered,
        "cpu_user_s": round(cpu_s, 1),
        "load_average_1min": round(os.getloadavg()[0], 2),
    }
    if args.plot:
        _plot(Path(args.plot), marks, created, at_broker, first_seen, at_hook, hook, pending_trace)
    return out


def _plot(
    path: Path,
    marks: dict[str, float],
    created: dict[str, float],
    at_broker: dict[str, float],
    first_seen: dict[str, float],
    at_hook: dict[str, float],
    hook: Webhook,
    pending: list[tuple[float, int, int]],
) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t0 = marks["start"]
    m = lambda t: (t - t0) / 60.0  # noqa: E731
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(8, 6.4), sharex=True)
    for ax in (ax1, ax2):
        if "broker_down" in marks and "broker_up" in marks:
            ax.axvspan(m(marks["broker_down"]), m(marks["broker_up"]), color="C0", alpha=0.12)
        if "webhook_500" in marks and "webhook_ok" in marks:
            ax.axvspan(m(marks["webhook_500"]), m(marks["webhook_ok"]), color="C3", alpha=0.10)
    ids = list(created)
    ax1.plot([m(created[a]) for a in ids], [m(created[a]) for a in ids], "k-", lw=0.6)
    for name, got, c in (
        ("MQTT subscriber", first_seen, "C0"),
        ("webhook", at_hook, "C3"),
        ("broker PUBACK", at_broker, "C2"),
    ):
        xs = [m(created[a]) for a in ids if a in got]
        ys = [m(got[a]) for a in ids if a in got]
        ax1.plot(xs, ys, ".", ms=3, color=c, label=name)
    falls = [a for a in ids if "probe" not in a]
    ax1.plot(
        [m(created[a]) for a in falls],
        [m(created[a]) for a in falls],
        "kx",
        ms=6,
        label="fall alert raised",
    )
    ax1.set_ylabel("delivered (min)")
    ax1.legend(loc="upper left", fontsize=8)
    ax1.set_title("Alerts through a broker outage (blue) and a failing webhook (red)", fontsize=10)
    if pending:
        ts = [m(t) for t, _, _ in pending]
        ax2.plot(ts, [p for _, p, _ in pending], color="C0", label="pending for MQTT")
        ax2.plot(ts, [p for _, _, p in pending], color="C3", label="pending for the webhook")
    tries = [m(t) for t, _, mode in hook.attempts if mode != "ok"]
    ax2.plot(tries, [0] * len(tries), "|", color="C3", ms=12, label="failed webhook attempt")
    ax2.set_xlabel("wall time since start (min); alerts raised (x) on both axes")
    ax2.set_ylabel("alerts pending")
    ax2.legend(loc="upper left", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--speed", type=float, default=3.0, help="source pace (x real time)")
    ap.add_argument("--before-s", type=float, default=60.0)
    ap.add_argument("--outage-s", type=float, default=600.0)
    ap.add_argument("--after-s", type=float, default=60.0)
    ap.add_argument("--webhook-500-s", type=float, default=150.0)
    ap.add_argument("--webhook-timeout-s", type=float, default=150.0)
    ap.add_argument("--probe-s", type=float, default=10.0, help="probe alert period (source s)")
    ap.add_argument("--flush-s", type=float, default=120.0)
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--plot", default="", help="write a PNG figure here")
    ap.add_argument("--quick", action="store_true", help="5 s outage (CI)")
    args = ap.parse_args()
    if args.quick:
        args.speed, args.before_s, args.outage_s, args.after_s = 8.0, 2.0, 5.0, 3.0
        args.webhook_500_s, args.webhook_timeout_s, args.probe_s = 2.0, 2.0, 3.0
        args.flush_s = 30.0
    logging.getLogger("emfall").setLevel(logging.ERROR)
    if not (shutil.which("mosquitto") or Path("/usr/sbin/mosquitto").exists()):
        json.dump({"skipped": "mosquitto not installed"}, sys.stdout)
        print()
        return 0
    with tempfile.TemporaryDirectory() as d:
        out = run(args, Path(d))
    json.dump(out, sys.stdout, indent=2)
    print()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
