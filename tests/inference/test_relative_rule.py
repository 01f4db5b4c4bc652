"""The rule's heights relative to the person (settled below a share of the standing height)
and the staged-descent veto (a deliberate lying down is no fall)."""

from __future__ import annotations

import dataclasses

import numpy as np

from emfall.config import RuleConfig
from emfall.inference.rule import (
    StageValues,
    decide,
    descent_time,
    settled_limit,
    standing_height,
)

CFG = dataclasses.replace(RuleConfig(), settle_relative_max=0.3, max_descent_s=3.0)


def _fall_values(**kw: float) -> StageValues:
    base = StageValues(p_drop=0.9, H_avg=-0.8, W_max=0.9, R_h=0.9, settled_m=0.25)
    return dataclasses.replace(base, **kw)


def _smoothstep(t: np.ndarray, t0: float, dur: float, top: float, low: float) -> np.ndarray:
    u = np.clip((t - t0) / dur, 0.0, 1.0)
    return top + (low - top) * u * u * (3.0 - 2.0 * u)


def test_settled_limit_is_the_lower_of_h_th_and_the_share_of_standing_height() -> None:
    assert settled_limit(_fall_values(standing_m=1.6), CFG) == np.float64(0.3 * 1.6)
    assert settled_limit(_fall_values(standing_m=2.5), CFG) == CFG.height_threshold_m
    assert settled_limit(_fall_values(), CFG) == CFG.height_threshold_m  # standing unknown
    off = dataclasses.replace(CFG, settle_relative_max=1.0)
    assert settled_limit(_fall_values(standing_m=1.0), off) == CFG.height_threshold_m


def test_squat_at_forty_percent_of_standing_is_rejected_at_any_scale() -> None:
    # the same squat seen by a radar that reads the person tall (1.6 m) or short (1.1 m)
    for standing in (1.1, 1.6):
        squat = _fall_values(standing_m=standing, settled_m=0.41 * standing)
        fall = _fall_values(standing_m=standing, settled_m=0.16 * standing)
        assert not decide(squat, CFG, drop_threshold=0.5).fall
        assert decide(fall, CFG, drop_threshold=0.5).fall


def test_staged_descent_fails_z1_and_a_fast_one_passes() -> None:
    assert not decide(_fall_values(descent_s=4.5), CFG, drop_threshold=0.5).z1
    assert decide(_fall_values(descent_s=1.2), CFG, drop_threshold=0.5).fall
    assert decide(_fall_values(), CFG, drop_threshold=0.5).fall  # unknown: no veto
    off = dataclasses.replace(CFG, max_descent_s=0.0)
    assert decide(_fall_values(descent_s=9.0), off, drop_threshold=0.5).fall


def test_descent_time_of_a_fall_and_of_a_staged_lying_down() -> None:
    for period in (0.055, 0.1):
        t = np.arange(0.0, 20.0, period)
        fall = _smoothstep(t, 10.0, 1.1 / 0.608, 1.5, 0.22)  # 10-90 % in 1.1 s
        d = descent_time(t, fall, 9.0, 16.0, 1.5, 0.22)
        assert 0.2 < d < 1.0
        # kneel (to 0.6 m), pause 3 s, hands and knees (0.4 m), pause 2 s, lie (0.22 m)
        staged = np.minimum.reduce(
            [
                _smoothstep(t, 5.0, 1.6, 1.5, 0.6),
                _smoothstep(t, 9.6, 1.5, 1.5, 0.4),
                _smoothstep(t, 13.1, 1.5, 1.5, 0.22),
            ]
        )
        assert descent_time(t, staged, 12.0, 18.0, 1.5, 0.22) > 3.0
    # never reached the bottom: unknown
    t = np.arange(0.0, 5.0, 0.1)
    assert np.isnan(descent_time(t, np.full(t.shape, 1.2), 0.0, 5.0, 1.5, 0.22))


def test_standing_height_reads_before_the_drop_with_a_floor() -> None:
    t = np.arange(0.0, 12.0, 0.1)
    h = np.where(t < 10.0, 1.5, 0.3)
    assert abs(standing_height(t, h, 10.0, 10.0, 1.0) - 1.5) < 1e-9
    assert standing_height(t, np.full(t.shape, 0.5), 10.0, 10.0, 1.0) == 1.0
    assert np.isnan(standing_height(t, h, 0.0, 10.0, 1.0))
