"""TI UART decode throughput: FrameStream against plain parsers that give the same frames.

Prints one JSON object. Frames: 3D People Tracking (TLV 1020, 100 points, 2 tracks, heights,
index, presence) and out-of-box (TLVs 1 + 7, 100 points, 256-bin range profile, stats).
The stream is fed in 64 KiB chunks (a file replay); a second figure uses 1 KiB chunks
(a serial port read). Every timed run also reads each frame's points (``points["x"]``), as a
user does, so work a decoder defers to the first read is counted.

Peers (all in one process, best-of CPU time):

- ``struct_peer``: the usual hand-written parser, ``struct`` per header, per TLV and per
  point (as TI's Python parsers), giving per frame what FrameStream gives — points as a
  numpy array a user can index by field, targets, heights, TLV 1011, presence, profiles,
  stats — in plain lists (cheaper than a ``RadarFrame``; targets left in their wire layout).
- ``numpy_peer``: the same outputs, ``np.frombuffer`` and vectorised numpy per TLV of each
  frame (fast on big frames, slow on small ones: ~20 numpy calls a frame).
- ``tuple_peer``: the peer of earlier runs, kept for comparison but not a fair one: points
  as a list of tuples, targets, heights, presence, profiles and stats skipped.

``framestream_over_best_peer_*`` divides by the faster of the two fair peers.

Real frames are small (issue 7 item 12b: a real 3D People Tracking capture averages 174 bytes
a frame, 0-10 points), so ``3dpt_small`` repeats the comparison on 0-10-point frames with a
track in about a third of them, where the per-frame overhead dominates (target: FrameStream
2x the best fair peer). ``tiny_feeds`` times 1-byte feeds over a fake header declaring
thousands of empty TLVs at two sizes: the time per byte stays flat when feeding is linear
(item 12).

Run: ``.venv/bin/python benchmarks/io.py [--seconds 1.0]``.
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import statistics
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
    """Feed ``data`` in ``chunk``-byte pieces and read every frame's points (a user's loop:
    a decoder that defers work to the first read pays for it here)."""
    stream = FrameStream(frame_period_s=0.05)
    n = 0
    for i in range(0, len(data), chunk):
        for frame in stream.feed(data[i : i + chunk]):
            n += frame.points["x"].shape[0] >= 0
    for frame in stream.flush():
        n += frame.points["x"].shape[0] >= 0
    return n


_HDR = struct.Struct("<8s8I")
_TLV = struct.Struct("<II")
_OOB_PT = struct.Struct("<4f")
_SIDE = struct.Struct("<hh")
_CP_UNITS = struct.Struct("<5f")
_CP_PT = struct.Struct("<bbhHH")
_U32 = struct.Struct("<I")
_STATS = struct.Struct("<6I")

#: The peers' points: what FrameStream gives minus ``track_id`` (and ``noise`` for TLV 1020,
#: which carries none).
PEER_CP_POINT = np.dtype([(name, "<f4") for name in ("x", "y", "z", "doppler", "snr")])
PEER_OOB_POINT = np.dtype([(name, "<f4") for name in ("x", "y", "z", "doppler", "snr", "noise")])
_NO_PEER_POINTS = np.zeros(0, PEER_CP_POINT)
_WIRE_POINT = np.dtype(
    [("el", "i1"), ("az", "i1"), ("doppler", "<i2"), ("range", "<u2"), ("snr", "<u2")]
)
_WIRE_OOB = np.dtype([(name, "<f4") for name in ("x", "y", "z", "doppler")])
_WIRE_SIDE = np.dtype([("snr", "<i2"), ("noise", "<i2")])
_WIRE_TARGET = np.dtype([("tid", "<u4"), *[(f"f{i}", "<f4") for i in range(27)]])
_WIRE_HEIGHT = np.dtype([("tid", "<u4"), ("max_z", "<f4"), ("min_z", "<f4")])


def _peer_payloads(data: bytes, p: int, t: int, length: int, out: list[object]) -> None:
    """The TLVs both peers decode the same way: zero-copy ``np.frombuffer`` views (targets
    in their wire layout, no field conversion) and ``struct`` for scalars."""
    if t == 1010:
        out[2] = np.frombuffer(data, _WIRE_TARGET, length // 112, p)
    elif t == 1012:
        out[3] = np.frombuffer(data, _WIRE_HEIGHT, length // 12, p)
    elif t == 1011:
        out[4] = np.frombuffer(data, np.uint8, length, p)
    elif t == 1021:
        out[5] = _U32.unpack_from(data, p)[0]
    elif t == 2:
        out[6] = np.frombuffer(data, "<u2", length // 2, p)
    elif t == 3:
        out[7] = np.frombuffer(data, "<u2", length // 2, p)
    elif t == 6:
        out[8] = _STATS.unpack_from(data, p)


def struct_peer_decode(data: bytes) -> int:
    """The fair peer: a plain parser that walks header, TLVs and points with
    ``struct.unpack`` (as TI's own Python parsers do) and gives what FrameStream gives — per
    frame the points as a numpy array a user can read, targets, heights, TLV 1011,
    presence, profiles and stats — then reads every frame's points as the FrameStream
    figures do. Frames are plain lists (cheaper than a RadarFrame); targets stay in their
    wire layout; TLV 1011 is not attached to the previous frame. All in the peer's favour.
    """
    pos = 0
    frames = 0
    end = len(data)
    read = 0
    while True:
        start = data.find(MAGIC, pos)
        if start < 0 or start + 40 > end:
            return frames
        _, _, total, _, number, _, num_obj, num_tlvs, _ = _HDR.unpack_from(data, start)
        p = start + 40
        frame: list[object] = [number, _NO_PEER_POINTS, None, None, None, None, None, None, None]
        oob: list[tuple[float, ...]] = []
        for _ in range(num_tlvs):
            tlv_type, length = _TLV.unpack_from(data, p)
            p += 8
            if tlv_type == 1020:
                u_el, u_az, u_dop, u_r, u_snr = _CP_UNITS.unpack_from(data, p)
                points = []
                for el, az, dop, r, snr in _CP_PT.iter_unpack(data[p + 20 : p + length]):
                    el *= u_el
                    az *= u_az
                    r *= u_r
                    rc = r * math.cos(el)
                    points.append(
                        (
                            rc * math.sin(az),
                            rc * math.cos(az),
                            r * math.sin(el),
                            dop * u_dop,
                            10 * math.log10(snr * u_snr) if snr else -math.inf,
                        )
                    )
                frame[1] = np.array(points, PEER_CP_POINT)
            elif tlv_type == 1:
                oob = [_OOB_PT.unpack_from(data, p + 16 * i) for i in range(num_obj)]
            elif tlv_type == 7:
                oob = [
                    (*point, 0.1 * snr, 0.1 * noise)
                    for point, (snr, noise) in zip(
                        oob, _SIDE.iter_unpack(data[p : p + 4 * num_obj]), strict=True
                    )
                ]
                frame[1] = np.array(oob, PEER_OOB_POINT)
            else:
                _peer_payloads(data, p, tlv_type, length, frame)
            p += length
        read += frame[1]["x"].shape[0] >= 0  # type: ignore[index]
        frames += 1
        pos = start + total


def numpy_peer_decode(data: bytes) -> int:
    """The other plain parser: ``struct`` for header and TLV headers, then each TLV of each
    frame with ``np.frombuffer`` and vectorised numpy (no per-point loop), the same outputs
    as :func:`struct_peer_decode`; faster on big frames, slower on small ones."""
    pos = 0
    frames = 0
    end = len(data)
    read = 0
    while True:
        start = data.find(MAGIC, pos)
        if start < 0 or start + 40 > end:
            return frames
        _, _, total, _, number, _, num_obj, num_tlvs, _ = _HDR.unpack_from(data, start)
        p = start + 40
        frame: list[object] = [number, _NO_PEER_POINTS, None, None, None, None, None, None, None]
        xyzd = None
        for _ in range(num_tlvs):
            tlv_type, length = _TLV.unpack_from(data, p)
            p += 8
            if tlv_type == 1020 and length > 20:
                units = np.frombuffer(data, "<f4", 5, p)
                c = np.frombuffer(data, _WIRE_POINT, (length - 20) // 8, p + 20)
                el = c["el"] * units[0]
                az = c["az"] * units[1]
                r = c["range"] * units[3]
                rc = r * np.cos(el)
                points = np.empty(c.shape[0], PEER_CP_POINT)
                points["x"] = rc * np.sin(az)
                points["y"] = rc * np.cos(az)
                points["z"] = r * np.sin(el)
                points["doppler"] = c["doppler"] * units[2]
                with np.errstate(divide="ignore"):
                    points["snr"] = 10 * np.log10(c["snr"] * units[4])
                frame[1] = points
            elif tlv_type == 1:
                xyzd = np.frombuffer(data, _WIRE_OOB, num_obj, p)
            elif tlv_type == 7 and xyzd is not None:
                side = np.frombuffer(data, _WIRE_SIDE, num_obj, p)
                points = np.empty(num_obj, PEER_OOB_POINT)
                for name in ("x", "y", "z", "doppler"):
                    points[name] = xyzd[name]
                points["snr"] = side["snr"] * np.float32(0.1)
                points["noise"] = side["noise"] * np.float32(0.1)
                frame[1] = points
            else:
                _peer_payloads(data, p, tlv_type, length, frame)
            p += length
        read += frame[1]["x"].shape[0] >= 0  # type: ignore[index]
        frames += 1
        pos = start + total


def tuple_peer_decode(data: bytes) -> int:
    """The peer of earlier runs (kept for comparison; not a fair one): per-point
    ``struct.unpack`` into a list of tuples, TLVs 1010-1012 and 1021, profiles and stats
    skipped, nothing a user could index by field."""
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


def measure_interleaved(
    fns: dict[str, Callable[[], int]], seconds: float
) -> tuple[dict[str, float], dict[str, int], list[dict[str, float]]]:
    """``measure`` for several decoders in turns (one call each a round), so that all see the
    same load on a shared machine: best CPU seconds a call, frame counts, and each round's
    times (for paired ratios)."""
    counts = {name: fn() for name, fn in fns.items()}  # warm up
    rounds: list[dict[str, float]] = []
    deadline = time.perf_counter() + seconds * len(fns)
    while not rounds or time.perf_counter() < deadline:
        times = {}
        for name, fn in fns.items():
            t0 = time.process_time()
            fn()
            times[name] = time.process_time() - t0
        rounds.append(times)
    best = {name: min(r[name] for r in rounds) for name in fns}
    return best, counts, rounds


PEERS: dict[str, Callable[[bytes], int]] = {
    "struct_peer": struct_peer_decode,
    "numpy_peer": numpy_peer_decode,
    "tuple_peer": tuple_peer_decode,
}
#: The fair peers (same outputs as FrameStream); the best of them is the one to beat.
FAIR_PEERS: tuple[str, ...] = ("struct_peer", "numpy_peer")


def _ratios(result: dict[str, object], key: str) -> None:
    """FrameStream over the best fair peer, and over the tuple peer (not a fair one)."""
    fs = float(result[f"framestream_{key}_frames_per_s"])  # type: ignore[arg-type]
    best = max(float(result[f"{name}_{key}_frames_per_s"]) for name in FAIR_PEERS)  # type: ignore[arg-type]
    result[f"framestream_over_best_peer_{key}"] = round(fs / best, 2)
    tuples = float(result[f"tuple_peer_{key}_frames_per_s"])  # type: ignore[arg-type]
    result[f"framestream_over_tuple_peer_{key}"] = round(fs / tuples, 2)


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
        runs: dict[str, Callable[[], int]] = {
            "framestream": lambda d=data: framestream_decode(d, 64 * 1024),
            "framestream_1KiB_chunks": lambda d=data: framestream_decode(d, 1024),
            **{name: (lambda d=data, f=fn: f(d)) for name, fn in PEERS.items()},
        }
        for name, fn in runs.items():
            seconds, count = measure(fn, args.seconds)
            if count != args.frames:
                raise RuntimeError(f"{name} decoded {count} of {args.frames} {demo} frames")
            result[f"{name}_{key}_MBps"] = round(mb / seconds, 2)
            result[f"{name}_{key}_frames_per_s"] = round(args.frames / seconds)
        _ratios(result, key)
    small = make_small_frames(args.frames * 5)
    n_small = args.frames * 5
    result["3dpt_small_frame_bytes"] = len(small) // n_small
    small_runs: dict[str, Callable[[], int]] = {
        "framestream": lambda: framestream_decode(small, 64 * 1024),
        **{name: (lambda f=fn: f(small)) for name, fn in PEERS.items()},
    }
    # in turns: the ratio of the target is not moved by load changing between figures
    best, counts, rounds = measure_interleaved(small_runs, args.seconds)
    for name, count in counts.items():
        if count != n_small:
            raise RuntimeError(f"{name} decoded {count} of {n_small} small frames")
        result[f"{name}_3dpt_small_frames_per_s"] = round(n_small / best[name])
    _ratios(result, "3dpt_small")
    # the same ratio round by round (each round's calls ran back to back): the median and
    # the worst quarter, a figure of how much the load moved it
    paired = sorted(min(r[name] for name in FAIR_PEERS) / r["framestream"] for r in rounds)
    result["framestream_over_best_peer_3dpt_small_paired_median"] = round(
        statistics.median(paired), 2
    )
    result["framestream_over_best_peer_3dpt_small_paired_p25"] = round(paired[len(paired) // 4], 2)
    result["3dpt_small_rounds"] = len(rounds)
    result["target_framestream_over_best_peer_3dpt_small"] = 2.0
    for size in (4096, 16384):
        result[f"tiny_feeds_{size}B_us_per_byte"] = round(tiny_feed_seconds_per_byte(size) * 1e6, 2)
    result["target_framestream_MBps"] = 100.0
    print(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
