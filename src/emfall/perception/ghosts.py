"""Ghost-target filter (paper §III-C): cluster screening, the eq. (5) state machine, mirrors.

Eq. (5), per track ``i`` and frame ``t``::

    c[t+1] = c[t] + 1        if i ∈ I_t and c[t] <  s1 − 1
             s1 + s2         if i ∈ I_t and c[t] >= s1 − 1
             max(0, c[t] − 1) if i ∉ I_t

``I_t`` is the set of tracks detected at frame ``t``: here, tracks with a screened cluster in
the stacked cloud of the cluster window ending at ``t`` (the paper stacks frames because a
single 55 ms frame of a walking person is empty 23 % of the time; a per-frame ``I_t`` would
call most real people ghosts). A track is a valid (confirmed) target once ``c`` reaches
``s1``. The paper calls a track whose
``c`` decays back to zero a ghost; we apply that to tracks that never reached ``s1``. A track
that was confirmed and then loses its points keeps its state machine running (it decays to 0)
but is not called a ghost for it: a person lying still after a fall vanishes from the cloud
(static clutter removal), and the tracker's coasting decides its life. ``Track.confidence`` is
``c / (s1 + s2)``.

Screening before eq. (5) (the paper's "per-cluster point count and aggregate SNR"): a cluster
with fewer than ``min_points`` points in the cluster window or a summed SNR below
``min_snr_db`` does not count as a detection.

Mirror rule (beyond the paper, needs a room map): a multipath ghost of a real target ``P`` off a
reflecting wall comes in two kinds (image sources; ``P'`` is the mirror image of ``P`` across
the wall, ``d1 = |P − radar|``, ``d2 = |P' − radar|``):

- double bounce (radar → wall → P → wall → radar): seen at ``P'`` itself, beyond the wall;
- single bounce (radar → P → wall → radar and back the other way): path ``d1 + d2``, so seen at
  range ``(d1 + d2) / 2``, at a bearing between those of ``P`` and ``P'`` (the echo leaves
  along one leg and returns along the other), usually inside the room, behind ``P`` as the
  radar looks. It is the stronger of the two (one reflection, not two).

A track within ``tolerance_m`` of the double-bounce image of a stronger (older) track is a
ghost for good (:func:`mirror_ghost`). A track whose range is within a tolerance of an older
track's single-bounce range while its bearing lies between the two legs' bearings sits where
that track's single-bounce ghost would (:func:`single_bounce_ghost`); a real person can walk
through such a spot, so the tracker calls a track a ghost only while it keeps to those spots
(:class:`~emfall.perception.tracker.MultiTargetTracker`).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "GhostConfidence",
    "cluster_passes_screening",
    "mirror_ghost",
    "mirror_point",
    "single_bounce_ghost",
]

F64 = NDArray[np.float64]


class GhostConfidence:
    """The eq. (5) confidence counter of one track.

    Parameters
    ----------
    s1
        Confirmation level (frames of detection).
    s2
        Saturation margin above ``s1``.
    """

    __slots__ = ("c", "ever_confirmed", "s1", "s2")

    def __init__(self, s1: int, s2: int) -> None:
        if s1 < 1:
            raise ValueError(f"The 's1' parameter must be >= 1. Got {s1} instead.")
        if s2 < 0:
            raise ValueError(f"The 's2' parameter must be >= 0. Got {s2} instead.")
        self.s1 = int(s1)
        self.s2 = int(s2)
        self.c = 0
        self.ever_confirmed = False

    def step(self, detected: bool) -> int:
        """Apply eq. (5) for one frame; returns the new ``c``."""
        if detected:
            if self.c < self.s1 - 1:
                self.c += 1
            else:
                self.c = self.s1 + self.s2
        else:
            self.c = max(0, self.c - 1)
        if self.c >= self.s1:
            self.ever_confirmed = True
        return self.c

    @property
    def confirmed(self) -> bool:
        """``c >= s1``: a valid target now."""
        return self.c >= self.s1

    @property
    def is_ghost(self) -> bool:
        """Decayed to zero without ever being confirmed."""
        return self.c == 0 and not self.ever_confirmed

    @property
    def confidence(self) -> float:
        """``c / (s1 + s2)`` in ``[0, 1]``."""
        return self.c / float(self.s1 + self.s2) if self.s1 + self.s2 else 1.0


def cluster_passes_screening(
    num_points: int, snr_db_sum: float, min_points: int, min_snr_db: float
) -> bool:
    """The paper's threshold screening on point count and aggregate SNR."""
    return num_points >= min_points and snr_db_sum >= min_snr_db


def mirror_point(p_xy: F64, a_xy: F64, b_xy: F64) -> F64:
    """Mirror image ``(2,)`` of ``p_xy`` across the line through wall ends ``a_xy, b_xy``."""
    d = b_xy - a_xy
    n2 = float(d @ d)
    if n2 < 1e-12:
        return p_xy.copy()
    t = float((p_xy - a_xy) @ d) / n2
    foot = a_xy + t * d
    out: F64 = 2.0 * foot - p_xy
    return out


def _single_bounce_leg(
    candidate_xy: F64,
    stronger_xy: F64,
    image_xy: F64,
    sensor_xy: F64,
    tolerance_m: float,
) -> bool:
    """Range within ``tolerance_m`` of ``(d1 + d2) / 2`` and bearing between the direct and
    the image legs (widened by ``tolerance_m`` at the candidate's range)."""
    u1 = stronger_xy - sensor_xy
    u2 = image_xy - sensor_xy
    uc = candidate_xy - sensor_xy
    d1 = float(np.hypot(u1[0], u1[1]))
    d2 = float(np.hypot(u2[0], u2[1]))
    rc = float(np.hypot(uc[0], uc[1]))
    if min(d1, d2, rc) < 1e-6 or abs(rc - 0.5 * (d1 + d2)) > tolerance_m:
        return False
    a1 = float(np.arctan2(u1[1], u1[0]))
    span = float(np.angle(np.exp(1j * (float(np.arctan2(u2[1], u2[0])) - a1))))
    off = float(np.angle(np.exp(1j * (float(np.arctan2(uc[1], uc[0])) - a1))))
    if span < 0.0:  # measure the sector from the direct leg towards the image leg
        span, off = -span, -off
    margin = tolerance_m / rc
    return -margin <= off <= span + margin


def _side(p_xy: F64, a_xy: F64, b_xy: F64) -> float:
    """Which side of the line a -> b ``p_xy`` lies on: the sign of the 2-D cross product
    (0 on the line)."""
    return float(
        (b_xy[0] - a_xy[0]) * (p_xy[1] - a_xy[1]) - (b_xy[1] - a_xy[1]) * (p_xy[0] - a_xy[0])
    )


def single_bounce_ghost(
    candidate_xy: F64,
    stronger_xy: F64,
    walls: F64,
    sensor_xy: F64,
    tolerance_m: float,
) -> bool:
    """Is ``candidate_xy`` where the single-bounce ghost of ``stronger_xy`` off one of
    ``walls`` appears to a radar at ``sensor_xy``?

    Only walls with the radar and ``stronger_xy`` on the same side count. The candidate's
    range must be within ``tolerance_m`` of ``(d1 + d2) / 2`` (the path length is exact and
    range is what a radar measures best) and its bearing must lie between the bearings of
    the direct and the image legs, widened by ``tolerance_m`` at its range (where in that
    sector the angle spectrum peaks depends on the antennas).
    """
    for ax, ay, bx, by in walls:
        a = np.array([ax, ay])
        b = np.array([bx, by])
        if _side(stronger_xy, a, b) * _side(sensor_xy, a, b) <= 0.0:
            continue
        img = mirror_point(stronger_xy, a, b)
        if _single_bounce_leg(candidate_xy, stronger_xy, img, sensor_xy, tolerance_m):
            return True
    return False


def mirror_ghost(
    candidate_xy: F64,
    stronger_xy: F64,
    walls: F64,
    sensor_xy: F64,
    tolerance_m: float,
) -> bool:
    """Is ``candidate_xy`` the double-bounce image of ``stronger_xy`` across one of
    ``walls``?

    Parameters
    ----------
    walls
        ``(K, 4)`` wall segments ``[ax, ay, bx, by]`` in the world frame (m).
    sensor_xy
        ``(2,)`` sensor position: the candidate must lie on the far side of the wall from the
        sensor (the image is seen through the wall).
    """
    for ax, ay, bx, by in walls:
        a = np.array([ax, ay])
        b = np.array([bx, by])
        img = mirror_point(stronger_xy, a, b)
        if float(np.hypot(*(img - candidate_xy))) > tolerance_m:
            continue
        if _side(candidate_xy, a, b) * _side(sensor_xy, a, b) <= 0.0:
            return True
    return False
