"""Inputs for fuzzing: real-format TI frames and the mutations applied to them.

Shared by the bounded CI tests (``tests/fuzz/``) and the long campaign
(``benchmarks/fuzz.py``, which puts this folder on ``sys.path``). Every mutation draws from an
explicit ``np.random.Generator``: the same seed gives the same inputs.
"""

from __future__ import annotations

import struct
from collections.abc import Iterator

import numpy as np

from emfall.io.ti import encode_frame
from emfall.types import HEIGHT_DTYPE, POINT_DTYPE, TRACK_DTYPE, RadarFrame

DEMOS = ("oob", "3dpt", "xwr14xx", "legacy")

#: Byte offsets of the count and length fields of an SDK 3.x header: totalPacketLen,
#: numDetectedObj, numTLVs (the xWR1443 and legacy headers put theirs at 12 and 28 / 44).
COUNT_FIELDS = (12, 28, 32)


def valid_frame(rng: np.random.Generator, number: int, demo: str, max_points: int = 30) -> bytes:
    """One valid frame of ``demo`` with 0..``max_points`` points (and tracks, heights,
    presence and TLV 1011 labels on the tracking layouts)."""
    n = int(rng.integers(0, max_points + 1))
    pts = np.zeros(n, POINT_DTYPE)
    pts["x"] = rng.uniform(-3, 3, n)
    pts["y"] = rng.uniform(0.3, 7, n)
    pts["z"] = rng.uniform(-1, 2, n)
    pts["doppler"] = rng.uniform(-3, 3, n)
    pts["snr"] = rng.uniform(3, 30, n)
    pts["noise"] = rng.uniform(30, 80, n)
    tracking = demo in ("3dpt", "legacy")
    m = int(rng.integers(0, 3)) if tracking else 0
    tracks = np.zeros(m, TRACK_DTYPE)
    tracks["tid"] = np.arange(m)
    heights = np.zeros(m if demo == "3dpt" else 0, HEIGHT_DTYPE)
    labels = None
    if tracking and number and rng.random() < 0.5:
        labels = rng.integers(0, 256, int(rng.integers(0, 11))).astype(np.uint8)
    frame = RadarFrame(
        frame_number=number,
        timestamp_s=0.0,
        points=pts,
        tracks=tracks,
        heights=heights,
        presence=int(rng.integers(0, 2)) if tracking else None,
        target_index=labels,
    )
    return encode_frame(frame, demo=demo)


def field_value(rng: np.random.Generator, current: int) -> int:
    """A hostile value for a length or count field: 0, huge, or off by one."""
    choice = int(rng.integers(0, 5))
    if choice == 0:
        return 0
    if choice == 1:
        return 0xFFFFFFFF
    if choice == 2:
        return int(rng.integers(1 << 16, 1 << 32))
    return max(0, min(0xFFFFFFFF, current + (1 if choice == 3 else -1)))


def mutate(rng: np.random.Generator, data: bytes) -> bytes:
    """``data`` with 1-4 mutations (never returned unchanged): bit flips, random bytes,
    truncation, insertion, deletion, and a header or TLV length / count set to 0, huge or
    off by one."""
    buf = bytearray(data)
    for _ in range(int(rng.integers(1, 5))):
        kind = int(rng.integers(0, 8))
        pos = int(rng.integers(0, max(1, len(buf))))
        if kind == 0 and buf:
            buf[pos] ^= 1 << int(rng.integers(0, 8))
        elif kind == 1 and buf:
            buf[pos] = int(rng.integers(0, 256))
        elif kind == 2:
            del buf[pos:]
        elif kind == 3:
            buf[pos:pos] = rng.bytes(int(rng.integers(1, 33)))
        elif kind == 4:
            del buf[pos : pos + int(rng.integers(1, 33))]
        elif kind == 5:
            at = int(rng.choice(COUNT_FIELDS))
            if len(buf) >= at + 4:
                old = struct.unpack_from("<I", buf, at)[0]
                struct.pack_into("<I", buf, at, field_value(rng, old))
        elif kind == 6 and len(buf) >= 48:  # the first TLV's length
            old = struct.unpack_from("<I", buf, 44)[0]
            struct.pack_into("<I", buf, 44, field_value(rng, old))
        elif kind == 7 and len(buf) >= 8:  # any aligned u32 in the frame
            at = int(rng.integers(0, len(buf) // 4)) * 4
            if at + 4 <= len(buf):
                old = struct.unpack_from("<I", buf, at)[0]
                struct.pack_into("<I", buf, at, field_value(rng, old))
    out = bytes(buf)
    return out if out != data else out + b"\x00"


def chunks(rng: np.random.Generator, data: bytes) -> Iterator[bytes]:
    """``data`` cut into pieces of 1 B to 64 KiB (log-uniform sizes)."""
    pos = 0
    while pos < len(data):
        size = int(np.exp(rng.uniform(0.0, np.log(64 * 1024))))
        yield data[pos : pos + size]
        pos += size


def pool(rng: np.random.Generator, demo: str, size: int) -> list[bytes]:
    """``size`` valid frames of ``demo`` numbered 0..size-1 (to draw streams from)."""
    return [valid_frame(rng, k, demo) for k in range(size)]


def stream(
    rng: np.random.Generator,
    demo: str,
    n_frames: int,
    mutated_share: float = 0.25,
    frames: list[bytes] | None = None,
) -> tuple[bytes, set[int], int]:
    """Valid frames interleaved with garbage and mutated frames.

    ``frames``: a :func:`pool` to draw the frames from (faster than encoding new ones).
    Returns the bytes, the frame numbers of the frames left intact (all must come out of a
    ``FrameStream``) and the number of mutated frames.
    """
    parts: list[bytes] = []
    valid: set[int] = set()
    mutated = 0
    numbers = (
        range(n_frames)
        if frames is None
        else np.sort(rng.choice(len(frames), min(n_frames, len(frames)), replace=False)).tolist()
    )
    for k in numbers:
        frame = valid_frame(rng, k, demo) if frames is None else frames[k]
        roll = rng.random()
        if roll < mutated_share:
            parts.append(mutate(rng, frame))
            mutated += 1
            continue
        if roll < mutated_share + 0.1:
            parts.append(rng.bytes(int(rng.integers(1, 200))))
        parts.append(frame)
        valid.add(k)
    return b"".join(parts), valid, mutated


def mutate_text(rng: np.random.Generator, text: str) -> str:
    """A ``.cfg``-style text with 1-4 mutations: byte-level damage, a field made empty,
    huge, negative, NaN or not a number, a line dropped, repeated or cut."""
    lines = text.splitlines()
    for _ in range(int(rng.integers(1, 5))):
        kind = int(rng.integers(0, 6))
        i = int(rng.integers(0, max(1, len(lines))))
        if not lines:
            lines = [""]
        if kind == 0:
            raw = mutate(rng, "\n".join(lines).encode())
            lines = raw.decode("utf-8", errors="replace").splitlines()
        elif kind == 1:
            fields = lines[i].split()
            if len(fields) > 1:
                j = int(rng.integers(1, len(fields)))
                fields[j] = str(
                    rng.choice(["", "1e999", "-1", "nan", "inf", "0x10", "abc", "99999999999"])
                )
                lines[i] = " ".join(fields)
        elif kind == 2:
            del lines[i : i + 1]
        elif kind == 3:
            lines.insert(i, lines[i])
        elif kind == 4:
            lines[i] = lines[i][: int(rng.integers(0, len(lines[i]) + 1))]
        else:
            fields = lines[i].split()
            if fields:
                lines[i] = " ".join(fields[: int(rng.integers(0, len(fields) + 1))])
    return "\n".join(lines)
