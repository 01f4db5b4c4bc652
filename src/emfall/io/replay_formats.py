"""Replay, the file side: format detection, raw TI capture timing and TI gtrack vectors.

The formats and their layouts are described in :mod:`emfall.io.replay`, whose
:class:`~emfall.io.replay.ReplaySource` drives these readers.
"""

from __future__ import annotations

import struct
from collections.abc import Iterator
from dataclasses import replace
from pathlib import Path
from typing import IO, Any, Literal

import numpy as np

from emfall.errors import FileFormatError
from emfall.geometry import spherical_to_cartesian
from emfall.types import POINT_DTYPE, TRACK_DTYPE, RadarFrame, empty_points, empty_tracks

__all__ = [
    "DEFAULT_TI_FRAME_PERIOD_S",
    "GTRACK_FRAME_PERIOD_S",
    "MCAP_MAGIC",
    "TI_CPU_CLOCK_HZ",
    "TI_MAGIC",
    "CaptureClock",
    "SourceFormat",
    "detect_format",
    "gtrack_frames",
    "open_recording",
    "read_all",
    "zero_clock",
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
    """The format of ``path`` from its content (see :mod:`emfall.io.replay`).

    Raises
    ------
    FileFormatError
        When the file is empty or in none of the supported formats.
    OSError
        When the file cannot be read (missing, permission).
    """
    path = Path(path)
    with open_recording(path) as f:
        head = f.read(_SNIFF_BYTES)
    return _detect(path, head)


def open_recording(path: Path) -> IO[bytes]:
    """``path`` opened for binary reading; a directory or unreadable file is a FileFormatError."""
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
# raw TI capture timing


def zero_clock() -> float:
    """A ``FrameStream`` clock for captures without wall time (``CaptureClock`` stamps)."""
    return 0.0


class CaptureClock:
    """Timestamps for a raw TI capture, which records no wall time.

    With an explicit frame period, frame k is at ``period × (frame-number steps)``. Without,
    out-of-box frames use the header's ``timeCpuCycles`` at ``TI_CPU_CLOCK_HZ`` (the 200 MHz
    MSS clock; the counter wraps every 21.5 s, so steps are taken modulo 2**32), and frames
    without it (3D People Tracking sends 0) ``default_period_s`` per frame step
    (``DEFAULT_TI_FRAME_PERIOD_S`` when ``None``; a config's ``radar.frame_period_s``). The
    first frame is at 0 s.
    """

    def __init__(self, frame_period_s: float | None, default_period_s: float | None = None) -> None:
        self._period = frame_period_s
        self._default = default_period_s or DEFAULT_TI_FRAME_PERIOD_S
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
                self._t += step * (self._period or self._default)
        self._last_number = frame.frame_number
        self._last_cycles = cycles
        return replace(frame, timestamp_s=self._t, frame_period_s=self._period)


# ---------------------------------------------------------------------------------------
# gtrack vectors


def read_all(path: Path) -> bytes:
    """The whole content of ``path`` (errors as :func:`open_recording`)."""
    with open_recording(path) as f:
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


def gtrack_frames(path: Path, data: bytes) -> Iterator[RadarFrame]:
    """The frames of TI gtrack vectors ``data`` (the content of ``path``, named in errors).

    Raises
    ------
    FileFormatError
        When the frame or TLV structure is broken or fits neither record layout.
    """
    layout_3d = _gtrack_layout_is_3d(path, data)
    points_dtype = _GTRACK_POINTS_3D if layout_3d else _GTRACK_POINTS_2D
    targets_dtype = _GTRACK_TARGETS_3D if layout_3d else _GTRACK_TARGETS_2D
    for frame_num, tlvs in _walk_gtrack(path, data):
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
