"""The fast one-pass frame scan must agree with the reference checks on any bytes."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from emfall.errors import FrameDecodeError
from emfall.io.ti import encode_frame
from emfall.io.ti.validate import check_sdk_tlvs, parse_sdk_frame, scan_sdk_frame
from emfall.types import HEIGHT_DTYPE, POINT_DTYPE, TRACK_DTYPE, RadarFrame


def _frame(n_points: int, n_tracks: int, seed: int) -> RadarFrame:
    rng = np.random.default_rng(seed)
    pts = np.zeros(n_points, POINT_DTYPE)
    pts["x"] = rng.uniform(-3, 3, n_points)
    pts["y"] = rng.uniform(0.5, 6, n_points)
    pts["z"] = rng.uniform(-1, 1, n_points)
    pts["doppler"] = rng.uniform(-2, 2, n_points)
    pts["snr"] = rng.uniform(6, 20, n_points)
    pts["noise"] = np.nan
    trk = np.zeros(n_tracks, TRACK_DTYPE)
    trk["tid"] = np.arange(n_tracks)
    hts = np.zeros(n_tracks, HEIGHT_DTYPE)
    hts["tid"] = np.arange(n_tracks)
    return RadarFrame(
        frame_number=seed,
        timestamp_s=0.0,
        points=pts,
        tracks=trk,
        heights=hts,
        presence=1 if n_tracks else None,
        target_index=np.full(3, 255, np.uint8) if n_tracks else None,
    )


def _outcome(fn, data: bytes):  # type: ignore[no-untyped-def]
    try:
        return ("ok", fn(data))
    except FrameDecodeError as exc:
        return ("error", str(exc))


def _reference(data: bytes):  # type: ignore[no-untyped-def]
    header, tlvs = parse_sdk_frame(data)
    found = check_sdk_tlvs(header, tlvs)
    return header, tuple(t for t, _, _ in tlvs), found


def _fast(data: bytes):  # type: ignore[no-untyped-def]
    header, types, found = scan_sdk_frame(data)
    return header, types, found


@settings(max_examples=300, deadline=None)
@given(
    demo=st.sampled_from(["3dpt", "oob"]),
    n_points=st.integers(0, 12),
    n_tracks=st.integers(0, 3),
    seed=st.integers(0, 2**16),
    flips=st.lists(st.tuples(st.integers(0, 10_000), st.integers(0, 7)), max_size=3),
    cut=st.one_of(st.none(), st.integers(0, 10_000)),
)
def test_fast_scan_agrees_with_the_reference_checks(
    demo: str,
    n_points: int,
    n_tracks: int,
    seed: int,
    flips: list[tuple[int, int]],
    cut: int | None,
) -> None:
    data = bytearray(encode_frame(_frame(n_points, n_tracks, seed), demo=demo))
    for pos, bit in flips:
        data[pos % len(data)] ^= 1 << bit
    if cut is not None:
        del data[cut % (len(data) + 1) :]
    buf = bytes(data)
    fast, ref = _outcome(_fast, buf), _outcome(_reference, buf)
    assert fast[0] == ref[0]
    if fast[0] == "error":
        assert fast[1] == ref[1]  # same message and byte offset
    else:
        f_header, f_types, f_found = fast[1]
        r_header, r_types, r_found = ref[1]
        assert tuple(f_header) == tuple(r_header)
        assert f_types == r_types
        assert dict(f_found) == dict(r_found)
