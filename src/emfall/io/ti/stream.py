"""Frame a TI UART byte stream: find magic words, validate, decode, recover from corruption.

``FrameStream.feed`` takes chunks of any size (a serial read, a file block) and returns the
frames they complete. Bad bytes never raise: a candidate frame that fails validation is
counted in ``frames_bad`` and the search resumes one byte after its magic word, so a valid
frame hidden behind garbage (even behind a fake header) is still found. Every byte that is
not part of a decoded frame is counted in ``bytes_dropped``.

A frame cut short inside its padding (the next magic word starts there) is still decoded —
its TLVs are complete — and the search resumes at that magic word. Deciding this can make
the stream wait for up to 7 more bytes when the buffer ends in something that looks like
the start of a magic word; ``flush()`` decides without waiting.

Memory is bounded: without a magic word only the last 7 bytes (a possible magic prefix) are
kept, and a header declaring more than ``max_frame_bytes`` is treated as corruption. After
``feed`` returns, at most ``max_frame_bytes`` bytes stay buffered.

TLV 1011 (and legacy TLV 8) labels the points of the PREVIOUS frame. As TI's visualizer does,
the stream copies those labels into the previous frame's ``points["track_id"]`` (ids 0..249;
the special values 250..255 — ghost, weak SNR, outside the box, unassigned — become -1; the raw
bytes stay in the carrying frame's ``target_index``). This needs one frame of latency on
people-tracking streams: each such frame is held until the next one arrives (or ``flush()``).
Out-of-box streams (TLV 1 / 7) are released at once. Labels are attached only when the frames
are consecutive and the label count equals the point count; otherwise ``index_mismatches``
is incremented and the points stay unlabelled.

Speed: when a ``feed`` leaves at least ``bulk_min_bytes`` from a frame's start, the run of
clean SDK 3.x frames there (each followed directly by the next magic word) is checked and
decoded as arrays (:mod:`emfall.io.ti.bulk`: all headers at once, the TLV tables column by
column, one gather per payload type). Everything else — garbage, frames cut short, legacy
and xWR1443 frames, the last frames of a feed — goes frame by frame: one pass over header
and TLV table (:func:`~emfall.io.ti.validate.scan_sdk_frame`; the full reference checks run
only to name the error of a bad frame), then the points (with the TLV 1011 labels) and TLV
1010 targets of the feed's frames in one vectorised pass (:mod:`emfall.io.ti.batch`). Both
paths give the same frames and counters. Each frame's arrays are read-only slices of shared
results or views into its own bytes. Feeding big chunks (file replay) is therefore much
faster per byte than feeding serial-sized reads (``benchmarks/io.py``).

Timestamps: with ``clock`` each frame gets ``clock()`` at the moment its last byte arrived;
with ``frame_period_s`` (and no clock) frame k gets ``start_s + period × (frame-number steps)``
(deterministic, for replaying files); with neither, ``time.monotonic()``.
"""

from __future__ import annotations

import struct
import time
from collections.abc import Callable
from typing import Final

from emfall.errors import FrameDecodeError
from emfall.io.ti import wire
from emfall.io.ti.batch import Item, attach_labels, build_frames, track_ids
from emfall.io.ti.bulk import ChunkIndex, Run, decode_run
from emfall.io.ti.decode import Layout
from emfall.io.ti.legacy import decode_legacy_frame
from emfall.io.ti.validate import (
    PartialCursor,
    check_partial,
    content_length,
    detect_layout,
    scan_sdk_frame,
)
from emfall.types import RadarFrame

__all__ = ["FrameStream"]

_U32: Final = struct.Struct("<I")
_VERSION_PLATFORM_FRAME: Final = struct.Struct("<I4xII")  # at byte 8
_MIN_FRAME_BYTES: Final[int] = wire.HEADER_XWR14XX_SIZE
_MAGIC: Final = wire.MAGIC
_NO_HEADER: Final = (0, 0, 0, 0, 0, 0, 0, 0)
_MAGIC_LEN: Final = len(wire.MAGIC)
_LEGACY_SIZE: Final = wire.LEGACY_HEADER_SIZE
_OOB_TLVS: Final = frozenset({wire.TLV_DETECTED_POINTS, wire.TLV_SIDE_INFO})
#: Bytes from a frame start a feed must leave for the bulk path (about 90 small frames): a
#: run costs a fixed ~250 numpy calls, so on 0-10-point frames the per-frame path is faster
#: below ~16 KiB feeds (benchmarks/io.py frames, 2-8 KiB feeds: 1.2-2.2x faster frame by
#: frame) and the bulk path above (32 KiB: 2.4x faster, 64 KiB: ~3x; load 8 on 2 cores).
_BULK_MIN_BYTES: Final[int] = 16384


_TRACKING: Final = 1
_OOB: Final = 2
_NEITHER: Final = 3
#: TLV-type tuple -> which demo it shows (few distinct tuples per stream; capped).
_STREAM_KIND: dict[tuple[int, ...], int] = {}


def _stream_kind(types: tuple[int, ...]) -> int:
    """``_TRACKING`` for people-tracking TLVs, else ``_OOB`` for TLV 1 / 7, else ``_NEITHER``."""
    if not wire.TRACKING_TLVS.isdisjoint(types):
        kind = _TRACKING
    elif not _OOB_TLVS.isdisjoint(types):
        kind = _OOB
    else:
        kind = _NEITHER
    if len(_STREAM_KIND) < 256:
        _STREAM_KIND[types] = kind
    return kind


def _magic_prefix_at_tail(buf: bytearray, lo: int, hi: int, n: int) -> bool:
    """Whether ``buf[m:n]`` is a proper prefix of the magic word for some ``lo <= m < hi``."""
    magic = wire.MAGIC
    return any(magic.startswith(buf[m:n]) for m in range(lo, min(hi, n)))


class FrameStream:
    """Turn TI UART bytes into :class:`~emfall.types.RadarFrame` values.

    Parameters
    ----------
    layout
        Header layout passed to :func:`~emfall.io.ti.decode_frame`; ``"auto"`` (default)
        accepts SDK 3.x, xWR1443 and legacy people-counting frames on the same stream.
    clock
        Called once per completed frame for ``timestamp_s`` (e.g. ``time.monotonic``).
    frame_period_s
        Nominal frame period; stored on every frame, and used for timestamps when there is
        no ``clock``.
    start_s
        Timestamp of the first frame when timestamps come from ``frame_period_s``.
    max_frame_bytes
        Largest ``totalPacketLen`` accepted; bigger declarations count as corruption.
    attach_target_index
        Copy TLV 1011 labels into the previous frame's ``track_id`` (one frame latency on
        people-tracking streams). ``False`` releases every frame at once.
    bulk_min_bytes
        Decode runs of clean frames as arrays when a feed leaves at least this many bytes
        from a frame's start; ``None`` decodes frame by frame only (same results, slower on
        big feeds).

    Attributes
    ----------
    bytes_dropped
        Bytes that were not part of any decoded frame.
    frames_bad
        Candidate frames (a magic word) that failed validation.
    frames_decoded
        Frames decoded (including the one held back, if any).
    tlvs_skipped
        Unknown / undecoded TLVs skipped inside decoded frames.
    index_mismatches
        TLV 1011 label sets that could not be attached (count or frame-number mismatch).
    last_error
        The most recent ``FrameDecodeError`` (``None`` before any).
    """

    def __init__(
        self,
        *,
        layout: Layout = "auto",
        clock: Callable[[], float] | None = None,
        frame_period_s: float | None = None,
        start_s: float = 0.0,
        max_frame_bytes: int = wire.MAX_FRAME_BYTES,
        attach_target_index: bool = True,
        bulk_min_bytes: int | None = _BULK_MIN_BYTES,
    ) -> None:
        if max_frame_bytes < 64:
            raise ValueError(f"max_frame_bytes must be >= 64; got {max_frame_bytes}")
        if frame_period_s is not None and not frame_period_s > 0:
            raise ValueError(f"frame_period_s must be > 0; got {frame_period_s}")
        self._layout: Layout = layout
        self._clock = clock
        self._frame_period_s = frame_period_s
        self._max = max_frame_bytes
        self._attach = attach_target_index
        self._bulk_min = bulk_min_bytes if layout in ("auto", "sdk") else None
        #: After a run attempt that decoded nothing, frames to take one by one before the
        #: next attempt (doubling up to 64): a stream the bulk path cannot take (legacy)
        #: pays for an attempt only now and then.
        self._bulk_wait = 0
        self._bulk_backoff = 1
        self._buf = bytearray()
        self._cursor: PartialCursor = {}
        self._scanned = 0
        self._layouts: dict[int, str] = {}  # (version << 32 | platform) -> layout
        self._held: RadarFrame | None = None
        self._tracking = False
        self._start_s = start_s
        self._steps = 0
        self._last_frame_number: int | None = None
        self.bytes_dropped = 0
        self.frames_bad = 0
        self.frames_decoded = 0
        self.tlvs_skipped = 0
        self.index_mismatches = 0
        self.last_error: FrameDecodeError | None = None

    @property
    def buffered_bytes(self) -> int:
        """Bytes waiting for the rest of their frame (bounded by ``max_frame_bytes``)."""
        return len(self._buf)

    @property
    def held_frame(self) -> RadarFrame | None:
        """The frame waiting for the next frame's TLV 1011, if any."""
        return self._held

    def feed(self, chunk: wire.BytesLike) -> list[RadarFrame]:
        """Add bytes; return the frames they complete, in stream order. Never raises on data."""
        buf = self._buf
        buf += chunk
        items: list[Item | Run] = []
        # ``view`` is released before ``buf`` is resized (an exported buffer cannot be).
        with memoryview(buf) as view:
            pos = self._find_frames(buf, view, items)
        del buf[:pos]
        out: list[RadarFrame] = []
        if items:
            self._build(items, out)
        return out

    def _find_frames(
        self, buf: bytearray, view: memoryview, items: list[Item | Run], *, final: bool = False
    ) -> int:
        """Validate the complete frames in ``buf`` into ``items``; return where to cut.

        ``final``: no more bytes will come (``flush``), so a complete frame whose last bytes
        look like the start of a magic word is not waited for.
        """
        n = len(buf)
        pos = 0
        dropped = 0
        max_bytes = self._max
        # What the last call learnt about the incomplete frame it stopped at (now at byte 0):
        # how far the magic search and the TLV check got. Linear time in small feeds.
        cursor, scanned = self._cursor, self._scanned
        self._cursor, self._scanned = {}, 0
        decoded = 0
        bulk_min = self._bulk_min
        bulk_ready = bulk_min is not None and not self._bulk_wait
        index: ChunkIndex | None = None
        while True:
            start = buf.find(_MAGIC, pos)
            if start < 0:
                keep = min(_MAGIC_LEN - 1, n - pos)
                dropped += n - pos - keep
                pos = n - keep
                break
            dropped += start - pos
            pos = start
            if n - start < 16:
                break
            if bulk_ready and bulk_min is not None and n - start >= bulk_min:
                bulk_ready = False  # again after a frame the per-frame path took
                if index is None:
                    index = ChunkIndex(view.tobytes())
                run = decode_run(
                    index,
                    start,
                    max_frame_bytes=max_bytes,
                    layouts=self._layouts if self._layout == "auto" else None,
                    last_frame_number=self._last_frame_number,
                    steps=self._steps,
                    clock=self._clock,
                    frame_period_s=self._frame_period_s,
                    start_s=self._start_s,
                    attach=self._attach,
                )
                if run is not None:
                    self._bulk_backoff = 1
                    self._steps = run.steps
                    self._last_frame_number = run.frame_number
                    items.append(run)
                    decoded += len(run.frames)
                    pos = run.end
                    continue
                self._bulk_wait = self._bulk_backoff
                self._bulk_backoff = min(2 * self._bulk_backoff, 64)
            total = _U32.unpack_from(buf, start + 12)[0]
            if total < _MIN_FRAME_BYTES or total > max_bytes:
                self._reject(
                    FrameDecodeError(
                        f"totalPacketLen {total} outside {_MIN_FRAME_BYTES}..{max_bytes}", 12
                    )
                )
                pos = start + 1
                continue
            end = start + total
            if start:
                cursor, scanned = {}, 0  # a new frame: nothing learnt yet
            # Another magic word inside this frame's extent means the frame was cut short
            # and the next one starts there (a magic word inside real data has odds 2^-64).
            lo = max(start + 1, start + scanned - (_MAGIC_LEN - 1))
            inner = buf.find(_MAGIC, lo, min(n, end + _MAGIC_LEN - 1))
            if not 0 <= inner < end:
                inner = -1
            if n < end:
                if inner >= 0:
                    if inner < end - (wire.PACKET_ALIGN - 1):
                        self._reject(
                            FrameDecodeError(
                                "frame cut short by the next magic word", inner - start
                            )
                        )
                        pos = start + 1
                        continue
                    break  # maybe only padding is missing: decide when complete
                early = check_partial(buf, start, n, total, self._layout, cursor)
                if early is None:
                    self._cursor, self._scanned = cursor, n - start
                    break
                self._reject(early)
                pos = start + 1
                continue
            if (
                inner < 0
                and not final
                and n < end + _MAGIC_LEN - 1
                and _magic_prefix_at_tail(buf, max(start + 1, n - _MAGIC_LEN + 1), end, n)
            ):
                break  # a magic word may be starting inside the frame: wait for more bytes
            data = view[start:end].tobytes()
            try:
                item = self._validate(data)
                if inner >= 0 and content_length(data, item.layout) > inner - start:
                    raise FrameDecodeError("frame cut short by the next magic word", inner - start)
            except FrameDecodeError as error:
                self._reject(error)
                pos = start + 1
                continue
            self._steps = item.steps
            self._last_frame_number = item.frame_number
            items.append(item)
            decoded += 1
            if self._bulk_wait:
                self._bulk_wait -= 1
            else:
                bulk_ready = bulk_min is not None
            # Cut short in its padding only: the frame is whole; resume at the next one.
            pos = end if inner < 0 else inner
        self.bytes_dropped += dropped
        self.frames_decoded += decoded
        return pos

    def flush(self) -> list[RadarFrame]:
        """Release what the stream still holds (call at the end of a stream).

        That is the frame held back for TLV 1011 and a complete frame that was waiting
        because its last bytes look like the start of a magic word (about 1 frame in 4,600
        of a real capture ends so). Bytes of an incomplete frame stay buffered; they are not
        frames yet.
        """
        buf = self._buf
        items: list[Item | Run] = []
        with memoryview(buf) as view:
            pos = self._find_frames(buf, view, items, final=True)
        del buf[:pos]
        out: list[RadarFrame] = []
        if items:
            self._build(items, out)
        held, self._held = self._held, None
        if held is not None:
            out.append(held)
        return out

    # -- internals -------------------------------------------------------------------------

    def _reject(self, error: FrameDecodeError) -> None:
        self.frames_bad += 1
        self.bytes_dropped += 1
        self.last_error = error

    def _validate(self, data: bytes) -> Item:
        """Check one complete candidate frame; nothing is committed yet."""
        cached: str | None = None
        layout: str
        if self._layout == "auto":
            # Frames from one firmware share version and platform: detect once per pair.
            version, platform, frame_number = _VERSION_PLATFORM_FRAME.unpack_from(data, 8)
            key = version << 32 | platform
            cached = self._layouts.get(key)
            if cached is None:
                layout = detect_layout(data)
                if layout != "legacy" and len(self._layouts) < 16:
                    self._layouts[key] = layout
            elif len(data) >= _LEGACY_SIZE and wire.legacy_checksum_ok(data):
                # As decode_frame does: a legacy header first (a 64-byte legacy frame holding
                # only TLV 8 also scans as an empty SDK frame, and its labels were lost).
                layout = "legacy"
            else:
                layout = cached
        else:
            layout = self._layout
            frame_number = _U32.unpack_from(data, 20)[0]
        # Frame-number steps since the first frame (committed once the frame decoded).
        last = self._last_frame_number
        if last is None:
            steps = 0
        else:
            step = (frame_number - last) & 0xFFFFFFFF
            # A radar restart or a wild jump advances one period: time never goes back.
            steps = self._steps + (step if 1 <= step <= 10_000 else 1)
        if self._clock is not None:
            t = self._clock()
        elif self._frame_period_s is not None:
            t = self._start_s + self._frame_period_s * steps
        else:
            t = time.monotonic()
        if layout == "legacy":
            try:
                return self._legacy_item(data, frame_number, steps, t)
            except FrameDecodeError:
                if self._layout != "auto":
                    raise
                layout = "sdk"  # a 1-in-65536 checksum collision on an SDK 3.x frame
        try:
            header, types, found = scan_sdk_frame(data, xwr14xx=layout == "xwr14xx")
        except FrameDecodeError:
            if cached is None or detect_layout(data) != "legacy":
                raise
            # a legacy frame sharing version and platform with the SDK frames seen before
            return self._legacy_item(data, frame_number, steps, t)
        return Item(data, layout, frame_number, steps, t, header, types, found)

    def _legacy_item(self, data: bytes, frame_number: int, steps: int, t: float) -> Item:
        item = Item(data, "legacy", frame_number, steps, t, _NO_HEADER, (), {})
        item.frame = decode_legacy_frame(data, timestamp_s=t, frame_period_s=self._frame_period_s)
        return item

    def _build(self, items: list[Item | Run], out: list[RadarFrame]) -> None:
        """Decode a feed's frames (the per-frame ones together, in one vectorised pass; the
        bulk runs are decoded already) and release them into ``out``."""
        frames: list[RadarFrame] = []
        legacy: list[bool] = []
        #: per frame: its TLV 1011 was dealt with (the frame before it labelled or not)
        done: list[bool] = []
        segment: list[Item] = []
        #: flat index of the first frame -> end of a run whose frames are all tracking ones
        tracking_runs: dict[int, int] = {}
        for entry in [*items, None]:
            if isinstance(entry, Item):
                segment.append(entry)
                continue
            if segment:
                if self._attach:
                    labelled, mismatches = attach_labels(segment)
                    self.index_mismatches += mismatches
                else:
                    labelled = [False] * len(segment)
                built, skipped = build_frames(segment, self._frame_period_s)
                self.tlvs_skipped += skipped
                frames += built
                legacy += [item.layout == "legacy" for item in segment]
                done += labelled
                segment = []
            if entry is not None:
                if frames and self._attach and not legacy[-1]:
                    # the SDK frame before the run takes the run's first TLV 1011
                    frames[-1] = self._label(frames[-1], entry.frames[0])
                    head = [True]
                else:
                    head = [False]
                self.tlvs_skipped += entry.skipped
                self.index_mismatches += entry.mismatches
                kinds = {_STREAM_KIND.get(t) or _stream_kind(t) for t in entry.tlv_tables}
                if kinds == {_TRACKING}:
                    tracking_runs[len(frames)] = len(frames) + len(entry.frames)
                frames += entry.frames
                legacy += [False] * len(entry.frames)
                done += head + [True] * (len(entry.frames) - 1)
        if not self._attach:
            out += frames
            return
        k = 0
        while True:
            # an SDK frame after a run takes its TLV 1011 to the run's last frame (runs are
            # done already: ``index`` skips their frames at C speed)
            try:
                k = done.index(False, k + 1)
            except ValueError:
                break
            if not legacy[k] and not legacy[k - 1]:
                frames[k - 1] = self._label(frames[k - 1], frames[k])
                done[k] = True
        # People-tracking frames wait for the next frame's TLV 1011; others go out at once.
        held = self._held
        tracking = self._tracking
        k = 0
        while k < len(frames):
            frame, is_legacy, is_done = frames[k], legacy[k], done[k]
            end = tracking_runs.get(k)
            if end is not None:
                # a run of tracking frames whose labels are attached: each waits for the next
                if held is not None:
                    out.append(held if is_done else self._label(held, frame))
                out += frames[k : end - 1]
                held = frames[end - 1]
                tracking = True
                k = end
                continue
            k += 1
            types = frame.tlv_types
            kind = _STREAM_KIND.get(types) or _stream_kind(types)
            if kind == _TRACKING or is_legacy:
                tracking = True
            elif kind == _OOB:
                tracking = False
            if not tracking:
                if held is not None:
                    out.append(held)
                    held = None
                out.append(frame)
                continue
            if held is not None:
                out.append(held if is_done else self._label(held, frame))
            held = frame
        self._held = held
        self._tracking = tracking

    def _label(self, prev: RadarFrame, nxt: RadarFrame) -> RadarFrame:
        index = nxt.target_index
        if index is None:
            return prev
        consecutive = ((nxt.frame_number - prev.frame_number) & 0xFFFFFFFF) == 1
        if not consecutive or index.shape[0] != prev.num_points:
            self.index_mismatches += 1
            return prev
        if not prev.num_points:
            return prev
        points = prev.points.copy()
        points["track_id"] = track_ids(index)
        return prev.with_points(points)
