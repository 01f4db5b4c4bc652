"""Point and target wire layouts shared by the SDK and legacy codecs (both sides import it).

TLV 1020 (and legacy TLV 6) compressed points: a 5 × float32 unit header, then 8 bytes a
point (``wire.COMPRESSED_POINT_DTYPE``); TLV 1010 (and legacy TLV 7) targets, 112 bytes each
(``wire.TARGET_DTYPE``). :func:`compressed_points` / :func:`tracks_from_wire` read them,
:func:`compress_points` / :func:`tracks_to_wire` write them.
"""

from __future__ import annotations

from typing import Final

import numpy as np
from numpy.typing import NDArray

from emfall.io.ti import wire
from emfall.types import POINT_DTYPE, TRACK_DTYPE

__all__ = [
    "compress_points",
    "compressed_points",
    "points_from_compressed",
    "tracks_from_wire",
    "tracks_to_wire",
]

#: One ``POINT_DTYPE`` row with NaN noise and track_id -1 (TLV 1020 carries no noise).
_UNLABELLED_POINT: Final = np.zeros(1, POINT_DTYPE)
_UNLABELLED_POINT["noise"] = np.nan
_UNLABELLED_POINT["track_id"] = -1
_UNLABELLED_POINT.flags.writeable = False

_TRACK_FIELDS: Final = TRACK_DTYPE.names or ()


def compressed_points(data: bytes, off: int, n: int) -> NDArray[np.void]:
    """TLV 1020 payload (5 × float32 units, then ``n`` × 8 B) → ``(n,)`` ``POINT_DTYPE``.

    Spherical → sensor Cartesian {S}: ``x = r·cos(el)·sin(az)``, ``y = r·cos(el)·cos(az)``,
    ``z = r·sin(el)``; SNR ``10·log10(count × unit)`` dB; noise NaN.
    """
    units = np.frombuffer(data, "<f4", 5, off)
    return points_from_compressed(
        np.frombuffer(data, wire.COMPRESSED_POINT_DTYPE, n, off + 20), units
    )


def points_from_compressed(c: NDArray[np.void], units: NDArray[np.float32]) -> NDArray[np.void]:
    """TLV 1020 point records (``wire.COMPRESSED_POINT_DTYPE``) and their 5 float32 units →
    ``POINT_DTYPE`` (as :func:`compressed_points`; the bulk path gathers the records of many
    frames first)."""
    pts = np.repeat(_UNLABELLED_POINT, c.shape[0])  # noise NaN, track_id -1
    # Zero SNR counts give -inf dB; corrupted units (any float32) give inf / NaN. Neither may
    # warn: with warnings as errors that would make FrameStream raise on bad bytes.
    with np.errstate(all="ignore"):
        el = c["elevation"] * units[0]
        az = c["azimuth"] * units[1]
        r = c["range"] * units[3]
        rc = r * np.cos(el)
        # float32 throughout, written straight into the (strided) fields
        np.multiply(rc, np.sin(az), out=pts["x"])
        np.multiply(rc, np.cos(az), out=pts["y"])
        np.multiply(r, np.sin(el), out=pts["z"])
        np.multiply(c["doppler"], units[2], out=pts["doppler"])
        np.multiply(10.0, np.log10(c["snr"] * units[4]), out=pts["snr"])
    return pts


def _byte_spans() -> list[tuple[int, int, int]] | None:
    """``TRACK_DTYPE`` as runs of wire bytes ``(out_start, wire_start, size)``, or ``None``
    when a field changes type between the two layouts."""
    spans: list[tuple[int, int, int]] = []
    for name in _TRACK_FIELDS:
        out_type, out_off = TRACK_DTYPE.fields[name][:2]  # type: ignore[index]
        wire_type, wire_off = wire.TARGET_DTYPE.fields[name][:2]  # type: ignore[index]
        if out_type != wire_type:
            return None
        if (
            spans
            and spans[-1][0] + spans[-1][2] == out_off
            and (spans[-1][1] + spans[-1][2] == wire_off)
        ):
            start, source, size = spans.pop()
            spans.append((start, source, size + out_type.itemsize))
        else:
            spans.append((out_off, wire_off, out_type.itemsize))
    return spans


#: TLV 1010 → ``TRACK_DTYPE`` as two byte copies (tid..az, then confidence).
_TRACK_SPANS: Final = _byte_spans()


def tracks_from_wire(data: bytes, off: int, m: int) -> NDArray[np.void]:
    """TLV 1010 (or legacy 7) payload → ``(m,)`` ``TRACK_DTYPE`` (drops ``ec`` and ``g``)."""
    out = np.empty(m, TRACK_DTYPE)
    if _TRACK_SPANS is None:
        raw = np.frombuffer(data, wire.TARGET_DTYPE, m, off)
        for name in _TRACK_FIELDS:
            out[name] = raw[name]
        return out
    size = wire.TARGET_DTYPE.itemsize
    raw_bytes = np.frombuffer(data, np.uint8, m * size, off).reshape(m, size)
    out_bytes = out.view(np.uint8).reshape(m, TRACK_DTYPE.itemsize)
    for start, source, length in _TRACK_SPANS:  # the same bytes, field by field
        out_bytes[:, start : start + length] = raw_bytes[:, source : source + length]
    return out


def compress_points(
    points: NDArray[np.void],
    units: tuple[float, float, float, float, float] = wire.FIRMWARE_UNITS,
) -> bytes:
    """``POINT_DTYPE`` points (sensor frame) → TLV 1020 payload (unit header + 8 B a point).

    Cartesian → spherical: ``r = |p|``, ``az = atan2(x, y)``, ``el = asin(z / r)`` (0 at
    ``r = 0``); SNR dB → linear ``10^(snr/10)``. Each value is divided by its float32 unit,
    rounded to the nearest integer and clipped to the field's range.
    """
    u = np.asarray(units, dtype="<f4")
    uf = u.astype(np.float64)
    x = points["x"].astype(np.float64)
    y = points["y"].astype(np.float64)
    z = points["z"].astype(np.float64)
    r = np.sqrt(x * x + y * y + z * z)
    sin_el = np.divide(z, r, out=np.zeros_like(r), where=r > 0)
    el = np.arcsin(np.clip(sin_el, -1.0, 1.0))
    az = np.arctan2(x, y)
    with np.errstate(over="ignore"):
        snr_lin = np.power(10.0, points["snr"].astype(np.float64) / 10.0)
    c = np.empty(points.shape[0], wire.COMPRESSED_POINT_DTYPE)
    c["elevation"] = _quantise(el, uf[0], -128, 127)
    c["azimuth"] = _quantise(az, uf[1], -128, 127)
    c["doppler"] = _quantise(points["doppler"].astype(np.float64), uf[2], -32768, 32767)
    c["range"] = _quantise(r, uf[3], 0, 65535)
    c["snr"] = _quantise(snr_lin, uf[4], 0, 65535)
    return u.tobytes() + c.tobytes()


def _quantise(values: NDArray[np.float64], unit: float, lo: int, hi: int) -> NDArray[np.int64]:
    scaled = np.nan_to_num(values / unit, nan=0.0, posinf=hi, neginf=lo)
    return np.clip(np.rint(scaled), lo, hi).astype(np.int64)


def tracks_to_wire(tracks: NDArray[np.void]) -> bytes:
    """``TRACK_DTYPE`` rows → TLV 1010 payload (112 B a target; matrix and gain zero)."""
    raw = np.zeros(tracks.shape[0], wire.TARGET_DTYPE)
    for name in tracks.dtype.names or ():
        raw[name] = tracks[name]
    return raw.tobytes()
