"""``FrameStream``'s bulk path: a run of clean SDK 3.x frames checked and decoded as arrays.

Real frames are small (a 3D People Tracking capture averages 174 bytes and 0-10 points a
frame), so a per-frame Python walk over header and TLV table costs more than the points.
When a ``feed`` brings many frames, the stream hands the run of *clean* frames — each one
followed directly by the next frame's magic word — to :func:`decode_run`, which

1. finds every magic word of the buffer in one comparison over a strided uint64 view,
2. reads all headers at once and walks the TLV tables column by column (TLV 0 of every
   frame, then TLV 1, ...), applying the same checks as
   :func:`~emfall.io.ti.validate.scan_sdk_frame`,
3. gathers every payload type (points, targets, heights, TLV 1011, presence, profiles,
   stats, temperature) of the run with one fancy index each, and
4. builds the ``RadarFrame`` values, each holding read-only slices of the shared arrays.

It accepts a frame only when the per-frame path would accept it with the same result:
frames of a layout other than a known SDK 3.x one (legacy, xWR1443, a version/platform pair
not seen yet), frames that pass the legacy checksum, frames cut short, incomplete frames and
anything that fails a check end the run, and the per-frame path takes over from there (so
its error messages and counters are unchanged). ``tests/io/test_ti_bulk.py`` checks that
both paths give identical frames and counters.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from itertools import repeat
from typing import Any, Final

import numpy as np
from numpy.typing import NDArray

from emfall.io.ti import wire
from emfall.io.ti.batch import track_ids
from emfall.io.ti.decode import NO_HEIGHTS, NO_TRACKS, oob_points
from emfall.io.ti.points import compressed_points, tracks_from_wire
from emfall.io.ti.validate import SIZE_RULES
from emfall.types import HEIGHT_DTYPE, POINT_DTYPE, RadarFrame, _trusted_radar_frame

__all__ = ["ChunkIndex", "Run", "at_every_byte", "decode_run"]

_MAGIC_U64: Final = int.from_bytes(wire.MAGIC, "little")
#: The bulk path is tried only on at least this many frames ...
MIN_RUN_FRAMES: Final[int] = 8
#: ... of at most this many bytes on average (bigger frames spend their time on points,
#: which the per-frame path decodes in one batch as well).
MAX_RUN_BYTES_PER_FRAME: Final[int] = 1024
#: A run stops at a frame declaring more TLVs (no TI demo sends more than 12).
MAX_RUN_TLVS: Final[int] = 32
_HEADER: Final = wire.HEADER_SIZE
_ALIGN_MASK: Final = wire.PACKET_ALIGN - 1
_WORDS24: Final = np.dtype(("<u2", (24,)))
_UNITS5: Final = np.dtype(("<f4", (5,)))
_TLV_PAIR: Final = np.dtype(("<u4", (2,)))
_V4: Final = np.dtype((np.void, 4))
_V8: Final = np.dtype((np.void, 8))
_V16: Final = np.dtype((np.void, 16))
#: The TLV types the decoder reads, sorted; their index is the row in ``_Table``.
_DECODED: Final = np.array(
    sorted(
        [
            wire.TLV_DETECTED_POINTS,
            wire.TLV_SIDE_INFO,
            wire.TLV_COMPRESSED_POINTS,
            wire.TLV_RANGE_PROFILE,
            wire.TLV_NOISE_PROFILE,
            wire.TLV_STATS,
            wire.TLV_TEMPERATURE,
            wire.TLV_TARGET_LIST,
            wire.TLV_TARGET_INDEX,
            wire.TLV_TARGET_HEIGHT,
            wire.TLV_PRESENCE,
        ]
    ),
    np.int64,
)
_ROW: Final = {int(t): i for i, t in enumerate(_DECODED)}
_UNKNOWN_ROW: Final = len(_DECODED)
_UNUSED_ROW: Final = len(_DECODED) + 1
_I64 = NDArray[np.int64]
_BOOL = NDArray[np.bool_]


def at_every_byte(chunk: bytes, dtype: np.dtype[Any] | str) -> NDArray[Any]:
    """Read-only records of ``dtype`` starting at every byte offset of ``chunk``.

    Element ``i`` is the record at byte ``i`` (stride 1 byte), so a fancy index with byte
    offsets gathers records from anywhere in the buffer in one call.
    """
    dt = np.dtype(dtype)
    count = max(len(chunk) - dt.itemsize + 1, 0)
    if dt.shape:  # a 1-D sub-array dtype such as ``(24,)<u2``: 2-D records
        (width,) = dt.shape
        return np.ndarray((count, width), dt.base, chunk, 0, (1, dt.base.itemsize))
    return np.ndarray((count,), dt, chunk, 0, (1,))


class ChunkIndex:
    """One ``feed`` call's buffer as bytes, with the positions of all its magic words."""

    __slots__ = ("chunk", "header", "magic", "size")

    def __init__(self, chunk: bytes) -> None:
        self.chunk = chunk
        self.size = len(chunk)
        #: Byte offsets of every magic word (the word cannot overlap itself): candidates at
        #: its first byte, then the whole word compared.
        first = np.flatnonzero(np.frombuffer(chunk, np.uint8, max(len(chunk) - 7, 0)) == 2)
        self.magic: _I64 = first[at_every_byte(chunk, "<u8")[first] == _MAGIC_U64]
        self.header = at_every_byte(chunk, wire.HEADER_DTYPE)

    def records(self, dtype: np.dtype[Any] | str, at: _I64) -> NDArray[Any]:
        """The records of ``dtype`` at byte offsets ``at`` (a copy).

        Gathered as opaque ``V<size>`` items (one memcpy each; a structured dtype would be
        copied field by field), then viewed as ``dtype``.
        """
        dt = np.dtype(dtype)
        raw = at_every_byte(self.chunk, np.dtype((np.void, dt.itemsize)))[at]
        if dt.shape:
            return raw.view(dt.base).reshape(-1, *dt.shape)
        return raw.view(dt)


class Run:
    """What :func:`decode_run` decoded: frames in stream order and the stream's new state."""

    __slots__ = ("end", "frame_number", "frames", "mismatches", "skipped", "steps", "tlv_tables")

    def __init__(
        self,
        frames: list[RadarFrame],
        end: int,
        frame_number: int,
        steps: int,
        skipped: int,
        mismatches: int,
        tlv_tables: set[tuple[int, ...]],
    ) -> None:
        self.frames = frames
        #: The distinct TLV-type tuples of the run's frames.
        self.tlv_tables = tlv_tables
        #: Buffer offset just past the run's last frame.
        self.end = end
        self.frame_number = frame_number
        self.steps = steps
        #: Unknown / undecoded TLVs in the run (``FrameStream.tlvs_skipped``).
        self.skipped = skipped
        #: TLV 1011 sets inside the run that did not fit the frame before them.
        self.mismatches = mismatches


def _prefix(ok: _BOOL) -> int:
    """Length of the leading run of ``True``."""
    bad = np.flatnonzero(~ok)
    return int(bad[0]) if bad.size else int(ok.size)


def _ragged(starts: _I64, counts: _I64, size: int) -> _I64:
    """Byte offsets ``starts[f] + size * j`` for ``j < counts[f]``, frame after frame."""
    before = np.cumsum(counts) - counts
    return np.repeat(starts - size * before, counts) + size * np.arange(int(counts.sum()))


def _slices(array: NDArray[Any], counts: _I64, present: _BOOL | None = None) -> list[Any]:
    """Each frame's rows of ``array`` (a read-only slice; empty for a frame without the TLV),
    or ``None`` where ``present`` is False."""
    ends = np.cumsum(counts).tolist()
    out: list[Any] = list(map(array.__getitem__, map(slice, [0, *ends[:-1]], ends)))
    if present is not None:
        for i in np.flatnonzero(~present).tolist():
            out[i] = None
    return out


def _header_ok(
    index: ChunkIndex,
    heads: _I64,
    nxt: _I64,
    hdr: NDArray[np.void],
    max_frame_bytes: int,
    layouts: dict[int, str] | None,
) -> _BOOL:
    """Which frames pass the header checks of the per-frame path as SDK 3.x frames."""
    total = hdr["total_packet_len"].astype(np.int64)
    num_tlvs = hdr["num_tlvs"].astype(np.int64)
    ok: _BOOL = (
        (nxt == heads + total)
        & (total <= max_frame_bytes)
        & (total >= 64)
        & ((total & _ALIGN_MASK) == 0)
        & (num_tlvs <= MAX_RUN_TLVS)
        & (_HEADER + 8 * num_tlvs <= total)
    )
    if layouts is not None:
        keys = (hdr["version"].astype(np.uint64) << np.uint64(32)) | hdr["platform"]
        if (keys == keys[0]).all():  # one firmware on the stream: one look-up
            ok &= layouts.get(int(keys[0])) == "sdk"
        else:
            ok &= np.isin(keys, [k for k in np.unique(keys).tolist() if layouts.get(k) == "sdk"])
        # as FrameStream._validate: a header passing the legacy checksum is tried as legacy
        words = index.records(_WORDS24, heads).sum(axis=1, dtype=np.int64)
        words = (words & 0xFFFF) + (words >> 16)
        words = (words & 0xFFFF) + (words >> 16)
        ok &= words != 0xFFFF
    return ok


class _Table:
    """The frames' TLV tables: types in wire order and, per decoded type, presence,
    payload offset in the buffer and length (rows of ``has`` / ``off`` / ``length``)."""

    __slots__ = ("good", "has", "length", "off", "types", "unknown")

    def __init__(self, index: ChunkIndex, heads: _I64, total: _I64, num_tlvs: _I64) -> None:
        k = heads.size
        width = int(num_tlvs.max())
        active = num_tlvs[:, None] > np.arange(width)
        types = np.empty((k, width), np.int64)
        offs = np.empty((k, width), np.int64)
        lens = np.empty((k, width), np.int64)
        pos = np.full(k, _HEADER, np.int64)
        limit = index.size - 8
        for j in range(width):
            # A header past a frame's end leaves pos > total, which fails below; clipping
            # only keeps the gather inside the buffer.
            raw = index.records(_TLV_PAIR, np.minimum(heads + pos, limit))
            types[:, j] = raw[:, 0]
            length = raw[:, 1].astype(np.int64)
            lens[:, j] = length
            offs[:, j] = pos
            pos += np.where(active[:, j], 8 + length, 0)
        types[~active] = -1
        lens[~active] = 0
        offs += heads[:, None] + 8
        # as validate.scan_sdk_frame: size rules, no type twice, padding to 32 bytes
        good: _BOOL = (pos <= total) & (((pos + _ALIGN_MASK) & ~_ALIGN_MASK) == total)
        present = set(np.unique(types).tolist())
        for tlv_type, (lo, step) in SIZE_RULES.items():
            if tlv_type in present:
                rule = types == tlv_type
                good &= ~(rule & ((lens < lo) | ((lens - lo) % step != 0))).any(axis=1)
        if width > 1:
            marked = np.where(active, types, -1 - np.arange(width))
            marked.sort(axis=1)
            good &= ~(marked[:, 1:] == marked[:, :-1]).any(axis=1)
        at = np.minimum(np.searchsorted(_DECODED, types), _UNKNOWN_ROW - 1)
        row = np.where(_DECODED[at] == types, at, _UNKNOWN_ROW)
        row[~active] = _UNUSED_ROW
        frame = np.broadcast_to(np.arange(k)[:, None], row.shape)
        self.has = np.zeros((_UNUSED_ROW + 1, k), bool)
        self.off = np.zeros((_UNUSED_ROW + 1, k), np.int64)
        self.length = np.zeros((_UNUSED_ROW + 1, k), np.int64)
        self.has[row, frame] = True
        self.off[row, frame] = offs
        self.length[row, frame] = lens
        self.unknown = (row == _UNKNOWN_ROW).sum(axis=1)
        self.types = types
        self.good = good

    def __call__(self, tlv_type: int) -> tuple[_BOOL, _I64, _I64]:
        """Per frame: TLV ``tlv_type`` present, its payload offset and length (0 if not)."""
        i = _ROW[tlv_type]
        return self.has[i], self.off[i], self.length[i]

    def cut(self, k: int) -> None:
        """Keep the first ``k`` frames."""
        self.has, self.off, self.length = self.has[:, :k], self.off[:, :k], self.length[:, :k]
        self.types, self.unknown, self.good = self.types[:k], self.unknown[:k], self.good[:k]


def _homogeneous(index: ChunkIndex, span: _Table, num_obj: _I64) -> tuple[_BOOL, _I64, str]:
    """Which frames keep the run's point format, their point counts and the format.

    A run holds one format: TLV 1020 with the first frame's unit header, or TLV 1 always
    or never with TLV 7 (frames without points fit any). A frame that differs ends the run
    (the per-frame path decodes it), so the points decode in one call, as in ``batch``.
    Which TLV holds a frame's points follows ``decode.point_source``.
    """
    has1, off1, _ = span(wire.TLV_DETECTED_POINTS)
    has7, _, _ = span(wire.TLV_SIDE_INFO)
    hasc, offc, lenc = span(wire.TLV_COMPRESSED_POINTS)
    cart = has1 & (num_obj > 0)
    comp = hasc & (lenc > 20)
    compressed = comp & (~cart | (offc > off1))
    cartesian = cart & ~compressed
    counts = np.where(compressed, (lenc - 20) // 8, np.where(cartesian, num_obj, 0))
    with_points = np.flatnonzero(counts)
    ok = np.ones(counts.size, bool)
    if not with_points.size:
        return ok, counts, "none"
    first = int(with_points[0])
    if compressed[first]:
        units = index.records(_UNITS5, np.where(compressed, offc, offc[first]))
        same = (units.view(np.uint32) == units[first].view(np.uint32)).all(axis=1)
        ok &= ~cartesian & (same | ~compressed)
        return ok, counts, "compressed"
    ok &= ~compressed & (~cartesian | (has7 == has7[first]))
    return ok, counts, "cartesian_side" if has7[first] else "cartesian"


def _points(
    index: ChunkIndex, span: _Table, counts: _I64, kind: str, frame_number: _I64, attach: bool
) -> tuple[NDArray[np.void], int]:
    """The run's points (read-only, frame after frame) and the number of TLV 1011 sets that
    did not fit (as ``batch.attach_labels`` decides)."""
    total = int(counts.sum())
    if not total:  # the frames with points may have been cut from the run
        kind = "none"
    if kind == "compressed":
        _, offc, _ = span(wire.TLV_COMPRESSED_POINTS)
        lead = int(offc[np.flatnonzero(counts)[0]])
        body = index.records(_V8, _ragged(offc + 20, counts, 8)).tobytes()
        pts = compressed_points(index.chunk[lead : lead + 20] + body, 0, total)
    elif kind != "none":
        _, off1, _ = span(wire.TLV_DETECTED_POINTS)
        xyz = index.records(_V16, _ragged(off1, counts, 16)).tobytes()
        side = b""
        if kind == "cartesian_side":
            _, off7, _ = span(wire.TLV_SIDE_INFO)
            side = index.records(_V4, _ragged(off7, counts, 4)).tobytes()
        pts = oob_points(xyz + side, 0, total, len(xyz) if side else None)
    else:
        pts = np.empty(0, POINT_DTYPE)
    mismatches = 0
    if attach and counts.size > 1:
        hasi, offi, leni = span(wire.TLV_TARGET_INDEX)
        consecutive = ((frame_number[1:] - frame_number[:-1]) & 0xFFFFFFFF) == 1
        fits = consecutive & (leni[1:] == counts[:-1])
        mismatches = int((hasi[1:] & ~fits).sum())
        labelled = np.append(hasi[1:] & fits, False)
        if labelled[counts > 0].any():
            lab_counts = np.where(labelled, counts, 0)
            raw = index.records("u1", _ragged(np.append(offi[1:], 0), lab_counts, 1))
            rows = _ragged(np.cumsum(counts) - counts, lab_counts, 1)
            pts["track_id"][rows] = track_ids(raw)
    pts.flags.writeable = False
    return pts, mismatches


def _rows(
    index: ChunkIndex, span: _Table, tlv_type: int, dtype: np.dtype[Any] | str, absent: Any
) -> list[Any]:
    """Each frame's rows of a TLV holding whole ``dtype`` records (``absent`` without it)."""
    has, off, length = span(tlv_type)
    if not has.any():
        return [absent] * has.size
    size = np.dtype(dtype).itemsize
    counts = length // size
    rows = index.records(dtype, _ragged(off, counts, size))
    rows.flags.writeable = False
    return _slices(rows, counts, None if absent is not None else has)


def _tracks(index: ChunkIndex, span: _Table) -> list[NDArray[np.void]]:
    has, off, length = span(wire.TLV_TARGET_LIST)
    if not has.any():
        return [NO_TRACKS] * has.size
    size = wire.TARGET_DTYPE.itemsize
    counts = length // size
    raw = index.records(np.dtype((np.void, size)), _ragged(off, counts, size)).tobytes()
    tracks = tracks_from_wire(raw, 0, int(counts.sum()))
    tracks.flags.writeable = False
    return _slices(tracks, counts)


def _tlv_tuples(types: _I64) -> tuple[list[tuple[int, ...]], set[tuple[int, ...]]]:
    """Each frame's TLV types in wire order (one tuple per distinct table, shared), and the
    distinct tuples."""
    if not types.shape[1]:
        return [()] * types.shape[0], {()}
    rows = np.ascontiguousarray(types).view(np.dtype((np.void, 8 * types.shape[1]))).ravel()
    _, first, inverse = np.unique(rows, return_index=True, return_inverse=True)
    shared = [tuple(t for t in types[i].tolist() if t >= 0) for i in first.tolist()]
    return list(map(shared.__getitem__, inverse.ravel().tolist())), set(shared)


def decode_run(
    index: ChunkIndex,
    start: int,
    *,
    max_frame_bytes: int,
    layouts: dict[int, str] | None,
    last_frame_number: int | None,
    steps: int,
    clock: Callable[[], float] | None,
    frame_period_s: float | None,
    start_s: float,
    attach: bool,
) -> Run | None:
    """Decode the run of clean SDK 3.x frames starting at the magic word at ``start``.

    ``layouts`` is ``FrameStream``'s version/platform → layout cache (``None`` when the
    stream's layout is fixed to ``"sdk"``); ``last_frame_number`` / ``steps`` its timestamp
    state. TLV 1011 labels inside the run are attached when ``attach``. Returns ``None``
    when not even the first frame qualifies.
    """
    magic = index.magic
    i0 = int(np.searchsorted(magic, start))
    heads = magic[i0:-1]  # a frame qualifies only when the next magic word follows it
    if heads.size < MIN_RUN_FRAMES or (index.size - start) > MAX_RUN_BYTES_PER_FRAME * heads.size:
        return None  # few or big frames: the per-frame path costs less than the set-up
    nxt = magic[i0 + 1 :]
    keep = heads + 64 <= index.size
    heads, nxt = heads[keep], nxt[keep]
    if not heads.size or heads[0] != start:
        return None
    hdr = index.header[heads]
    k = _prefix(_header_ok(index, heads, nxt, hdr, max_frame_bytes, layouts))
    if not k:
        return None
    heads, hdr = heads[:k], hdr[:k]
    total = hdr["total_packet_len"].astype(np.int64)
    span = _Table(index, heads, total, hdr["num_tlvs"].astype(np.int64))
    num_obj = hdr["num_detected_obj"].astype(np.int64)
    has1, _, len1 = span(wire.TLV_DETECTED_POINTS)
    has7, _, len7 = span(wire.TLV_SIDE_INFO)
    good = span.good & (~has1 | (len1 == 16 * num_obj))
    good &= ~has7 | (len7 == np.where(has1, 4 * num_obj, 0))
    k = _prefix(good)
    if not k:
        return None
    same, counts, kind = _homogeneous(index, span, num_obj)
    k = min(k, _prefix(same))
    if k < heads.size:
        heads, hdr, total, counts = heads[:k], hdr[:k], total[:k], counts[:k]
        span.cut(k)
    frame_number = hdr["frame_number"].astype(np.int64)
    # timestamps as FrameStream._validate: frame-number steps, a wild jump counts as one
    diffs = np.diff(frame_number) & 0xFFFFFFFF
    incs = np.where((diffs >= 1) & (diffs <= 10_000), diffs, 1)
    if last_frame_number is None:
        first = 0
    else:
        step = (int(frame_number[0]) - last_frame_number) & 0xFFFFFFFF
        first = steps + (step if 1 <= step <= 10_000 else 1)
    step_list = [first, *(first + np.cumsum(incs)).tolist()]
    if clock is not None:
        stamps = [clock() for _ in step_list]
    elif frame_period_s is not None:
        stamps = [start_s + frame_period_s * s for s in step_list]
    else:
        stamps = [time.monotonic() for _ in step_list]
    pts, mismatches = _points(index, span, counts, kind, frame_number, attach)
    hasp, offp, _ = span(wire.TLV_PRESENCE)
    presence: list[int | None] = [None] * k
    if hasp.any():
        presence = index.records("<u4", offp).tolist()
        if not hasp.all():
            presence = [v if h else None for v, h in zip(presence, hasp.tolist(), strict=True)]
    tlv_types, tables = _tlv_tuples(span.types)
    frames = list(
        map(
            _trusted_radar_frame,
            frame_number.tolist(),
            stamps,
            _slices(pts, counts),
            _tracks(index, span),
            _rows(index, span, wire.TLV_TARGET_HEIGHT, HEIGHT_DTYPE, NO_HEIGHTS),
            presence,
            repeat(frame_period_s),
            _rows(index, span, wire.TLV_TARGET_INDEX, "u1", None),
            hdr["platform"].tolist(),
            hdr["version"].tolist(),
            tlv_types,
            _rows(index, span, wire.TLV_RANGE_PROFILE, "<u2", None),
            _rows(index, span, wire.TLV_NOISE_PROFILE, "<u2", None),
            _rows(index, span, wire.TLV_STATS, wire.STATS_DTYPE, None),
            _rows(index, span, wire.TLV_TEMPERATURE, wire.TEMPERATURE_WIRE_DTYPE, None),
            hdr["time_cpu_cycles"].tolist(),
            hdr["subframe_number"].tolist(),
            span.unknown.tolist(),
        )
    )
    return Run(
        frames,
        int(heads[-1] + total[-1]),
        int(frame_number[-1]),
        step_list[-1],
        int(span.unknown.sum()),
        mismatches,
        tables,
    )
