"""Recording conventions: topic names, frame ids, the ``/radar/tracks`` JSON and its schema.

:func:`jsonable` makes any value JSON-safe (numpy values, NaN → ``null``);
:func:`radar_tracks_message` builds the ``/radar/tracks`` object of a frame, described by
:data:`RADAR_TRACKS_SCHEMA`. The topics themselves are described in :mod:`emfall.io.recording`,
which re-exports every public name here.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from emfall.types import RadarFrame

__all__ = [
    "FRAME_BASE_LINK",
    "FRAME_ODOM",
    "FRAME_RADAR",
    "GENERIC_SCHEMA",
    "RADAR_TRACKS_SCHEMA",
    "TOPIC_ODOM",
    "TOPIC_POINTS",
    "TOPIC_RAW",
    "TOPIC_TF",
    "TOPIC_TF_STATIC",
    "TOPIC_TRACKS",
    "json_schema_name",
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

#: Schema of JSON topics written without one: any object.
GENERIC_SCHEMA: dict[str, Any] = {"type": "object"}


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


def json_schema_name(topic: str) -> str:
    """The schema name of a JSON topic: ``emfall.`` and the topic in CamelCase."""
    parts = [p for p in topic.split("/") if p]
    return "emfall." + "".join(p[:1].upper() + p[1:] for p in parts)
