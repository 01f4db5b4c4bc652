"""TI mmWave UART codec: decode and encode frames, frame a byte stream.

Contract entry points (ARCHITECTURE.md): :func:`decode_frame`, :func:`encode_frame`,
:class:`FrameStream`. Formats, units and quirks: ``../shared/docs/radar-facts.md`` §1 and
:mod:`emfall.io.ti.wire`.
"""

from __future__ import annotations

from emfall.io.ti.decode import BytesLike, Layout, decode_frame, detect_layout
from emfall.io.ti.encode import DEMOS, Demo, compress_points, encode_frame
from emfall.io.ti.legacy import decode_legacy_frame, encode_legacy_frame
from emfall.io.ti.stream import FrameStream
from emfall.io.ti.wire import (
    FIRMWARE_UNITS,
    HEADER_SIZE,
    HEADER_XWR14XX_SIZE,
    LEGACY_HEADER_SIZE,
    MAGIC,
    MAX_FRAME_BYTES,
    PACKET_ALIGN,
    PLATFORM_IWR1443,
    PLATFORM_IWR1843,
    PLATFORM_IWR6843,
    TLV_AZIMUTH_STATIC_HEATMAP,
    TLV_COMPRESSED_POINTS,
    TLV_DETECTED_POINTS,
    TLV_NOISE_PROFILE,
    TLV_PRESENCE,
    TLV_RANGE_DOPPLER_HEATMAP,
    TLV_RANGE_PROFILE,
    TLV_SIDE_INFO,
    TLV_STATS,
    TLV_TARGET_HEIGHT,
    TLV_TARGET_INDEX,
    TLV_TARGET_LIST,
    TLV_TEMPERATURE,
    profile_db,
)

__all__ = [
    "DEMOS",
    "FIRMWARE_UNITS",
    "HEADER_SIZE",
    "HEADER_XWR14XX_SIZE",
    "LEGACY_HEADER_SIZE",
    "MAGIC",
    "MAX_FRAME_BYTES",
    "PACKET_ALIGN",
    "PLATFORM_IWR1443",
    "PLATFORM_IWR1843",
    "PLATFORM_IWR6843",
    "TLV_AZIMUTH_STATIC_HEATMAP",
    "TLV_COMPRESSED_POINTS",
    "TLV_DETECTED_POINTS",
    "TLV_NOISE_PROFILE",
    "TLV_PRESENCE",
    "TLV_RANGE_DOPPLER_HEATMAP",
    "TLV_RANGE_PROFILE",
    "TLV_SIDE_INFO",
    "TLV_STATS",
    "TLV_TARGET_HEIGHT",
    "TLV_TARGET_INDEX",
    "TLV_TARGET_LIST",
    "TLV_TEMPERATURE",
    "BytesLike",
    "Demo",
    "FrameStream",
    "Layout",
    "compress_points",
    "decode_frame",
    "decode_legacy_frame",
    "detect_layout",
    "encode_frame",
    "encode_legacy_frame",
    "profile_db",
]
