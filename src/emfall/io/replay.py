"""Replay recorded radar data as ``RadarFrame`` values: MCAP, raw TI captures, gtrack vectors.

``open_source(path)`` detects the format from the file's first bytes (the extension is only
used in messages):

- **MCAP** (magic ``\\x89MCAP0\\r\\n``): frames from ``/radar/raw`` through
  ``emfall.io.ti.FrameStream`` when that topic exists (the exact TI bytes), otherwise from
  ``/radar/points`` (``sensor_msgs/msg/PointCloud2``) joined with ``/radar/tracks`` (JSON,
  see ``emfall.io.recording``). Timestamps are the recorded log times; frame numbers the
  recorded ones.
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
"""

from __future__ import annotations

import json
import math
import struct
import time
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import IO, Any, Literal

import numpy as np
from mcap.decoder import DecoderFactory as McapDecoderFactory
from mcap.exceptions import McapError
from mcap.reader import McapReader, NonSeekingReader, make_reader
from mcap.records import Schema
from mcap.summary import Summary
from mcap_ros2.decoder import DecoderFactory as Ros2DecoderFactory

from emfall.errors import FileFormatError
from emfall.geometry import spherical_to_cartesian
from emfall.io.recording import TOPIC_ODOM, TOPIC_POINTS, TOPIC_RAW, TOPIC_TRACKS
from emfall.io.ros2_msgs import points_from_pointcloud2, robot_state_from_odometry
from emfall.io.ti import FrameStream
from emfall.types import (
    HEIGHT_DTYPE,
    POINT_DTYPE,
    TRACK_DTYPE,
    RadarFrame,
    RobotState,
    empty_points,
    empty_tracks,
)

__all__ = [
    "DEFAULT_TI_FRAME_PERIOD_S",
    "GTRACK_FRAME_PERIOD_S",
    "MCAP_MAGIC",
    "TI_CPU_CLOCK_HZ",
    "TI_MAGIC",
    "FrameSource",
    "RecordedMessage",
    "SourceFormat",
    "detect_format",
    "mcap_topic_counts",
    "open_source",
    "paced",
    "read_messages",
    "read_odometry",
    "read_truth",
]

SourceFormat = Literal["mcap", "ti_uart", "gtrack_vectors"]

MCAP_MAGIC = b"\x89MCAP0\r\n"
TI_MAGIC = b"\x02\x01\x04\x03\x06\x05\x08\x07"

#: Clock of ``timeCpuCycles`` in SDK 3.x headers (the MSS R4F at 200 MHz; README of the real
#: captures: 20.0 M cycles per 100 ms frame).
TI_CPU_CLOCK_HZ = 200e6
#: Frame period assumed for raw captures without ``timeCpuCycles`` (TI's 3D People Tracking
#: ISK configuration: 55 ms, radar-facts §1.4).
DEFAULT_TI_FRAME_PERIOD_S = 0.055

#: deltaT of TI's gtrack test harness for the people-counting vectors (20 fps).
GTRACK_FRAME_PERIOD_S = 0.05

_SNIFF_BYTES = 64 * 1024
_CHUNK_BYTES = 64 * 1024
_GTRACK_POINT_TLV = 6
_GTRACK_TARGET_TLV = 7
_GTRACK_MAX_TLVS = 16
_GTRACK_MAX_TID = 1000  # gtrack allocates at most a few hundred ids; garbage gives ~1e9

_GTRACK_POINTS_3D = np.dtype(
    [("range", "<f4"), ("azimuth", "<f4"), ("elevation", "<f4"), ("doppler", "<f4"), ("snr", "<f4")]
)
_GTRACK_POINTS_2D = np.dtype(
    [("range", "<f4"), ("azimuth", "<f4"), ("doppler", "<f4"), ("snr", "<f4")]
)
_GTRACK_TARGETS_3D = np.dtype(
    [("tid", "<u4")] + [(k, "<f4") for k in ("x", "y", "z", "vx", "vy", "vz", "ax", "ay", "az")]
)
_GTRACK_TARGETS_2D = np.dtype(
    [("tid", "<u4")] + [(k, "<f4") for k in ("x", "y", "vx", "vy", "ax", "ay")]
)


# ---------------------------------------------------------------------------------------
# format detection


def detect_format(path: str | Path) -> SourceFormat:
    """The format of ``path`` from its content (see the module docstring).

    Raises
    ------
    FileFormatError
        When the file is empty or in none of the supported formats.
    OSError
        When the file cannot be read (missing, permission).
    """
    path = Path(path)
    with _open(path) as f:
        head = f.read(_SNIFF_BYTES)
    return _detect(path, head)


def _open(path: Path) -> IO[bytes]:
    if path.is_dir():
        raise FileFormatError(f"{path} is a directory; expected a recording file")
    try:
        return open(path, "rb")
    except FileNotFoundError as exc:
        raise FileFormatError(f"{path}: no such file") from exc
    except OSError as exc:
        raise FileFormatError(f"cannot read {path}: {exc.strerror or exc}") from exc


def _detect(path: Path, head: bytes) -> SourceFormat:
    if not head:
        raise FileFormatError(f"{path} is empty; expected an MCAP, TI UART or gtrack file")
    if head.startswith(MCAP_MAGIC):
        return "mcap"
    if TI_MAGIC in head:
        return "ti_uart"
    if _looks_like_gtrack(head, path.stat().st_size):
        return "gtrack_vectors"
    raise FileFormatError(
        f"{path} is not a radar recording: no MCAP magic, no TI magic word "
        f"(02 01 04 03 06 05 08 07) in the first {min(len(head), _SNIFF_BYTES)} bytes, "
        f"and not TI gtrack vectors (first bytes {head[:8].hex(' ')})"
    )


def _looks_like_gtrack(head: bytes, file_size: int) -> bool:
    """Walk the frame and TLV headers that fit in ``head``; all must be consistent."""
    off = 0
    frames = 0
    previous: int | None = None
    while off + 8 <= len(head) and frames < 64:
        frame_num, num_tlvs = struct.unpack_from("<II", head, off)
        if num_tlvs > _GTRACK_MAX_TLVS or (previous is not None and frame_num <= previous):
            return False
        previous = frame_num
        off += 8
        for _ in range(num_tlvs):
            if off + 8 > len(head):
                return frames > 0
            tlv_type, length = struct.unpack_from("<II", head, off)
            if tlv_type not in (_GTRACK_POINT_TLV, _GTRACK_TARGET_TLV) or length % 4:
                return False
            off += 8 + length
            if off > file_size:
                return frames > 0  # truncated: the full parse reports where
        frames += 1
    return frames > 0 and (off == file_size or off >= len(head) or frames >= 64)


# ---------------------------------------------------------------------------------------
# the frame source


class FrameSource(Iterator[RadarFrame]):
    """An iterator over the frames of a recording, with the stream counters.

    Parameters
    ----------
    path
        The recording.
    frame_period_s
        Raw TI captures only: the radar's frame period, for timestamps (see
        ``TI_CPU_CLOCK_HZ``). Other formats carry their own times.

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
    """

    def __init__(self, path: str | Path, *, frame_period_s: float | None = None) -> None:
        if frame_period_s is not None and not frame_period_s > 0:
            raise ValueError(f"frame_period_s must be > 0; got {frame_period_s}")
        self.path = Path(path)
        self.frame_period_s = frame_period_s
        self.format: SourceFormat = detect_format(self.path)
        self.bytes_total = 0
        self.bytes_dropped = 0
        self.frames_bad = 0
        self.truncated = False
        self._iterator: Iterator[RadarFrame] | None = None

    def __iter__(self) -> FrameSource:
        return self

    def __next__(self) -> RadarFrame:
        if self._iterator is None:
            readers: dict[SourceFormat, Callable[[], Iterator[RadarFrame]]] = {
                "mcap": self._iter_mcap,
                "ti_uart": self._iter_ti_uart,
                "gtrack_vectors": self._iter_gtrack,
            }
            self._iterator = readers[self.format]()
        return next(self._iterator)

    # -- raw TI UART bytes -------------------------------------------------------------

    def _iter_ti_uart(self) -> Iterator[RadarFrame]:
        stream = FrameStream(clock=_zero_clock)
        timing = _CaptureClock(self.frame_period_s)
        with _open(self.path) as f:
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
        data = _read_all(self.path)
        self.bytes_total = len(data)
        layout_3d = _gtrack_layout_is_3d(self.path, data)
        points_dtype = _GTRACK_POINTS_3D if layout_3d else _GTRACK_POINTS_2D
        targets_dtype = _GTRACK_TARGETS_3D if layout_3d else _GTRACK_TARGETS_2D
        for frame_num, tlvs in _walk_gtrack(self.path, data):
            points = empty_points()
            tracks = empty_tracks()
            for tlv_type, off, length in tlvs:
                if tlv_type == _GTRACK_POINT_TLV:
                    raw = np.frombuffer(data, points_dtype, length // points_dtype.itemsize, off)
                    points = _gtrack_points(raw)
                else:
                    raw = np.frombuffer(data, targets_dtype, length // targets_dtype.itemsize, off)
                    tracks = _gtrack_targets(raw)
            yield RadarFrame(
                frame_number=frame_num,
                timestamp_s=(frame_num - 1) * GTRACK_FRAME_PERIOD_S,
                points=points,
                tracks=tracks,
                frame_period_s=GTRACK_FRAME_PERIOD_S,
                tlv_types=tuple(t for t, _, _ in tlvs),
            )

    # -- MCAP --------------------------------------------------------------------------

    def _iter_mcap(self) -> Iterator[RadarFrame]:
        topics = _mcap_topics(self.path)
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
                    yield _frame_from_messages(self.path, pending)
                pending = {}
            key = msg_key
            pending[msg.topic] = msg
        if TOPIC_POINTS in pending:
            yield _frame_from_messages(self.path, pending)

    def _messages(self, topics: Sequence[str]) -> Iterator[RecordedMessage]:
        def mark_truncated() -> None:
            self.truncated = True

        return _iter_messages(self.path, topics, on_truncated=mark_truncated)


def open_source(
    path: str | Path, *, speed: float | None = None, frame_period_s: float | None = None
) -> Iterator[RadarFrame]:
    """Frames of the recording at ``path`` (MCAP, raw TI capture or gtrack vectors).

    Parameters
    ----------
    path
        The file; its format is detected from its content.
    speed
        ``None`` (default): as fast as possible. Otherwise replay at ``speed`` × the
        recorded rate, sleeping between frames (``paced``).
    frame_period_s
        Raw TI captures only: the frame period used for timestamps (see ``FrameSource``).

    Returns
    -------
    Iterator[RadarFrame]
        A ``FrameSource`` (format and stream counters as attributes) when ``speed`` is
        ``None``, else a pacing generator over one.

    Raises
    ------
    FileFormatError
        Missing, unreadable, unknown or structurally broken file (one line).
    """
    source = FrameSource(path, frame_period_s=frame_period_s)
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


# ---------------------------------------------------------------------------------------
# MCAP message access


@dataclass(frozen=True, slots=True)
class RecordedMessage:
    """One message of an MCAP recording.

    ``value`` is the decoded message: a ``dict``/``list`` for JSON channels, an
    ``mcap_ros2`` object (attribute access) for ROS 2 channels, else the raw ``bytes``.
    """

    topic: str
    timestamp_s: float
    log_time_ns: int
    sequence: int
    schema_name: str
    value: Any
    size_bytes: int


class _JsonDecoderFactory(McapDecoderFactory):
    def decoder_for(
        self, message_encoding: str, schema: Schema | None
    ) -> Callable[[bytes], Any] | None:
        return json.loads if message_encoding == "json" else None


def _summary(path: Path) -> Summary | None:
    """The MCAP summary, or ``None`` when the file has none or its end is damaged."""
    with _open(path) as f:
        try:
            summary: Summary | None = make_reader(f).get_summary()
        except (McapError, struct.error, EOFError, ValueError):
            return None
    return summary


def _mcap_topics(path: Path) -> set[str]:
    summary = _summary(path)
    if summary is not None:
        return {ch.topic for ch in summary.channels.values()}
    return {m.topic for m in _iter_messages(path, None, on_truncated=None)}


def mcap_topic_counts(path: str | Path) -> dict[str, int]:
    """Topic → message count of an MCAP file (from its summary; by reading when it has none)."""
    path = Path(path)
    summary = _summary(path)
    if summary is not None and summary.statistics is not None:
        counts = summary.statistics.channel_message_counts
        out: dict[str, int] = {}
        for cid, ch in summary.channels.items():
            out[ch.topic] = out.get(ch.topic, 0) + int(counts.get(cid, 0))
        return out
    totals: dict[str, int] = {}
    for m in _iter_messages(path, None, on_truncated=None):
        totals[m.topic] = totals.get(m.topic, 0) + 1
    return totals


def read_messages(
    path: str | Path, *, topics: Sequence[str] | None = None
) -> Iterator[RecordedMessage]:
    """Messages of an MCAP file in log-time order, decoded (JSON and ROS 2 CDR).

    A file that ends inside a record (a killed recorder) yields every complete message
    before that point and stops.

    Parameters
    ----------
    path
        The ``.mcap`` file.
    topics
        Only these topics (all when ``None``).

    Raises
    ------
    FileFormatError
        When the file is missing, not MCAP, or breaks before its first message.
    """
    return _iter_messages(Path(path), topics, on_truncated=None)


def _iter_messages(
    path: Path, topics: Sequence[str] | None, *, on_truncated: Callable[[], None] | None
) -> Iterator[RecordedMessage]:
    factories = [Ros2DecoderFactory(), _JsonDecoderFactory()]
    seen = 0
    indexed = _summary(path) is not None
    with _open(path) as f:
        if f.read(len(MCAP_MAGIC)) != MCAP_MAGIC:
            raise FileFormatError(f"{path} is not an MCAP file (no MCAP magic at byte 0)")
        f.seek(0)
        try:
            # Without a summary (a killed recorder, a cut file) read the stream in write
            # order: sorting by log time would need the whole, damaged, data section first.
            reader: McapReader = (
                make_reader(f, decoder_factories=factories)
                if indexed
                else NonSeekingReader(f, decoder_factories=factories)
            )
            for schema, channel, message, value in reader.iter_decoded_messages(
                topics=list(topics) if topics is not None else None, log_time_order=indexed
            ):
                seen += 1
                yield RecordedMessage(
                    topic=channel.topic,
                    timestamp_s=message.log_time * 1e-9,
                    log_time_ns=message.log_time,
                    sequence=message.sequence,
                    schema_name=schema.name if schema is not None else "",
                    value=value,
                    size_bytes=len(message.data),
                )
        except (McapError, struct.error, EOFError, ValueError) as exc:
            if seen == 0:
                reason = str(exc) or type(exc).__name__
                if isinstance(exc, EOFError | struct.error) or "EndOfFile" in type(exc).__name__:
                    reason = "it ends before its first complete message (truncated?)"
                raise FileFormatError(f"{path} is not a readable MCAP file: {reason}") from exc
            if on_truncated is not None:
                on_truncated()


def read_truth(path: str | Path, topic: str = "/truth/objects") -> Iterator[tuple[float, Any]]:
    """``(timestamp_s, value)`` of every message on a JSON topic (default ground truth)."""
    for msg in _iter_messages(Path(path), [topic], on_truncated=None):
        yield msg.timestamp_s, msg.value


def read_odometry(path: str | Path, topic: str = TOPIC_ODOM) -> Iterator[RobotState]:
    """The robot states recorded on ``/robot/odom`` (``nav_msgs/msg/Odometry``)."""
    for msg in _iter_messages(Path(path), [topic], on_truncated=None):
        yield robot_state_from_odometry(msg.value)


def _frame_from_messages(path: Path, msgs: dict[str, RecordedMessage]) -> RadarFrame:
    cloud = msgs[TOPIC_POINTS]
    points = points_from_pointcloud2(cloud.value)
    info = msgs.get(TOPIC_TRACKS)
    if info is None or not isinstance(info.value, dict):
        return RadarFrame(frame_number=cloud.sequence, timestamp_s=cloud.timestamp_s, points=points)
    d: dict[str, Any] = info.value
    try:
        target_index = d.get("target_index")
        return RadarFrame(
            frame_number=int(d.get("frame_number", cloud.sequence)),
            timestamp_s=cloud.timestamp_s,
            points=points,
            tracks=_structured(d.get("tracks") or [], TRACK_DTYPE),
            heights=_structured(d.get("heights") or [], HEIGHT_DTYPE),
            presence=d.get("presence"),
            frame_period_s=d.get("frame_period_s"),
            target_index=None if target_index is None else np.asarray(target_index, np.uint8),
            platform=int(d.get("platform", 0)),
            version=int(d.get("version", 0)),
            tlv_types=tuple(int(t) for t in d.get("tlv_types", ())),
        )
    except (TypeError, ValueError, KeyError) as exc:
        raise FileFormatError(
            f"{path}: {TOPIC_TRACKS} message at {info.timestamp_s:.6f} s is malformed: {exc}"
        ) from exc


def _structured(rows: list[dict[str, Any]], dtype: np.dtype[Any]) -> np.ndarray[Any, Any]:
    out = np.zeros(len(rows), dtype=dtype)
    for name in dtype.names or ():
        default = 0 if dtype[name].kind in "iu" else np.nan
        column = [default if (v := row.get(name)) is None else v for row in rows]
        out[name] = column
    return out


# ---------------------------------------------------------------------------------------
# raw TI capture timing


def _zero_clock() -> float:
    return 0.0


class _CaptureClock:
    """Timestamps for a raw TI capture, which records no wall time.

    With an explicit frame period, frame k is at ``period × (frame-number steps)``. Without,
    out-of-box frames use the header's ``timeCpuCycles`` at ``TI_CPU_CLOCK_HZ`` (the 200 MHz
    MSS clock; the counter wraps every 21.5 s, so steps are taken modulo 2**32), and frames
    without it (3D People Tracking sends 0) ``DEFAULT_TI_FRAME_PERIOD_S`` per frame step.
    The first frame is at 0 s.
    """

    def __init__(self, frame_period_s: float | None) -> None:
        self._period = frame_period_s
        self._t = 0.0
        self._last_number: int | None = None
        self._last_cycles = 0

    def stamp(self, frame: RadarFrame) -> RadarFrame:
        cycles = int(frame.time_cpu_cycles)
        if self._last_number is not None:
            step = (frame.frame_number - self._last_number) & 0xFFFFFFFF
            step = step if 1 <= step <= 10_000 else 1
            if self._period is None and cycles and self._last_cycles:
                self._t += ((cycles - self._last_cycles) & 0xFFFFFFFF) / TI_CPU_CLOCK_HZ
            else:
                self._t += step * (self._period or DEFAULT_TI_FRAME_PERIOD_S)
        self._last_number = frame.frame_number
        self._last_cycles = cycles
        return replace(frame, timestamp_s=self._t, frame_period_s=self._period)


# ---------------------------------------------------------------------------------------
# gtrack vectors


def _read_all(path: Path) -> bytes:
    with _open(path) as f:
        return f.read()


def _walk_gtrack(path: Path, data: bytes) -> Iterator[tuple[int, list[tuple[int, int, int]]]]:
    """``(frameNum, [(type, payload offset, length), ...])`` per frame; checks structure."""
    off = 0
    n = len(data)
    while off < n:
        if off + 8 > n:
            raise FileFormatError(
                f"{path}: gtrack frame header truncated at byte {off} ({n - off} of 8 bytes)"
            )
        frame_num, num_tlvs = struct.unpack_from("<II", data, off)
        if num_tlvs > _GTRACK_MAX_TLVS:
            raise FileFormatError(
                f"{path}: gtrack frame {frame_num} declares {num_tlvs} TLVs "
                f"(at byte {off + 4}); expected at most {_GTRACK_MAX_TLVS}"
            )
        off += 8
        tlvs: list[tuple[int, int, int]] = []
        for _ in range(num_tlvs):
            if off + 8 > n:
                raise FileFormatError(f"{path}: gtrack TLV header truncated at byte {off}")
            tlv_type, length = struct.unpack_from("<II", data, off)
            if tlv_type not in (_GTRACK_POINT_TLV, _GTRACK_TARGET_TLV):
                raise FileFormatError(
                    f"{path}: gtrack TLV type {tlv_type} at byte {off}; expected 6 or 7"
                )
            if off + 8 + length > n:
                raise FileFormatError(
                    f"{path}: gtrack TLV {tlv_type} declares {length} bytes past the end "
                    f"of the file (at byte {off})"
                )
            tlvs.append((tlv_type, off + 8, length))
            off += 8 + length
        yield frame_num, tlvs


def _gtrack_layout_is_3d(path: Path, data: bytes) -> bool:
    """3-D (20 B points, 40 B targets) or 2-D (16 B, 28 B) record layout.

    A layout fits when every TLV length is a multiple of its record size and every target
    id is small; the misaligned reading of the other layout gives float bits as ids.
    """
    fits = {True: True, False: True}
    for _, tlvs in _walk_gtrack(path, data):
        for tlv_type, off, length in tlvs:
            for is_3d in (True, False):
                if not fits[is_3d]:
                    continue
                if tlv_type == _GTRACK_POINT_TLV:
                    size = (_GTRACK_POINTS_3D if is_3d else _GTRACK_POINTS_2D).itemsize
                    fits[is_3d] = length % size == 0
                else:
                    dtype = _GTRACK_TARGETS_3D if is_3d else _GTRACK_TARGETS_2D
                    if length % dtype.itemsize:
                        fits[is_3d] = False
                        continue
                    tids = np.frombuffer(data, dtype, length // dtype.itemsize, off)["tid"]
                    fits[is_3d] = bool((tids < _GTRACK_MAX_TID).all())
        if not (fits[True] or fits[False]):
            break
    if fits[True]:
        return True
    if fits[False]:
        return False
    raise FileFormatError(
        f"{path}: gtrack TLV sizes fit neither the 3-D (20/40 B) nor the 2-D (16/28 B) layout"
    )


def _gtrack_points(raw: np.ndarray[Any, Any]) -> np.ndarray[Any, Any]:
    elevation = raw["elevation"] if "elevation" in (raw.dtype.names or ()) else 0.0
    x, y, z = spherical_to_cartesian(raw["range"], raw["azimuth"], elevation)
    out = np.empty(raw.shape[0], dtype=POINT_DTYPE)
    out["x"], out["y"], out["z"] = x, y, z
    out["doppler"] = raw["doppler"]
    with np.errstate(divide="ignore", invalid="ignore"):
        out["snr"] = 10.0 * np.log10(raw["snr"].astype(np.float64))
    out["noise"] = np.nan
    out["track_id"] = -1
    return out


def _gtrack_targets(raw: np.ndarray[Any, Any]) -> np.ndarray[Any, Any]:
    out = np.zeros(raw.shape[0], dtype=TRACK_DTYPE)
    for name in raw.dtype.names or ():
        out[name] = raw[name]
    out["confidence"] = np.nan
    return out
