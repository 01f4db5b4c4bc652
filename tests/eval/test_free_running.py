"""Scoring of free-running days: alarms matched to falls, false alarms per hour, pet jumps."""

from __future__ import annotations

import numpy as np
import pytest

from emfall.eval.free_running import (
    DaySegment,
    baseline_alarms,
    poisson_upper95,
    score_alarms,
)


def _segment(
    t0: float, falls: tuple[float, ...], pet_jump_at: float | None = None, minutes: float = 10.0
) -> DaySegment:
    t = t0 + np.arange(0.0, 60.0 * minutes, 0.1)  # at 10 fps
    pet = ["walk"] * t.size
    if pet_jump_at is not None:
        i = round((pet_jump_at - t0) / 0.1)
        pet[i : i + 8] = ["jump_off"] * 8
    return DaySegment(
        family="S3",
        seed=0,
        t=t,
        frames=[()] * t.size,
        falls_s=falls,
        activity=("walk",) * t.size,
        pet_activity=tuple(pet),
        pet="cat",
    )


def test_alarms_are_matched_to_falls_and_the_rest_counted_per_hour() -> None:
    segs = [_segment(0.0, (100.0,), pet_jump_at=300.0), _segment(600.0, (900.0, 1100.0))]
    # fall at 100 s: two alarms (one counts); 900 s: early by 1 s (counts); 1100 s: missed;
    # 300.5 s: after the cat's jump (false); 700 s: false
    alarms = [103.0, 108.0, 899.0, 300.5, 700.0]
    r = score_alarms("x", segs, alarms)
    assert r.hours == pytest.approx(20.0 / 60.0)
    assert (r.falls, r.detected, r.missed, r.false_alarms) == (3, 2, 1, 2)
    assert r.per_hour == pytest.approx(2 / (20.0 / 60.0))
    assert r.latency_s == pytest.approx([3.0, -1.0])
    assert (r.pet_jumps_off, r.pet_jump_alarms) == (1, 1)
    assert sum(r.false_alarm_context.values()) == 2
    assert any("jump_off" in k for k in r.false_alarm_context)
    j = r.as_json()
    assert j["false_alarms_per_8h"] == pytest.approx(48.0)
    assert j["false_alarm_upper95_per_8h"] > j["false_alarms_per_8h"]


def test_an_alarm_too_early_or_too_late_is_false() -> None:
    segs = [_segment(0.0, (100.0,))]
    r = score_alarms("x", segs, [97.0, 116.0])
    assert (r.detected, r.false_alarms) == (0, 2)


def test_poisson_upper_bound_of_zero_events_is_three() -> None:
    assert poisson_upper95(0) == pytest.approx(2.996, abs=1e-3)
    assert poisson_upper95(5) > 5


class _Threshold:
    """A 'model' whose probability is the share of frames with points in the window."""

    def predict_proba(self, seqs: list[object]) -> np.ndarray:
        return np.array([np.mean([p.shape[0] > 0 for p in s.points]) for s in seqs])  # type: ignore[attr-defined]


def test_baseline_alarms_slide_and_merge() -> None:
    from emfall.types import POINT_DTYPE, Track

    seg = _segment(0.0, (), minutes=1.0)
    pts = np.zeros(5, dtype=POINT_DTYPE)
    frames = []
    for ti in seg.t:
        on = 10.0 <= ti <= 30.0 or 40.0 <= ti <= 43.0
        frames.append(
            (
                Track(
                    track_id=1,
                    state=np.zeros(6),
                    covariance=np.eye(6),
                    points=pts if on else pts[:0],
                    is_human=True,
                    confidence=1.0,
                    age_s=float(ti),
                    status="confirmed",
                    timestamp_s=float(ti),
                ),
            )
        )
    seg = DaySegment("S1", 0, seg.t, frames, (), seg.activity, seg.pet_activity, None)
    alarms = baseline_alarms([seg], _Threshold(), threshold=0.9)
    # one alarm for the 20-s stretch (alarms 1 s apart merge), one for the 3-s one (more
    # than merge_s later)
    assert len(alarms) == 2
    assert 12.0 <= alarms[0] <= 14.0
    assert 42.0 <= alarms[1] <= 44.0
