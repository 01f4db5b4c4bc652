"""The radar's data port: read loop, framing, outages and reconnection.

:class:`DataPortReader` owns the data port of a :class:`emfall.io.serial.SerialRadar`: it
opens it, reads it, frames the bytes (a new :class:`~emfall.io.serial_ports.ByteFramer` per
connection), loses it when a read fails or the device node vanishes, and reopens it with
exponential backoff, asking its owner to reconfigure the radar (``reconfigure``) before it
streams again. The behaviour is described in :mod:`emfall.io.serial`.
"""

from __future__ import annotations

import errno
import logging
import os
import threading
from collections.abc import Callable, Iterator

from emfall.config import SerialConfig
from emfall.errors import RadarPortError
from emfall.io.serial_ports import (
    READ_SIZE_MAX,
    ByteFramer,
    DataGap,
    PortOpener,
    RawChunk,
    SerialPort,
    close_quietly,
    port_error,
)
from emfall.types import RadarFrame

__all__ = ["DataPortReader", "open_port_or_raise"]

# The logger of emfall.io.serial: one logger for the whole radar link.
log = logging.getLogger("emfall.io.serial")


def open_port_or_raise(
    opener: PortOpener, role: str, path: str, baudrate: int, timeout_s: float
) -> SerialPort:
    """``opener(path, baudrate, timeout_s)``, its ``OSError`` as one ``RadarPortError`` line."""
    try:
        return opener(path, baudrate, timeout_s)
    except OSError as exc:
        raise port_error(role, path, exc) from None


class DataPortReader:
    """The data port of one radar, read until ``stop`` is set; survives outages.

    Parameters
    ----------
    path
        Data port path.
    serial_config
        Baud rate, read timeout and reconnection backoff.
    clock
        Monotonic clock for chunk timestamps and gap times (s).
    open_port
        Opens the port.
    new_framer
        Builds the byte-stream framer for one connection.
    stop
        Ends ``chunks()`` (within about one read timeout) and interrupts a backoff.
    sleep
        ``sleep(seconds) -> bool``: waits, ``True`` when a stop was requested.
    reconfigure
        Called after the port reopened, before streaming: ``False`` means "not yet" (the
        port is closed again and retried with backoff).
    on_gap
        Called with each :class:`DataGap` once the port is back.
    """

    def __init__(
        self,
        path: str,
        *,
        serial_config: SerialConfig,
        clock: Callable[[], float],
        open_port: PortOpener,
        new_framer: Callable[[], ByteFramer],
        stop: threading.Event,
        sleep: Callable[[float], bool],
        reconfigure: Callable[[], bool],
        on_gap: Callable[[DataGap], None] | None = None,
    ) -> None:
        self.path = path
        self.serial_config = serial_config
        self.clock = clock
        self.on_gap = on_gap
        self.gaps: list[DataGap] = []
        self.bytes_read = 0
        self._open_port = open_port
        self._new_framer = new_framer
        self._stop = stop
        self._sleep = sleep
        self._reconfigure = reconfigure
        self._port: SerialPort | None = None
        self._framer: ByteFramer | None = None
        self._released: tuple[RadarFrame, ...] = ()
        self._gap_start = 0.0
        self._gap_reason = ""
        self._dropped_before = 0
        self._bad_before = 0
        #: When the port last gave bytes (or opened): for ``silence_timeout_s``.
        self._last_data_t = 0.0

    # -- state ---------------------------------------------------------------------------

    @property
    def is_open(self) -> bool:
        """``False`` before ``open()``, after ``close()`` and while the port is lost."""
        return self._port is not None

    @property
    def bytes_dropped(self) -> int:
        """Bytes on the data port that were not part of any frame (all connections)."""
        now = 0 if self._framer is None else self._framer.bytes_dropped
        return self._dropped_before + now

    @property
    def frames_bad(self) -> int:
        """Candidate frames that failed validation (all connections)."""
        now = 0 if self._framer is None else self._framer.frames_bad
        return self._bad_before + now

    def open(self) -> None:
        """Open the port and start a new framer; raises ``RadarPortError``."""
        sc = self.serial_config
        self._port = self._open(sc)
        self._framer = self._new_framer()
        self._last_data_t = self.clock()

    def close(self) -> None:
        """Close the port (idempotent); counters are kept."""
        port, self._port = self._port, None
        close_quietly(port)

    # -- reading -------------------------------------------------------------------------

    def chunks(self) -> Iterator[RawChunk]:
        """Yield every non-empty read until ``stop`` is set; survives outages."""
        while not self._stop.is_set():
            if self._released:
                released, self._released = self._released, ()
                yield RawChunk(self.clock(), b"", released)
            if self._port is None:
                self._reconnect()
                continue
            chunk = self._read_chunk(self._port)
            if chunk is not None:
                yield chunk
        if self._released:
            released, self._released = self._released, ()
            yield RawChunk(self.clock(), b"", released)
        # Frames held back for TLV 1011 are released when the loop ends; the bytes of a
        # frame still incomplete then are dropped (as a replay of the same bytes counts them).
        framer = self._framer
        if framer is not None:
            rest = tuple(framer.flush())
            self._retire(framer)
            self._framer = self._new_framer()
            if rest:
                yield RawChunk(self.clock(), b"", rest)

    def _read_chunk(self, port: SerialPort) -> RawChunk | None:
        try:
            # Block up to read_timeout_s for the first byte, then take whatever is waiting.
            data = port.read(1)
            if data:
                waiting = port.in_waiting
                if waiting:
                    data += port.read(min(waiting, READ_SIZE_MAX))
            elif not os.path.exists(self.path):
                raise FileNotFoundError(errno.ENOENT, "device node vanished", self.path)
        except OSError as exc:  # pyserial's SerialException is an OSError
            self._lose(exc)
            return None
        if not data:
            silence = self.serial_config.silence_timeout_s
            if silence and self.clock() - self._last_data_t > silence:
                # The port is there but the radar stopped streaming (a firmware stall, a
                # sensorStop from elsewhere): an outage like a pulled cable, so the port is
                # reopened and the cfg resent, which restarts the radar.
                self._lose(TimeoutError(f"no data for {silence:g} s"))
            return None
        t = self.clock()
        self._last_data_t = t
        self.bytes_read += len(data)
        framer = self._framer
        frames = () if framer is None else tuple(framer.feed(data))
        return RawChunk(t, data, frames)

    # -- outages -------------------------------------------------------------------------

    def _lose(self, exc: BaseException) -> None:
        self._gap_start = self.clock()
        self._gap_reason = str(exc) or type(exc).__name__
        sc = self.serial_config
        log.warning(
            "data port %s lost (%s); retrying every %.2g..%.2g s",
            self.path,
            self._gap_reason,
            sc.reconnect_initial_s,
            sc.reconnect_max_s,
        )
        self.close()
        if self._framer is not None:
            # Bytes of a frame cut off by the outage are lost. A frame held back for the next
            # frame's TLV 1011 is released unlabelled (its labels would come after the gap).
            self._released += tuple(self._framer.flush())
            self._retire(self._framer)
            self._framer = None

    def _retire(self, framer: ByteFramer) -> None:
        """Add a framer's counters, and its incomplete frame's bytes, to the totals."""
        self._dropped_before += framer.bytes_dropped + framer.buffered_bytes
        self._bad_before += framer.frames_bad

    def _reconnect(self) -> None:
        """Retry opening the port with exponential backoff until it opens or stop."""
        sc = self.serial_config
        delay = sc.reconnect_initial_s
        attempts = 0
        while True:
            if self._sleep(delay) or self._stop.is_set():
                return
            attempts += 1
            try:
                port = self._open(sc)
            except RadarPortError as exc:
                log.debug("data port %s still unavailable (%s)", self.path, exc)
                delay = min(2.0 * delay, sc.reconnect_max_s)
                continue
            if not self._reconfigure():
                close_quietly(port)
                delay = min(2.0 * delay, sc.reconnect_max_s)
                continue
            self._port = port
            self._framer = self._new_framer()
            self._last_data_t = self.clock()
            gap = DataGap(self._gap_start, self.clock(), self._gap_reason, attempts)
            self.gaps.append(gap)
            log.warning(
                "data port %s back after %.1f s (%d attempts)",
                self.path,
                gap.duration_s,
                attempts,
            )
            if self.on_gap is not None:
                self.on_gap(gap)
            return

    def _open(self, sc: SerialConfig) -> SerialPort:
        return open_port_or_raise(
            self._open_port, "data", self.path, sc.data_baud, sc.read_timeout_s
        )
