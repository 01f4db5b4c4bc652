"""CaptureClock: how raw TI captures, which record no wall time, are timed."""

from __future__ import annotations

import dataclasses

import pytest

from emfall.io.replay_formats import DEFAULT_TI_FRAME_PERIOD_S, CaptureClock
from emfall.types import RadarFrame


def _frames(n: int, cycles_step: int = 0) -> list[RadarFrame]:
    base = RadarFrame(frame_number=1, timestamp_s=0.0)
    return [
        dataclasses.replace(
            base, frame_number=1 + k, time_cpu_cycles=(1 + k) * cycles_step if cycles_step else 0
        )
        for k in range(n)
    ]


def test_3dpt_frames_without_cycles_take_the_default_period() -> None:
    clock = CaptureClock(None, default_period_s=0.1)
    times = [clock.stamp(f).timestamp_s for f in _frames(4)]
    assert times == pytest.approx([0.0, 0.1, 0.2, 0.3])
    clock = CaptureClock(None)
    times = [clock.stamp(f).timestamp_s for f in _frames(3)]
    assert times == pytest.approx([0.0, DEFAULT_TI_FRAME_PERIOD_S, 2 * DEFAULT_TI_FRAME_PERIOD_S])


def test_cycle_counter_wins_over_the_default_and_an_explicit_period_over_both() -> None:
    clock = CaptureClock(None, default_period_s=0.1)
    times = [clock.stamp(f).timestamp_s for f in _frames(3, cycles_step=10_000_000)]
    assert times == pytest.approx([0.0, 0.05, 0.10])  # 10 M cycles at 200 MHz
    clock = CaptureClock(0.2, default_period_s=0.1)
    times = [clock.stamp(f).timestamp_s for f in _frames(3, cycles_step=10_000_000)]
    assert times == pytest.approx([0.0, 0.2, 0.4])
