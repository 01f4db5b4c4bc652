"""Replay recorded radar data as ``RadarFrame`` values: MCAP, raw TI captures, gtrack vectors.

``open_source(path)`` detects the format from the file's first bytes (the extension is only
used in messages):

- **MCAP** (magic ``\\x89MCAP0\\r\\n``): frames from ``/radar/raw`` through
  ``emfall.io.ti.FrameStream`` when that topic exists (the exact TI bytes), otherwise from
  ``/radar/points`` (``sensor_msgs/msg/PointCloud2``) joined with ``/radar/tracks``
  (``emfall_msgs/msg/RadarTracks``, see ``emfall.io.recording``). Timestamps are the
  recorded log times minus the recording's clock offset; frame numbers the recorded ones.
- **Raw TI UART capture** (TI's visualizer ``.dat`` / ``.bin`` dumps; a magic word
  ``02 01 04 03 06 05 08 07`` within the first 64 KiB): the bytes go through ``FrameStream``
  in 64 KiB chunks, so corrupt stretches are skipped and counted
  (``bytes_dropped``, ``frames_bad``).
- **TI gtrack regression vectors** (e.g. ``fHistScene4_3d_0001.bin`` from TI's gtrack unit
  test; no magic word): frames of ``uint32 frameNum, uint32 numTLVs`` and TLVs
  ``uint32 type, uint32 length`` + payload; TLV 6 points ``{float32 range m, azimuth rad,
  elevation rad, doppler m/s, snr linear}`` (20 B; 16 B without elevation in the 2-D build)
  and TLV 7 expected targets ``{uint32 tid, float32 posX, posY, posZ, velX, velY, velZ, accX,
  accY, accZ}`` (40 B; 28 B without the z terms in the 2-D build). Points are converted to
  the sensor frame (``x = r cos(el) sin(az)``, ``y = r cos(el) cos(az)``, ``z = r sin(el)``),
  SNR to dB (``10 log10``), noise is NaN and ``track_id`` -1. The expected targets become
  ``frame.tracks`` (``confidence`` NaN: the vectors carry none). The harness runs at 20 fps,
  so ``timestamp_s = (frameNum - 1) * 0.05`` and ``frame_period_s = 0.05``.

Anything else, or a file that breaks its format's structure, raises one
``FileFormatError`` line naming the file, the byte offset and what was expected.

``paced(frames, speed)`` sleeps between frames to replay at recorded speed (``speed`` 1.0),
faster or slower; ``speed=None`` replays as fast as possible.

Format detection and the raw TI and gtrack readers live in :mod:`emfall.io.replay_formats`
(``detect_format``, the format constants), the MCAP message helpers in
:mod:`emfall.io.replay_mcap` (``read_messages``, ``read_truth``, ``read_odometry``,
``mcap_topic_counts``); import each name from its module.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterable, Iterator, Sequence
from pathlib import Path

from emfall.errors import FileFormatError
from emfall.io.recording_schema import TOPIC_POINTS, TOPIC_RAW, TOPIC_TRACKS
from emfall.io.replay_formats import (
    CaptureClock,
    SourceFormat,
    detect_format,
    gtrack_frames,
    open_recording,
    read_all,
    zero_clock,
)
from emfall.io.replay_mcap import RecordedMessage, frame_from_messages, iter_messages, mcap_topics
from emfall.io.ti import FrameStream
from emfall.types import RadarFrame

__all__ = ["ReplaySource", "open_source", "paced"]

_CHUNK_BYTES = 64 * 1024


# ---------------------------------------------------------------------------------------
# the frame source


class ReplaySource(Iterator[RadarFrame]):
    """An iterator over the frames of a recording, with the stream counters.

    Parameters
    ----------
    path
        The recording.
    frame_period_s
        Raw TI captures only: the radar's frame period, for timestamps (see
        ``TI_CPU_CLOCK_HZ``). Other formats carry their own times.
    default_period_s
        Raw TI captures without ``frame_period_s``: the period of frames that carry no
        CPU-cycle time (3D People Tracking), e.g. the config's ``radar.frame_period_s``;
        ``None``: ``DEFAULT_TI_FRAME_PERIOD_S`` (55 ms).

    Attributes
    ----------
    path, format
        The file and its detected format.
    bytes_total
        Bytes read so far.
    bytes_dropped, frames_bad
        ``FrameStream`` counters (raw TI bytes only; 0 for the other formats).
    truncated
        True when an MCAP file ended in the middle of a record (e.g. a killed recorder):
        every complete message before that point was replayed.
    missing_frames
        Frame numbers skipped between consecutive frames (steps of 2 to ``MAX_FRAME_STEP``):
        frames the radar or the transport lost.
    frame_number_jumps
        Steps that no frame loss explains: backwards, zero, or more than ``MAX_FRAME_STEP``
        (a radar restart, or damaged data).
    """

    #: The largest frame-number step still counted as lost frames (100,000 frames: 1.5 h
    #: at 18 fps); bigger steps are jumps.
    MAX_FRAME_STEP = 100_000

    def __init__(
        self,
        path: str | Path,
        *,
        frame_period_s: float | None = None,
        default_period_s: float | None = None,
    ) -> None:
        for name, value in (
            ("frame_period_s", frame_period_s),
            ("default_period_s", default_period_s),
        ):
            if value is not None and not value > 0:
                raise ValueError(f"{name} must be > 0; got {value}")
        self.path = Path(path)
        self.frame_period_s = frame_period_s
        self.default_period_s = default_period_s
        self.format: SourceFormat = detect_format(self.path)
        self.bytes_total = 0
        self.bytes_dropped = 0
        self.frames_bad = 0
        self.truncated = False
        self.missing_frames = 0
        self.frame_number_jumps = 0
        self._last_frame_number: int | None = None
        self._iterator: Iterator[RadarFrame] | None = None

    def __iter__(self) -> ReplaySource:
        return self

    def __next__(self) -> RadarFrame:
        if self._iterator is None:
            readers: dict[SourceFormat, Callable[[], Iterator[RadarFrame]]] = {
                "mcap": self._iter_mcap,
                "ti_uart": self._iter_ti_uart,
                "gtrack_vectors": self._iter_gtrack,
            }
            self._iterator = readers[self.format]()
        frame = next(self._iterator)
        last, self._last_frame_number = self._last_frame_number, frame.frame_number
        if last is not None:
            step = (frame.frame_number - last) & 0xFFFFFFFF
            if 1 <= step <= self.MAX_FRAME_STEP:
                self.missing_frames += step - 1
            else:
                self.frame_number_jumps += 1
        return frame

    # -- raw TI UART bytes -------------------------------------------------------------

    def _iter_ti_uart(self) -> Iterator[RadarFrame]:
        stream = FrameStream(clock=zero_clock)
        timing = CaptureClock(self.frame_period_s, self.default_period_s)
        with open_recording(self.path) as f:
            while chunk := f.read(_CHUNK_BYTES):
                self.bytes_total += len(chunk)
                frames = stream.feed(chunk)
                self._count(stream)
                for frame in frames:
                    yield timing.stamp(frame)
            frames = stream.flush()
            self._count(stream)
            for frame in frames:
                yield timing.stamp(frame)
        self.bytes_dropped += stream.buffered_bytes  # an incomplete last frame

    def _count(self, stream: FrameStream) -> None:
        self.bytes_dropped, self.frames_bad = stream.bytes_dropped, stream.frames_bad

    # -- gtrack regression vectors -----------------------------------------------------

    def _iter_gtrack(self) -> Iterator[RadarFrame]:
        data = read_all(self.path)
        self.bytes_total = len(data)
        yield from gtrack_frames(self.path, data)

    # -- MCAP --------------------------------------------------------------------------

    def _iter_mcap(self) -> Iterator[RadarFrame]:
        topics = mcap_topics(self.path)
        if TOPIC_RAW in topics:
            yield from self._iter_mcap_raw()
        elif TOPIC_POINTS in topics:
            yield from self._iter_mcap_points()
        else:
            raise FileFormatError(
                f"{self.path} has neither {TOPIC_RAW} nor {TOPIC_POINTS}; "
                f"topics: {sorted(topics) or 'none'}"
            )

    def _iter_mcap_raw(self) -> Iterator[RadarFrame]:
        # Each frame gets the log time of the message that completed it (the stream calls
        # the clock when a frame's last byte arrives), whatever the chunking on /radar/raw.
        now = [0.0]
        stream = FrameStream(clock=lambda: now[0])
        for msg in self._messages([TOPIC_RAW]):
            raw = bytes(msg.value.data)
            self.bytes_total += len(raw)
            now[0] = msg.timestamp_s
            frames = stream.feed(raw)
            self._count(stream)
            yield from frames
        yield from stream.flush()
        self._count(stream)
        self.bytes_dropped += stream.buffered_bytes

    def _iter_mcap_points(self) -> Iterator[RadarFrame]:
        pending: dict[str, RecordedMessage] = {}
        key: tuple[int, int] | None = None
        for msg in self._messages([TOPIC_POINTS, TOPIC_TRACKS]):
            self.bytes_total += msg.size_bytes
            msg_key = (msg.log_time_ns, msg.sequence)
            if key is not None and (msg_key != key or msg.topic in pending):
                if TOPIC_POINTS in pending:
                    yield frame_from_messages(self.path, pending)
                pending = {}
            key = msg_key
            pending[msg.topic] = msg
        if TOPIC_POINTS in pending:
            yield frame_from_messages(self.path, pending)

    def _messages(self, topics: Sequence[str]) -> Iterator[RecordedMessage]:
        def mark_truncated() -> None:
            self.truncated = True

        return iter_messages(self.path, topics, on_truncated=mark_truncated)


def open_source(
    path: str | Path,
    *,
    speed: float | None = None,
    frame_period_s: float | None = None,
    default_period_s: float | None = None,
) -> Iterator[RadarFrame]:
    """Frames of the recording at ``path`` (MCAP, raw TI capture or gtrack vectors).

    Parameters
    ----------
    path
        The file; its format is detected from its content.
    speed
        ``None`` (default): as fast as possible. Otherwise replay at ``speed`` × the
        recorded rate, sleeping between frames (``paced``).
    frame_period_s, default_period_s
        Raw TI captures only: the frame period used for timestamps, and the one for frames
        without CPU-cycle time when ``frame_period_s`` is not given (see ``ReplaySource``).

    Returns
    -------
    Iterator[RadarFrame]
        A ``ReplaySource`` (format and stream counters as attributes) when ``speed`` is
        ``None``, else a pacing generator over one.

    Raises
    ------
    FileFormatError
        Missing, unreadable, unknown or structurally broken file (one line).
    """
    source = ReplaySource(path, frame_period_s=frame_period_s, default_period_s=default_period_s)
    return source if speed is None else paced(source, speed)


def paced(
    frames: Iterable[RadarFrame],
    speed: float | None = 1.0,
    *,
    clock: Callable[[], float] = time.monotonic,
    sleep: Callable[[float], None] = time.sleep,
) -> Iterator[RadarFrame]:
    """Yield ``frames`` no earlier than their recorded spacing divided by ``speed``.

    Frame ``i`` is released at ``start + (t_i - t_0) / speed`` on ``clock`` (an absolute
    schedule, so sleep jitter does not accumulate). ``speed=None`` or ``inf`` disables
    pacing. Timestamps going backwards are released at once.
    """
    if speed is not None and not (speed > 0):
        raise ValueError(f"speed must be > 0 (or None for as fast as possible); got {speed}")
    if speed is None or math.isinf(speed):
        yield from frames
        return
    start: float | None = None
    t0 = 0.0
    for frame in frames:
        if start is None:
            start, t0 = clock(), frame.timestamp_s
        else:
            wait = start + (frame.timestamp_s - t0) / speed - clock()
            if wait > 0:
                sleep(wait)
        yield frame
