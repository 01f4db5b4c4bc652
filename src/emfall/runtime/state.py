"""What the runtime knows right now, for the status line, the web page and MQTT status.

:class:`RuntimeState` is updated by the loop thread and read by the web server's threads
(one lock). ``person_status`` is what a caregiver wants first: ``"fallen"`` while an alert is
unacknowledged, ``"acknowledged"`` after, ``"in view"`` / ``"no one in view"`` otherwise.
"""

from __future__ import annotations

import threading
import time
from collections import deque
from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = ["RuntimeState"]


@dataclass(slots=True)
class RuntimeState:
    """Counters and the latest view of the scene (see the module docstring)."""

    site: str = ""
    device: str = ""
    source: str = ""
    started_wall_s: float = field(default_factory=time.time)
    frames: int = 0
    dropped: int = 0
    tracks: int = 0
    humans: int = 0
    t_source_s: float = 0.0
    last_event: str = ""
    alerts_raised: int = 0
    open_alert: str | None = None
    pending_deliveries: int = 0
    #: The alert outbox's error while it cannot be written (disk full), else ``None``.
    outbox_error: str | None = None
    sinks: dict[str, str] = field(default_factory=dict)
    _latency_s: deque[float] = field(default_factory=lambda: deque(maxlen=2000))
    _frame_times: deque[float] = field(default_factory=lambda: deque(maxlen=200))
    lock: threading.Lock = field(default_factory=threading.Lock)

    def frame_done(self, latency_s: float, tracks: int, humans: int, t_source_s: float) -> None:
        with self.lock:
            self.frames += 1
            self.tracks = tracks
            self.humans = humans
            self.t_source_s = t_source_s
            self._latency_s.append(latency_s)
            self._frame_times.append(time.monotonic())

    def fps(self) -> float:
        with self.lock:
            times = list(self._frame_times)
        if len(times) < 2 or times[-1] - times[0] <= 0:
            return 0.0
        # Frames over the last few seconds only, so the figure follows a stall.
        recent = [t for t in times if t >= times[-1] - 3.0]
        if len(recent) < 2:
            return 0.0
        return (len(recent) - 1) / (recent[-1] - recent[0])

    def latency_ms(self) -> tuple[float, float]:
        """p50 and p99 of frame-in → decisions-out over the last 2000 frames (ms)."""
        with self.lock:
            lat = np.asarray(self._latency_s)
        if lat.size == 0:
            return (0.0, 0.0)
        return (float(np.percentile(lat, 50) * 1e3), float(np.percentile(lat, 99) * 1e3))

    def person_status(self, acked: bool) -> str:
        with self.lock:
            if self.open_alert is not None:
                return "acknowledged" if acked else "fallen"
            return "in view" if self.humans else "no one in view"

    def snapshot(self) -> dict[str, Any]:
        """A JSON-ready view (the MQTT status message, the web page's /api/state)."""
        p50, p99 = self.latency_ms()
        fps = self.fps()
        with self.lock:
            return {
                "state": "online",
                "site": self.site,
                "device": self.device,
                "source": self.source,
                "frames": self.frames,
                "dropped_frames": self.dropped,
                "fps": round(fps, 2),
                "tracks": self.tracks,
                "people_in_view": self.humans,
                "t_source_s": round(self.t_source_s, 2),
                "last_event": self.last_event,
                "alerts_raised": self.alerts_raised,
                "pending_deliveries": self.pending_deliveries,
                "outbox": "ok" if self.outbox_error is None else f"failing: {self.outbox_error}",
                "latency_ms_p50": round(p50, 2),
                "latency_ms_p99": round(p99, 2),
                "uptime_s": round(time.time() - self.started_wall_s, 1),
            }

    def status_line(self) -> str:
        s = self.snapshot()
        return (
            f"{s['fps']:5.1f} fps  t={s['t_source_s']:8.1f} s  tracks {s['tracks']} "
            f"(people {s['people_in_view']})  dropped {s['dropped_frames']}  "
            f"alerts {s['alerts_raised']} (pending {s['pending_deliveries']})  "
            f"p99 {s['latency_ms_p99']:.0f} ms  last: {s['last_event'] or '-'}"
            + ("  OUTBOX FAILING" if self.outbox_error is not None else "")
        )
