"""The online loop of ``emfall run``: source → ``Pipeline.step`` → decisions → actions.

One process, two threads that matter: a reader thread pulls frames from the source into a
bounded queue, the loop thread runs the pipeline on them. When the pipeline falls behind a
paced source (a live radar, real-time replay) the queue keeps only the newest
``max_queue_frames`` and counts every frame it drops — the latency stays bounded and no drop
is silent. An unpaced source (``--speed 0``) is back-pressured instead: nothing is dropped.

Per frame, ``alert`` and ``escalate`` decisions become alert payloads committed to the
outbox (:class:`emfall.actions.AlertDispatcher`) before anything else happens; ``follow``
decisions drive the robot adapter; fall events go to the sinks' event topics. Observers (the
web page, Foxglove, DDS) see every step. If the pipeline has no decision stage (``[decision]
enabled = false``), every fall event is still alerted (the second path).

``stop()`` (from a signal handler) ends the loop after the current frame; ``run`` then
closes the source (``sensorStop`` on a radar), flushes the outbox for a few seconds and
closes the sinks. Alerts not delivered by then stay in the outbox for the next start.
"""

from __future__ import annotations

import logging
import math
import threading
import time
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol

from emfall.actions import ALERT_KINDS, AlertDispatcher, alert_payload
from emfall.pipeline import Pipeline
from emfall.runtime.sources import FrameSource, SourceItem
from emfall.runtime.state import RuntimeState
from emfall.types import Action, ActionKind, FallEvent, RobotState, StepResult

__all__ = ["RobotAdapter", "RunSummary", "Runtime", "RuntimeObserver", "events_as_actions"]

log = logging.getLogger(__name__)


class RuntimeObserver(Protocol):
    """Something that watches the loop (web page, Foxglove, DDS publisher)."""

    def on_step(self, item: SourceItem, result: StepResult) -> None: ...

    def on_alert(self, payload: dict[str, Any]) -> None: ...

    def close(self) -> None: ...


class RobotAdapter(Protocol):
    """The robot side: odometry in, velocity commands out (e.g. ROS 2 over DDS)."""

    def read_odometry(self) -> RobotState | None: ...

    def send_velocity(self, vx_mps: float, vy_mps: float, wz_rps: float) -> None: ...

    def stop(self) -> None: ...


def events_as_actions(events: Sequence[FallEvent]) -> list[Action]:
    """The second path: one alert per fall event (escalate for a long lie) with the event's
    stable id, for a pipeline without a decision stage."""
    out = []
    for e in events:
        t_ms = round(e.t_drop_s * 1000.0) if math.isfinite(e.t_drop_s) else -1
        kind: ActionKind = "escalate" if e.kind == "long_lie" else "alert"
        what = "still on the floor (long lie)" if e.kind == "long_lie" else "fall detected"
        out.append(
            Action(
                kind,
                timestamp_s=e.t_confirmed_s,
                message=f"{what}, track {e.track_id}",
                track_id=e.track_id,
                alert_id=f"{e.kind}-{e.track_id}-{t_ms}",
                position=e.position,
                evidence=dict(e.evidence),
                policy="rule",
            )
        )
    return out


@dataclass(slots=True)
class RunSummary:
    """What one ``Runtime.run`` did."""

    frames: int = 0
    dropped: int = 0
    #: The alerts raised, oldest first — the latest ``SUMMARY_ALERTS`` only, so a process
    #: that runs for weeks keeps flat memory (every alert is in the outbox).
    alerts: list[dict[str, Any]] = field(default_factory=list)
    undelivered: int = 0
    source_error: BaseException | None = None
    #: Frame into the process → alert delivered per sink (s), by alert id (the latest
    #: ``SUMMARY_ALERTS`` alerts).
    alert_latency_s: dict[str, dict[str, float]] = field(default_factory=dict)


#: How many alerts a :class:`RunSummary` keeps (the oldest are dropped beyond it).
SUMMARY_ALERTS = 10_000


class Runtime:
    """The loop (see the module docstring).

    Parameters
    ----------
    pipeline
        The composed stages.
    source
        Frames (and odometry for the simulated robot).
    dispatcher
        Outbox and sinks; started by ``run``.
    state
        Shared counters (status line, web page).
    session
        This run's id, part of every ``alert_id``.
    max_queue_frames
        Queue bound of a paced source.
    paced
        Whether the source runs on its own clock (drop when behind) or not (back-pressure).
    observers
        Web page, Foxglove, DDS.
    robot
        Where ``follow`` commands go and odometry comes from (``None``: none).
    on_status
        Called about every ``status_period_s`` with the state (status line, MQTT status).
    flush_timeout_s
        How long shutdown waits for undelivered alerts.
    """

    def __init__(
        self,
        pipeline: Pipeline,
        source: FrameSource,
        dispatcher: AlertDispatcher,
        state: RuntimeState,
        *,
        session: str,
        max_queue_frames: int = 36,
        paced: bool = True,
        observers: Sequence[RuntimeObserver] = (),
        robot: RobotAdapter | None = None,
        on_status: Callable[[RuntimeState], None] | None = None,
        status_period_s: float = 1.0,
        flush_timeout_s: float = 5.0,
        wall_clock: Callable[[], float] = time.time,
    ) -> None:
        self.pipeline = pipeline
        self.source = source
        self.dispatcher = dispatcher
        self.state = state
        self.session = session
        self.max_queue = max_queue_frames
        self.paced = paced
        self.observers = list(observers)
        self.robot = robot
        self.on_status = on_status
        self.status_period_s = status_period_s
        self.flush_timeout_s = flush_timeout_s
        self.wall_clock = wall_clock
        self._queue: deque[SourceItem] = deque()
        self._cv = threading.Condition()
        self._stop = threading.Event()
        self._eof = False
        self._summary = RunSummary()
        self._t_in_of: dict[str, float] = {}
        self._has_decision = getattr(pipeline, "decision", None) is not None

    # ------------------------------------------------------------------ control

    def stop(self) -> None:
        """End the loop soon (safe from a signal handler or another thread)."""
        self._stop.set()
        self.source.stop()
        with self._cv:
            self._cv.notify_all()

    @property
    def stopping(self) -> bool:
        return self._stop.is_set()

    def run(self) -> RunSummary:
        """Run until the source ends or ``stop()``; then shut down cleanly."""
        self.dispatcher.on_delivered = self._delivered  # latency of each delivery
        self.dispatcher.start()
        reader = threading.Thread(target=self._read, name="source", daemon=True)
        reader.start()
        next_status = time.monotonic() + self.status_period_s
        try:
            while True:
                item = self._next(timeout_s=min(0.2, self.status_period_s))
                if item is not None:
                    self._process(item)
                now = time.monotonic()
                if now >= next_status:
                    next_status = now + self.status_period_s
                    self._status()
                if item is None and (self._eof or self._stop.is_set()):
                    break
        finally:
            self._shutdown(reader)
        return self._summary

    # ------------------------------------------------------------------ threads

    def _read(self) -> None:
        try:
            for item in self.source:
                with self._cv:
                    if self.paced:
                        if len(self._queue) >= self.max_queue:
                            self._queue.popleft()
                            self.state.dropped += 1
                            self._summary.dropped += 1
                    else:
                        while len(self._queue) >= self.max_queue and not self._stop.is_set():
                            self._cv.wait(0.1)
                    self._queue.append(item)
                    self._cv.notify_all()
                if self._stop.is_set():
                    break
        except Exception as exc:  # reported by run(): the CLI turns EmfallErrors into a line
            self._summary.source_error = exc
            if not isinstance(exc, OSError | ValueError):
                log.exception("the frame source failed")
        finally:
            with self._cv:
                self._eof = True
                self._cv.notify_all()

    def _next(self, timeout_s: float) -> SourceItem | None:
        with self._cv:
            if not self._queue and not self._eof and not self._stop.is_set():
                self._cv.wait(timeout_s)
            if self._stop.is_set() or not self._queue:
                return None
            item = self._queue.popleft()
            self._cv.notify_all()
            return item

    # ------------------------------------------------------------------ per frame

    def _process(self, item: SourceItem) -> None:
        if item.new_scene and self.state.frames > 0:
            self.pipeline.reset()
        robot_state = item.robot_state
        if robot_state is None and self.robot is not None:
            robot_state = self.robot.read_odometry()
        result = self.pipeline.step(item.frame, robot_state)
        actions: Sequence[Action] = result.decisions
        if not self._has_decision and result.events:
            actions = events_as_actions(result.events)
        for action in actions:
            if action.kind in ALERT_KINDS:
                self._alert(action, item)
            elif action.kind == "follow" and action.cmd_vel is not None and self.robot:
                try:
                    self.robot.send_velocity(*action.cmd_vel)
                except Exception:  # a robot link failure must not stop the monitor
                    log.exception("sending the follow command failed")
        for event in result.events:
            self._event(event)
        humans = sum(1 for t in result.tracks if t.is_human)
        self.state.frame_done(
            time.perf_counter() - item.t_in, len(result.tracks), humans, item.frame.timestamp_s
        )
        self._summary.frames += 1
        for obs in self.observers:
            try:
                obs.on_step(item, result)
            except Exception:  # a viewer's failure never stops the monitor
                log.exception("observer %s failed", type(obs).__name__)

    def _alert(self, action: Action, item: SourceItem) -> None:
        payload = alert_payload(
            action,
            site=self.state.site,
            device=self.state.device,
            wall_time_s=self.wall_clock(),
            session=self.session,
        )
        self._t_in_of[payload["alert_id"]] = item.t_in
        if len(self._t_in_of) > 1000:  # only for latency figures: keep memory flat
            del self._t_in_of[next(iter(self._t_in_of))]
        new = self.dispatcher.submit(payload)  # committed to the outbox on return
        if not new:
            return
        self._summary.alerts.append(payload)
        if len(self._summary.alerts) > SUMMARY_ALERTS:
            del self._summary.alerts[0]
        if action.annotates is not None:
            # An LLM annotation of an alert already raised: delivered (durably) like an
            # alert, but it is not a new alert of the person's status.
            log.info(
                "alert annotated", extra={"event": "annotation", "alert_id": payload["alert_id"]}
            )
            return
        with self.state.lock:
            self.state.alerts_raised += 1
            self.state.open_alert = payload["alert_id"]
            self.state.last_event = f"{action.kind} t={action.timestamp_s:.1f} s"
        log.warning(
            "alert raised",
            extra={"event": "alert", "alert_id": payload["alert_id"], "kind": action.kind},
        )
        for obs in self.observers:
            try:
                obs.on_alert(payload)
            except Exception:
                log.exception("observer %s failed on an alert", type(obs).__name__)

    def _event(self, event: FallEvent) -> None:
        message = {
            "type": event.kind,
            "site": self.state.site,
            "device": self.state.device,
            "track_id": event.track_id,
            "t_drop_s": round(event.t_drop_s, 3) if math.isfinite(event.t_drop_s) else None,
            "t_confirmed_s": round(event.t_confirmed_s, 3),
            "score": round(float(event.score), 4) if math.isfinite(event.score) else None,
        }
        with self.state.lock:
            if not self.state.last_event.startswith(("alert", "escalate")):
                self.state.last_event = f"{event.kind} t={event.t_confirmed_s:.1f} s"
        log.info("fall event", extra={"event": event.kind, "track_id": event.track_id})
        for sink in self.dispatcher.sinks:
            sink.publish_event(message)

    def _delivered(self, sink: str, payload: dict[str, Any]) -> None:
        t_in = self._t_in_of.get(str(payload.get("alert_id")))
        if t_in is not None:
            latency = self._summary.alert_latency_s
            per = latency.setdefault(str(payload["alert_id"]), {})
            if len(latency) > SUMMARY_ALERTS:
                del latency[next(iter(latency))]
            per[sink] = time.perf_counter() - t_in
        log.info(
            "alert delivered",
            extra={"event": "delivered", "sink": sink, "alert_id": payload.get("alert_id")},
        )

    def _status(self) -> None:
        self.state.pending_deliveries = self.dispatcher.pending()
        self.state.outbox_error = self.dispatcher.outbox_error
        if self.on_status is not None:
            self.on_status(self.state)

    # ------------------------------------------------------------------ shutdown

    def _shutdown(self, reader: threading.Thread) -> None:
        self.source.stop()
        with self._cv:
            self._cv.notify_all()
        reader.join(timeout=5.0)
        try:
            self.source.close()
        except Exception:
            log.exception("closing the source failed")
        if self.robot is not None:
            try:
                self.robot.stop()
            except Exception:
                log.exception("stopping the robot failed")
        for obs in self.observers:
            try:
                obs.close()
            except Exception:
                log.exception("closing observer %s failed", type(obs).__name__)
        self._status()
        self._summary.undelivered = self.dispatcher.close(self.flush_timeout_s)
        if self._summary.undelivered:
            log.warning(
                "%d alert deliveries still pending; kept in the outbox for the next start",
                self._summary.undelivered,
            )
