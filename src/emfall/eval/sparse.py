"""Thin a point cloud to the density of a real radar (robustness sweeps, seeded).

The simulator's clouds are denser than a real TI 3D People Tracking cloud: about one point
of a person per frame, and after a fall about half the frames empty (calibration.md A and
H). Perception and fall inference must hold up on such clouds, so the sweeps in
``benchmarks/perception.py`` (and any other that wants it) thin simulated frames:

- with probability ``extra_empty_share`` a frame loses every point (an extra empty frame);
- otherwise at most ``k`` points are kept, ``k`` drawn uniformly from
  ``[min_points, max_points]``, the kept points drawn uniformly without replacement.

Points are thinned whatever they belong to (person, pet, ghost, clutter): a real sparse
cloud is sparse everywhere. The radar's own tracks and heights (TLV 1010 / 1012) are left
as they are. Thinning is a pure function of the frame and the generator: the same seed
gives the same frames.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from emfall.types import RadarFrame, readonly

__all__ = ["SPARSE_LEVELS", "ThinningSpec", "thin_frame", "thin_frames", "thin_indices"]


@dataclass(frozen=True, slots=True)
class ThinningSpec:
    """How to thin each frame (see the module docstring).

    Attributes
    ----------
    name
        Short label for reports, e.g. ``"1-5"``.
    min_points, max_points
        Range of the per-frame point cap (inclusive), ``1 <= min_points <= max_points``.
    extra_empty_share
        Probability that a frame is emptied on top of the frames that are empty anyway.
    """

    name: str
    min_points: int = 1
    max_points: int = 5
    extra_empty_share: float = 0.2

    def __post_init__(self) -> None:
        if not 1 <= self.min_points <= self.max_points:
            raise ValueError(
                "ThinningSpec needs 1 <= min_points <= max_points; "
                f"got {self.min_points} and {self.max_points}"
            )
        if not 0.0 <= self.extra_empty_share < 1.0:
            raise ValueError(
                f"ThinningSpec extra_empty_share must be in [0, 1); got {self.extra_empty_share}"
            )


#: The levels the sweeps use: 1-5 points per frame with 20 % extra empty frames, and the
#: real 3D People Tracking density (1-2 points, 15 % extra empty: under one point a frame).
SPARSE_LEVELS: dict[str, ThinningSpec] = {
    "1-5": ThinningSpec("1-5", 1, 5, 0.2),
    "1-2": ThinningSpec("1-2", 1, 2, 0.15),
}


def thin_indices(num_points: int, rng: np.random.Generator, spec: ThinningSpec) -> NDArray[np.intp]:
    """Sorted indices of the points of a ``num_points`` frame that survive thinning.

    Exactly two draws per frame whatever ``num_points`` is (the empty-frame draw and the
    cap), plus the choice of points when there are more than the cap, so the streams of two
    runs stay aligned frame by frame.
    """
    empty = rng.random() < spec.extra_empty_share
    cap = int(rng.integers(spec.min_points, spec.max_points + 1))
    if empty or num_points == 0:
        return np.zeros(0, dtype=np.intp)
    if num_points <= cap:
        return np.arange(num_points, dtype=np.intp)
    return np.sort(rng.choice(num_points, size=cap, replace=False)).astype(np.intp)


def thin_frame(
    frame: RadarFrame, rng: np.random.Generator, spec: ThinningSpec
) -> tuple[RadarFrame, NDArray[np.intp]]:
    """``frame`` with its points thinned, and the kept indices (to thin labels alike)."""
    keep = thin_indices(int(frame.points.shape[0]), rng, spec)
    if keep.shape[0] == frame.points.shape[0]:
        return frame, keep
    return replace(frame, points=readonly(frame.points[keep].copy())), keep


def thin_frames(
    frames: Iterable[RadarFrame], spec: ThinningSpec, seed: int
) -> Iterator[RadarFrame]:
    """Thin a stream of frames with a generator seeded by ``seed``."""
    rng = np.random.default_rng(seed)
    for f in frames:
        yield thin_frame(f, rng, spec)[0]
