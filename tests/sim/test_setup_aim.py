"""Set-up tilts are aimed: the radar sees a standing head 2 m away and the floor from 3 m."""

from __future__ import annotations

import numpy as np
import pytest

from emfall.sim.scenes.setups import (
    MODULE_ELEVATION_FOV_DEG,
    VIEW_FLOOR_FROM_M,
    VIEW_HEAD_AT_M,
    SetupMix,
    viewing_tilt_span,
)


def test_hand_worked_spans() -> None:
    # ISK 0.8 m up: the head 1.0 m above at 2 m is 26.6 deg up, beyond the 20 deg search
    # already at no tilt: the upper limit (no down-tilt) wins.
    assert viewing_tilt_span(0.8, "isk", (0.0, 15.0)) == (0.0, 0.0)
    # ISK 2.2 m up: the floor at 3 m is 36.3 deg down, 16.3 beyond the search: tilt 15.
    assert viewing_tilt_span(2.2, "isk", (0.0, 15.0)) == pytest.approx((15.0, 15.0))
    # ISK 1.3 m up: head 14.0 deg up (tilt <= 6.0), floor 23.4 deg down (tilt >= 3.4).
    lo, hi = viewing_tilt_span(1.3, "isk", (0.0, 15.0))
    assert lo == pytest.approx(np.degrees(np.arctan2(1.3, 3.0)) - 20.0)
    assert hi == pytest.approx(20.0 - np.degrees(np.arctan2(0.5, 2.0)))
    # The AOP's +-40 deg search allows the whole span at 1.0 m.
    assert viewing_tilt_span(1.0, "aop", (0.0, 15.0)) == (0.0, 15.0)


def test_draws_stay_where_the_radar_sees_head_and_floor() -> None:
    mix = SetupMix()
    head_z, head_d = VIEW_HEAD_AT_M
    for i in range(200):
        s = mix.draw(np.random.default_rng(i))
        fov = MODULE_ELEVATION_FOV_DEG[s.module]
        lo, hi = viewing_tilt_span(s.height_m, s.module, mix.tilt_deg)
        assert 0.0 <= lo <= s.tilt_deg <= hi <= 15.0
        # The head is in view unless even no tilt cannot keep it there (a low ISK).
        head_el = np.degrees(np.arctan2(head_z - s.height_m, head_d)) + s.tilt_deg
        assert head_el <= fov + 1e-9 or s.tilt_deg == 0.0
        # The floor at 3 m is in view unless the head or the 15 deg limit forbids the tilt.
        floor_el = np.degrees(np.arctan2(s.height_m, VIEW_FLOOR_FROM_M)) - s.tilt_deg
        assert floor_el <= fov + 1e-9 or s.tilt_deg == hi


def test_unaimed_mix_draws_over_the_whole_span() -> None:
    tilts = [SetupMix(aimed=False).draw(np.random.default_rng(i)).tilt_deg for i in range(200)]
    assert min(tilts) < 1.0
    assert max(tilts) > 14.0
    # The same draw, aimed, consumes the same random numbers (platform, height, module).
    a = SetupMix().draw(np.random.default_rng(5))
    b = SetupMix(aimed=False).draw(np.random.default_rng(5))
    assert (a.platform, a.height_m, a.module, a.profile) == (
        b.platform,
        b.height_m,
        b.module,
        b.profile,
    )
