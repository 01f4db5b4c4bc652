"""Decode one TI UART frame into a :class:`~emfall.types.RadarFrame`.

Three header layouts are understood (``layout=``):

``"sdk"``
    the 40-byte mmWave SDK 3.x header of the out-of-box demo and of Radar Toolbox 3D People
    Tracking; TLV ``length`` counts the payload only; packets padded to 32 bytes.
``"xwr14xx"``
    the 36-byte xWR1443 header (no ``subFrameNumber``), same TLVs and padding. Its TLV 1 is
    read in the SDK 3.x float layout (x, y, z, doppler).
``"legacy"``
    the 48-byte Industrial Toolbox 4.x 3D People Counting header with a uint16 checksum;
    TLV ``length`` includes the 8-byte TLV header (see :mod:`emfall.io.ti.legacy`).
``"auto"`` (default)
    ``xwr14xx`` when the platform field says 0xA1443, ``legacy`` when the 48-byte header
    checksum holds and the legacy parse succeeds, ``sdk`` otherwise.

Every inconsistency raises :class:`~emfall.errors.FrameDecodeError` with the byte offset in
the frame. Padding bytes are never inspected (real SDK 3.3 output leaves them non-zero).
Payloads are read with ``np.frombuffer`` and structured dtypes; there is no per-point Python
loop. The decoder has no clock: ``timestamp_s`` is whatever the caller passes.
"""

from __future__ import annotations

import struct
from typing import Final, Literal

import numpy as np
from numpy.typing import NDArray

from emfall.errors import FrameDecodeError
from emfall.io.ti import wire
from emfall.types import (
    HEIGHT_DTYPE,
    POINT_DTYPE,
    TRACK_DTYPE,
    RadarFrame,
    empty_heights,
    empty_points,
    empty_tracks,
)

__all__ = ["BytesLike", "Layout", "content_length", "decode_frame", "detect_layout"]

#: What the decoder accepts as a frame buffer.
BytesLike = bytes | bytearray | memoryview

Layout = Literal["auto", "sdk", "xwr14xx", "legacy"]
_LAYOUTS: Final = ("auto", "sdk", "xwr14xx", "legacy")

_HEADER: Final = struct.Struct("<8s8I")
_HEADER14: Final = struct.Struct("<8s7I")
_TLV: Final = struct.Struct("<II")
_U32: Final = struct.Struct("<I")

#: Header fields ``(version, total, platform, frame_number, time_cpu_cycles,
#: num_detected_obj, num_tlvs, subframe_number)`` and ``[(type, payload_offset, length)]``.
_Header = tuple[int, int, int, int, int, int, int, int]
_Tlvs = list[tuple[int, int, int]]

_TRACK_FIELDS: Final = TRACK_DTYPE.names or ()


def detect_layout(buf: BytesLike) -> Literal["sdk", "xwr14xx", "legacy"]:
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
    if len(mv) >= wire.LEGACY_HEADER_SIZE:
        from emfall.io.ti.legacy import legacy_checksum_ok

        if legacy_checksum_ok(mv[: wire.LEGACY_HEADER_SIZE]):
            return "legacy"
    return "sdk"


def decode_frame(
    buf: BytesLike,
    *,
    timestamp_s: float = 0.0,
    frame_period_s: float | None = None,
    layout: Layout = "auto",
) -> RadarFrame:
    """Decode exactly one TI UART frame (magic word first, padding included).

    Parameters
    ----------
    buf
        The frame's bytes, ``totalPacketLen`` long.
    timestamp_s
        Stored as ``RadarFrame.timestamp_s`` (the decoder has no clock).
    frame_period_s
        Stored as ``RadarFrame.frame_period_s``.
    layout
        Header layout, see the module docstring.

    Returns
    -------
    RadarFrame
        Points in the sensor frame {S}. For TLV 1020 the spherical values are converted with
        ``x = r·cos(el)·sin(az)``, ``y = r·cos(el)·cos(az)``, ``z = r·sin(el)``, SNR to
        ``10·log10(linear)`` dB (``-inf`` for a zero SNR count) and ``noise`` is NaN.
        ``track_id`` is -1 (TLV 1011 labels the *previous* frame's points; ``FrameStream``
        attaches it). Skipped TLV types are counted in ``unknown_tlvs``.

    Raises
    ------
    FrameDecodeError
        On any inconsistency, with the byte offset in the frame.
    """
    if layout not in _LAYOUTS:
        raise ValueError(f"layout must be one of {_LAYOUTS}; got {layout!r}")
    data = bytes(buf)
    if layout == "auto":
        _check_magic(data)
        layout = detect_layout(data)
        if layout == "legacy":
            from emfall.io.ti.legacy import decode_legacy_frame

            try:
                return decode_legacy_frame(
                    data, timestamp_s=timestamp_s, frame_period_s=frame_period_s
                )
            except FrameDecodeError:
                layout = "sdk"  # a 1-in-65536 checksum collision: read it as SDK 3.x
    if layout == "legacy":
        from emfall.io.ti.legacy import decode_legacy_frame

        return decode_legacy_frame(data, timestamp_s=timestamp_s, frame_period_s=frame_period_s)
    header, tlvs = parse_sdk_frame(data, xwr14xx=layout == "xwr14xx")
    found = check_sdk_tlvs(header, tlvs)
    return build_sdk_frame(data, header, tlvs, found, timestamp_s, frame_period_s)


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


def _check_magic(data: bytes) -> None:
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


def parse_sdk_frame(data: bytes, *, xwr14xx: bool = False) -> tuple[_Header, _Tlvs]:
    """Validate an SDK 3.x (or xWR1443) frame's framing and list its TLVs.

    Returns the header fields and ``[(type, payload_offset, payload_length)]`` in wire order.
    Element counts inside the TLVs are checked by :func:`build_sdk_frame`.
    """
    _check_magic(data)
    header_size = wire.HEADER_XWR14XX_SIZE if xwr14xx else wire.HEADER_SIZE
    if len(data) < header_size:
        raise FrameDecodeError(
            f"frame header needs {header_size} bytes; the buffer holds {len(data)}", len(data)
        )
    header: _Header
    if xwr14xx:
        _, *fields = _HEADER14.unpack_from(data, 0)
        header = (*fields, 0)
    else:
        _, *fields = _HEADER.unpack_from(data, 0)
        header = tuple(fields)
    total = header[1]
    _check_total(data, total, header_size)
    if total % wire.PACKET_ALIGN:
        raise FrameDecodeError(
            f"totalPacketLen {total} is not a multiple of {wire.PACKET_ALIGN}", 12
        )
    num_tlvs = header[6]
    tlvs: _Tlvs = []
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


def oob_points(data: bytes, off: int, n: int, side_off: int | None) -> NDArray[np.void]:
    """TLV 1 (+ optional TLV 7) payloads → ``(n,)`` ``POINT_DTYPE`` (snr/noise NaN w/o TLV 7)."""
    raw = np.frombuffer(data, wire.OOB_POINT_DTYPE, n, off)
    pts = np.empty(n, POINT_DTYPE)
    pts["x"] = raw["x"]
    pts["y"] = raw["y"]
    pts["z"] = raw["z"]
    pts["doppler"] = raw["doppler"]
    if side_off is None:
        pts["snr"] = np.nan
        pts["noise"] = np.nan
    else:
        side = np.frombuffer(data, wire.SIDE_INFO_DTYPE, n, side_off)
        pts["snr"] = side["snr"] * np.float32(wire.SIDE_INFO_UNIT_DB)
        pts["noise"] = side["noise"] * np.float32(wire.SIDE_INFO_UNIT_DB)
    pts["track_id"] = -1
    return pts


def compressed_points(data: bytes, off: int, n: int) -> NDArray[np.void]:
    """TLV 1020 payload (5 × float32 units, then ``n`` × 8 B) → ``(n,)`` ``POINT_DTYPE``.

    Spherical → sensor Cartesian {S}: ``x = r·cos(el)·sin(az)``, ``y = r·cos(el)·cos(az)``,
    ``z = r·sin(el)``; SNR ``10·log10(count × unit)`` dB; noise NaN.
    """
    units = np.frombuffer(data, "<f4", 5, off)
    c = np.frombuffer(data, wire.COMPRESSED_POINT_DTYPE, n, off + 20)
    el = c["elevation"] * units[0]
    az = c["azimuth"] * units[1]
    r = c["range"] * units[3]
    rc = r * np.cos(el)
    pts = np.empty(n, POINT_DTYPE)
    pts["x"] = rc * np.sin(az)
    pts["y"] = rc * np.cos(az)
    pts["z"] = r * np.sin(el)
    pts["doppler"] = c["doppler"] * units[2]
    with np.errstate(divide="ignore"):
        pts["snr"] = 10.0 * np.log10(c["snr"] * units[4])
    pts["noise"] = np.nan
    pts["track_id"] = -1
    return pts


def tracks_from_wire(data: bytes, off: int, m: int) -> NDArray[np.void]:
    """TLV 1010 (or legacy 7) payload → ``(m,)`` ``TRACK_DTYPE`` (drops ``ec`` and ``g``)."""
    raw = np.frombuffer(data, wire.TARGET_DTYPE, m, off)
    out = np.empty(m, TRACK_DTYPE)
    for name in _TRACK_FIELDS:
        out[name] = raw[name]
    return out


#: ``{type: (payload_offset, payload_length)}`` of a validated frame.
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


def check_sdk_tlvs(header: _Header, tlvs: _Tlvs) -> Found:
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


def sdk_point_count(header: _Header, found: Found) -> int:
    """Number of points a validated frame carries (TLV 1 or TLV 1020)."""
    if wire.TLV_DETECTED_POINTS in found:
        return header[5]
    cp = found.get(wire.TLV_COMPRESSED_POINTS)
    return 0 if cp is None else (cp[1] - 20) // 8


def build_sdk_frame(
    data: bytes,
    header: _Header,
    tlvs: _Tlvs,
    found: Found,
    timestamp_s: float,
    frame_period_s: float | None,
    points: NDArray[np.void] | None = None,
    tracks: NDArray[np.void] | None = None,
) -> RadarFrame:
    """Turn a frame validated by :func:`parse_sdk_frame` and :func:`check_sdk_tlvs` into a
    ``RadarFrame``. ``points`` / ``tracks`` (already decoded, e.g. in a batch) replace
    TLV 1 / 1020 and TLV 1010."""
    version, _, platform, frame_number, cycles, num_obj, _, subframe = header
    decode_tracks = tracks is None
    if tracks is None:
        tracks = empty_tracks()
    heights = empty_heights()
    presence: int | None = None
    target_index: NDArray[np.uint8] | None = None
    range_profile: NDArray[np.uint16] | None = None
    noise_profile: NDArray[np.uint16] | None = None
    stats: NDArray[np.void] | None = None
    temperature: NDArray[np.void] | None = None
    unknown = 0
    decode_points = points is None
    for tlv_type, (off, length) in found.items():
        if tlv_type == wire.TLV_DETECTED_POINTS:
            if decode_points and num_obj:
                side = found.get(wire.TLV_SIDE_INFO)
                points = oob_points(data, off, num_obj, None if side is None else side[0])
        elif tlv_type == wire.TLV_SIDE_INFO:
            pass
        elif tlv_type == wire.TLV_COMPRESSED_POINTS:
            if decode_points and length > 20:
                points = compressed_points(data, off, (length - 20) // 8)
        elif tlv_type in (wire.TLV_RANGE_PROFILE, wire.TLV_NOISE_PROFILE):
            profile = np.frombuffer(data, "<u2", length // 2, off).copy()
            if tlv_type == wire.TLV_RANGE_PROFILE:
                range_profile = profile
            else:
                noise_profile = profile
        elif tlv_type == wire.TLV_STATS:
            stats = np.frombuffer(data, wire.STATS_DTYPE, 1, off).copy()
        elif tlv_type == wire.TLV_TEMPERATURE:
            temperature = np.frombuffer(data, wire.TEMPERATURE_WIRE_DTYPE, 1, off).copy()
        elif tlv_type == wire.TLV_TARGET_LIST:
            if decode_tracks:
                tracks = tracks_from_wire(data, off, length // wire.TARGET_DTYPE.itemsize)
        elif tlv_type == wire.TLV_TARGET_INDEX:
            target_index = np.frombuffer(data, np.uint8, length, off).copy()
        elif tlv_type == wire.TLV_TARGET_HEIGHT:
            heights = np.frombuffer(data, HEIGHT_DTYPE, length // HEIGHT_DTYPE.itemsize, off)
            heights = heights.copy()
        elif tlv_type == wire.TLV_PRESENCE:
            presence = _U32.unpack_from(data, off)[0]
        else:
            unknown += 1

    return RadarFrame(
        frame_number=frame_number,
        timestamp_s=timestamp_s,
        points=empty_points() if points is None else points,
        tracks=tracks,
        heights=heights,
        presence=presence,
        frame_period_s=frame_period_s,
        target_index=target_index,
        platform=platform,
        version=version,
        tlv_types=tuple(t for t, _, _ in tlvs),
        range_profile=range_profile,
        noise_profile=noise_profile,
        stats=stats,
        temperature=temperature,
        time_cpu_cycles=cycles,
        subframe_number=subframe,
        unknown_tlvs=unknown,
    )
