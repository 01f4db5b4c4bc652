from __future__ import annotations

import numpy as np
import pytest

from emfall.perception.ghosts import (
    GhostConfidence,
    cluster_passes_screening,
    mirror_ghost,
    mirror_point,
    single_bounce_ghost,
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


def test_single_bounce_ghost_geometry() -> None:
    # wall x = 3, radar at the origin, person at (2, 1): image (4, 1); the single-bounce
    # path is d1 + d2 = sqrt(5) + sqrt(17), so the ghost's range is 3.18 m, its bearing
    # between the direct leg's 26.6 deg and the image leg's 14.0 deg
    wall = np.array([[3.0, -5.0, 3.0, 5.0]])
    sensor = np.array([0.0, 0.0])
    person = np.array([2.0, 1.0])
    r = 0.5 * (np.sqrt(5.0) + np.sqrt(17.0))

    def at(range_m: float, bearing_deg: float) -> np.ndarray:
        b = np.radians(bearing_deg)
        return np.array([range_m * np.cos(b), range_m * np.sin(b)])

    assert single_bounce_ghost(at(r, 20.0), person, wall, sensor, 0.2)
    assert single_bounce_ghost(at(r + 0.15, 14.0), person, wall, sensor, 0.2)
    assert not single_bounce_ghost(at(r + 0.3, 20.0), person, wall, sensor, 0.2)  # range off
    assert not single_bounce_ghost(at(r, 40.0), person, wall, sensor, 0.2)  # bearing off
    assert not single_bounce_ghost(np.array([2.5, 1.0]), person, wall, sensor, 0.2)
    # a source beyond the wall (the radar cannot see it off this wall) makes no ghost
    assert not single_bounce_ghost(at(r, 20.0), np.array([4.0, 1.0]), wall, sensor, 0.2)
    # the double-bounce rule is a different place: the image itself
    assert not mirror_ghost(at(r, 20.0), person, wall, sensor, 0.5)


def _points(xy: tuple[float, float], n: int = 5) -> np.ndarray:
    pts = np.zeros(n, dtype=POINT_DTYPE)
    pts["x"], pts["y"], pts["z"], pts["snr"] = xy[0], xy[1], 1.0, 10.0
    return readonly(pts)


def test_a_track_at_a_single_bounce_spot_is_no_person_while_it_stays_there() -> None:
    wall = np.array([[3.0, -5.0, 3.0, 5.0]])
    sensor = np.array([0.0, 0.0, 1.0])
    b = np.radians(20.0)
    r = 0.5 * (np.sqrt(5.0) + np.sqrt(17.0))
    spot = (r * np.cos(b), r * np.sin(b))
    prm = TrackerParams(mirror_single_tolerance_m=0.2)
    trk = MultiTargetTracker(prm, wall, 0.5)
    real = trk._birth(_cluster((2.0, 1.0)), 0.0, sensor)
    ghost = trk._birth(_cluster(spot), 0.1, sensor)
    trk._tracks = [real, ghost]
    for k in range(20):
        ghost.frame_points = _points(spot)
        ghost.is_human = True  # what the vote says: the image of a person reads tall
        trk.apply_mirror_rule(wall, sensor[:2], 0.5, 0.055)
        assert ghost.bounce_ghost, k
        assert not ghost.is_human, k
        assert not ghost.voter.latched
    assert not real.bounce_ghost
    assert not ghost.mirror_ghost  # not a ghost for good
    # it walks off the spot: human again once most of its recent frames are elsewhere
    ghost.x = ghost.x.copy()
    ghost.x[:2] = (1.0, -1.5)
    for _ in range(40):
        ghost.frame_points = _points((1.0, -1.5))
        trk.apply_mirror_rule(wall, sensor[:2], 0.5, 0.055)
    assert not ghost.bounce_ghost
    # frames without points of its own (coasting) are no evidence: a still person whose
    # track coasts on such a spot is not turned into a ghost
    ghost.x[:2] = spot
    ghost.frame_points = readonly(np.zeros(0, dtype=POINT_DTYPE))
    for _ in range(40):
        trk.apply_mirror_rule(wall, sensor[:2], 0.5, 0.055)
    assert not ghost.bounce_ghost


def test_single_bounce_rule_never_marks_a_latched_person_and_can_be_off() -> None:
    wall = np.array([[3.0, -5.0, 3.0, 5.0]])
    sensor = np.array([0.0, 0.0, 1.0])
    b = np.radians(20.0)
    r = 0.5 * (np.sqrt(5.0) + np.sqrt(17.0))
    spot = (r * np.cos(b), r * np.sin(b))
    for prm, latched in (
        (TrackerParams(mirror_single_tolerance_m=0.2), True),
        (TrackerParams(mirror_single_tolerance_m=0.0), False),
    ):
        trk = MultiTargetTracker(prm, wall, 0.5)
        real = trk._birth(_cluster((2.0, 1.0)), 0.0, sensor)
        person = trk._birth(_cluster(spot), 0.1, sensor)
        person.voter.latched = latched
        trk._tracks = [real, person]
        for _ in range(10):
            person.frame_points = _points(spot)
            trk.apply_mirror_rule(wall, sensor[:2], 0.5, 0.055)
        assert not person.bounce_ghost


def test_human_voter_held_s_and_restart() -> None:
    from emfall.perception.nonhuman import HumanVoter

    v = HumanVoter(1.05, 0.8, 4, 2.0, 0.6, 1.5, min_votes=1)
    assert v.held_s(0.0) == -np.inf
    v.vote(0.0, 1.6, 1.0, 10)
    v.vote(0.5, 1.6, 1.0, 10)
    assert v.held_s(0.5) == pytest.approx(0.5)
    v.restart()  # a ghost for now: the clock starts again at the next vote
    v.vote(0.6, 1.6, 1.0, 10)
    assert v.held_s(0.6) == pytest.approx(0.0)
    v.vote(2.2, 1.6, 1.0, 10)
    assert v.latched
    assert v.held_s(2.2) == np.inf
