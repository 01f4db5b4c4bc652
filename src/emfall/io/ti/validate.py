"""Framing checks of SDK 3.x (and xWR1443) frames: header, TLV table, element counts.

:func:`parse_sdk_frame` and :func:`check_sdk_tlvs` are the reference checks: they raise
:class:`~emfall.errors.FrameDecodeError` with the byte offset of the first inconsistency.
:func:`scan_sdk_frame` is the hot path used by the decoder and ``FrameStream``: one pass over
the header and TLV table that accepts only frames both reference checks accept (and returns
what they would); on any doubt it runs the reference checks, so the error raised — message,
offset and which inconsistency is reported first — is always theirs.
"""

from __future__ import annotations

import struct
from typing import Final, Literal

from emfall.errors import FrameDecodeError
from emfall.io.ti import wire
from emfall.types import HEIGHT_DTYPE

__all__ = [
    "SIZE_RULES",
    "Found",
    "Header",
    "PartialCursor",
    "Tlvs",
    "check_partial",
    "check_sdk_tlvs",
    "content_length",
    "detect_layout",
    "parse_sdk_frame",
    "scan_sdk_frame",
]

_HEADER: Final = struct.Struct("<8s8I")
_HEADER14: Final = struct.Struct("<8s7I")
_TLV: Final = struct.Struct("<II")
_U32: Final = struct.Struct("<I")

#: Header fields ``(version, total, platform, frame_number, time_cpu_cycles,
#: num_detected_obj, num_tlvs, subframe_number)``.
Header = tuple[int, int, int, int, int, int, int, int]
#: ``[(type, payload_offset, payload_length)]`` in wire order.
Tlvs = list[tuple[int, int, int]]
#: ``{type: (payload_offset, payload_length)}`` of a validated frame (wire order).
Found = dict[int, tuple[int, int]]

_FIXED_SIZES: Final = {
    wire.TLV_STATS: wire.STATS_DTYPE.itemsize,
    wire.TLV_TEMPERATURE: wire.TEMPERATURE_WIRE_DTYPE.itemsize,
    wire.TLV_PRESENCE: 4,
}
_ROW_SIZES: Final = {
    wire.TLV_TARGET_LIST: wire.TARGET_DTYPE.itemsize,
    wire.TLV_TARGET_HEIGHT: HEIGHT_DTYPE.itemsize,
}
#: ``check_sdk_tlvs``'s size rules other than TLV 1 / 7 as ``type: (lo, step)``: a payload
#: length is valid iff ``length >= lo`` and ``(length - lo) % step == 0``. A step beyond any
#: uint32 length makes a fixed size.
_FIXED_STEP: Final[int] = 1 << 33
SIZE_RULES: Final[dict[int, tuple[int, int]]] = {
    wire.TLV_COMPRESSED_POINTS: (20, 8),
    wire.TLV_RANGE_PROFILE: (0, 2),
    wire.TLV_NOISE_PROFILE: (0, 2),
    **{t: (size, _FIXED_STEP) for t, size in _FIXED_SIZES.items()},
    **{t: (0, size) for t, size in _ROW_SIZES.items()},
}


def detect_layout(buf: wire.BytesLike) -> Literal["sdk", "xwr14xx", "legacy"]:
    """Guess the header layout of a frame that starts with the magic word.

    Parameters
    ----------
    buf
        At least the first 48 bytes of the frame (fewer bytes give ``"sdk"`` or
        ``"xwr14xx"``).
    """
    mv = memoryview(buf)
    if len(mv) >= 20 and _U32.unpack_from(mv, 16)[0] == wire.PLATFORM_IWR1443:
        return "xwr14xx"
    if len(mv) >= wire.LEGACY_HEADER_SIZE and wire.legacy_checksum_ok(
        mv[: wire.LEGACY_HEADER_SIZE]
    ):
        return "legacy"
    return "sdk"


#: Where :func:`check_partial` stopped in an incomplete frame, per header layout: the offset
#: of the next TLV header from the frame start and the TLVs checked so far.
PartialCursor = dict[str, tuple[int, int]]


def check_partial(
    buf: bytearray,
    start: int,
    n: int,
    total: int,
    layout_setting: str,
    cursor: PartialCursor | None = None,
) -> FrameDecodeError | None:
    """Validate the part of an incomplete frame that has arrived.

    ``layout_setting`` is ``FrameStream``'s ``layout``. Rejecting a fake header early
    (garbage that happens to hold the magic word) means the real frame behind it comes out as
    soon as it is complete, instead of after ``totalPacketLen`` bytes of waiting.
    ``cursor`` (empty for a new frame, then passed again with the same frame) makes the next
    call resume where this one stopped, so feeding a frame in many small chunks costs time
    linear in its size, not in its size times the number of chunks.
    """
    if n - start < wire.LEGACY_HEADER_SIZE:
        return None
    head = bytes(buf[start : start + wire.LEGACY_HEADER_SIZE])
    layout = detect_layout(head) if layout_setting == "auto" else layout_setting
    cursor = {} if cursor is None else cursor
    error = _check_partial_as(buf, head, start, n, total, layout, cursor)
    if error is not None and layout_setting == "auto" and layout == "legacy":
        # About 1 SDK frame in 65,536 passes the legacy checksum by chance: as for whole
        # frames, the frame is bad only when the SDK reading fails too.
        return _check_partial_as(buf, head, start, n, total, "sdk", cursor)
    return error


def _check_partial_as(
    buf: bytearray,
    head: bytes,
    start: int,
    n: int,
    total: int,
    layout: str,
    cursor: PartialCursor,
) -> FrameDecodeError | None:
    """:func:`check_partial` for one header layout."""
    if layout == "legacy":
        num_tlvs = struct.unpack_from("<H", head, 44)[0]
        header_size = wire.LEGACY_HEADER_SIZE
        includes_header = True
    else:
        if total % wire.PACKET_ALIGN:
            return FrameDecodeError(
                f"totalPacketLen {total} is not a multiple of {wire.PACKET_ALIGN}", 12
            )
        num_tlvs = _U32.unpack_from(head, 32)[0]
        header_size = wire.HEADER_XWR14XX_SIZE if layout == "xwr14xx" else wire.HEADER_SIZE
        includes_header = False
    if header_size + wire.TLV_HEADER_SIZE * num_tlvs > total:
        return FrameDecodeError(f"{num_tlvs} TLV headers do not fit in totalPacketLen {total}", 32)
    offset, done = cursor.get(layout, (header_size, 0))
    pos = start + offset
    end = start + total
    for i in range(done, num_tlvs):
        if pos + wire.TLV_HEADER_SIZE > n:
            cursor[layout] = (pos - start, i)
            return None
        tlv_type, length = _TLV.unpack_from(buf, pos)
        size = length if includes_header else wire.TLV_HEADER_SIZE + length
        if size < wire.TLV_HEADER_SIZE or pos + size > end:
            return FrameDecodeError(
                f"TLV {tlv_type} declares {length} bytes past the frame end", pos - start + 8
            )
        pos += size
    cursor[layout] = (pos - start, num_tlvs)
    return None


def content_length(data: bytes, layout: str) -> int:
    """Bytes of header plus TLVs (without padding) of a frame that decoded with ``layout``."""
    if layout == "legacy":
        pos = wire.LEGACY_HEADER_SIZE
        for _ in range(struct.unpack_from("<H", data, 44)[0]):
            pos += _TLV.unpack_from(data, pos)[1]
        return pos
    pos = wire.HEADER_XWR14XX_SIZE if layout == "xwr14xx" else wire.HEADER_SIZE
    for _ in range(_U32.unpack_from(data, 32)[0]):
        pos += wire.TLV_HEADER_SIZE + _TLV.unpack_from(data, pos)[1]
    return pos


def check_magic(data: bytes) -> None:
    """Raise unless ``data`` starts with the magic word."""
    if data[:8] != wire.MAGIC:
        raise FrameDecodeError(
            f"bad magic word: expected {wire.MAGIC.hex()}, got {data[:8].hex() or 'nothing'}", 0
        )


def _check_total(data: bytes, total: int, header_size: int) -> None:
    if total < header_size:
        raise FrameDecodeError(
            f"totalPacketLen {total} is smaller than the {header_size}-byte header", 12
        )
    if total != len(data):
        raise FrameDecodeError(
            f"totalPacketLen declares {total} bytes; the buffer holds {len(data)}", 12
        )


def _unpack_header(data: bytes, xwr14xx: bool) -> Header:
    if xwr14xx:
        _, *fields = _HEADER14.unpack_from(data, 0)
        return (*fields, 0)
    return _HEADER.unpack_from(data, 0)[1:]


def parse_sdk_frame(data: bytes, *, xwr14xx: bool = False) -> tuple[Header, Tlvs]:
    """Validate an SDK 3.x (or xWR1443) frame's framing and list its TLVs.

    Returns the header fields and ``[(type, payload_offset, payload_length)]`` in wire order.
    Element counts inside the TLVs are checked by :func:`check_sdk_tlvs`.
    """
    check_magic(data)
    header_size = wire.HEADER_XWR14XX_SIZE if xwr14xx else wire.HEADER_SIZE
    if len(data) < header_size:
        raise FrameDecodeError(
            f"frame header needs {header_size} bytes; the buffer holds {len(data)}", len(data)
        )
    header = _unpack_header(data, xwr14xx)
    total = header[1]
    _check_total(data, total, header_size)
    if total % wire.PACKET_ALIGN:
        raise FrameDecodeError(
            f"totalPacketLen {total} is not a multiple of {wire.PACKET_ALIGN}", 12
        )
    num_tlvs = header[6]
    tlvs: Tlvs = []
    pos = header_size
    for i in range(num_tlvs):
        if pos + wire.TLV_HEADER_SIZE > total:
            raise FrameDecodeError(
                f"TLV header {i + 1} of {num_tlvs} runs past the frame end ({total} bytes)", pos
            )
        tlv_type, length = _TLV.unpack_from(data, pos)
        pos += wire.TLV_HEADER_SIZE
        if pos + length > total:
            raise FrameDecodeError(
                f"TLV {tlv_type} declares {length} bytes past the frame end "
                f"({pos + length} > {total})",
                pos,
            )
        tlvs.append((tlv_type, pos, length))
        pos += length
    if wire.align_up(pos) != total:
        raise FrameDecodeError(
            f"header and TLVs end at byte {pos}, padded to {wire.align_up(pos)}; "
            f"totalPacketLen says {total}",
            12,
        )
    return header, tlvs


def _size_error(tlv_type: int, length: int, expected: str, offset: int) -> FrameDecodeError:
    return FrameDecodeError(f"TLV {tlv_type} holds {length} bytes; expected {expected}", offset - 8)


def check_sdk_tlvs(header: Header, tlvs: Tlvs) -> Found:
    """Check repeats and element counts of the TLVs listed by :func:`parse_sdk_frame`.

    Returns ``{type: (payload_offset, payload_length)}``; after this, building the frame
    cannot fail.
    """
    num_obj = header[5]
    found: Found = {}
    for tlv_type, off, length in tlvs:
        if tlv_type in found:
            raise FrameDecodeError(f"TLV {tlv_type} appears twice", off - 8)
        found[tlv_type] = (off, length)
    for tlv_type, (off, length) in found.items():
        if tlv_type == wire.TLV_DETECTED_POINTS:
            if length != 16 * num_obj:
                raise _size_error(
                    tlv_type, length, f"16 bytes × numDetectedObj {num_obj} = {16 * num_obj}", off
                )
        elif tlv_type == wire.TLV_SIDE_INFO:
            if wire.TLV_DETECTED_POINTS not in found:
                if length:
                    raise FrameDecodeError(
                        f"TLV 7 holds {length} bytes of side info but the frame has no TLV 1",
                        off - 8,
                    )
            elif length != 4 * num_obj:
                raise _size_error(
                    tlv_type, length, f"4 bytes × numDetectedObj {num_obj} = {4 * num_obj}", off
                )
        elif tlv_type == wire.TLV_COMPRESSED_POINTS:
            if length < 20 or (length - 20) % 8:
                raise _size_error(tlv_type, length, "20 + 8 × N", off)
        elif tlv_type in (wire.TLV_RANGE_PROFILE, wire.TLV_NOISE_PROFILE):
            if length % 2:
                raise _size_error(tlv_type, length, "an even number (uint16 bins)", off)
        elif tlv_type in _FIXED_SIZES:
            if length != _FIXED_SIZES[tlv_type]:
                raise _size_error(tlv_type, length, str(_FIXED_SIZES[tlv_type]), off)
        elif tlv_type in _ROW_SIZES and length % _ROW_SIZES[tlv_type]:
            raise _size_error(tlv_type, length, f"a multiple of {_ROW_SIZES[tlv_type]}", off)
    return found


def scan_sdk_frame(data: bytes, *, xwr14xx: bool = False) -> tuple[Header, tuple[int, ...], Found]:
    """:func:`parse_sdk_frame` then :func:`check_sdk_tlvs` in one pass.

    Returns the header, the TLV types in wire order and ``{type: (offset, length)}``.
    Accepts exactly the frames the reference checks accept; anything else is handed to them,
    so the ``FrameDecodeError`` raised is theirs.
    """
    header_size = _HEADER14_SIZE if xwr14xx else _HEADER_SIZE
    total = len(data)
    if total >= header_size and data.startswith(_MAGIC):
        header = _unpack_header(data, xwr14xx)
        if header[1] == total and not total & _ALIGN_MASK:
            found = _scan_tlvs(data, header_size, header[6], total)
            if found is not None and (
                (_T_POINTS not in found and _T_SIDE not in found)
                or _oob_counts_ok(found, header[5])
            ):
                return header, tuple(found), found
    header, tlvs = parse_sdk_frame(data, xwr14xx=xwr14xx)
    found = check_sdk_tlvs(header, tlvs)
    return header, tuple(t for t, _, _ in tlvs), found


_MAGIC: Final = wire.MAGIC
_HEADER_SIZE: Final = wire.HEADER_SIZE
_HEADER14_SIZE: Final = wire.HEADER_XWR14XX_SIZE
_ALIGN_MASK: Final = wire.PACKET_ALIGN - 1
_T_POINTS: Final = wire.TLV_DETECTED_POINTS
_T_SIDE: Final = wire.TLV_SIDE_INFO


def _scan_tlvs(data: bytes, pos: int, num_tlvs: int, total: int) -> Found | None:
    """The TLV table if it is well formed and every size rule holds, else ``None``."""
    if pos + 8 * num_tlvs > total:  # 8-byte TLV headers
        return None
    found: Found = {}
    rules = SIZE_RULES
    unpack = _TLV.unpack_from
    try:
        for _ in range(num_tlvs):
            # ``data`` is exactly ``total`` bytes: a TLV header past its end raises.
            tlv_type, length = unpack(data, pos)
            pos += 8
            found[tlv_type] = (pos, length)
            pos += length
            rule = rules.get(tlv_type)
            if rule is not None and (length < rule[0] or (length - rule[0]) % rule[1]):
                return None
    except struct.error:
        return None
    # a repeated type overwrote its first entry: fewer entries than TLVs
    if len(found) != num_tlvs or pos > total or (pos + _ALIGN_MASK) & ~_ALIGN_MASK != total:
        return None
    return found


def _oob_counts_ok(found: Found, num_obj: int) -> bool:
    """TLV 1 holds ``16 × numDetectedObj`` bytes and TLV 7 ``4 ×`` (nothing without TLV 1)."""
    points = found.get(wire.TLV_DETECTED_POINTS)
    if points is not None and points[1] != 16 * num_obj:
        return False
    side = found.get(wire.TLV_SIDE_INFO)
    return side is None or side[1] == (0 if points is None else 4 * num_obj)
