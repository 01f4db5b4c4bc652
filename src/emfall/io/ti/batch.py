"""Batch decoding for ``FrameStream``: the frames of one ``feed`` call decoded together.

Validation happens frame by frame in :mod:`emfall.io.ti.stream`; here the point payloads
(TLV 1 + 7 or TLV 1020) and TLV 1010 targets of all validated frames are joined and decoded
in one vectorised pass, and each frame gets a slice of the shared result.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from emfall.io.ti import wire
from emfall.io.ti.decode import Found, compressed_points, oob_points, tracks_from_wire
from emfall.types import RadarFrame

__all__ = ["Item", "batch_points", "batch_tracks", "track_ids"]


def track_ids(index: NDArray[np.uint8]) -> NDArray[np.int16]:
    """TLV 1011 values → ``track_id``: 0..249 kept, 250..255 (not a track) → -1."""
    track_id = index.astype(np.int16)
    track_id[index >= wire.TARGET_INDEX_FIRST_SPECIAL] = -1
    return track_id


class Item:
    """One validated frame of a ``feed`` call, before it is built."""

    __slots__ = (
        "data",
        "found",
        "frame",
        "frame_number",
        "header",
        "layout",
        "points",
        "steps",
        "timestamp_s",
        "tlvs",
    )

    def __init__(
        self, data: bytes, layout: str, frame_number: int, steps: int, timestamp_s: float
    ) -> None:
        self.data = data
        self.layout = layout
        self.frame_number = frame_number
        self.steps = steps
        self.timestamp_s = timestamp_s
        self.frame: RadarFrame | None = None  # legacy frames are decoded at once
        self.header: tuple[int, int, int, int, int, int, int, int] = (0,) * 8
        self.tlvs: list[tuple[int, int, int]] = []
        self.found: Found = {}
        self.points: NDArray[np.void] | None = None


def batch_points(items: list[Item]) -> list[NDArray[np.void] | None]:
    """Points of SDK frames, decoded in one vectorised pass per point format.

    Frames whose TLV 1020 unit headers differ, or out-of-box frames some of which lack
    TLV 7, fall back to one pass per frame. Each frame gets a slice of the shared array.
    """
    out: list[NDArray[np.void] | None] = [None] * len(items)
    compressed = []
    cartesian = []
    for k, item in enumerate(items):
        found = item.found
        if wire.TLV_DETECTED_POINTS in found:
            if item.header[5]:
                cartesian.append(k)
        elif wire.TLV_COMPRESSED_POINTS in found and found[wire.TLV_COMPRESSED_POINTS][1] > 20:
            compressed.append(k)
    if compressed:
        spans = [items[k].found[wire.TLV_COMPRESSED_POINTS] for k in compressed]
        units = {
            items[k].data[off : off + 20] for k, (off, _) in zip(compressed, spans, strict=True)
        }
        if len(units) == 1:
            joined = units.pop() + b"".join(
                items[k].data[off + 20 : off + length]
                for k, (off, length) in zip(compressed, spans, strict=True)
            )
            counts = [(length - 20) // 8 for _, length in spans]
            split_into(out, compressed, counts, compressed_points(joined, 0, sum(counts)))
        else:
            for k, (off, length) in zip(compressed, spans, strict=True):
                out[k] = compressed_points(items[k].data, off, (length - 20) // 8)
    if cartesian:
        if all(wire.TLV_SIDE_INFO in items[k].found for k in cartesian):
            counts = [items[k].header[5] for k in cartesian]
            xyz = b"".join(
                items[k].data[off : off + length]
                for k in cartesian
                for off, length in (items[k].found[wire.TLV_DETECTED_POINTS],)
            )
            side = b"".join(
                items[k].data[off : off + length]
                for k in cartesian
                for off, length in (items[k].found[wire.TLV_SIDE_INFO],)
            )
            split_into(out, cartesian, counts, oob_points(xyz + side, 0, sum(counts), len(xyz)))
        else:
            for k in cartesian:
                found = items[k].found
                side_tlv = found.get(wire.TLV_SIDE_INFO)
                out[k] = oob_points(
                    items[k].data,
                    found[wire.TLV_DETECTED_POINTS][0],
                    items[k].header[5],
                    None if side_tlv is None else side_tlv[0],
                )
    return out


def batch_tracks(items: list[Item]) -> list[NDArray[np.void] | None]:
    """TLV 1010 targets of SDK frames, converted in one pass (``None``: frame has none)."""
    where = [k for k, item in enumerate(items) if wire.TLV_TARGET_LIST in item.found]
    out: list[NDArray[np.void] | None] = [None] * len(items)
    if not where:
        return out
    spans = [items[k].found[wire.TLV_TARGET_LIST] for k in where]
    joined = b"".join(
        items[k].data[off : off + length] for k, (off, length) in zip(where, spans, strict=True)
    )
    size = wire.TARGET_DTYPE.itemsize
    counts = [length // size for _, length in spans]
    split_into(out, where, counts, tracks_from_wire(joined, 0, len(joined) // size))
    return out


def split_into(
    out: list[NDArray[np.void] | None],
    where: list[int],
    counts: list[int],
    points: NDArray[np.void],
) -> None:
    start = 0
    for k, count in zip(where, counts, strict=True):
        out[k] = points[start : start + count]
        start += count
