"""The drop read where it happened (z1) and the settled post-drop height (z2): truth tables
of the pure functions and the detector on sparse, silent and sit-like post-drop windows."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from synthetic import fall_events, fall_profile, person_tracks, rule_detector

from emfall.config import RuleConfig
from emfall.inference.rule import StageValues, decide, drop_span, settled_height


def test_drop_span_reads_the_descent_anywhere_in_the_episode() -> None:
    t = np.arange(0.0, 6.0, 0.1)
    h = np.where(t < 2.0, 1.2, np.where(t < 2.6, 1.2 - (t - 2.0) / 0.6, 0.2))
    # window ends late (4.2-5.0 s: the person already lies): the 1.5 s window misses it
    assert drop_span(t, h, 4.2, 5.0, 1.5) == pytest.approx(0.0)
    # the episode spans the descent: the whole 1.0 m is read
    assert drop_span(t, h, 2.0, 5.0, 1.5) == pytest.approx(1.0)
    # no frame in the range
    assert drop_span(t, h, 7.0, 8.0, 1.5) == 0.0


def test_settled_height_pools_late_points_then_falls_back() -> None:
    tz = np.array([1.0, 1.1, 2.5, 2.6, 2.7, 2.8])
    z = np.array([1.5, 1.4, 0.3, 0.2, 0.25, 0.9])
    # (2.0, 3.0]: four points, median 0.275 (one high outlier does not move it)
    assert settled_height(tz, z, 0.5, 3.0, 1.0, 3, 9.0) == pytest.approx(0.275)
    # late window (3.0, 4.0] empty: the last 3 points after the drop
    assert settled_height(tz, z, 0.5, 4.0, 1.0, 3, 9.0) == pytest.approx(0.25)
    # fewer than 3 points after the drop at all: the fallback (coasting track's height)
    assert settled_height(tz, z, 2.65, 4.0, 1.0, 3, 0.4) == pytest.approx(0.4)
    # after a large drop an empty late window leaves the height unknown
    assert np.isnan(settled_height(tz, z, 0.5, 4.0, 1.0, 3, 9.0, vanished=True))


def _values(**kw: float) -> StageValues:
    base = {"p_drop": 0.9, "H_avg": -0.6, "W_max": 1.0, "R_h": 1.0}
    base.update(kw)
    return StageValues(**base)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("settled", "fall"),
    [(0.3, True), (0.59, True), (0.61, False), (0.9, False), (float("nan"), True)],
)
def test_settled_height_gates_z2(settled: float, fall: bool) -> None:
    d = decide(_values(settled_m=settled), RuleConfig(), drop_threshold=0.5)
    assert d.fall is fall
    assert (d.score > 0.5) is fall


def test_settled_check_can_be_switched_off() -> None:
    cfg = RuleConfig(use_settled=False)
    assert decide(_values(settled_m=0.9), cfg, drop_threshold=0.5).fall


@pytest.mark.parametrize(("span", "z1"), [(0.0, False), (0.29, False), (0.31, True)])
def test_z1_reads_the_drop_span(span: float, z1: bool) -> None:
    v = _values(H_avg=-0.2, drop_span_m=span)
    assert decide(v, RuleConfig(), drop_threshold=0.5).z1 is z1
    assert not decide(v, RuleConfig(pre_fall_on_drop=False), drop_threshold=0.5).z1


@pytest.mark.parametrize(
    ("H_avg", "recent_m", "z1"),
    [
        (-0.2, 0.15, True),  # the drop led up to t_f
        (-0.1, 0.15, False),  # a pause since (a kneel, a hold): the span no longer counts
        (0.05, 0.15, False),
        (-0.1, 0.0, True),  # gate off
    ],
)
def test_z1_reads_the_drop_span_only_when_it_is_recent(
    H_avg: float, recent_m: float, z1: bool
) -> None:
    v = _values(H_avg=H_avg, drop_span_m=0.9)
    cfg = RuleConfig(drop_span_recent_m=recent_m)
    assert decide(v, cfg, drop_threshold=0.5).z1 is z1


@pytest.mark.parametrize("period", [0.055, 0.1])
def test_sparse_post_fall_cloud_gives_one_event(period: float) -> None:
    # 1 point per frame, every other frame empty after the fall (real 3DPT, calibration H)
    frames = person_tracks(
        fall_profile(3.0),
        12.0,
        period_s=period,
        points_per_frame=1,
        silent=lambda t: t > 3.6 and int(t / period) % 2 == 0,
    )
    falls = fall_events(rule_detector(), frames)
    assert len(falls) == 1
    assert falls[0].evidence["settled_m"] < 0.4
    assert falls[0].evidence["drop_span_m"] > 0.7


def test_sit_then_silence_is_not_a_fall() -> None:
    # a fast drop to chair height, then the still sitter vanishes from the cloud: silence
    # filled R_h before; the settled height (the points that did arrive) now says "seated"
    frames = person_tracks(
        fall_profile(3.0, drop_s=0.5, top=1.3, floor=0.85), 12.0, silent=lambda t: t > 4.0
    )
    det = rule_detector()
    assert fall_events(det, frames) == []
    assert not det.judged or all(v.settled_m > 0.6 for *_x, v in det.judged)


def test_pet_with_a_fall_profile_never_alarms() -> None:
    frames = person_tracks(fall_profile(3.0), 12.0, is_human=False, points_per_frame=1)
    assert fall_events(rule_detector(), frames) == []


def test_a_track_human_only_just_before_the_drop_opens_none() -> None:
    frames = person_tracks(fall_profile(3.0), 12.0)
    late = [
        (t, tuple(dataclasses.replace(tr, is_human=t >= 2.8) for tr in trs)) for t, trs in frames
    ]
    # human 0.2 s before the descent: with a 2 s minimum no episode may open in time
    assert fall_events(rule_detector(min_human_s=2.0), late) == []
    assert len(fall_events(rule_detector(min_human_s=0.0), late)) == 1
    early = [
        (t, tuple(dataclasses.replace(tr, is_human=t >= 0.5) for tr in trs)) for t, trs in frames
    ]
    assert len(fall_events(rule_detector(min_human_s=2.0), early)) == 1


def test_drop_span_ignores_descents_from_below_the_start_height() -> None:
    t = np.arange(0.0, 4.0, 0.1)
    h = np.where(t < 2.0, 0.7, 0.1)  # a 0.6 m drop from knee height (a pet off a sofa)
    assert drop_span(t, h, 1.5, 3.0, 1.5, min_start=0.8) == 0.0
    assert drop_span(t, h, 1.5, 3.0, 1.5) == pytest.approx(0.6)
