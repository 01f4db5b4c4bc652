"""MCAP recordings that open in Foxglove and in ROS 2 tooling (``ros2`` profile).

Topics written by ``McapRecorder`` (ARCHITECTURE.md, "MCAP recordings"):

================= ============================== =============================================
topic             schema (encoding)              content
================= ============================== =============================================
``/radar/points`` ``sensor_msgs/msg/PointCloud2`` points of one frame, sensor frame, frame_id
                  (ros2msg / cdr)                ``radar``; layout in ``emfall.io.ros2_msgs``
``/radar/tracks`` ``emfall.RadarTracks``         the radar's own tracker output and the frame's
                  (jsonschema / json)            side data (see ``RADAR_TRACKS_SCHEMA``)
``/radar/raw``    ``std_msgs/msg/UInt8MultiArray`` raw TI UART bytes (a frame, or a serial read)
                  (ros2msg / cdr)
``/robot/odom``   ``nav_msgs/msg/Odometry``      ``T_WR`` and the planar twist
``/tf``           ``tf2_msgs/msg/TFMessage``     moving transforms, e.g. ``odom`` →
                                                 ``base_link`` (``T_WR``) per frame
``/tf_static``    ``tf2_msgs/msg/TFMessage``     fixed transforms, written once each, e.g.
                                                 ``base_link`` → ``radar`` (the mount ``T_RS``)
``/emfall/...``,  ``emfall.<Topic>``             any JSON value (``write_json``)
``/truth/...``    (jsonschema / json)
================= ============================== =============================================

Why JSON for ``/radar/tracks``: TI's target list has no standard ROS 2 message, and a JSON
row per target keeps every ``TRACK_DTYPE`` field by name, plots directly in Foxglove
(``/radar/tracks.tracks[:].x``) and also carries the frame's TLV 1012 heights, TLV 1021
presence, frame number and TI header fields, so a recording without ``/radar/raw`` (e.g.
simulated) still replays into complete ``RadarFrame`` values. One ``/radar/tracks`` message
is written per frame, with an empty ``tracks`` list when the radar reported none.

Frames: ``radar`` is the sensor frame {S}, ``base_link`` the robot frame {R} and ``odom``
the odometry world frame {W} (``FRAME_RADAR``, ``FRAME_BASE_LINK``, ``FRAME_ODOM``). With
``/tf_static`` ``base_link`` → ``radar`` and ``/tf`` ``odom`` → ``base_link``, Foxglove's 3D
panel (display frame ``odom``) places ``/radar/points`` in the room.

Times: every message's ``log_time`` and ``publish_time`` are ``timestamp_s`` in integer
nanoseconds (the source's clock; ROS 2 header stamps carry the same value). The MCAP
``sequence`` of the radar topics is the radar's frame number (mod 2**32).

Robustness: ``close()`` (called by ``__exit__`` whatever happened) always writes the MCAP
summary and footer, so a failure in the middle of a recording leaves a complete, readable
file holding every message written before it. Chunks are kept small (256 KiB by default) so
that even a killed process loses little (``mcap recover`` restores the finished chunks).
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from types import TracebackType
from typing import IO, Any, TypeVar

import numpy as np
from mcap.well_known import MessageEncoding, Profile, SchemaEncoding
from mcap.writer import CompressionType, Writer
from mcap_ros2._dynamic import serialize_dynamic
from numpy.typing import ArrayLike

from emfall import __version__
from emfall.errors import RecordingError
from emfall.io.ros2_msgs import (
    ODOMETRY,
    ODOMETRY_MSGDEF,
    POINTCLOUD2,
    POINTCLOUD2_MSGDEF,
    TF_MESSAGE,
    TF_MESSAGE_MSGDEF,
    UINT8_MULTIARRAY,
    UINT8_MULTIARRAY_MSGDEF,
    nanoseconds,
    odometry_message,
    pointcloud2_message,
    tf_message,
    uint8_multiarray_message,
)
from emfall.types import RadarFrame, RobotState

__all__ = [
    "FRAME_BASE_LINK",
    "FRAME_ODOM",
    "FRAME_RADAR",
    "RADAR_TRACKS_SCHEMA",
    "TOPIC_ODOM",
    "TOPIC_POINTS",
    "TOPIC_RAW",
    "TOPIC_TF",
    "TOPIC_TF_STATIC",
    "TOPIC_TRACKS",
    "McapRecorder",
    "jsonable",
    "radar_tracks_message",
]

TOPIC_POINTS = "/radar/points"
TOPIC_TRACKS = "/radar/tracks"
TOPIC_RAW = "/radar/raw"
TOPIC_ODOM = "/robot/odom"
TOPIC_TF = "/tf"
TOPIC_TF_STATIC = "/tf_static"

#: Sensor frame {S} (``/radar/points``), robot frame {R} and odometry world frame {W}.
FRAME_RADAR = "radar"
FRAME_BASE_LINK = "base_link"
FRAME_ODOM = "odom"

_T = TypeVar("_T")

_NUMBER = {"type": "number"}
_NULLABLE_NUMBER = {"type": ["number", "null"]}

#: JSON schema of ``/radar/tracks`` messages (one per radar frame).
RADAR_TRACKS_SCHEMA: dict[str, Any] = {
    "$schema": "https://json-schema.org/draft/2020-12/schema",
    "title": "emfall.RadarTracks",
    "description": "The radar's own tracker output (TI TLV 1010, sensor frame) and frame data.",
    "type": "object",
    "properties": {
        "frame_number": {"type": "integer"},
        "timestamp_s": _NUMBER,
        "tracks": {
            "type": "array",
            "items": {
                "type": "object",
                "properties": {
                    "tid": {"type": "integer"},
                    **{
                        k: _NULLABLE_NUMBER
                        for k in ("x", "y", "z", "vx", "vy", "vz", "ax", "ay", "az", "confidence")
                    },
                },
            },
        },
        "heights": {
            "type": "array",
            "items": {
                "type": "object",
                "properties": {
                    "tid": {"type": "integer"},
                    "max_z": _NULLABLE_NUMBER,
                    "min_z": _NULLABLE_NUMBER,
                },
            },
        },
        "presence": {"type": ["integer", "null"]},
        "frame_period_s": _NULLABLE_NUMBER,
        "platform": {"type": "integer"},
        "version": {"type": "integer"},
        "tlv_types": {"type": "array", "items": {"type": "integer"}},
        "target_index": {"type": ["array", "null"], "items": {"type": "integer"}},
    },
    "required": ["frame_number", "timestamp_s", "tracks"],
}

_GENERIC_SCHEMA: dict[str, Any] = {"type": "object"}

_COMPRESSION = {
    "zstd": CompressionType.ZSTD,
    "lz4": CompressionType.LZ4,
    "none": CompressionType.NONE,
}


def jsonable(obj: Any) -> Any:
    """``obj`` made JSON-safe: numpy arrays and scalars to lists and numbers, tuples to
    lists, dataclass-like objects with ``to_json()`` through it, NaN and infinities to
    ``None`` (JSON has no NaN, and Foxglove rejects it)."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if obj is None or isinstance(obj, bool | int | str):
        return obj
    if isinstance(obj, np.ndarray):
        if obj.dtype.names is not None:
            return [{name: jsonable(row[name].item()) for name in obj.dtype.names} for row in obj]
        return jsonable(obj.tolist())
    if isinstance(obj, np.generic):
        return jsonable(obj.item())
    if isinstance(obj, Mapping):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [jsonable(v) for v in obj]
    to_json = getattr(obj, "to_json", None)
    if callable(to_json):
        return jsonable(to_json())
    raise TypeError(f"cannot write {type(obj).__name__} as JSON; expected numbers, strings, ...")


def _records(array: np.ndarray[Any, Any]) -> list[dict[str, Any]]:
    """Rows of a structured array as JSON objects (column-wise ``tolist`` then zip)."""
    names = array.dtype.names or ()
    columns = [jsonable(array[name].tolist()) for name in names]
    return [dict(zip(names, row, strict=True)) for row in zip(*columns, strict=True)]


def radar_tracks_message(frame: RadarFrame) -> dict[str, Any]:
    """The ``/radar/tracks`` JSON object of ``frame`` (see ``RADAR_TRACKS_SCHEMA``)."""
    return {
        "frame_number": int(frame.frame_number),
        "timestamp_s": float(frame.timestamp_s),
        "tracks": _records(frame.tracks),
        "heights": _records(frame.heights),
        "presence": frame.presence,
        "frame_period_s": frame.frame_period_s,
        "platform": int(frame.platform),
        "version": int(frame.version),
        "tlv_types": [int(t) for t in frame.tlv_types],
        "target_index": None if frame.target_index is None else frame.target_index.tolist(),
    }


def _schema_name(topic: str) -> str:
    parts = [p for p in topic.split("/") if p]
    return "emfall." + "".join(p[:1].upper() + p[1:] for p in parts)


class McapRecorder:
    """Write radar frames, odometry and JSON topics to one MCAP file.

    Nothing is opened in ``__init__``: use it as a context manager or call ``open()`` and
    ``close()``.

    Parameters
    ----------
    path
        Output ``.mcap`` file; overwritten if it exists. Its folder must exist.
    chunk_size
        Uncompressed bytes per MCAP chunk (smaller: less lost if the process is killed).
    compression
        ``"zstd"`` (default), ``"lz4"`` or ``"none"``.

    Examples
    --------
    >>> with McapRecorder("out/run.mcap") as rec:  # doctest: +SKIP
    ...     rec.write_metadata("config", {"source": "sim"})
    ...     rec.write_transforms(0.0, [("base_link", "radar", mount.T_RS)], static=True)
    ...     rec.write_frame(frame, raw=frame_bytes)
    ...     rec.write_odometry(robot_state)
    ...     rec.write_transforms(robot_state.timestamp_s, [("odom", "base_link", robot_state.T_WR)])
    ...     rec.write_json("/emfall/events", frame.timestamp_s, {"events": []})
    """

    def __init__(
        self, path: str | Path, *, chunk_size: int = 256 * 1024, compression: str = "zstd"
    ) -> None:
        if compression not in _COMPRESSION:
            raise ValueError(
                f"compression must be one of {sorted(_COMPRESSION)}; got {compression!r}"
            )
        if chunk_size <= 0:
            raise ValueError(f"chunk_size must be > 0; got {chunk_size}")
        self.path = Path(path)
        self._chunk_size = chunk_size
        self._compression = _COMPRESSION[compression]
        self._stream: IO[bytes] | None = None
        self._writer: Writer | None = None
        self._closed = False
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self._encoders: dict[str, Callable[[Any], bytes]] = {}
        self._sequence: dict[str, int] = {}
        self._static_children: set[str] = set()
        self.messages_written = 0

    # -- lifecycle ---------------------------------------------------------------------

    @property
    def is_open(self) -> bool:
        """True between ``open()`` and ``close()``."""
        return self._writer is not None

    def open(self) -> McapRecorder:
        """Create the file and write the MCAP header; returns ``self``."""
        if self._writer is not None:
            return self
        if self._closed:
            raise RecordingError(f"recording {self.path} was already closed; open a new one")
        try:
            self._stream = open(self.path, "wb")  # noqa: SIM115 (closed in close())
            writer = Writer(
                self._stream, chunk_size=self._chunk_size, compression=self._compression
            )
            writer.start(profile=Profile.ROS2, library=f"emfall {__version__}")
        except OSError as exc:
            if self._stream is not None:
                self._stream.close()
                self._stream = None
            raise RecordingError(
                f"cannot create recording {self.path}: {exc.strerror or exc}"
            ) from exc
        self._writer = writer
        return self

    def close(self) -> None:
        """Write the summary and footer and close the file (safe to call twice)."""
        writer, stream = self._writer, self._stream
        self._writer = None
        self._stream = None
        self._closed = True
        if writer is None or stream is None:
            return
        error: OSError | None = None
        try:
            writer.finish()  # type: ignore[no-untyped-call]
        except OSError as exc:
            error = exc
        try:
            stream.close()
        except OSError as exc:
            error = error or exc
        if error is not None:
            raise RecordingError(
                f"cannot finish recording {self.path}: {error.strerror or error}"
            ) from error

    def __enter__(self) -> McapRecorder:
        return self.open()

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        try:
            self.close()
        except RecordingError:
            if exc is None:
                raise
            # The original failure matters more; the file holds what was written so far.

    # -- writing -----------------------------------------------------------------------

    def write_frame(self, frame: RadarFrame, *, raw: bytes | None = None) -> None:
        """Write one radar frame: ``/radar/points``, ``/radar/tracks`` and, when ``raw``
        (the frame's TI UART bytes) is given, ``/radar/raw``. All at ``frame.timestamp_s``."""
        log_ns = nanoseconds(frame.timestamp_s)
        seq = int(frame.frame_number) & 0xFFFFFFFF
        if raw is not None:
            self._write_ros2(
                TOPIC_RAW,
                UINT8_MULTIARRAY,
                UINT8_MULTIARRAY_MSGDEF,
                uint8_multiarray_message(raw),
                log_ns,
                seq,
            )
        self._write_ros2(
            TOPIC_POINTS,
            POINTCLOUD2,
            POINTCLOUD2_MSGDEF,
            pointcloud2_message(frame.points, timestamp_s=frame.timestamp_s, frame_id=FRAME_RADAR),
            log_ns,
            seq,
        )
        self._write_json_bytes(
            TOPIC_TRACKS,
            "emfall.RadarTracks",
            RADAR_TRACKS_SCHEMA,
            radar_tracks_message(frame),
            log_ns,
            seq,
        )

    def write_raw(self, timestamp_s: float, data: bytes) -> None:
        """Write raw TI UART bytes on ``/radar/raw`` exactly as read (any chunking).

        Use this for live recordings (``SerialRadar.chunks()``: every read, garbage
        included) and ``write_frame(frame)`` without ``raw`` for the decoded frames; a
        replay feeds ``/radar/raw`` back through ``FrameStream`` and gets the same frames.
        """
        self._write_ros2(
            TOPIC_RAW,
            UINT8_MULTIARRAY,
            UINT8_MULTIARRAY_MSGDEF,
            uint8_multiarray_message(data),
            nanoseconds(timestamp_s),
            self._next_sequence(TOPIC_RAW),
        )

    def write_odometry(
        self,
        state: RobotState,
        *,
        frame_id: str = FRAME_ODOM,
        child_frame_id: str = FRAME_BASE_LINK,
    ) -> None:
        """Write ``state`` on ``/robot/odom`` as ``nav_msgs/msg/Odometry``."""
        msg = odometry_message(state, frame_id=frame_id, child_frame_id=child_frame_id)
        self._write_ros2(
            TOPIC_ODOM,
            ODOMETRY,
            ODOMETRY_MSGDEF,
            msg,
            nanoseconds(state.timestamp_s),
            self._next_sequence(TOPIC_ODOM),
        )

    def write_transforms(
        self,
        timestamp_s: float,
        transforms: Sequence[tuple[str, str, ArrayLike]],
        *,
        static: bool = False,
    ) -> None:
        """Write one ``tf2_msgs/msg/TFMessage`` on ``/tf`` (or ``/tf_static``).

        Parameters
        ----------
        timestamp_s
            Log time and header stamp of every transform (s, >= 0).
        transforms
            ``(parent, child, T)`` triples; ``T`` is the ``(4, 4)`` rigid transform child →
            parent, i.e. the child frame's pose in the parent (``(FRAME_BASE_LINK,
            FRAME_RADAR, mount.T_RS)``, ``(FRAME_ODOM, FRAME_BASE_LINK, state.T_WR)``).
        static
            Write on ``/tf_static``: transforms that never change, written once per child
            frame, before the data that needs them (tf keeps the latest static transform of
            each child for all times).

        Raises
        ------
        ValueError
            When ``transforms`` is empty, a transform is not a finite rigid ``(4, 4)``, a
            frame name is empty or equals its parent, or (``static``) a child frame already
            has a static transform in this recording.
        """
        if len(transforms) == 0:
            raise ValueError(
                f"transforms must hold at least one (parent, child, T); got {transforms!r}"
            )
        msg = tf_message(transforms, timestamp_s=timestamp_s)
        topic = TOPIC_TF_STATIC if static else TOPIC_TF
        children = [child for _parent, child, _T in transforms]
        if static:
            again = sorted(self._static_children.intersection(children))
            again += sorted({c for c in children if children.count(c) > 1} - set(again))
            if again:
                raise ValueError(
                    f"static transforms are written once per child frame; got {again} again "
                    f"in {self.path}"
                )
        self._write_ros2(
            topic,
            TF_MESSAGE,
            TF_MESSAGE_MSGDEF,
            msg,
            nanoseconds(timestamp_s),
            self._next_sequence(topic),
        )
        if static:
            self._static_children.update(children)

    def write_json(
        self,
        topic: str,
        timestamp_s: float,
        obj: Any,
        *,
        schema: Mapping[str, Any] | None = None,
    ) -> None:
        """Write a JSON message (e.g. ``/emfall/tracks``, ``/emfall/events``,
        ``/truth/objects``).

        ``obj`` goes through ``jsonable`` (numpy values, NaN → null, objects with
        ``to_json()``). A topic's schema is fixed by its first message: ``schema`` when
        given, else ``{"type": "object"}`` (Foxglove needs a ``jsonschema``; a permissive
        one keeps any object). The schema is named ``emfall.<CamelTopic>``.
        """
        if not topic.startswith("/"):
            raise ValueError(f"topic must start with '/'; got {topic!r}")
        self._write_json_bytes(
            topic,
            _schema_name(topic),
            schema if schema is not None else _GENERIC_SCHEMA,
            jsonable(obj),
            nanoseconds(timestamp_s),
            self._next_sequence(topic),
        )

    def write_metadata(self, name: str, data: Mapping[str, Any]) -> None:
        """Write an MCAP metadata record (e.g. ``"config"``, ``"source"``).

        MCAP metadata maps strings to strings: string values are kept, anything else is
        stored as its JSON text.
        """
        writer = self._require_open()
        record = {
            str(k): v if isinstance(v, str) else json.dumps(jsonable(v), allow_nan=False)
            for k, v in data.items()
        }
        self._guard(lambda: writer.add_metadata(name, record))

    # -- internals ---------------------------------------------------------------------

    def _require_open(self) -> Writer:
        if self._writer is None:
            state = "closed" if self._closed else "not open yet"
            raise RecordingError(
                f"recording {self.path} is {state}; use 'with McapRecorder(...)' or open()"
            )
        return self._writer

    def _guard(self, action: Callable[[], _T]) -> _T:
        try:
            return action()
        except OSError as exc:
            raise RecordingError(
                f"cannot write recording {self.path}: {exc.strerror or exc}"
            ) from exc

    def _next_sequence(self, topic: str) -> int:
        seq = self._sequence.get(topic, 0)
        self._sequence[topic] = (seq + 1) & 0xFFFFFFFF
        return seq

    def _channel(
        self, topic: str, schema_name: str, encoding: str, schema_data: bytes, msg_enc: str
    ) -> int:
        channel = self._channels.get(topic)
        if channel is None:
            writer = self._require_open()
            schema_id = self._schemas.get(schema_name)
            if schema_id is None:
                schema_id = self._guard(
                    lambda: int(writer.register_schema(schema_name, encoding, schema_data))
                )
                self._schemas[schema_name] = schema_id
            sid = schema_id
            channel = self._guard(lambda: int(writer.register_channel(topic, msg_enc, sid)))
            self._channels[topic] = channel
        return channel

    def _write_ros2(
        self, topic: str, type_name: str, msgdef: str, msg: Any, log_ns: int, seq: int
    ) -> None:
        writer = self._require_open()
        encoder = self._encoders.get(type_name)
        if encoder is None:
            encoder = serialize_dynamic(type_name, msgdef)[type_name]
            self._encoders[type_name] = encoder
        data = encoder(msg)
        channel = self._channel(
            topic, type_name, SchemaEncoding.ROS2, msgdef.encode(), MessageEncoding.CDR
        )
        self._add(writer, channel, log_ns, seq, data)

    def _write_json_bytes(
        self,
        topic: str,
        schema_name: str,
        schema: Mapping[str, Any],
        obj: Any,
        log_ns: int,
        seq: int,
    ) -> None:
        writer = self._require_open()
        data = json.dumps(obj, allow_nan=False, separators=(",", ":")).encode()
        channel = self._channel(
            topic,
            schema_name,
            SchemaEncoding.JSONSchema,
            json.dumps(dict(schema)).encode(),
            MessageEncoding.JSON,
        )
        self._add(writer, channel, log_ns, seq, data)

    def _add(self, writer: Writer, channel: int, log_ns: int, seq: int, data: bytes) -> None:
        self._guard(
            lambda: writer.add_message(
                channel_id=channel, log_time=log_ns, data=data, publish_time=log_ns, sequence=seq
            )
        )
        self.messages_written += 1
