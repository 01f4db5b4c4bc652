"""The bulk path of ``FrameStream`` (``emfall.io.ti.bulk``) gives exactly what the per-frame
path gives: the same frames, field by field, and the same counters, on clean streams, mixed
layouts, garbage, cut frames, label mismatches and odd frame numbers."""

from __future__ import annotations

import struct
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from emfall.io.ti import FrameStream, encode_frame, wire
from emfall.io.ti import bulk as bulk_module
from emfall.types import HEIGHT_DTYPE, POINT_DTYPE, TRACK_DTYPE, RadarFrame

FIELDS = RadarFrame.__slots__
COUNTERS = (
    "bytes_dropped",
    "frames_bad",
    "frames_decoded",
    "tlvs_skipped",
    "index_mismatches",
    "buffered_bytes",
)


def _frame(rng: np.random.Generator, number: int, demo: str, *, big: bool = False) -> bytes:
    n = int(rng.integers(0, 300 if big else 11))
    pts = np.zeros(n, POINT_DTYPE)
    pts["x"] = rng.uniform(-3, 3, n)
    pts["y"] = rng.uniform(0.3, 7, n)
    pts["z"] = rng.uniform(-1, 1, n)
    pts["doppler"] = rng.uniform(-2, 2, n)
    pts["snr"] = rng.uniform(3, 30, n)
    pts["noise"] = rng.uniform(30, 80, n)
    if demo == "oob":
        kwargs: dict[str, Any] = {}
        if rng.random() < 0.5:
            kwargs["range_profile"] = rng.integers(0, 9000, 64).astype(np.uint16)
        if rng.random() < 0.3:
            kwargs["noise_profile"] = rng.integers(0, 9000, 64).astype(np.uint16)
        if rng.random() < 0.3:
            kwargs["stats"] = np.zeros(1, wire.STATS_DTYPE)
        frame = RadarFrame(frame_number=number, timestamp_s=0.0, points=pts, **kwargs)
        return encode_frame(frame, demo=demo)
    m = int(rng.integers(0, 3))
    tracks = np.zeros(m, TRACK_DTYPE)
    tracks["tid"] = np.arange(m)
    tracks["x"] = rng.uniform(-2, 2, m)
    heights = np.zeros(m, HEIGHT_DTYPE)
    heights["tid"] = np.arange(m)
    # labels for the previous frame: usually right, sometimes the wrong count
    index = None
    if number and rng.random() < 0.7:
        count = int(rng.integers(0, 11))
        index = rng.choice([0, 1, 2, 250, 255], count).astype(np.uint8)
    frame = RadarFrame(
        frame_number=number,
        timestamp_s=0.0,
        points=pts,
        tracks=tracks,
        heights=heights if demo == "3dpt" else np.zeros(0, HEIGHT_DTYPE),
        presence=int(rng.integers(0, 2)) if rng.random() < 0.8 else None,
        target_index=index,
    )
    return encode_frame(frame, demo=demo)


def _stream(seed: int, *, garbage: bool = True, mixed: bool = True) -> bytes:
    rng = np.random.default_rng(seed)
    demos = ["3dpt", "oob"] + (["legacy", "xwr14xx"] if mixed else [])
    parts = []
    number = int(rng.integers(0, 1 << 32))
    demo = "3dpt"
    for _ in range(int(rng.integers(30, 200))):
        if rng.random() < 0.05:
            demo = str(rng.choice(demos))
        roll = rng.random()
        if roll < 0.9:
            number = (number + 1) & 0xFFFFFFFF
        elif roll < 0.95:
            number = int(rng.integers(0, 1 << 32))  # a jump
        data = _frame(rng, number, demo, big=rng.random() < 0.05)
        if demo == "3dpt" and rng.random() < 0.05:  # other TLV 1020 units
            data = encode_frame(
                _decoded(data), demo="3dpt", units=(0.02, 0.01, 0.0005, 0.0005, 0.04)
            )
        if garbage and rng.random() < 0.05:
            cut = int(rng.integers(1, len(data)))
            data = data[:cut] if rng.random() < 0.5 else data[:cut] + rng.bytes(7) + data[cut:]
        if garbage and rng.random() < 0.03:
            parts.append(rng.bytes(int(rng.integers(1, 100))))
        parts.append(data)
    return b"".join(parts)


def _decoded(data: bytes) -> RadarFrame:
    stream = FrameStream(attach_target_index=False)
    (frame,) = stream.feed(data) + stream.flush()
    return frame


def _equal(a: object, b: object) -> bool:
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        if not (isinstance(a, np.ndarray) and isinstance(b, np.ndarray)):
            return False
        if a.dtype != b.dtype or a.shape != b.shape or a.flags.writeable or b.flags.writeable:
            return False
        return a.tobytes() == b.tobytes()  # bit-identical, NaN included
    if isinstance(a, float) and isinstance(b, float):
        return a == b or (a != a and b != b)
    return type(a) is type(b) and a == b


def _run(data: bytes, chunks: list[int], bulk: bool, **kwargs: Any) -> tuple[list[Any], Any]:
    stream = FrameStream(bulk_min_bytes=0 if bulk else None, **kwargs)
    frames = []
    pos = 0
    k = 0
    while pos < len(data):
        step = chunks[k % len(chunks)]
        frames += stream.feed(data[pos : pos + step])
        pos += step
        k += 1
    counters = [getattr(stream, name) for name in COUNTERS]
    frames += stream.flush()
    return frames, counters + [getattr(stream, name) for name in COUNTERS]


def _assert_same(data: bytes, chunks: list[int], **kwargs: Any) -> int:
    calls = []
    original = bulk_module.decode_run

    def counting(*args: Any, **kw: Any) -> bulk_module.Run | None:
        run = original(*args, **kw)
        calls.append(0 if run is None else len(run.frames))
        return run

    bulk_module_decode = pytest.MonkeyPatch()
    bulk_module_decode.setattr("emfall.io.ti.stream.decode_run", counting)
    try:
        fast, fast_counters = _run(data, chunks, True, **kwargs)
    finally:
        bulk_module_decode.undo()
    slow, slow_counters = _run(data, chunks, False, **kwargs)
    assert fast_counters == slow_counters
    assert len(fast) == len(slow)
    for a, b in zip(fast, slow, strict=True):
        for name in FIELDS:
            assert _equal(getattr(a, name), getattr(b, name)), (a.frame_number, name)
    return sum(calls)


@pytest.mark.parametrize("chunk", [1 << 20, 65536, 4096, 333])
def test_a_clean_tracking_stream_decodes_in_bulk_and_identically(chunk: int) -> None:
    data = _stream(1, garbage=False, mixed=False)
    in_bulk = _assert_same(data, [chunk], frame_period_s=0.05)
    assert in_bulk > 0 if chunk >= 4096 else in_bulk == 0  # serial-sized reads: frame by frame


@pytest.mark.parametrize("seed", range(6))
def test_mixed_streams_with_garbage_give_the_same_frames_and_counters(seed: int) -> None:
    data = _stream(seed)
    in_bulk = _assert_same(data, [65536], frame_period_s=0.05)
    assert in_bulk > 0 or seed != 0  # seed 0 has clean runs of small SDK frames
    _assert_same(data, [4099, 900, 20000], frame_period_s=0.1)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"attach_target_index": False},
        {"layout": "sdk"},
        {"clock": iter(np.arange(10_000) * 0.1).__next__},
        {"max_frame_bytes": 1024},
    ],
)
def test_stream_options_give_the_same_frames_in_bulk(kwargs: dict[str, Any]) -> None:
    data = _stream(11)
    if "clock" in kwargs:  # both runs need their own clock with the same readings
        fast, _ = _run(data, [65536], True, clock=iter(np.arange(10_000) * 0.1).__next__)
        slow, _ = _run(data, [65536], False, clock=iter(np.arange(10_000) * 0.1).__next__)
        assert [f.timestamp_s for f in fast] == [f.timestamp_s for f in slow]
        return
    _assert_same(data, [65536], frame_period_s=0.05, **kwargs)


def test_a_frame_passing_the_legacy_checksum_ends_a_run() -> None:
    rng = np.random.default_rng(5)
    frames = [_frame(rng, k, "oob") for k in range(40)]
    # find a time_cpu_cycles value that makes frame 20's first 48 bytes pass the checksum
    raw = bytearray(frames[20])
    for cycles in range(1 << 20):
        struct.pack_into("<I", raw, 24, cycles)
        if wire.legacy_checksum_ok(raw[:48]):
            break
    frames[20] = bytes(raw)
    data = b"".join(frames)
    assert _assert_same(data, [65536], frame_period_s=0.05) > 0


def test_duplicate_tlvs_and_bad_sizes_leave_the_per_frame_path_to_name_the_error() -> None:
    rng = np.random.default_rng(6)
    frames = [bytearray(_frame(rng, k, "3dpt")) for k in range(60)]
    struct.pack_into("<I", frames[10], 32, 0)  # no TLVs but bytes: padding check fails
    struct.pack_into("<I", frames[30], 20, 7)  # frame number jumps
    data = b"".join(bytes(f) for f in frames)
    _assert_same(data, [65536], frame_period_s=0.05)


def _retyped(frame: bytes, old: int, new: int) -> bytes:
    """``frame`` with its TLV of type ``old`` given type ``new``."""
    raw = bytearray(frame)
    pos = 40
    for _ in range(struct.unpack_from("<I", raw, 32)[0]):
        tlv_type, length = struct.unpack_from("<II", raw, pos)
        if tlv_type == old:
            struct.pack_into("<I", raw, pos, new)
            return bytes(raw)
        pos += 8 + length
    raise AssertionError(f"no TLV {old}")


def test_repeated_and_unknown_tlv_types_in_a_run_agree_with_the_per_frame_path() -> None:
    pts = np.zeros(3, POINT_DTYPE)
    pts["y"] = 2.0
    frames = [
        encode_frame(
            RadarFrame(k, 0.0, points=pts, presence=1, target_index=np.zeros(3, np.uint8)),
            demo="3dpt",
        )
        for k in range(60)
    ]
    frames[10] = _retyped(frames[10], wire.TLV_PRESENCE, wire.TLV_TARGET_INDEX)  # 1011 twice
    frames[20] = _retyped(frames[20], wire.TLV_PRESENCE, 4242)  # one unknown type
    frames[30] = _retyped(_retyped(frames[30], wire.TLV_PRESENCE, 4242), 1011, 4242)  # twice
    frames[40] = _retyped(frames[40], wire.TLV_PRESENCE, wire.TLV_STATS)  # breaks a size rule
    assert _assert_same(b"".join(frames), [65536], frame_period_s=0.05) > 0


def test_frames_without_tlvs_and_without_points_decode_in_bulk() -> None:
    empty = [RadarFrame(frame_number=k, timestamp_s=0.0) for k in range(40)]
    data = b"".join(encode_frame(f, demo="oob") for f in empty)
    assert _assert_same(data, [65536], frame_period_s=0.05) > 0
    header_only = bytearray(data[:64])
    struct.pack_into("<I", header_only, 32, 0)  # numTLVs 0: a 64-byte frame of padding
    frames = []
    for k in range(40):
        struct.pack_into("<I", header_only, 20, k)
        frames.append(bytes(header_only))
    assert _assert_same(b"".join(frames), [65536], frame_period_s=0.05) > 0


def test_a_run_cut_before_its_first_frame_with_points() -> None:
    # Found by benchmarks/fuzz.py (an IndexError out of feed): the run's point format came
    # from a frame after the first bad frame, and the run was cut before it.
    empty = [encode_frame(RadarFrame(k, 0.0), demo="3dpt") for k in range(12)]
    full = []
    for k in range(12, 30):
        pts = np.zeros(5, POINT_DTYPE)
        pts["y"] = 2.0
        full.append(encode_frame(RadarFrame(k, 0.0, points=pts), demo="3dpt"))
    bad = bytearray(full[0])
    assert struct.unpack_from("<II", bad, 40) == (wire.TLV_COMPRESSED_POINTS, 20 + 8 * 5)
    struct.pack_into("<I", bad, 44, 20 + 8 * 5 + 1)  # TLV 1020 breaks its size rule
    data = b"".join([*empty, bytes(bad), *full[1:]])
    assert _assert_same(data, [len(data)], frame_period_s=0.05) > 0


fuzz = settings(
    max_examples=25,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow],
)


@fuzz
@given(seed=st.integers(0, 2**32 - 1), chunk=st.integers(1024, 70000))
def test_random_streams_agree_between_bulk_and_per_frame(seed: int, chunk: int) -> None:
    rng = np.random.default_rng(seed)
    data = bytearray(_stream(seed % 1000))
    for _ in range(int(rng.integers(0, 6))):  # flipped bits anywhere
        data[int(rng.integers(0, len(data)))] ^= 1 << int(rng.integers(0, 8))
    _assert_same(bytes(data), [chunk], frame_period_s=0.1)
