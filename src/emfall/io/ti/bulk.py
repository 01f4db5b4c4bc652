"""``FrameStream``'s bulk path: a run of clean SDK 3.x frames checked and decoded as arrays.

Real frames are small (a 3D People Tracking capture averages 174 bytes and 0-10 points a
frame), so a per-frame Python walk over header and TLV table costs more than the points.
When a ``feed`` brings many frames, the stream hands the run of *clean* frames — each one
followed directly by the next frame's magic word — to :func:`decode_run`, which

1. finds every magic word of the buffer in one comparison over a strided uint64 view,
2. reads all headers at once (one gather of 48 bytes a frame, which also gives the legacy
   checksum words) and walks the TLV tables column by column (TLV 0 of every frame, then
   TLV 1, ...), applying the same checks as :func:`~emfall.io.ti.validate.scan_sdk_frame`,
3. gathers every payload type (points, targets, heights, TLV 1011, presence, profiles,
   stats, temperature) of the run with one fancy index each, and
4. builds the ``RadarFrame`` values, each holding read-only slices of the shared arrays
   (frames without a TLV share one empty array instead of an empty slice each).

It accepts a frame only when the per-frame path would accept it with the same result:
frames of a layout other than a known SDK 3.x one (legacy, xWR1443, a version/platform pair
not seen yet), frames that pass the legacy checksum, frames cut short, incomplete frames and
anything that fails a check end the run, and the per-frame path takes over from there (so
its error messages and counters are unchanged). ``tests/io/test_ti_bulk.py`` checks that
both paths give identical frames and counters.

Cost (``benchmarks/io.py``, 0-10-point frames): a fixed part per run — about 250 numpy calls
of 1-5 microseconds each whatever the run's length (0.5-1.4 ms on a loaded 2-core machine),
which is why ``FrameStream`` takes this path only from 16 KiB feeds — and a per-frame part:
the ``RadarFrame`` itself (18 slot stores, ~0.4 us), one slice per non-empty array (~0.25 us
each) and the numpy work proportional to points and TLVs. In 64 KiB feeds (~350 frames a
run) the two are about equal. Small numpy calls cost their overhead, not their work, so the
cheapest spellings are used: ``count_nonzero`` / ``add.reduce`` instead of
``ndarray.all`` / ``any`` / ``sum``, and ``V<n>`` gathers viewed as the wanted dtype
instead of structured gathers (which copy field by field, ~10x slower).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable
from itertools import repeat
from typing import Any, Final

import numpy as np
from numpy.typing import NDArray

from emfall.io.ti import wire
from emfall.io.ti.batch import track_ids
from emfall.io.ti.decode import NO_HEIGHTS, NO_POINTS, NO_TRACKS, oob_points
from emfall.io.ti.points import points_from_compressed, tracks_from_wire
from emfall.io.ti.validate import SIZE_RULES
from emfall.types import HEIGHT_DTYPE, RadarFrame, _RadarFrameSlots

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
#: The first 48 bytes of a frame as 12 uint32 words: the SDK header (words 2-9) and, viewed
#: as 24 uint16 words, what the legacy checksum sums.
_WORDS12: Final = np.dtype(("<u4", (12,)))
_UNITS5: Final = np.dtype(("<f4", (5,)))
_V4: Final = np.dtype((np.void, 4))
_V16: Final = np.dtype((np.void, 16))
_U1: Final = np.dtype(np.uint8)
_U2: Final = np.dtype("<u2")
_U4: Final = np.dtype("<u4")
_TARGET_VOID: Final = np.dtype((np.void, wire.TARGET_DTYPE.itemsize))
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
_ROWS: Final = _UNUSED_ROW + 1
#: Search keys for the row of a TLV type: -1 marks a table cell past a frame's last TLV
#: (types are uint32, never negative), then the decoded types; ``_KEY_ROW`` is their row.
_KEYS: Final = np.concatenate([[-1], _DECODED]).astype(np.int64)
_KEY_ROW: Final = np.array([_UNUSED_ROW, *range(len(_DECODED))], np.int64)
#: Row codes of a TLV table packed 4 bits a TLV into one int64 (the table's signature);
#: tables of more TLVs, or with unknown types, are told apart by their bytes instead.
_SIGNATURE_TLVS: Final[int] = 15
_SHIFTS: Final = (4 * np.arange(_SIGNATURE_TLVS, dtype=np.int64))[:, None]
#: Size rules by row as columns ``lo`` / ``step``: a length is valid iff ``length >= lo``
#: and ``(length - lo) % step == 0`` (``validate.SIZE_RULES``; rows without a rule: 0 / 1).
_RULE_LO: Final = np.zeros((_ROWS, 1), np.int64)
_RULE_STEP: Final = np.ones((_ROWS, 1), np.int64)
for _type, (_lo, _step) in SIZE_RULES.items():
    _RULE_LO[_ROW[_type]], _RULE_STEP[_ROW[_type]] = _lo, _step
#: ``_Table.unknown`` of a run without unknown TLVs (broadcasts against any run).
_NO_UNKNOWN: Final = np.zeros(1, np.int64)
_I64 = NDArray[np.int64]
_BOOL = NDArray[np.bool_]

# The run's arrays are small (a few hundred frames), so a numpy call costs its overhead, not
# its work: the reductions below are the cheapest spellings (``ndarray.all`` / ``any`` /
# ``sum`` go through Python wrappers and cost 3-8x ``count_nonzero`` / ``add.reduce``).
_count: Final = np.count_nonzero
_accumulate: Final = np.add.accumulate
_reduce: Final = np.add.reduce
_or_reduce: Final = np.logical_or.reduce


def _all(mask: _BOOL) -> bool:
    return bool(_count(mask) == mask.size)


def _where(mask: NDArray[Any]) -> _I64:
    """Indices where ``mask`` (or an int array) is non-zero."""
    where: _I64 = mask.nonzero()[0]
    return where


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

    __slots__ = ("_views", "chunk", "magic", "size", "u64")

    def __init__(self, chunk: bytes) -> None:
        self.chunk = chunk
        self.size = len(chunk)
        #: The uint64 at every byte offset (TLV headers: type in the low word).
        self.u64 = at_every_byte(chunk, "<u8")
        #: Byte offsets of every magic word (the word cannot overlap itself): candidates at
        #: its first byte, then the whole word compared.
        first = _where(np.frombuffer(chunk, np.uint8, max(len(chunk) - 7, 0)) == 2)
        self.magic: _I64 = first[self.u64[first] == _MAGIC_U64]
        #: ``V<size>`` records at every byte offset, by size (made once per size).
        self._views: dict[int, NDArray[np.void]] = {}

    def records(self, dtype: np.dtype[Any], at: _I64) -> NDArray[Any]:
        """The records of ``dtype`` at byte offsets ``at`` (a copy).

        Gathered as opaque ``V<size>`` items (one memcpy each; a structured dtype would be
        copied field by field), then viewed as ``dtype``.
        """
        size = dtype.itemsize
        view = self._views.get(size)
        if view is None:
            view = self._views[size] = at_every_byte(self.chunk, _VOID[size])
        raw = view[at]
        if dtype.shape:
            return raw.view(dtype.base).reshape(at.size, dtype.shape[0])
        return raw.view(dtype)


class _VoidDtypes(dict[int, np.dtype[np.void]]):
    """``V<size>`` dtypes by size, made on first use."""

    def __missing__(self, size: int) -> np.dtype[np.void]:
        dtype = self[size] = np.dtype((np.void, size))
        return dtype


_VOID: Final = _VoidDtypes()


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
    if not ok.size:
        return 0
    k = int(ok.argmin())
    return k if not ok[k] else int(ok.size)


def _ragged(starts: _I64, counts: _I64, size: int) -> _I64:
    """Byte offsets ``starts[f] + size * j`` for ``j < counts[f]``, frame after frame."""
    if not counts.size or np.maximum.reduce(counts) <= 1:  # one row a frame at most
        picked: _I64 = starts[counts.astype(bool)]
        return picked
    before = _accumulate(counts) - counts
    offsets: _I64 = np.repeat(starts - size * before, counts)
    return offsets + size * np.arange(offsets.size)


def _slices(array: NDArray[Any], counts: _I64, empty: Any, has: _BOOL | None = None) -> list[Any]:
    """Each frame's rows of ``array`` (read-only slices, one after the other).

    A frame with no rows gets ``empty`` (one shared array: an empty slice costs as much as
    a full one), or ``None`` where ``has`` (the frame carries the TLV) is False.
    """
    if has is None:
        out: list[Any] = [empty] * counts.size
    else:
        out = [None] * counts.size
        for i in _where(has & (counts == 0)).tolist():
            out[i] = empty
    nonzero = _where(counts)
    if not nonzero.size:
        return out
    sizes = counts[nonzero]
    size = int(sizes[0])
    if _all(sizes == size):
        # the same count in every frame that has rows (one person, one track): the rows of a
        # 2-D view, which iterating hands out at half the cost of a slice
        for i, rows in zip(nonzero.tolist(), array.reshape(-1, size), strict=True):
            out[i] = rows
        return out
    ends = _accumulate(sizes)
    for i, a, b in zip(nonzero.tolist(), (ends - sizes).tolist(), ends.tolist(), strict=True):
        out[i] = array[a:b]
    return out


class _Table:
    """The frames' TLV tables: types in wire order and, per decoded type, presence,
    payload offset in the buffer and length (rows of ``has`` / ``off`` / ``length``)."""

    __slots__ = ("good", "has", "length", "off", "present", "row", "types", "unknown")

    def __init__(self, index: ChunkIndex, heads: _I64, total: _I64, num_tlvs: _I64) -> None:
        k = heads.size
        width = int(np.maximum.reduce(num_tlvs))
        # column j: the j-th TLV of every frame (past a frame's last TLV: type -1, length 0)
        types = np.empty((width, k), np.int64)
        lens = np.empty((width, k), np.int64)
        offs = np.empty((width, k), np.int64)
        pos = heads + _HEADER
        u64 = index.u64
        limit = index.size - 8
        everyone = int(np.minimum.reduce(num_tlvs))  # TLVs every frame has
        for j in range(width):
            # A header past a frame's end leaves pos > its end, which fails below; clipping
            # only keeps the gather inside the buffer.
            pair = u64[np.minimum(pos, limit)].view("<u4").reshape(k, 2)
            types[j] = pair[:, 0]
            length = lens[j]
            length[:] = pair[:, 1]
            np.add(pos, 8, out=offs[j])
            if j < everyone:
                pos += length
                pos += 8
            else:
                active = num_tlvs > j
                types[j][~active] = -1
                length *= active
                pos += (length + 8) * active
        end = pos - heads
        # as validate.scan_sdk_frame: padding to 32 bytes, size rules, no type twice
        good: _BOOL = (end <= total) & (((end + _ALIGN_MASK) & ~_ALIGN_MASK) == total)
        at = np.searchsorted(_KEYS, types)
        np.minimum(at, _KEYS.size - 1, out=at)
        row = np.where(_KEYS[at] == types, _KEY_ROW[at], _UNKNOWN_ROW)
        flat = (row * k + np.arange(k)).ravel()
        has = np.zeros(_ROWS * k, bool)
        has[flat] = True
        off = np.zeros(_ROWS * k, np.int64)
        off[flat] = offs.ravel()
        size = np.zeros(_ROWS * k, np.int64)
        size[flat] = lens.ravel()
        self.has = has.reshape(_ROWS, k)
        self.off = off.reshape(_ROWS, k)
        self.length = size.reshape(_ROWS, k)
        present = _or_reduce(self.has, axis=1)
        self.unknown = _NO_UNKNOWN
        cells = int(_reduce(num_tlvs))  # TLVs in the run
        if present[_UNKNOWN_ROW]:
            is_unknown = row == _UNKNOWN_ROW
            self.unknown = _reduce(is_unknown, axis=0, dtype=np.int64)
            cells -= int(_reduce(self.unknown))
            if width > 1:  # an unknown type twice: compare sorted
                marked = np.where(is_unknown, types, -1 - np.arange(width)[:, None])
                marked.sort(axis=0)
                good &= ~_or_reduce(marked[1:] == marked[:-1], axis=0)
        # a decoded type twice fills one cell: fewer cells than TLVs (checked frame by frame
        # only when the whole run has fewer cells than decoded TLVs)
        decoded = self.has[:_UNKNOWN_ROW]
        if _count(decoded) != cells:
            good &= _reduce(decoded, axis=0, dtype=np.int64) + self.unknown == num_tlvs
        self.present = present.tolist()
        # the size rules of the decoded types some frame carries, at once (an integer
        # remainder costs ~30 instructions an element: not over rows no frame uses)
        live = [i for i in range(_UNKNOWN_ROW) if self.present[i]]
        length = self.length[live]
        lo, step = _RULE_LO[live], _RULE_STEP[live]
        bad = ((length < lo) | ((length - lo) % step != 0)) & self.has[live]
        if _count(bad):
            good &= ~_or_reduce(bad, axis=0)
        self.types = types
        self.row = row
        self.good = good

    def __call__(self, tlv_type: int) -> tuple[_BOOL, _I64, _I64]:
        """Per frame: TLV ``tlv_type`` present, its payload offset and length (0 if not)."""
        i = _ROW[tlv_type]
        return self.has[i], self.off[i], self.length[i]

    def any(self, tlv_type: int) -> bool:
        """Whether any frame carries TLV ``tlv_type``."""
        return bool(self.present[_ROW[tlv_type]])

    def cut(self, k: int) -> None:
        """Keep the first ``k`` frames."""
        self.has, self.off, self.length = self.has[:, :k], self.off[:, :k], self.length[:, :k]
        self.types, self.row = self.types[:, :k], self.row[:, :k]
        self.unknown, self.good = self.unknown[:k], self.good[:k]
        self.present = _or_reduce(self.has, axis=1).tolist()


def _homogeneous(index: ChunkIndex, span: _Table, num_obj: _I64) -> tuple[_BOOL, _I64, str]:
    """Which frames keep the run's point format, their point counts and the format.

    A run holds one format: TLV 1020 with the first frame's unit header, or TLV 1 always
    or never with TLV 7 (frames without points fit any). A frame that differs ends the run
    (the per-frame path decodes it), so the points decode in one call, as in ``batch``.
    Which TLV holds a frame's points follows ``decode.point_source``.
    """
    k = num_obj.size
    ok = np.ones(k, bool)
    hasc, offc, lenc = span(wire.TLV_COMPRESSED_POINTS)
    if not span.any(wire.TLV_DETECTED_POINTS):
        if not span.any(wire.TLV_COMPRESSED_POINTS):
            return ok, np.zeros(k, np.int64), "none"
        counts = (lenc - 20) >> 3  # lenc is 20 + 8n where present (size rule), 0 where not
        counts[counts < 0] = 0
        first = int((counts > 0).argmax())  # the first frame with points
        if not counts[first]:
            return ok, counts, "none"
        # frames without TLV 1020 read the bytes at offset 0 and are let through
        units = index.records(_UNITS5, offc).view(np.uint32)
        ok = np.logical_and.reduce(units == units[first], axis=1) | (counts == 0)
        return ok, counts, "compressed"
    has1, off1, _ = span(wire.TLV_DETECTED_POINTS)
    has7, _, _ = span(wire.TLV_SIDE_INFO)
    cart = has1 & (num_obj > 0)
    comp = hasc & (lenc > 20)
    compressed = comp & (~cart | (offc > off1))
    cartesian = cart & ~compressed
    counts = np.where(compressed, (lenc - 20) // 8, np.where(cartesian, num_obj, 0))
    with_points = _where(counts)
    if not with_points.size:
        return ok, counts, "none"
    first = int(with_points[0])
    if compressed[first]:
        units = index.records(_UNITS5, np.where(compressed, offc, offc[first])).view(np.uint32)
        same = np.logical_and.reduce(units == units[first], axis=1)
        ok &= ~cartesian & (same | ~compressed)
        return ok, counts, "compressed"
    ok &= ~compressed & (~cartesian | (has7 == has7[first]))
    return ok, counts, "cartesian_side" if has7[first] else "cartesian"


def _points(
    index: ChunkIndex, span: _Table, counts: _I64, kind: str, frame_number: _I64, attach: bool
) -> tuple[NDArray[np.void], int]:
    """The run's points (read-only, frame after frame) and the number of TLV 1011 sets that
    did not fit (as ``batch.attach_labels`` decides)."""
    total = int(_reduce(counts))
    if not total:  # the frames with points may have been cut from the run
        kind = "none"
    if kind == "compressed":
        _, offc, _ = span(wire.TLV_COMPRESSED_POINTS)
        lead = int(offc[_where(counts)[0]])
        units = np.frombuffer(index.chunk, "<f4", 5, lead)
        records = index.records(wire.COMPRESSED_POINT_DTYPE, _ragged(offc + 20, counts, 8))
        pts = points_from_compressed(records, units)
    elif kind != "none":
        _, off1, _ = span(wire.TLV_DETECTED_POINTS)
        xyz = index.records(_V16, _ragged(off1, counts, 16)).tobytes()
        side = b""
        if kind == "cartesian_side":
            _, off7, _ = span(wire.TLV_SIDE_INFO)
            side = index.records(_V4, _ragged(off7, counts, 4)).tobytes()
        pts = oob_points(xyz + side, 0, total, len(xyz) if side else None)
    else:
        pts = NO_POINTS
    mismatches = 0
    if attach and counts.size > 1 and span.any(wire.TLV_TARGET_INDEX):
        hasi, offi, leni = span(wire.TLV_TARGET_INDEX)
        consecutive = ((frame_number[1:] - frame_number[:-1]) & 0xFFFFFFFF) == 1
        fits = consecutive & (leni[1:] == counts[:-1])
        labelled = hasi[1:] & fits
        mismatches = int(_count(hasi[1:]) - _count(labelled))
        lab_counts = counts[:-1] * labelled
        n_labels = int(_reduce(lab_counts))
        if n_labels:
            # label j of frame f + 1's TLV 1011 -> point j of frame f
            before = _accumulate(lab_counts) - lab_counts
            step = np.arange(n_labels) - np.repeat(before, lab_counts)
            rows = np.repeat((_accumulate(counts) - counts)[:-1], lab_counts) + step
            raw = index.records(_U1, np.repeat(offi[1:], lab_counts) + step)
            pts["track_id"][rows] = track_ids(raw)
    pts.flags.writeable = False
    return pts, mismatches


def _rows(index: ChunkIndex, span: _Table, tlv_type: int, dtype: Any, absent: Any) -> list[Any]:
    """Each frame's rows of a TLV holding whole ``dtype`` records: ``absent`` where the
    frame has none; when ``absent`` is ``None``, an empty array for a frame whose TLV is
    there but empty."""
    has, off, length = span(tlv_type)
    size = dtype.itemsize
    counts = length // size
    rows = index.records(dtype, _ragged(off, counts, size))
    rows.flags.writeable = False
    if absent is None:
        return _slices(rows, counts, rows[:0], has)
    return _slices(rows, counts, absent)


def _tracks(index: ChunkIndex, span: _Table) -> list[NDArray[np.void]]:
    _, off, length = span(wire.TLV_TARGET_LIST)
    size = wire.TARGET_DTYPE.itemsize
    counts = length // size
    raw = index.records(_TARGET_VOID, _ragged(off, counts, size)).tobytes()
    tracks = tracks_from_wire(raw, 0, int(_reduce(counts)))
    tracks.flags.writeable = False
    return _slices(tracks, counts, NO_TRACKS)


def _tlv_tuples(span: _Table) -> tuple[list[tuple[int, ...]], set[tuple[int, ...]]]:
    """Each frame's TLV types in wire order (one tuple per distinct table, shared), and the
    distinct tuples."""
    types, row = span.types, span.row
    width, k = types.shape
    if not width:
        return [()] * k, {()}
    if width <= _SIGNATURE_TLVS and not span.present[_UNKNOWN_ROW]:
        # known types only: the row codes, 4 bits each, say which types in which order
        keys = _reduce(row << _SHIFTS[:width], axis=0).tolist()
        shared = {}
        for key in dict.fromkeys(keys):
            codes = [(key >> (4 * j)) & 15 for j in range(width)]
            shared[key] = tuple(int(_DECODED[c]) for c in codes if c < _UNKNOWN_ROW)
        return list(map(shared.__getitem__, keys)), set(shared.values())
    rows = np.ascontiguousarray(types.T).view(np.dtype((np.void, 8 * width))).ravel()
    _, first, inverse = np.unique(rows, return_index=True, return_inverse=True)
    tables = [tuple(t for t in types[:, i].tolist() if t >= 0) for i in first.tolist()]
    return list(map(tables.__getitem__, inverse.ravel().tolist())), set(tables)


def _build(
    frame_number: list[int],
    stamps: list[float],
    points: list[Any],
    tracks: Iterable[Any],
    heights: Iterable[Any],
    presence: Iterable[int | None],
    frame_period_s: float | None,
    target_index: Iterable[Any],
    platform: Iterable[int],
    version: Iterable[int],
    tlv_types: Iterable[tuple[int, ...]],
    range_profile: Iterable[Any],
    noise_profile: Iterable[Any],
    stats: Iterable[Any],
    temperature: Iterable[Any],
    time_cpu_cycles: Iterable[int],
    subframe_number: Iterable[int],
    unknown_tlvs: Iterable[int],
) -> list[RadarFrame]:
    """The run's ``RadarFrame`` values, as ``types._trusted_radar_frame`` builds them (its
    slot stores inlined: a Python call per frame costs as much as half the stores).

    The arrays are read-only already and of the contract dtypes. A column that is the same
    in every frame comes as ``itertools.repeat(value)``.
    """
    frames: list[Any] = [_RadarFrameSlots() for _ in frame_number]
    cls = RadarFrame
    for (
        frame,
        number,
        stamp,
        pts,
        trk,
        hgt,
        pres,
        index,
        plat,
        ver,
        types,
        rp,
        npf,
        st,
        temp,
        cycles,
        sub,
        unknown,
    ) in zip(
        frames,
        frame_number,
        stamps,
        points,
        tracks,
        heights,
        presence,
        target_index,
        platform,
        version,
        tlv_types,
        range_profile,
        noise_profile,
        stats,
        temperature,
        time_cpu_cycles,
        subframe_number,
        unknown_tlvs,
        strict=False,  # the constant columns are endless repeats
    ):
        frame.frame_number = number
        frame.timestamp_s = stamp
        frame.points = pts
        frame.tracks = trk
        frame.heights = hgt
        frame.presence = pres
        frame.frame_period_s = frame_period_s
        frame.target_index = index
        frame.platform = plat
        frame.version = ver
        frame.tlv_types = types
        frame.range_profile = rp
        frame.noise_profile = npf
        frame.stats = st
        frame.temperature = temp
        frame.time_cpu_cycles = cycles
        frame.subframe_number = sub
        frame.unknown_tlvs = unknown
        frame.__class__ = cls
    return frames


if len(RadarFrame.__slots__) != 18:  # a new RadarFrame field must be set in _build as well
    raise TypeError(f"bulk._build sets 18 RadarFrame fields; got {RadarFrame.__slots__}")


def _column(values: NDArray[Any]) -> Iterable[int]:
    """A header column as Python ints: one repeated value when all frames agree."""
    first = values[0]
    if _all(values == first):
        return repeat(int(first))
    return values.tolist()  # type: ignore[no-any-return]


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
    n_heads = magic.size - 1 - i0  # a frame qualifies only when the next magic word follows it
    if n_heads < MIN_RUN_FRAMES or (index.size - start) > MAX_RUN_BYTES_PER_FRAME * n_heads:
        return None  # few or big frames: the per-frame path costs less than the set-up
    # the headers need 64 bytes (the legacy checksum reads 48): magic is sorted, so the
    # frames starting too late are a suffix
    stop = i0 + int(np.searchsorted(magic[i0:-1], index.size - 64, "right"))
    if stop == i0 or int(magic[i0]) != start:
        return None
    heads = magic[i0:stop]
    total = magic[i0 + 1 : stop + 1] - heads
    words = index.records(_WORDS12, heads)
    num_tlvs = words[:, 8].astype(np.int64)
    # the header checks of the per-frame path for an SDK 3.x frame, and the next magic
    # word right at its end
    ok: _BOOL = (
        (words[:, 3] == total)
        & (total <= max_frame_bytes)
        & (total >= 64)
        & ((total & _ALIGN_MASK) == 0)
        & (num_tlvs <= MAX_RUN_TLVS)
        & (_HEADER + 8 * num_tlvs <= total)
    )
    if layouts is not None:
        version, platform = words[:, 2], words[:, 4]
        v0, p0 = int(version[0]), int(platform[0])
        if _all(version == v0) and _all(platform == p0):  # one firmware: one look-up
            if layouts.get(v0 << 32 | p0) != "sdk":
                return None
        else:
            keys = (version.astype(np.uint64) << np.uint64(32)) | platform
            known = [key for key in np.unique(keys).tolist() if layouts.get(key) == "sdk"]
            ok &= np.isin(keys, known)
        # as FrameStream._validate: a header passing the legacy checksum is tried as legacy
        sums = _reduce(words.view("<u2"), axis=1, dtype=np.int64)
        sums = (sums & 0xFFFF) + (sums >> 16)
        sums = (sums & 0xFFFF) + (sums >> 16)
        ok &= sums != 0xFFFF
    k = _prefix(ok)
    if not k:
        return None
    heads, total, words, num_tlvs = heads[:k], total[:k], words[:k], num_tlvs[:k]
    span = _Table(index, heads, total, num_tlvs)
    num_obj = words[:, 7].astype(np.int64)
    good = span.good
    if span.any(wire.TLV_DETECTED_POINTS) or span.any(wire.TLV_SIDE_INFO):
        has1, _, len1 = span(wire.TLV_DETECTED_POINTS)
        has7, _, len7 = span(wire.TLV_SIDE_INFO)
        good = good & (~has1 | (len1 == 16 * num_obj))
        good &= ~has7 | (len7 == np.where(has1, 4 * num_obj, 0))
    k = _prefix(good)
    if not k:
        return None
    if k < heads.size:  # the payload offsets of frames past a bad one may be anything
        heads, words, total, num_obj = heads[:k], words[:k], total[:k], num_obj[:k]
        span.cut(k)
    same, counts, kind = _homogeneous(index, span, num_obj)
    k = _prefix(same)
    if k < heads.size:
        heads, words, total, counts = heads[:k], words[:k], total[:k], counts[:k]
        span.cut(k)
    version, platform = words[:, 2], words[:, 4]
    frame_number = words[:, 5].astype(np.int64)
    numbers = frame_number.tolist()
    # timestamps as FrameStream._validate: frame-number steps, a wild jump counts as one
    if last_frame_number is None:
        first = 0
    else:
        step = (numbers[0] - last_frame_number) & 0xFFFFFFFF
        first = steps + (step if 1 <= step <= 10_000 else 1)
    diffs = np.diff(frame_number)
    if _count(diffs == 1) == k - 1:  # consecutive frame numbers (no drop, no wrap)
        step_array = np.arange(first, first + k, dtype=np.int64)
    else:
        diffs &= 0xFFFFFFFF
        step_array = np.empty(k, np.int64)
        step_array[0] = first
        step_array[1:] = np.where((diffs >= 1) & (diffs <= 10_000), diffs, 1)
        _accumulate(step_array, out=step_array)
    last_step = int(step_array[-1])
    if clock is not None:
        stamps = [clock() for _ in numbers]
    elif frame_period_s is not None:
        # the same float64 operations as the per-frame path: bit for bit the same times
        stamps = (start_s + frame_period_s * step_array).tolist()
    else:
        stamps = [time.monotonic() for _ in numbers]
    pts, mismatches = _points(index, span, counts, kind, frame_number, attach)
    presence: Iterable[int | None] = repeat(None)
    if span.any(wire.TLV_PRESENCE):
        hasp, offp, _ = span(wire.TLV_PRESENCE)
        values: list[int | None] = index.records(_U4, offp).tolist()
        if not _all(hasp):
            for i in _where(~hasp).tolist():
                values[i] = None
        presence = values
    tlv_types, tables = _tlv_tuples(span)

    def rows(tlv_type: int, dtype: Any, empty: Any) -> Iterable[Any]:
        if not span.any(tlv_type):
            return repeat(empty)
        return _rows(index, span, tlv_type, dtype, empty)

    unknown = span.unknown
    skipped = int(_reduce(unknown))
    frames = _build(
        numbers,
        stamps,
        _slices(pts, counts, NO_POINTS),
        _tracks(index, span) if span.any(wire.TLV_TARGET_LIST) else repeat(NO_TRACKS),
        rows(wire.TLV_TARGET_HEIGHT, HEIGHT_DTYPE, NO_HEIGHTS),
        presence,
        frame_period_s,
        rows(wire.TLV_TARGET_INDEX, _U1, None),
        _column(platform),
        _column(version),
        tlv_types,
        rows(wire.TLV_RANGE_PROFILE, _U2, None),
        rows(wire.TLV_NOISE_PROFILE, _U2, None),
        rows(wire.TLV_STATS, wire.STATS_DTYPE, None),
        rows(wire.TLV_TEMPERATURE, wire.TEMPERATURE_WIRE_DTYPE, None),
        _column(words[:, 6]),
        _column(words[:, 9]),
        unknown.tolist() if skipped else repeat(0),
    )
    return Run(
        frames,
        int(heads[-1] + total[-1]),
        numbers[-1],
        last_step,
        skipped,
        mismatches,
        tables,
    )
