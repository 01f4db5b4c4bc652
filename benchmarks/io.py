"""TI UART decode throughput: FrameStream against a per-point ``struct.unpack`` peer.

Prints one JSON object. Frames: 3D People Tracking (TLV 1020, 100 points, 2 tracks, heights,
index, presence) and out-of-box (TLVs 1 + 7, 100 points, 256-bin range profile, stats).
The stream is fed in 64 KiB chunks (a file replay); a second figure uses 1 KiB chunks
(a serial port read). The peer is the usual hand-written parser: ``struct.unpack_from`` per
header, per TLV and per point, producing a list of per-point tuples.

Real frames are small (issue 7 item 12b: a real 3D People Tracking capture averages 174 bytes
a frame, 0-10 points), so ``3dpt_small`` repeats the comparison on 0-10-point frames with a
track in about a third of them, where the per-frame overhead dominates. ``tiny_feeds``
times 1-byte feeds over a fake header declaring thousands of empty TLVs at two sizes: the
time per byte stays flat when feeding is linear (item 12).

Run: ``.venv/bin/python benchmarks/io.py [--seconds 1.0]``.
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import struct
import time
from collections.abc import Callable

import numpy as np

from emfall.io.ti import FrameStream, encode_frame
from emfall.types import HEIGHT_DTYPE, POINT_DTYPE, TRACK_DTYPE, RadarFrame

MAGIC = b"\x02\x01\x04\x03\x06\x05\x08\x07"


def make_small_frames(n_frames: int) -> bytes:
    """3D People Tracking frames of real size: 0-10 points, a track in about a third."""
    rng = np.random.default_rng(8)
    out = []
    for k in range(n_frames):
        n = int(rng.integers(0, 11))
        pts = np.zeros(n, POINT_DTYPE)
        pts["x"] = rng.uniform(-2, 2, n)
        pts["y"] = rng.uniform(0.5, 5, n)
        pts["z"] = rng.uniform(-1, 1, n)
        pts["doppler"] = rng.uniform(-1, 1, n)
        pts["snr"] = rng.uniform(5, 30, n)
        tracked = rng.random() < 0.35
        trk = np.zeros(int(tracked), TRACK_DTYPE)
        hgt = np.zeros(int(tracked), HEIGHT_DTYPE)
        frame = RadarFrame(
            frame_number=k,
            timestamp_s=0.0,
            points=pts,
            tracks=trk,
            heights=hgt,
            presence=int(tracked),
            target_index=np.zeros(n, np.uint8) if k and tracked else None,
        )
        out.append(encode_frame(frame, demo="3dpt"))
    return b"".join(out)


def tiny_feed_seconds_per_byte(size: int) -> float:
    """Seconds per byte feeding a fake header with (size - 40) / 8 empty TLVs 1 byte at a
    time (then a valid frame, which must come out)."""
    n_tlvs = (size - 40) // 8
    head = MAGIC + struct.pack("<8I", 0x03050004, size, 0xA6843, 1, 0, 0, n_tlvs, 0)
    data = head + struct.pack("<II", 1000, 0) * n_tlvs + make_frames("oob", 1, 3)
    stream = FrameStream()
    t0 = time.perf_counter()
    got = 0
    for i in range(len(data)):
        got += len(stream.feed(data[i : i + 1]))
    seconds = time.perf_counter() - t0
    if got + len(stream.flush()) != 1:
        raise RuntimeError("the frame behind the fake header was lost")
    return seconds / len(data)


def make_frames(demo: str, n_frames: int, n_points: int) -> bytes:
    rng = np.random.default_rng(7)
    out = []
    for k in range(n_frames):
        pts = np.zeros(n_points, POINT_DTYPE)
        pts["x"] = rng.uniform(-3, 3, n_points)
        pts["y"] = rng.uniform(0.5, 6, n_points)
        pts["z"] = rng.uniform(-1, 1, n_points)
        pts["doppler"] = rng.uniform(-2, 2, n_points)
        pts["snr"] = rng.uniform(5, 30, n_points)
        pts["noise"] = rng.uniform(40, 80, n_points)
        if demo == "3dpt":
            trk = np.zeros(2, TRACK_DTYPE)
            trk["tid"] = [0, 1]
            hgt = np.zeros(2, HEIGHT_DTYPE)
            hgt["tid"] = [0, 1]
            index = rng.integers(0, 3, n_points).astype(np.uint8) if k else None
            frame = RadarFrame(
                frame_number=k,
                timestamp_s=0.0,
                points=pts,
                tracks=trk,
                heights=hgt,
                presence=1,
                target_index=index,
            )
        else:
            frame = RadarFrame(
                frame_number=k,
                timestamp_s=0.0,
                points=pts,
                range_profile=rng.integers(0, 9000, 256).astype(np.uint16),
                stats=np.zeros(1, [(f"f{i}", "<u4") for i in range(6)]),
            )
        out.append(encode_frame(frame, demo=demo))
    return b"".join(out)


def framestream_decode(data: bytes, chunk: int) -> int:
    stream = FrameStream(frame_period_s=0.05)
    n = 0
    for i in range(0, len(data), chunk):
        n += len(stream.feed(data[i : i + chunk]))
    return n + len(stream.flush())


_HDR = struct.Struct("<8s8I")
_TLV = struct.Struct("<II")
_OOB_PT = struct.Struct("<4f")
_SIDE = struct.Struct("<hh")
_CP_UNITS = struct.Struct("<5f")
_CP_PT = struct.Struct("<bbhHH")


def struct_peer_decode(data: bytes) -> int:
    """The per-point ``struct.unpack`` parser most TI scripts use (the named peer)."""
    pos = 0
    frames = 0
    end = len(data)
    while True:
        start = data.find(MAGIC, pos)
        if start < 0 or start + 40 > end:
            return frames
        _, _, total, _, _, _, num_obj, num_tlvs, _ = _HDR.unpack_from(data, start)
        p = start + 40
        points: list[tuple[float, ...]] = []
        for _ in range(num_tlvs):
            tlv_type, length = _TLV.unpack_from(data, p)
            p += 8
            if tlv_type == 1:
                for i in range(num_obj):
                    points.append(_OOB_PT.unpack_from(data, p + 16 * i))
            elif tlv_type == 7:
                for i in range(num_obj):
                    points[i] = points[i] + _SIDE.unpack_from(data, p + 4 * i)
            elif tlv_type == 1020:
                u_el, u_az, u_dop, u_r, u_snr = _CP_UNITS.unpack_from(data, p)
                for i in range((length - 20) // 8):
                    el, az, dop, r, snr = _CP_PT.unpack_from(data, p + 20 + 8 * i)
                    el *= u_el
                    az *= u_az
                    r *= u_r
                    points.append(
                        (
                            r * math.cos(el) * math.sin(az),
                            r * math.cos(el) * math.cos(az),
                            r * math.sin(el),
                            dop * u_dop,
                            10 * math.log10(snr * u_snr) if snr else -math.inf,
                        )
                    )
            p += length
        frames += 1
        pos = start + total


def measure(fn: Callable[[], int], seconds: float) -> tuple[float, int]:
    """Best-of-repeats CPU seconds per call and the frame count it returned.

    CPU time of this (single-threaded) process, not wall time: on a shared machine the
    wall clock also counts the time other processes held the core, which moved the
    FrameStream / peer ratio by up to 2x between runs.
    """
    count = fn()  # warm up
    best = math.inf
    deadline = time.perf_counter() + seconds
    while True:
        t0 = time.process_time()
        fn()
        best = min(best, time.process_time() - t0)
        if time.perf_counter() > deadline:
            return best, count


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=1.0, help="time per figure")
    parser.add_argument("--frames", type=int, default=2000, help="frames per stream")
    args = parser.parse_args()
    result: dict[str, object] = {
        "python": platform.python_version(),
        "numpy": np.__version__,
        "points_per_frame": 100,
    }
    for demo, key in (("3dpt", "3dpt_100pts"), ("oob", "oob_100pts")):
        data = make_frames(demo, args.frames, 100)
        mb = len(data) / 1e6
        result[f"{key}_frame_bytes"] = len(data) // args.frames
        runs = {
            "framestream": lambda d=data: framestream_decode(d, 64 * 1024),
            "framestream_1KiB_chunks": lambda d=data: framestream_decode(d, 1024),
            "struct_peer": lambda d=data: struct_peer_decode(d),
        }
        for name, fn in runs.items():
            seconds, count = measure(fn, args.seconds)
            if count != args.frames:
                raise RuntimeError(f"{name} decoded {count} of {args.frames} {demo} frames")
            result[f"{name}_{key}_MBps"] = round(mb / seconds, 2)
            result[f"{name}_{key}_frames_per_s"] = round(args.frames / seconds)
    small = make_small_frames(args.frames * 5)
    n_small = args.frames * 5
    result["3dpt_small_frame_bytes"] = len(small) // n_small
    small_runs = {
        "framestream": lambda: framestream_decode(small, 64 * 1024),
        "struct_peer": lambda: struct_peer_decode(small),
    }
    for name, fn in small_runs.items():
        seconds, count = measure(fn, args.seconds)
        if count != n_small:
            raise RuntimeError(f"{name} decoded {count} of {n_small} small frames")
        result[f"{name}_3dpt_small_frames_per_s"] = round(n_small / seconds)
    result["framestream_over_struct_peer_3dpt_small"] = round(
        result["framestream_3dpt_small_frames_per_s"]  # type: ignore[operator]
        / result["struct_peer_3dpt_small_frames_per_s"],  # type: ignore[operator]
        2,
    )
    result["target_framestream_over_struct_peer_3dpt_small"] = 2.0
    for size in (4096, 16384):
        result[f"tiny_feeds_{size}B_us_per_byte"] = round(tiny_feed_seconds_per_byte(size) * 1e6, 2)
    result["target_framestream_MBps"] = 100.0
    print(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
