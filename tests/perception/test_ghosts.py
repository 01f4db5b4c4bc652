from __future__ import annotations

import numpy as np
import pytest

from emfall.perception.ghosts import (
    GhostConfidence,
    cluster_passes_screening,
    mirror_ghost,
    mirror_point,
)
from emfall.perception.tracker import ClusterMeasurement, MultiTargetTracker, TrackerParams
from emfall.types import POINT_DTYPE, readonly


@pytest.mark.parametrize(
    ("c", "detected", "expected"),
    [
        # s1 = 3, s2 = 2. Detected and c < s1 - 1 = 2: increment.
        (0, True, 1),
        (1, True, 2),
        # detected and c >= s1 - 1: jump to (clamp at) s1 + s2.
        (2, True, 5),
        (3, True, 5),
        (5, True, 5),
        # not detected: one-step decay, floor at zero.
        (5, False, 4),
        (1, False, 0),
        (0, False, 0),
    ],
)
def test_eq5_truth_table(c: int, detected: bool, expected: int) -> None:
    g = GhostConfidence(3, 2)
    g.c = c
    assert g.step(detected) == expected


def test_eq5_confirmed_at_s1_and_ghost_when_decayed_unconfirmed() -> None:
    g = GhostConfidence(3, 2)
    g.step(True)
    assert not g.confirmed
    g.step(True)
    assert g.c == 2
    assert not g.confirmed
    g.step(False)
    g.step(False)
    assert g.is_ghost  # decayed to 0 before ever reaching s1
    g.step(True)
    g.step(True)
    g.step(True)
    assert g.c == 5
    assert g.confirmed
    assert g.confidence == 1.0
    for _ in range(5):
        g.step(False)
    assert g.c == 0
    assert not g.is_ghost


def test_bad_thresholds() -> None:
    with pytest.raises(ValueError, match=r"'s1' parameter must be >= 1"):
        GhostConfidence(0, 2)


def test_screening() -> None:
    assert cluster_passes_screening(3, 20.0, 3, 15.0)
    assert not cluster_passes_screening(2, 50.0, 3, 15.0)
    assert not cluster_passes_screening(5, 10.0, 3, 15.0)


def test_mirror_across_a_wall() -> None:
    wall = np.array([[3.0, -5.0, 3.0, 5.0]])  # the line x = 3
    np.testing.assert_allclose(
        mirror_point(np.array([2.0, 1.0]), wall[0, :2], wall[0, 2:]), [4.0, 1.0]
    )
    sensor = np.array([0.0, 0.0])
    assert mirror_ghost(np.array([4.1, 1.0]), np.array([2.0, 1.0]), wall, sensor, 0.5)
    assert not mirror_ghost(np.array([2.5, 1.0]), np.array([2.0, 1.0]), wall, sensor, 0.5)


def _cluster(xy: tuple[float, float]) -> ClusterMeasurement:
    return ClusterMeasurement(
        centroid=np.array([xy[0], xy[1], 1.0]),
        variance=np.full(3, 0.01),
        doppler=0.0,
        points=readonly(np.zeros(0, dtype=POINT_DTYPE)),
        window_points=8,
        window_snr_db=80.0,
    )


def test_mirror_rule_marks_an_image_but_never_a_latched_person() -> None:
    wall = np.array([[3.0, -5.0, 3.0, 5.0]])  # the line x = 3
    sensor = np.array([0.0, 0.0, 1.0])
    trk = MultiTargetTracker(TrackerParams(), wall, 0.5)
    real = trk._birth(_cluster((2.0, 1.0)), 0.0, sensor)
    image = trk._birth(_cluster((4.1, 1.0)), 0.1, sensor)  # younger, beyond the wall
    trk._tracks = [real, image]
    trk.apply_mirror_rule(wall, sensor[:2], 0.5)
    assert image.mirror_ghost
    assert not real.mirror_ghost
    # the same geometry with the younger track already a latched person: not a ghost
    trk2 = MultiTargetTracker(TrackerParams(), wall, 0.5)
    real2 = trk2._birth(_cluster((2.0, 1.0)), 0.0, sensor)
    person = trk2._birth(_cluster((4.1, 1.0)), 0.1, sensor)
    person.voter.latched = True
    trk2._tracks = [real2, person]
    trk2.apply_mirror_rule(wall, sensor[:2], 0.5)
    assert not person.mirror_ghost
