"""At-least-once delivery: the outbox first, then one worker thread per sink.

``submit`` commits the alert to the :class:`~emfall.actions.outbox.AlertOutbox` and wakes the
workers; it never waits for the network. Each sink's worker delivers that sink's pending
alerts strictly in the order they were stored: when one fails it is retried after a delay
that doubles per failure (``retry_initial_s`` → ``retry_max_s``) and the alerts behind it
wait, so a receiver sees them in order. Retry times are wall-clock times in the outbox: a
restarted process picks up where the last one stopped, including alerts that were being
delivered when it was killed (they are sent again; receivers de-duplicate on ``alert_id``).

A failing sink never stops the loop or the other sinks; its error is logged once per outage
and kept in the outbox row.

A failing outbox (disk full, file removed, I/O error) never stops delivery either: an alert
that cannot be stored is delivered at once through every sink (one critical log line) and
kept in memory; it is stored — with the sinks that already have it marked delivered — as
soon as the outbox can be written again, so a sink that failed then is retried from the
outbox. A delivery whose "delivered" mark cannot be written is remembered in memory (not
sent again every second) until the mark can be written. ``outbox_error`` says what is wrong
while it lasts (the status line and the MQTT status show it).
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable, Sequence
from typing import Any

from emfall.actions.outbox import AlertOutbox
from emfall.actions.sink import AlertSink
from emfall.errors import DeliveryError, OutboxError

__all__ = ["AlertDispatcher", "retry_delay_s"]

log = logging.getLogger(__name__)

#: Alerts kept in memory at most while the outbox cannot be written.
_MAX_UNSTORED = 10_000


def retry_delay_s(attempts: int, initial_s: float, max_s: float) -> float:
    """Delay before the next try after ``attempts`` failures (1, 2, 4 ... x initial, capped)."""
    return float(min(max_s, initial_s * 2.0 ** max(0, min(attempts - 1, 60))))


class AlertDispatcher:
    """Deliver the outbox's alerts through ``sinks``.

    Parameters
    ----------
    outbox
        Where alerts are stored first.
    sinks
        Destinations; names must be unique.
    retry_initial_s, retry_max_s
        Backoff bounds (s).
    clock
        Wall clock (the outbox's retry times are on it).
    on_delivered
        Called with ``(sink_name, payload)`` after each delivery (status line, benchmarks).
    """

    def __init__(
        self,
        outbox: AlertOutbox,
        sinks: Sequence[AlertSink],
        *,
        retry_initial_s: float = 1.0,
        retry_max_s: float = 60.0,
        clock: Callable[[], float] = time.time,
        on_delivered: Callable[[str, dict[str, Any]], None] | None = None,
    ) -> None:
        names = [s.name for s in sinks]
        if len(set(names)) != len(names):
            raise ValueError(f"alert sink names must be unique; got {names}")
        self.outbox = outbox
        self.sinks = tuple(sinks)
        self._initial = retry_initial_s
        self._max = retry_max_s
        self._clock = clock
        self.on_delivered = on_delivered
        self._wake = threading.Condition()
        self._stop = False
        self._threads: list[threading.Thread] = []
        self._kicked: set[str] = set()
        self._failing: dict[str, str] = {}
        self.delivered = dict.fromkeys(names, 0)
        self.failures = dict.fromkeys(names, 0)
        # Outbox faults: alerts not stored yet (payload, sinks that already have it), and
        # deliveries whose "delivered" mark is not written yet (per sink: seq numbers).
        self._outbox_lock = threading.Lock()
        self._unstored: list[tuple[dict[str, Any], tuple[str, ...]]] = []
        self._unmarked: dict[str, set[int]] = {n: set() for n in names}
        # Held while a worker writes a "delivered" mark and drops it from ``_unmarked``, and
        # while ``pending`` reads both: otherwise ``pending`` could see the mark written and
        # the seq still unmarked, subtract it twice and let ``flush`` return early.
        self._mark_lock = threading.Lock()
        self._last_restore = 0.0
        #: The outbox's current error (``None`` while it works).
        self.outbox_error: str | None = None
        #: Outbox operations that failed, and alerts delivered directly because of it.
        self.outbox_failures = 0
        self.direct_deliveries = 0

    def start(self) -> None:
        """Start one worker thread per sink (pending alerts of a previous run go first)."""
        if self._threads:
            return
        for sink in self.sinks:
            if hasattr(sink, "on_connected"):  # a connection-oriented sink (MQTT) came back
                sink.on_connected = self.kick
            t = threading.Thread(target=self._work, args=(sink,), name=f"sink-{sink.name}")
            t.daemon = True
            t.start()
            self._threads.append(t)

    def submit(self, payload: dict[str, Any]) -> bool:
        """Store ``payload`` (committed on return) and wake the sinks; False if already known.

        If the outbox cannot be written (disk full, file removed), the alert is not dropped:
        it is delivered at once, synchronously, through every sink, the failure is logged as
        critical, and the alert is stored later when the outbox works again (see the module
        docstring).
        """
        self._restore(force=True)
        try:
            new = self.outbox.put(payload, [s.name for s in self.sinks])
        except OutboxError as exc:
            self._outbox_failed(exc)
            log.critical(
                "alert outbox failed (%s): delivering %s directly", exc, payload.get("alert_id")
            )
            got = self._deliver_direct(payload)
            with self._outbox_lock:
                self._unstored.append((payload, got))
                if len(self._unstored) > _MAX_UNSTORED:
                    lost = self._unstored.pop(0)[0]
                    log.critical(
                        "alert %s dropped from memory: the outbox has been failing for %d alerts",
                        lost.get("alert_id"),
                        _MAX_UNSTORED,
                    )
            return True
        self._outbox_ok()
        with self._wake:
            self._wake.notify_all()
        return new

    def _deliver_direct(self, payload: dict[str, Any]) -> tuple[str, ...]:
        """Every sink once, now; the names of those that delivered."""
        got = []
        for sink in self.sinks:
            try:
                sink.deliver(payload)
            except Exception as exc:  # every sink gets its chance
                log.critical("direct delivery through %s failed: %s", sink.name, exc)
                continue
            got.append(sink.name)
            self.direct_deliveries += 1
            self.delivered[sink.name] += 1
            self._notify(sink.name, payload)
        return tuple(got)

    def _notify(self, sink: str, payload: dict[str, Any]) -> None:
        if self.on_delivered is None:
            return
        try:
            self.on_delivered(sink, payload)
        except Exception:  # a status/latency hook's bug must not stop a delivery worker
            log.exception("on_delivered hook failed for %s", payload.get("alert_id"))

    def _restore(self, *, force: bool = False) -> None:
        """Store alerts kept in memory while the outbox failed (at most once a second)."""
        now = time.monotonic()
        if not self._unstored or (not force and now - self._last_restore < 1.0):
            return
        if not self._outbox_lock.acquire(blocking=False):
            return
        try:
            self._last_restore = now
            names = [s.name for s in self.sinks]
            while self._unstored:
                payload, got = self._unstored[0]
                try:
                    self.outbox.put(payload, names, delivered=got)
                except OutboxError as exc:
                    self._outbox_failed(exc)
                    return
                self._unstored.pop(0)
            self._outbox_ok()
            log.warning("alert outbox writable again: alerts kept in memory are stored")
        finally:
            self._outbox_lock.release()
        with self._wake:
            self._wake.notify_all()

    def _outbox_failed(self, exc: OutboxError) -> None:
        self.outbox_failures += 1
        if self.outbox_error is None:
            log.critical("alert outbox failing: %s", exc)
        self.outbox_error = str(exc)

    def _outbox_ok(self) -> None:
        if self.outbox_error is not None and not self._unstored:
            log.warning("alert outbox working again")
            self.outbox_error = None

    def kick(self) -> None:
        """Retry each sink's oldest pending alert now (e.g. the broker just came back)."""
        with self._wake:
            self._kicked = {s.name for s in self.sinks}
            self._wake.notify_all()

    def pending(self) -> int:
        """Undelivered (alert, sink) pairs (in the outbox, or in memory while it fails)."""
        with self._outbox_lock:
            waiting = sum(len(self.sinks) - len(got) for _, got in self._unstored)
        with self._mark_lock:
            unmarked = sum(len(v) for v in self._unmarked.values())
            try:
                stored = sum(self.outbox.count_pending(s.name) for s in self.sinks)
            except OutboxError as exc:
                self._outbox_failed(exc)
                return waiting
        return stored + waiting - unmarked

    def flush(self, timeout_s: float) -> bool:
        """Wait until every alert is delivered (True) or ``timeout_s`` passed (False)."""
        deadline = time.monotonic() + timeout_s
        self.kick()
        while self.pending():
            if time.monotonic() >= deadline:
                return False
            time.sleep(0.05)
        return True

    def close(self, flush_timeout_s: float = 0.0) -> int:
        """Flush for up to ``flush_timeout_s``, stop the workers, close the sinks.

        Returns the number of (alert, sink) pairs still undelivered (kept in the outbox for
        the next run).
        """
        if flush_timeout_s > 0:
            self.flush(flush_timeout_s)
        with self._wake:
            self._stop = True
            self._wake.notify_all()
        for t in self._threads:
            t.join(timeout=10.0)
        left = self.pending()
        for sink in self.sinks:
            try:
                sink.close()
            except Exception:  # a sink's bug must not lose the others' shutdown
                log.exception("closing alert sink %s failed", sink.name)
        return left

    # ------------------------------------------------------------------ worker

    def _work(self, sink: AlertSink) -> None:
        while True:
            with self._wake:
                if self._stop:
                    return
            wait_s = self._drain(sink)
            with self._wake:
                if self._stop:
                    return
                if sink.name not in self._kicked:
                    self._wake.wait(timeout=wait_s)

    def _drain(self, sink: AlertSink) -> float:
        """Deliver what is due, in order; return how long to sleep."""
        try:
            return self._drain_outbox(sink)
        except OutboxError as exc:  # disk full, file gone: retried, never fatal
            self._outbox_failed(exc)
            return 1.0

    def _drain_outbox(self, sink: AlertSink) -> float:
        self._restore()
        unmarked = self._unmarked[sink.name]
        for seq in sorted(unmarked):  # deliveries whose mark could not be written
            self._mark(seq, sink.name)
            self._outbox_ok()
        while True:
            with self._wake:
                if self._stop:
                    return 0.0
            batch = self.outbox.pending(sink.name, limit=20)
            if not batch:
                with self._wake:
                    self._kicked.discard(sink.name)
                return 1.0
            for item in batch:
                now = self._clock()
                if item.next_try_s > now + 1e-3 and not self._take_kick(sink.name):
                    return min(1.0, item.next_try_s - now)
                try:
                    sink.deliver(item.payload)
                except DeliveryError as exc:
                    self._failed(sink, item.seq, item.attempts, str(exc))
                    return min(1.0, retry_delay_s(item.attempts + 1, self._initial, self._max))
                except Exception as exc:  # a sink bug: logged with its traceback, retried
                    log.exception("alert sink %s raised", sink.name)
                    self._failed(sink, item.seq, item.attempts, f"{type(exc).__name__}: {exc}")
                    return min(1.0, retry_delay_s(item.attempts + 1, self._initial, self._max))
                unmarked.add(item.seq)  # delivered: not sent again even if the mark fails
                self.delivered[sink.name] += 1
                self._mark(item.seq, sink.name)
                self._outbox_ok()
                if sink.name in self._failing:
                    log.info("alert sink %s delivering again", sink.name)
                    del self._failing[sink.name]
                self._notify(sink.name, item.payload)

    def _mark(self, seq: int, sink: str) -> None:
        """Write the "delivered" mark, then forget the seq as unmarked (atomic for ``pending``)."""
        with self._mark_lock:
            self.outbox.mark_delivered(seq, sink)
            self._unmarked[sink].discard(seq)

    def _take_kick(self, name: str) -> bool:
        with self._wake:
            if name in self._kicked:
                self._kicked.discard(name)
                return True
        return False

    def _failed(self, sink: AlertSink, seq: int, attempts: int, error: str) -> None:
        delay = retry_delay_s(attempts + 1, self._initial, self._max)
        self.outbox.mark_failed(seq, sink.name, error, delay)
        self.failures[sink.name] += 1
        if sink.name not in self._failing:
            log.warning("alert sink %s failing (%s); alerts queued in the outbox", sink.name, error)
        self._failing[sink.name] = error
