"""The detector on the hard negatives and the hard falls of real rooms, at the default config:
a squat to ~45 % of the standing height at two scales (a radar that reads the person tall or
short), a staged lying down on the floor, a fall seen by a radar whose field of view ends
above the floor, and a track-only fall (TI centre heights, no points)."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest
from synthetic import fall_events, person_tracks, rule_detector


def _ramp(t: float, t0: float, dur: float, a: float, b: float) -> float:
    u = min(max((t - t0) / dur, 0.0), 1.0)
    return a + (b - a) * u * u * (3.0 - 2.0 * u)


def _squat(top: float, low_share: float) -> Callable[[float], float]:
    # down in 1.1 s at t = 4, held 3 s, back up in 1.5 s
    def h(t: float) -> float:
        if t < 8.1:
            return _ramp(t, 4.0, 1.1, top, low_share * top)
        return _ramp(t, 8.1, 1.5, low_share * top, top)

    return h


#: Two fixed mounts that see the floor at the synthetic person's place (2, 1).
MOUNTS = [((0.0, 0.0, 1.2), 0.0), ((0.0, 0.0, 1.7), 15.0)]


@pytest.mark.parametrize(("mount", "tilt"), MOUNTS)
@pytest.mark.parametrize("top", [1.1, 1.6])
def test_squat_is_no_fall_but_the_same_drop_to_the_floor_is(
    mount: tuple[float, float, float], tilt: float, top: float
) -> None:
    for period in (0.055, 0.1):
        det = rule_detector()
        det.set_fixed_radar(mount, tilt, 20.0)
        squat = person_tracks(_squat(top, 0.45), 14.0, period_s=period, points_per_frame=2)
        assert fall_events(det, squat) == []
        det.reset()
        fall = person_tracks(_squat(top, 0.15), 8.0, period_s=period, points_per_frame=2)
        falls = fall_events(det, fall)
        assert len(falls) == 1
        assert falls[0].evidence["standing_m"] == pytest.approx(top, abs=0.15)


def _staged_lie(t: float) -> float:
    # kneel (1.5 -> 0.62 m), stay 3 s, hands and knees (0.42 m), stay 2 s, lie (0.2 m)
    if t < 7.2:
        return _ramp(t, 3.0, 1.4, 1.5, 0.62)
    if t < 10.4:
        return _ramp(t, 7.2, 1.2, 0.62, 0.42)
    return _ramp(t, 10.4, 1.2, 0.42, 0.2)


@pytest.mark.parametrize("period", [0.055, 0.1])
def test_staged_lying_down_on_the_floor_is_no_fall(period: float) -> None:
    det = rule_detector()
    frames = person_tracks(_staged_lie, 18.0, period_s=period, points_per_frame=2)
    assert fall_events(det, frames) == []
    assert det.judged  # the kneel was proposed, and rejected: it stopped at knee height
    # a fall from standing to the floor in the same place is one
    det.reset()
    fast = person_tracks(lambda t: _ramp(t, 3.0, 1.2, 1.5, 0.2), 8.0, period_s=period)
    falls = fall_events(det, fast)
    assert len(falls) == 1
    assert falls[0].evidence["descent_s"] < det.config.rule.max_descent_s


def _edge_fall(t: float) -> float:
    # falls at t = 3 s; the radar cannot see below ~0.6 m there, so the body reads at the edge
    return _ramp(t, 3.0, 0.8, 1.1, 0.61)


@pytest.mark.parametrize("period", [0.055, 0.1])
def test_fall_seen_by_a_radar_that_cannot_see_the_floor(period: float) -> None:
    # 1.7 m, 8 deg down, 20 deg half field of view, 2.06 m from the person: the lowest
    # height it can report there is 0.60 m
    radar = ((0.2, 0.0, 1.7), 8.0, 20.0)
    frames = person_tracks(_edge_fall, 10.0, period_s=period, points_per_frame=2, lying_below_m=0.7)
    det = rule_detector()
    det.set_fixed_radar(*radar)
    falls = fall_events(det, frames)
    assert len(falls) == 1
    assert falls[0].evidence["edge_m"] == pytest.approx(0.605, abs=0.01)
    # without the field-of-view floor (or without knowing the mount) it reads as a seat
    off = rule_detector(fov_edge_margin_m=0.0)
    off.set_fixed_radar(*radar)
    assert fall_events(off, frames) == []
    unknown = rule_detector()
    assert fall_events(unknown, frames) == []
    # a radar that cannot see below 1.2 m there cannot tell a fall from a seat: no alarm
    high = rule_detector()
    high.set_fixed_radar((0.2, 0.0, 2.2), 0.0, 20.0)
    high_frames = person_tracks(
        lambda t: _ramp(t, 3.0, 0.8, 1.6, 1.45), 10.0, period_s=period, lying_below_m=1.5
    )
    assert fall_events(high, high_frames) == []


@pytest.mark.parametrize("period", [0.055, 0.1])
def test_track_only_fall_and_squat(period: float) -> None:
    # TI's centre (0.9 x the profile) and no points: the fall alarms once, the squat never
    fall = person_tracks(
        lambda t: _ramp(t, 3.0, 1.0, 1.6, 0.3), 9.0, period_s=period, source="radar"
    )
    det = rule_detector()
    falls = fall_events(det, fall)
    assert len(falls) == 1
    assert falls[0].evidence["track_only"] == 1.0
    det.reset()
    squat = person_tracks(_squat(1.6, 0.45), 14.0, period_s=period, source="radar")
    assert fall_events(det, squat) == []
    assert np.isfinite(falls[0].evidence["descent_s"])
