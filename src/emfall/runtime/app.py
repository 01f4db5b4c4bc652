"""Assemble and run ``emfall run`` from a config: source, pipeline, outbox, sinks, viewers.

``run_from_config(config)`` builds every part from ``[runtime]`` and ``[alerts]``, installs
SIGINT/SIGTERM handlers (first signal: clean stop; the outbox is flushed for a few seconds
and the radar gets ``sensorStop``), runs the loop and returns its :class:`RunSummary`.
Passwords and keys come from the environment variables the config names.
"""

from __future__ import annotations

import logging
import os
import secrets
import signal
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from types import FrameType
from typing import Any, TextIO

from emfall.actions import (
    AlertDispatcher,
    AlertOutbox,
    AlertSink,
    ConsoleAlertSink,
    WebhookAlertSink,
)
from emfall.actions.mqtt import MqttAlertSink
from emfall.config import EmfallConfig
from emfall.errors import ConfigError
from emfall.pipeline import Pipeline
from emfall.runtime.loop import RobotAdapter, RunSummary, Runtime, RuntimeObserver
from emfall.runtime.sources import open_source
from emfall.runtime.state import RuntimeState

__all__ = ["RuntimeApp", "build_app", "new_session_id", "run_from_config"]

log = logging.getLogger(__name__)


def new_session_id(clock: Callable[[], float] = time.time) -> str:
    """``YYYYMMDDTHHMMSSZ-xxxx``: the run's start (UTC) and 4 random hex digits."""
    return time.strftime("%Y%m%dT%H%M%SZ", time.gmtime(clock())) + "-" + secrets.token_hex(2)


@dataclass(slots=True)
class RuntimeApp:
    """Everything ``emfall run`` built, before it runs (tests and benchmarks poke at it)."""

    config: EmfallConfig
    runtime: Runtime
    outbox: AlertOutbox
    dispatcher: AlertDispatcher
    state: RuntimeState
    mqtt: MqttAlertSink | None = None
    web: Any = None
    extras: list[Any] = field(default_factory=list)

    def run(self) -> RunSummary:
        return self.runtime.run()


def _env(name: str) -> str:
    return os.environ.get(name, "") if name else ""


def build_sinks(
    config: EmfallConfig, outbox: AlertOutbox, *, console_stream: TextIO | None = None
) -> tuple[list[AlertSink], MqttAlertSink | None]:
    """The configured sinks (console, MQTT, webhook) in that order."""
    rt, al = config.runtime, config.alerts
    sinks: list[AlertSink] = []
    if al.console:
        sinks.append(ConsoleAlertSink(console_stream))
    mqtt: MqttAlertSink | None = None
    if rt.mqtt:
        mqtt = MqttAlertSink(
            rt.mqtt,
            site=rt.site,
            device=rt.device,
            username=al.mqtt_username,
            password=_env(al.mqtt_password_env),
            tls_ca=al.mqtt_tls_ca,
            qos=al.mqtt_qos,
            timeout_s=al.deliver_timeout_s,
            keepalive_s=al.mqtt_keepalive_s,
            on_ack=lambda alert_id, by: _remote_ack(outbox, alert_id, by),
        )
        sinks.append(mqtt)
    if rt.webhook:
        sinks.append(
            WebhookAlertSink(
                rt.webhook,
                secret=_env(al.webhook_secret_env).encode(),
                timeout_s=al.deliver_timeout_s,
            )
        )
    if not sinks:
        raise ConfigError(
            "no alert sink: set [alerts] console = true, [runtime] mqtt or [runtime] webhook"
        )
    return sinks, mqtt


def _remote_ack(outbox: AlertOutbox, alert_id: str, by: str) -> None:
    if outbox.record_ack(alert_id, by):
        log.info("alert acknowledged", extra={"event": "ack", "alert_id": alert_id, "by": by})


def build_app(
    config: EmfallConfig,
    *,
    ti_cfg: str | None = None,
    console_stream: TextIO | None = None,
    status_stream: TextIO | None = None,
    session: str | None = None,
    flush_timeout_s: float = 5.0,
) -> RuntimeApp:
    """Build (not run) the whole runtime from ``config`` (``[runtime]``, ``[alerts]``)."""
    rt = config.runtime
    outbox_path = Path(rt.outbox)
    if outbox_path.parent and not outbox_path.parent.is_dir():
        raise ConfigError(f"outbox {outbox_path}: folder {outbox_path.parent} does not exist")
    source = open_source(
        rt.source,
        config,
        robot=rt.robot,
        seed=rt.seed,
        speed=rt.speed,
        duration_s=rt.duration_s,
        ti_cfg=ti_cfg,
    )
    outbox = AlertOutbox(outbox_path)
    sinks, mqtt = build_sinks(config, outbox, console_stream=console_stream)
    for sink in sinks:
        if isinstance(sink, MqttAlertSink):
            sink.start()
    dispatcher = AlertDispatcher(
        outbox,
        sinks,
        retry_initial_s=config.alerts.retry_initial_s,
        retry_max_s=config.alerts.retry_max_s,
    )
    state = RuntimeState(site=rt.site, device=rt.device, source=rt.source)
    observers: list[RuntimeObserver] = []
    web = None
    if rt.web_port:
        from emfall.runtime.web import WebPage

        web = WebPage(
            state,
            outbox,
            host=rt.web_host,
            port=rt.web_port,
            token=_env(rt.web_token_env),
            on_ack=(lambda a, b: mqtt.publish_ack(a, b)) if mqtt is not None else None,
        )
        web.start()
        log.info("caregivers' page at %s", web.url, extra={"event": "web", "port": web.port})
        observers.append(web)
    robot: RobotAdapter | None = None
    extras: list[Any] = []
    if rt.robot == "dds":
        from emfall.control.ros2_dds import Ros2DdsRobot

        dds_robot = Ros2DdsRobot(domain_id=rt.dds_domain)
        dds_robot.open()
        robot = dds_robot
    if rt.dds:
        from emfall.runtime.dds import DdsPublisher

        observers.append(DdsPublisher(config, domain_id=rt.dds_domain))
    if rt.foxglove_port:
        from emfall.runtime.foxglove import FoxgloveView

        view = FoxgloveView(config, host=rt.foxglove_host, port=rt.foxglove_port)
        log.info("Foxglove live view at %s", view.url, extra={"event": "foxglove"})
        observers.append(view)
    status = StatusReporter(sinks, status_stream)
    runtime = Runtime(
        Pipeline.from_config(config),
        source,
        dispatcher,
        state,
        session=session or new_session_id(),
        max_queue_frames=rt.max_queue_frames,
        paced=source.kind == "serial" or rt.speed > 0,
        observers=observers,
        robot=robot,
        on_status=status,
        status_period_s=rt.status_period_s,
        flush_timeout_s=flush_timeout_s,
    )
    return RuntimeApp(config, runtime, outbox, dispatcher, state, mqtt, web, extras)


class StatusReporter:
    """The status line on a terminal (redrawn in place), a log line every 30 s otherwise, and
    the retained MQTT status every 5 s."""

    def __init__(self, sinks: list[AlertSink], stream: TextIO | None) -> None:
        self.sinks = sinks
        self.stream = stream
        self._last_publish = 0.0
        self._last_log = time.monotonic()

    def __call__(self, state: RuntimeState) -> None:
        stream = self.stream or sys.stderr
        now = time.monotonic()
        if stream.isatty():
            stream.write("\r\x1b[2K" + state.status_line())
            stream.flush()
        elif now - self._last_log >= 30.0:
            self._last_log = now
            log.info("status: %s", state.status_line(), extra={"event": "status"})
        if now - self._last_publish >= 5.0:
            self._last_publish = now
            snap = state.snapshot()
            for sink in self.sinks:
                sink.publish_status(snap)


def run_from_config(
    config: EmfallConfig,
    *,
    ti_cfg: str | None = None,
    install_signals: bool = True,
    on_ready: Callable[[RuntimeApp], None] | None = None,
) -> RunSummary:
    """Build, run until the source ends or SIGINT/SIGTERM, shut down; the run's summary."""
    app = build_app(config, ti_cfg=ti_cfg)
    previous: dict[signal.Signals, Any] = {}
    if install_signals and threading.current_thread() is threading.main_thread():

        def handle(signum: int, frame: FrameType | None) -> None:
            log.info("signal %d: stopping", signum, extra={"event": "stop"})
            app.runtime.stop()

        for sig in (signal.SIGINT, signal.SIGTERM):
            previous[sig] = signal.signal(sig, handle)
    try:
        if on_ready is not None:
            on_ready(app)
        summary = app.run()
    finally:
        for sig, old in previous.items():
            signal.signal(sig, old)
        app.outbox.close()
    return summary
