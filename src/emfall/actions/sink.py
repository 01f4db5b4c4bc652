"""The alert sink interface and the console sink.

A sink delivers one alert payload (``deliver``) or raises
:class:`~emfall.errors.DeliveryError`; the dispatcher records the outcome in the outbox and
retries with backoff. ``publish_event`` and ``publish_status`` carry best-effort traffic
(events, the device's status) and never raise. A sink never stops the loop.
"""

from __future__ import annotations

import sys
import threading
from typing import Any, Protocol, TextIO, runtime_checkable

__all__ = ["AlertSink", "ConsoleAlertSink"]


@runtime_checkable
class AlertSink(Protocol):
    """What the dispatcher needs from a destination of alerts."""

    #: Unique per configured sink (the outbox's delivery rows are keyed on it).
    name: str

    def deliver(self, payload: dict[str, Any]) -> None:
        """Deliver one alert or raise ``DeliveryError`` (it will be retried)."""
        ...

    def publish_event(self, event: dict[str, Any]) -> None:
        """Best effort: a non-alert event (fall confirmed, person up again, ack)."""
        ...

    def publish_status(self, status: dict[str, Any]) -> None:
        """Best effort: the device's current status."""
        ...

    def close(self) -> None:
        """Release connections."""
        ...


class ConsoleAlertSink:
    """Prints each alert as one line (the local path that needs no network)."""

    name = "console"

    def __init__(self, stream: TextIO | None = None) -> None:
        self._stream = stream
        self._lock = threading.Lock()

    def deliver(self, payload: dict[str, Any]) -> None:
        stream = self._stream or sys.stdout
        line = (
            f"ALERT {payload.get('kind', 'alert').upper()} [{payload.get('site')}/"
            f"{payload.get('device')}] {payload.get('time')} {payload.get('message', '')} "
            f"(track {payload.get('track_id')}, id {payload.get('alert_id')})"
        )
        with self._lock:
            print(line, file=stream, flush=True)

    def publish_event(self, event: dict[str, Any]) -> None:
        return None

    def publish_status(self, status: dict[str, Any]) -> None:
        return None

    def close(self) -> None:
        return None
