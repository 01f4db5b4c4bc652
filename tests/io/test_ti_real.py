"""Golden checks on the real IWR6843 SDK 3.3 capture (``../shared/data/real/ti_tb470``).

Facts from ``../shared/data/real/README.md`` §1. Byte-exact re-encoding is checked up to the
padding: the capture's padding bytes are stale buffer contents (non-zero in 91 of 101
packets) and carry no information, so the decoder ignores them and the encoder writes zeros.
"""

from __future__ import annotations

import struct
from pathlib import Path

import numpy as np
import pytest

from emfall.io.ti import FrameStream, decode_frame, encode_frame
from emfall.types import RadarFrame

CAPTURE = "ti_tb470/xwr68xx_processed_stream_2019_12_04T21_44_51_663.dat"


@pytest.fixture
def capture(real_data: Path) -> bytes:
    return (real_data / CAPTURE).read_bytes()


def split_packets(data: bytes) -> list[bytes]:
    out = []
    pos = 0
    while pos < len(data):
        total = struct.unpack_from("<I", data, pos + 12)[0]
        out.append(data[pos : pos + total])
        pos += total
    return out


def content_end(packet: bytes) -> int:
    """Byte where the last TLV ends (padding starts)."""
    num_tlvs = struct.unpack_from("<I", packet, 32)[0]
    pos = 40
    for _ in range(num_tlvs):
        pos += 8 + struct.unpack_from("<I", packet, pos + 4)[0]
    return pos


def stream_frames(capture: bytes, chunk: int) -> tuple[list[RadarFrame], FrameStream]:
    stream = FrameStream(frame_period_s=0.1)
    frames = []
    for i in range(0, len(capture), chunk):
        frames += stream.feed(capture[i : i + chunk])
    frames += stream.flush()
    return frames, stream


@pytest.mark.real_data
def test_capture_facts(capture: bytes) -> None:
    frames, stream = stream_frames(capture, 4096)
    assert len(frames) == 101
    assert stream.bytes_dropped == 0
    assert stream.frames_bad == 0
    assert [f.frame_number for f in frames] == list(range(209, 310))
    assert {f.platform for f in frames} == {0xA6843}
    assert {f.version for f in frames} == {0x03030002}
    sets = [f.tlv_types for f in frames]
    assert sets.count((1, 7, 2, 6)) == 97
    empty = [f.frame_number for f in frames if f.num_points == 0]
    assert empty == [265, 266, 287, 293]
    assert all(f.tlv_types == (1, 2, 6) for f in frames if f.num_points == 0)
    assert sum(f.num_points for f in frames) == 825
    assert max(f.num_points for f in frames) == 23
    pts = np.concatenate([f.points for f in frames])
    assert (pts["z"] == 0).all()  # an azimuth-only point cloud
    assert pts["x"].min() == pytest.approx(-6.34, abs=0.01)
    assert pts["x"].max() == pytest.approx(8.09, abs=0.01)
    assert pts["y"].min() == pytest.approx(0.02, abs=0.01)
    assert pts["y"].max() == pytest.approx(8.62, abs=0.01)
    assert pts["doppler"].min() == pytest.approx(-1.00, abs=0.01)
    assert pts["doppler"].max() == pytest.approx(0.88, abs=0.01)
    assert pts["snr"].min() == pytest.approx(15.0, abs=0.05)
    assert pts["snr"].max() == pytest.approx(52.5, abs=0.05)
    assert pts["noise"].min() == pytest.approx(42.4, abs=0.05)
    assert pts["noise"].max() == pytest.approx(88.1, abs=0.05)
    assert (pts["track_id"] == -1).all()
    for f in frames:
        assert f.range_profile is not None
        assert f.range_profile.shape == (256,)
        assert f.stats is not None
        assert f.noise_profile is None
    steps = np.diff([f.time_cpu_cycles for f in frames]).astype(np.int64) % 2**32
    assert np.median(steps) == pytest.approx(20.0e6, rel=0.01)  # 100 ms at 200 MHz
    assert frames[-1].timestamp_s == pytest.approx(10.0)


@pytest.mark.real_data
def test_capture_zero_point_frames_send_tlv1_of_length_zero(capture: bytes) -> None:
    for packet in split_packets(capture):
        if struct.unpack_from("<I", packet, 28)[0] == 0:
            assert struct.unpack_from("<II", packet, 40) == (1, 0)


@pytest.mark.real_data
def test_capture_reencodes_byte_exact_up_to_padding(capture: bytes) -> None:
    packets = split_packets(capture)
    assert len(packets) == 101
    nonzero_padding = 0
    for packet in packets:
        frame = decode_frame(packet)
        encoded = encode_frame(frame, demo="oob")
        end = content_end(packet)
        assert len(encoded) == len(packet)
        assert encoded[:end] == packet[:end]
        assert encoded[end:] == bytes(len(packet) - end)
        nonzero_padding += packet[end:] != bytes(len(packet) - end)
    assert nonzero_padding == 91


@pytest.mark.real_data
@pytest.mark.parametrize("chunk", [1, 7, 100, 1 << 20])
def test_capture_chunking_does_not_matter(capture: bytes, chunk: int) -> None:
    frames, stream = stream_frames(capture[:20_000] if chunk == 1 else capture, chunk)
    reference = [decode_frame(p) for p in split_packets(capture)]
    assert stream.frames_bad == 0
    for got, ref in zip(frames, reference, strict=False):
        assert got.frame_number == ref.frame_number
        assert got.points.tobytes() == ref.points.tobytes()
