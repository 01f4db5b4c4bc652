"""The upright bias: an upright person's points read higher, a lying person's do not."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from radar_fixtures import T_WS_FIXED, V_ZERO

from emfall.config import SimRadarConfig
from emfall.errors import ConfigError
from emfall.geometry import transform_points
from emfall.sim.radar.model import UPRIGHT_RAMP_M, RadarModel, upright_bias
from emfall.sim.radar.scatterers import ObjectKind, Scatterers

#: Exact geometry (no noise, no fading, no range bias) so heights can be compared.
EXACT = replace(
    SimRadarConfig(),
    range_noise_bins=0.0,
    azimuth_noise_deg=0.0,
    elevation_noise_deg=0.0,
    elevation_bias_deg_per_m=0.0,
    object_fading_db=0.0,
    object_dropout_prob=0.0,
    near_noise_range_m=0.0,
)


def column(top_m: float, kind: ObjectKind = ObjectKind.PERSON, x_m: float = 3.0) -> Scatterers:
    """A vertical line of strong scatterers 0.1 m ... ``top_m`` high, ``x_m`` in front of
    the radar, moving toward it at 1 m/s (one object)."""
    z = np.linspace(0.1, top_m, 8)
    n = z.size
    pos = np.stack([np.full(n, x_m), np.zeros(n), z], axis=1)
    vel = np.tile([-1.0, 0.0, 0.0], (n, 1))
    return Scatterers(
        pos,
        vel,
        np.full(n, 50.0),
        np.zeros(n, np.int32),
        np.full(n, kind, np.uint8),
        np.zeros(n, np.uint8),
    )


def test_bias_ramps_in_with_the_highest_body_point() -> None:
    cfg = replace(EXACT, upright_bias_m=0.4, upright_top_m=1.2)
    every = np.arange(8)
    # Highest point 1.7 m: full bias; 1.2 + half the ramp: half of it; 0.3 m (lying): none.
    assert upright_bias(cfg, column(1.7), every) == pytest.approx(np.full(8, 0.4))
    half = upright_bias(cfg, column(1.2 + 0.5 * UPRIGHT_RAMP_M), every)
    assert half == pytest.approx(np.full(8, 0.2))
    assert not upright_bias(cfg, column(0.3), every).any()
    # Pets and ghosts get none, and 0 switches it off.
    assert not upright_bias(cfg, column(1.7, ObjectKind.PET), every).any()
    assert not upright_bias(cfg, column(1.7, ObjectKind.GHOST), every).any()
    assert not upright_bias(replace(cfg, upright_bias_m=0.0), column(1.7), every).any()


def mean_height(cfg: SimRadarConfig, sc: Scatterers) -> float:
    pts, _ = RadarModel(cfg).detect(sc, T_WS_FIXED, V_ZERO, np.random.default_rng(0))
    assert pts.size > 0
    w = transform_points(T_WS_FIXED, np.stack([pts["x"], pts["y"], pts["z"]], axis=1))
    return float(w[:, 2].mean())


def test_an_upright_person_reads_higher_and_a_lying_one_does_not() -> None:
    on = replace(EXACT, upright_bias_m=0.3, elevation_fov_deg=60.0)
    off = replace(on, upright_bias_m=0.0)
    standing, lying = column(1.7), column(0.3)
    assert mean_height(on, standing) - mean_height(off, standing) == pytest.approx(0.3, abs=0.03)
    assert mean_height(on, lying) == mean_height(off, lying)


def test_the_biased_elevation_is_still_clipped_at_the_fov() -> None:
    # 2 m away and 1.1 m up, a point 1.8 m high reads at 19.3 deg; +0.45 m would be 31 deg.
    cfg = replace(EXACT, upright_bias_m=0.45)
    pts, _ = RadarModel(cfg).detect(
        column(1.8, x_m=2.0).select(np.array([7])), T_WS_FIXED, V_ZERO, np.random.default_rng(0)
    )
    el = np.degrees(np.arcsin(pts["z"] / np.sqrt(pts["x"] ** 2 + pts["y"] ** 2 + pts["z"] ** 2)))
    assert el == pytest.approx(np.full(pts.size, cfg.elevation_fov_deg), abs=1e-6)


def test_bad_upright_settings_are_refused() -> None:
    with pytest.raises(ConfigError, match="upright_bias_m"):
        SimRadarConfig.preset("3dpt", upright_bias_m=-0.1)
    with pytest.raises(ConfigError, match="upright_top_m"):
        SimRadarConfig.preset("3dpt", upright_top_m=5.0)
