"""The sweep's cloud thinning (``emfall.eval.sparse``): caps, extra empty frames, seeding."""

from __future__ import annotations

import numpy as np
import pytest

from emfall.eval.sparse import SPARSE_LEVELS, ThinningSpec, thin_frame, thin_frames, thin_indices
from emfall.types import POINT_DTYPE, RadarFrame


def _frames(n_frames: int, n_points: int) -> list[RadarFrame]:
    out = []
    for k in range(n_frames):
        pts = np.zeros(n_points, dtype=POINT_DTYPE)
        pts["x"] = np.arange(n_points)
        pts["y"] = k
        out.append(RadarFrame(frame_number=k, timestamp_s=0.1 * k, points=pts))
    return out


def test_caps_and_empty_share() -> None:
    spec = ThinningSpec("t", 2, 4, 0.3)
    rng = np.random.default_rng(0)
    counts = np.array([thin_indices(20, rng, spec).shape[0] for _ in range(4000)])
    assert set(np.unique(counts)) == {0, 2, 3, 4}
    assert abs(np.mean(counts == 0) - 0.3) < 0.03
    kept = counts[counts > 0]
    assert abs(kept.mean() - 3.0) < 0.1


def test_small_frames_are_kept_whole_and_indices_sorted() -> None:
    spec = ThinningSpec("t", 3, 3, 0.0)
    rng = np.random.default_rng(1)
    assert thin_indices(2, rng, spec).tolist() == [0, 1]
    idx = thin_indices(50, rng, spec)
    assert idx.shape == (3,)
    assert np.all(np.diff(idx) > 0)


def test_thin_frame_keeps_the_chosen_rows_and_does_not_touch_the_input() -> None:
    (frame,) = _frames(1, 10)
    before = frame.points.copy()
    out, keep = thin_frame(frame, np.random.default_rng(2), ThinningSpec("t", 2, 2, 0.0))
    assert out.points.shape[0] == 2
    assert out.points["x"].tolist() == keep.tolist()
    assert not out.points.flags.writeable
    assert np.array_equal(frame.points, before)
    assert out.frame_number == frame.frame_number


def test_same_seed_same_stream() -> None:
    frames = _frames(50, 8)
    spec = SPARSE_LEVELS["1-2"]
    a = [f.points["x"].tolist() for f in thin_frames(frames, spec, seed=5)]
    b = [f.points["x"].tolist() for f in thin_frames(frames, spec, seed=5)]
    c = [f.points["x"].tolist() for f in thin_frames(frames, spec, seed=6)]
    assert a == b
    assert a != c


def test_bad_spec() -> None:
    with pytest.raises(ValueError, match="min_points <= max_points"):
        ThinningSpec("t", 3, 2)
    with pytest.raises(ValueError, match="extra_empty_share"):
        ThinningSpec("t", 1, 2, 1.0)
