"""A live TI radar on two USB-UARTs: configure it, stream its frames, survive unplugging.

The EVM shows up as two serial ports (radar-facts §1): the CLI port (115200 baud) takes the
``.cfg`` lines and answers each with ``Done`` (or ``Error ...``); the data port (921600 baud)
streams the UART frames that :class:`emfall.io.ti.FrameStream` decodes.

:class:`SerialRadar` opens nothing in ``__init__``. ``connect()`` opens both ports and, when
given a :class:`~emfall.io.ticfg.TiRadarConfig`, sends it line by line, waiting for each
answer. ``chunks()`` yields every read as a :class:`RawChunk` — the raw bytes (for
``/radar/raw``) together with the frames they completed — and ``frames()`` yields just the
frames. ``close()`` sends ``sensorStop`` and closes both ports. It is a context manager::

    with SerialRadar("/dev/ttyUSB0", "/dev/ttyUSB1", cfg=load_ti_cfg("isk_wall")) as radar:
        for chunk in radar.chunks():
            recorder.write_raw(chunk.timestamp_s, chunk.data)
            for frame in chunk.frames:
                recorder.write_frame(frame)

When the data port disappears (the USB cable is pulled: a read raises, or the device node
vanishes) the iterator does not end: it closes the port, retries opening it with exponential
backoff (``SerialConfig.reconnect_initial_s`` doubling up to ``reconnect_max_s``), resends the
configuration when it has one (an unplugged EVM loses power and its configuration), and
carries on. Each outage is logged, appended to ``gaps`` as a :class:`DataGap` and passed to
``on_gap``. ``stop()`` (thread-safe) ends the iteration within about one read timeout.

People-tracking frames come one frame late (``FrameStream`` holds each one until the next
frame's TLV 1011 labels its points). After ``stop()`` the iterator yields the held frame in a
last chunk before it ends, so keep iterating rather than ``break`` to get it.

This module is ``emfall.io.serial``; pyserial is imported inside functions as the absolute
``serial`` package, so the two never shadow each other.
"""

from __future__ import annotations

import errno
import logging
import os
import re
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from types import TracebackType
from typing import Protocol

from emfall.config import SerialConfig
from emfall.errors import DeviceNotConnectedError, RadarConfigError, RadarPortError
from emfall.io.ticfg import CfgLine, TiRadarConfig
from emfall.types import RadarFrame

__all__ = [
    "DataGap",
    "FrameSource",
    "PortOpener",
    "RawChunk",
    "SerialPort",
    "SerialRadar",
    "open_serial_port",
]

log = logging.getLogger(__name__)

_PROMPT_RE = re.compile(r"^\S*:/>\s*")
_NOT_RECOGNIZED_RE = re.compile(r"'([^']*)' is not recognized as a CLI command")
_BUSY_ERRNOS = frozenset({errno.EBUSY, errno.EAGAIN, errno.EWOULDBLOCK})
_READ_SIZE_MAX = 1 << 16


class SerialPort(Protocol):
    """The part of ``serial.Serial`` that :class:`SerialRadar` uses."""

    @property
    def in_waiting(self) -> int: ...

    def read(self, size: int = 1) -> bytes: ...

    def write(self, data: bytes, /) -> int | None: ...

    def reset_input_buffer(self) -> None: ...

    def close(self) -> None: ...


#: ``open_port(path, baudrate, timeout_s)`` → an open port; raises ``OSError`` (pyserial's
#: ``SerialException`` is one) on failure.
PortOpener = Callable[[str, int, float], SerialPort]


class FrameSource(Protocol):
    """What :class:`SerialRadar` needs from :class:`emfall.io.ti.FrameStream`."""

    bytes_dropped: int
    frames_bad: int

    def feed(self, chunk: bytes) -> list[RadarFrame]: ...

    def flush(self) -> list[RadarFrame]: ...


def open_serial_port(path: str, baudrate: int, timeout_s: float) -> SerialPort:
    """Open ``path`` with pyserial, exclusively (a second opener gets "busy").

    Raises
    ------
    OSError
        pyserial's ``SerialException`` (an ``OSError`` carrying the ``errno``).
    """
    import serial  # pyserial; absolute import, never this module

    port: SerialPort = serial.Serial(
        port=path, baudrate=baudrate, timeout=timeout_s, write_timeout=timeout_s, exclusive=True
    )
    return port


def _port_error(role: str, path: str, exc: BaseException) -> RadarPortError:
    """One clear line for a port that cannot be opened."""
    code = getattr(exc, "errno", None)
    if isinstance(exc, FileNotFoundError) or code == errno.ENOENT:
        return RadarPortError(f"{role} port {path} not found; is the radar plugged in?")
    if isinstance(exc, PermissionError) or code in (errno.EACCES, errno.EPERM):
        return RadarPortError(
            f"no permission to open {role} port {path}; add your user to the 'dialout' group "
            "(sudo usermod -aG dialout $USER) and log in again"
        )
    if code in _BUSY_ERRNOS or "exclusively lock" in str(exc):
        return RadarPortError(
            f"{role} port {path} is busy; another program (TI visualizer, minicom, screen) "
            "has it open"
        )
    return RadarPortError(f"cannot open {role} port {path}: {exc}")


@dataclass(frozen=True, slots=True, eq=False)
class RawChunk:
    """One read from the data port.

    Parameters
    ----------
    timestamp_s
        ``clock()`` right after the read returned (s).
    data
        The bytes exactly as read (may hold partial frames and garbage): what to record on
        ``/radar/raw`` so a replay through ``FrameStream`` gives the same frames. Empty for a
        chunk that only releases frames held back by ``FrameStream`` (at the end of the
        loop, or when the data port is lost).
    frames
        The frames these bytes completed, in stream order (people-tracking frames come one
        frame late, see ``FrameStream``).
    """

    timestamp_s: float
    data: bytes
    frames: tuple[RadarFrame, ...] = ()


@dataclass(frozen=True, slots=True)
class DataGap:
    """An outage of the data port, from the failed read to the successful reopen.

    Parameters
    ----------
    start_s, end_s
        ``clock()`` times (s) when the port was lost and when it was back.
    reason
        What failed, e.g. ``"read failed: [Errno 5] Input/output error"``.
    attempts
        Opening attempts until the port came back (the last one succeeded).
    """

    start_s: float
    end_s: float
    reason: str
    attempts: int

    @property
    def duration_s(self) -> float:
        """Length of the outage (s)."""
        return self.end_s - self.start_s


class SerialRadar:
    """A TI radar on its CLI and data serial ports.

    Parameters
    ----------
    cli_port
        CLI port path (e.g. ``/dev/ttyUSB0``); ``None`` or ``""`` = do not open it (the radar
        is configured already, e.g. by the TI visualizer). Defaults to
        ``serial_config.cli_port``.
    data_port
        Data port path (e.g. ``/dev/ttyUSB1``). Defaults to ``serial_config.data_port``.
    cfg
        Configuration to send on ``connect()`` (needs ``cli_port``), and again after the data
        port comes back from an outage.
    serial_config
        Baud rates, timeouts and reconnection backoff.
    clock
        Monotonic clock for chunk and frame timestamps and gap times (s).
    open_port
        Opens one port (tests pass pseudo-terminals or failing openers).
    on_gap
        Called with each :class:`DataGap` when the data port is back.
    frame_source
        Builds the byte-stream framer (default :class:`emfall.io.ti.FrameStream` with
        ``clock`` and the cfg's frame period); a new one per connection so TLV 1011 labels
        never cross an outage.
    sleep
        ``sleep(seconds) -> bool``: waits, returns ``True`` when a stop was requested. Default
        waits on the stop event, so ``stop()`` interrupts a backoff.
    """

    def __init__(
        self,
        cli_port: str | None = None,
        data_port: str | None = None,
        *,
        cfg: TiRadarConfig | None = None,
        serial_config: SerialConfig | None = None,
        clock: Callable[[], float] = time.monotonic,
        open_port: PortOpener = open_serial_port,
        on_gap: Callable[[DataGap], None] | None = None,
        frame_source: Callable[[], FrameSource] | None = None,
        sleep: Callable[[float], bool] | None = None,
    ) -> None:
        self.serial_config = serial_config if serial_config is not None else SerialConfig()
        self.cli_port = (cli_port if cli_port is not None else self.serial_config.cli_port) or None
        resolved_data = data_port if data_port is not None else self.serial_config.data_port
        if not resolved_data:
            raise RadarPortError("no data port given (e.g. --data-port /dev/ttyUSB1)")
        self.data_port: str = resolved_data
        if cfg is not None and self.cli_port is None:
            raise RadarPortError(f"a radar config ({cfg.source}) needs a CLI port to be sent on")
        self.cfg = cfg
        self.clock = clock
        self.on_gap = on_gap
        self.gaps: list[DataGap] = []
        self._open_port = open_port
        self._frame_source = frame_source
        self._stop = threading.Event()
        self._sleep = sleep if sleep is not None else self._stop.wait
        self._cli: SerialPort | None = None
        self._data: SerialPort | None = None
        self._cli_buffer = b""
        self._stream: FrameSource | None = None
        self._connected = False
        self._gap_start = 0.0
        self._released: tuple[RadarFrame, ...] = ()
        self._gap_reason = ""
        self._dropped_before = 0
        self._bad_before = 0
        self.bytes_read = 0

    # ------------------------------------------------------------------ lifecycle

    def __enter__(self) -> SerialRadar:
        self.connect()
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    @property
    def is_connected(self) -> bool:
        """``True`` between ``connect()`` and ``close()`` (also during an outage)."""
        return self._connected

    @property
    def data_port_open(self) -> bool:
        """``False`` while the data port is lost and being retried."""
        return self._data is not None

    def connect(self) -> None:
        """Open the CLI port (if any) and the data port; send ``cfg`` if given.

        Raises
        ------
        RadarPortError
            A port is missing, busy or not permitted, or the radar does not answer.
        RadarConfigError
            The radar answered a line with ``Error`` (the line is named; nothing after it
            is sent).
        """
        if self._connected:
            return
        self._stop.clear()
        sc = self.serial_config
        try:
            if self.cli_port is not None:
                self._cli = self._open("CLI", self.cli_port, sc.cli_baud, sc.read_timeout_s)
            self._data = self._open("data", self.data_port, sc.data_baud, sc.read_timeout_s)
            self._stream = self._new_stream()
            self._connected = True
            if self.cfg is not None:
                self.configure(self.cfg)
        except BaseException:
            self._close_ports()
            self._connected = False
            raise

    def close(self) -> None:
        """Send ``sensorStop`` (when the CLI port is open) and close both ports. Idempotent."""
        self._stop.set()
        if self._cli is not None:
            try:
                self.send_command("sensorStop")
            except (RadarConfigError, OSError) as exc:
                log.warning("sensorStop on close failed: %s", exc)
        self._close_ports()
        self._connected = False

    def stop(self) -> None:
        """Ask a running ``chunks()`` / ``frames()`` loop to end (safe from any thread)."""
        self._stop.set()

    # ------------------------------------------------------------------ CLI

    def configure(self, cfg: TiRadarConfig) -> None:
        """Send every line of ``cfg``, waiting for each answer.

        Raises
        ------
        RadarConfigError
            The radar answered ``Error ...`` (or did not recognise a command); nothing after
            that line is sent.
        RadarPortError
            No answer within ``serial_config.cli_timeout_s``.
        """
        if self._cli is not None:
            self._cli.reset_input_buffer()
        self._cli_buffer = b""
        for line in cfg.commands:
            self._send_cfg_line(cfg, line)
        log.info("sent %d lines of %s to %s", len(cfg.commands), cfg.source, self.cli_port)

    def _send_cfg_line(self, cfg: TiRadarConfig, line: CfgLine) -> None:
        where = f"line {line.line_number} of {cfg.source}"
        self.send_command(line.text, where=where)

    def send_command(self, text: str, *, where: str | None = None) -> list[str]:
        """Send one CLI line and wait for ``Done``; return the answer lines before it.

        Parameters
        ----------
        text
            The command, e.g. ``"sensorStop"`` (no newline).
        where
            How to name the line in errors (default: the command itself).

        Raises
        ------
        DeviceNotConnectedError
            The CLI port is not open.
        RadarConfigError
            The radar answered ``Error ...`` or did not recognise the command.
        RadarPortError
            No ``Done`` within ``serial_config.cli_timeout_s``, or the port failed.
        """
        port = self._cli
        if port is None:
            raise DeviceNotConnectedError(
                f"the CLI port is not open (connect() first, with a CLI port); cannot send {text!r}"
            )
        where = where or repr(text)
        command = text.split()[0] if text.split() else text
        try:
            port.write(text.encode("ascii", "replace") + b"\n")
        except OSError as exc:
            raise RadarPortError(
                f"writing {where} to CLI port {self.cli_port} failed: {exc}"
            ) from None
        timeout_s = self.serial_config.cli_timeout_s
        deadline = self.clock() + timeout_s
        answer: list[str] = []
        while True:
            while b"\n" in self._cli_buffer:
                raw, self._cli_buffer = self._cli_buffer.split(b"\n", 1)
                reply = _PROMPT_RE.sub("", raw.decode("ascii", "replace").strip()).strip()
                if not reply or reply == text.strip():
                    continue  # blank line, or the radar echoing the command
                if reply == "Done":
                    return answer
                not_recognized = _NOT_RECOGNIZED_RE.search(reply)
                if reply.lower().startswith("error") or (
                    not_recognized is not None
                    and not_recognized.group(1).strip() in (command, text.strip())
                ):
                    raise RadarConfigError(f"radar answered {reply!r} to {where}: {text}")
                answer.append(reply)
            if self.clock() > deadline:
                raise RadarPortError(
                    f"radar did not answer {where} ({text!r}) within {timeout_s} s on CLI port "
                    f"{self.cli_port}; is it the CLI port, and is the radar powered and flashed?"
                )
            try:
                self._cli_buffer += port.read(max(1, min(port.in_waiting, _READ_SIZE_MAX)))
            except OSError as exc:
                raise RadarPortError(
                    f"reading the answer to {where} from CLI port {self.cli_port} failed: {exc}"
                ) from None

    # ------------------------------------------------------------------ data

    @property
    def bytes_dropped(self) -> int:
        """Bytes on the data port that were not part of any frame (all connections)."""
        now = 0 if self._stream is None else self._stream.bytes_dropped
        return self._dropped_before + now

    @property
    def frames_bad(self) -> int:
        """Candidate frames that failed validation (all connections)."""
        now = 0 if self._stream is None else self._stream.frames_bad
        return self._bad_before + now

    def frames(self) -> Iterator[RadarFrame]:
        """Yield decoded frames until ``stop()``; survives data-port outages."""
        for chunk in self.chunks():
            yield from chunk.frames

    def __iter__(self) -> Iterator[RadarFrame]:
        return self.frames()

    def chunks(self) -> Iterator[RawChunk]:
        """Yield every non-empty data-port read until ``stop()``; survives outages.

        Raises
        ------
        DeviceNotConnectedError
            Called before ``connect()``.
        """
        if not self._connected:
            raise DeviceNotConnectedError("SerialRadar.chunks() before connect()")
        while not self._stop.is_set():
            if self._released:
                released, self._released = self._released, ()
                yield RawChunk(self.clock(), b"", released)
            if self._data is None:
                self._reconnect()
                continue
            chunk = self._read_chunk(self._data)
            if chunk is not None:
                yield chunk
        if self._released:
            released, self._released = self._released, ()
            yield RawChunk(self.clock(), b"", released)
        # Frames held back for TLV 1011 are released when the loop ends.
        if self._stream is not None:
            rest = tuple(self._stream.flush())
            if rest:
                yield RawChunk(self.clock(), b"", rest)

    def _read_chunk(self, port: SerialPort) -> RawChunk | None:
        try:
            # Block up to read_timeout_s for the first byte, then take whatever is waiting.
            data = port.read(1)
            if data:
                waiting = port.in_waiting
                if waiting:
                    data += port.read(min(waiting, _READ_SIZE_MAX))
            elif not os.path.exists(self.data_port):
                raise FileNotFoundError(errno.ENOENT, "device node vanished", self.data_port)
        except OSError as exc:  # pyserial's SerialException is an OSError
            self._lose_data_port(exc)
            return None
        if not data:
            return None
        t = self.clock()
        self.bytes_read += len(data)
        stream = self._stream
        frames = () if stream is None else tuple(stream.feed(data))
        return RawChunk(t, data, frames)

    def _lose_data_port(self, exc: BaseException) -> None:
        self._gap_start = self.clock()
        self._gap_reason = str(exc) or type(exc).__name__
        sc = self.serial_config
        log.warning(
            "data port %s lost (%s); retrying every %.2g..%.2g s",
            self.data_port,
            self._gap_reason,
            sc.reconnect_initial_s,
            sc.reconnect_max_s,
        )
        port, self._data = self._data, None
        _close_quietly(port)
        if self._stream is not None:
            # Bytes of a frame cut off by the outage are lost. A frame held back for the next
            # frame's TLV 1011 is released unlabelled (its labels would come after the gap).
            self._released += tuple(self._stream.flush())
            self._dropped_before += self._stream.bytes_dropped
            self._bad_before += self._stream.frames_bad
            self._stream = None

    def _reconnect(self) -> None:
        """Retry opening the data port with exponential backoff until it opens or stop()."""
        sc = self.serial_config
        delay = sc.reconnect_initial_s
        attempts = 0
        while True:
            if self._sleep(delay) or self._stop.is_set():
                return
            attempts += 1
            try:
                port = self._open("data", self.data_port, sc.data_baud, sc.read_timeout_s)
            except RadarPortError as exc:
                log.debug("data port %s still unavailable (%s)", self.data_port, exc)
                delay = min(2.0 * delay, sc.reconnect_max_s)
                continue
            if self.cfg is not None and not self._reconfigure():
                _close_quietly(port)
                delay = min(2.0 * delay, sc.reconnect_max_s)
                continue
            self._data = port
            self._stream = self._new_stream()
            gap = DataGap(self._gap_start, self.clock(), self._gap_reason, attempts)
            self.gaps.append(gap)
            log.warning(
                "data port %s back after %.1f s (%d attempts)",
                self.data_port,
                gap.duration_s,
                attempts,
            )
            if self.on_gap is not None:
                self.on_gap(gap)
            return

    def _reconfigure(self) -> bool:
        """Reopen the CLI port and resend the cfg after an outage; ``False`` to retry later."""
        if self.cfg is None or self.cli_port is None:
            return True
        sc = self.serial_config
        _close_quietly(self._cli)
        self._cli = None
        try:
            self._cli = self._open("CLI", self.cli_port, sc.cli_baud, sc.read_timeout_s)
            self.configure(self.cfg)
        except RadarPortError as exc:
            log.info("radar not ready for its configuration yet (%s)", exc)
            return False
        except RadarConfigError as exc:
            # It was accepted before the outage: keep streaming whatever the radar sends.
            log.error("resending the radar configuration failed: %s", exc)
        return True

    # ------------------------------------------------------------------ helpers

    def _open(self, role: str, path: str, baudrate: int, timeout_s: float) -> SerialPort:
        try:
            return self._open_port(path, baudrate, timeout_s)
        except OSError as exc:
            raise _port_error(role, path, exc) from None

    def _new_stream(self) -> FrameSource:
        if self._frame_source is not None:
            return self._frame_source()
        from emfall.io.ti import FrameStream

        period = None
        if self.cfg is not None and self.cfg.frame is not None:
            period = self.cfg.frame.frame_period_s
        stream: FrameSource = FrameStream(clock=self.clock, frame_period_s=period)
        return stream

    def _close_ports(self) -> None:
        cli, data = self._cli, self._data
        self._cli = self._data = None
        _close_quietly(cli)
        _close_quietly(data)


def _close_quietly(port: SerialPort | None) -> None:
    if port is None:
        return
    try:
        port.close()
    except OSError as exc:
        log.debug("closing a port failed: %s", exc)
