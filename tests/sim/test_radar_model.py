from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from radar_fixtures import T_WS_FIXED, V_ZERO, point_target, walker

from emfall.config import SimRadarConfig, load_config_dict
from emfall.errors import ConfigError
from emfall.geometry import cartesian_to_spherical, spherical_to_cartesian, transform_points
from emfall.sim.calibration.sweep import sweep_calibration
from emfall.sim.radar.model import RadarModel
from emfall.sim.radar.scatterers import ObjectKind, Scatterers
from emfall.types import POINT_DTYPE

#: No measurement noise, no object fading: cells are exact.
EXACT = replace(
    SimRadarConfig(),
    range_noise_bins=0.0,
    azimuth_noise_deg=0.0,
    elevation_noise_deg=0.0,
    elevation_bias_deg_per_m=0.0,
    upright_bias_m=0.0,
    object_fading_db=0.0,
    object_dropout_prob=0.0,
    # The radar equation alone: no near-range rise of the detection noise floor.
    near_noise_range_m=0.0,
)


def world_of_sensor(r: float, az_deg: float, el_deg: float) -> np.ndarray:
    """World position of a point given in the fixed radar's spherical coordinates."""
    xyz_s = np.array(spherical_to_cartesian(r, np.deg2rad(az_deg), np.deg2rad(el_deg)))
    return transform_points(T_WS_FIXED, xyz_s)


def radial_velocity_w(r: float, az_deg: float, el_deg: float, v_mps: float) -> np.ndarray:
    u = world_of_sensor(r, az_deg, el_deg) - T_WS_FIXED[:3, 3]
    return v_mps * u / np.linalg.norm(u)


def detect_one(cfg, r, az, el, v_radial, rcs=100.0, seed=0):
    model = RadarModel(cfg)
    sc = point_target(world_of_sensor(r, az, el), radial_velocity_w(r, az, el, v_radial), rcs)
    return model.detect(sc, T_WS_FIXED, V_ZERO, np.random.default_rng(seed))


def test_point_target_lands_in_its_cells() -> None:
    # 3.0 m → bin round(3.0 / 0.084) = 36 → 3.024 m; 1.0 m/s → bin 11 → 1.023 m/s.
    pts, labels = detect_one(EXACT, 3.0, 20.0, 0.0, 1.0)
    assert pts.dtype == POINT_DTYPE
    assert pts.shape == (1,)
    r, az, el = cartesian_to_spherical(np.array([[pts["x"][0], pts["y"][0], pts["z"][0]]]))
    assert r[0] == pytest.approx(36 * 0.084, abs=1e-5)
    assert np.rad2deg(az[0]) == pytest.approx(20.0, abs=1e-3)
    assert np.rad2deg(el[0]) == pytest.approx(0.0, abs=1e-3)
    assert pts["doppler"][0] == pytest.approx(11 * 0.093, abs=1e-5)
    assert np.isnan(pts["noise"][0])
    assert pts["track_id"][0] == -1
    assert labels["kind"][0] == ObjectKind.PERSON
    assert labels["object_id"][0] == 1


def test_doppler_sign_is_positive_away() -> None:
    assert detect_one(EXACT, 3.0, 0.0, 0.0, -1.0)[0]["doppler"][0] < 0
    assert detect_one(EXACT, 3.0, 0.0, 0.0, 1.0)[0]["doppler"][0] > 0


@pytest.mark.parametrize(
    ("v_true", "v_seen"),
    [
        (4.40, 47 * 0.093),  # inside ±4.45: bin 47
        (5.00, -42 * 0.093),  # 5.00 - 8.90 = -3.90 → bin -42
        (-6.00, 31 * 0.093),  # -6.00 + 8.90 = 2.90 → bin 31
    ],
)
def test_doppler_wraps_past_max_velocity(v_true: float, v_seen: float) -> None:
    pts, _ = detect_one(EXACT, 3.0, 0.0, 0.0, v_true)
    assert pts["doppler"][0] == pytest.approx(v_seen, abs=1e-4)


def test_snr_falls_40_db_per_decade() -> None:
    model = RadarModel(EXACT)
    ranges = np.array([1.0, 1.5, 2.0, 3.0, 4.0, 5.0, 6.0])
    rng = np.random.default_rng(3)
    med = []
    for r in ranges:
        sc = point_target(world_of_sensor(r, 0.0, 0.0), radial_velocity_w(r, 0, 0, 1.0), 1e3)
        snr = [model.detect(sc, T_WS_FIXED, V_ZERO, rng)[0]["snr"][0] for _ in range(400)]
        med.append(np.median(snr))
    slope = np.polyfit(np.log10(ranges), med, 1)[0]
    assert slope == pytest.approx(-40.0, abs=2.0)


def test_default_snr_is_flattened_by_the_near_noise_term() -> None:
    # The defaults as shipped: the near-range noise term takes 10 log10(1 + 8^3.5) = 31.6 dB
    # at 1 m, so a 1 m^2 scatterer there is not at snr_reference_db, and mean SNR falls only
    # 6.3 dB from 1 m to 7 m (the radar equation alone: 40 log10(7) = 33.8 dB).
    cfg = SimRadarConfig()
    assert cfg.near_noise_range_m > cfg.max_range_m
    snr = RadarModel(cfg).mean_snr_db(np.ones(3), np.array([1.0, 3.0, 7.0]))
    assert snr[0] == pytest.approx(cfg.snr_reference_db - 31.61, abs=0.01)
    assert snr[0] - snr[2] == pytest.approx(6.34, abs=0.01)
    assert snr[0] > snr[1] > snr[2]
    plain = RadarModel(EXACT).mean_snr_db(np.ones(3), np.array([1.0, 3.0, 7.0]))
    assert plain[0] == pytest.approx(cfg.snr_reference_db)
    assert plain[0] - plain[2] == pytest.approx(40.0 * np.log10(7.0))
    # What the detections show at the defaults (fading and noise on): SNR nearly flat.
    model = RadarModel(replace(cfg, object_dropout_prob=0.0))
    rng = np.random.default_rng(3)
    med = []
    for r in (1.0, 6.0):
        sc = point_target(world_of_sensor(r, 0.0, 0.0), radial_velocity_w(r, 0, 0, 1.0), 0.05)
        snrs = [model.detect(sc, T_WS_FIXED, V_ZERO, rng)[0]["snr"] for _ in range(300)]
        med.append(float(np.median(np.concatenate(snrs))))
    assert med[0] - med[1] < 12.0  # the radar equation alone would give 31 dB


def test_cells_never_share_a_key() -> None:
    # 0.2 deg azimuth cells give azimuth indices up to +-286; packed into 8 bits they spilled
    # into the Doppler field, and two targets in different cells (azimuth index 143 at
    # Doppler bin 11, index -113 at bin 12) merged into one detection.
    cfg = replace(EXACT, azimuth_cell_deg=0.2)
    s = np.sin(np.deg2rad(0.2))
    az_a, az_b = np.rad2deg(np.arcsin(143.5 * s)), np.rad2deg(np.arcsin(-112.5 * s))
    v_a, v_b = 11 * 0.093, 12 * 0.093
    sc = Scatterers.concat(
        [
            point_target(
                world_of_sensor(3.0, az_a, 0.0), radial_velocity_w(3.0, az_a, 0, v_a), 100.0, 1
            ),
            point_target(
                world_of_sensor(3.0, az_b, 0.0), radial_velocity_w(3.0, az_b, 0, v_b), 100.0, 2
            ),
        ]
    )
    pts, labels = RadarModel(cfg).detect(sc, T_WS_FIXED, V_ZERO, np.random.default_rng(0))
    assert sorted(labels["object_id"].tolist()) == [1, 2]
    assert pts.size == 2


def test_cell_grids_too_fine_for_the_key_are_rejected() -> None:
    fine = replace(SimRadarConfig(), range_resolution_m=1e-9, doppler_resolution_mps=1e-9)
    with pytest.raises(ConfigError, match=r"do not fit the 63-bit cell key; coarsen range_res"):
        RadarModel(fine)
    with pytest.raises(
        ConfigError, match=r"config key 'sim\.radar\.azimuth_cell_deg' must be in \[0\.05, 90\.0\]"
    ):
        load_config_dict({"sim": {"radar": {"azimuth_cell_deg": 120.0}}})


def test_hard_static_clutter_removal_drops_slow_targets() -> None:
    hard = replace(EXACT, static_removal="hard")
    assert detect_one(hard, 3.0, 0.0, 0.0, 0.05)[0].size == 0
    assert detect_one(hard, 3.0, 0.0, 0.0, 0.0)[0].size == 0
    assert detect_one(hard, 3.0, 0.0, 0.0, 0.08)[0].size == 1


def _median_snr(cfg: SimRadarConfig, v: float, rcs: float) -> float:
    model = RadarModel(cfg)
    sc = point_target(world_of_sensor(3.0, 0, 0), radial_velocity_w(3.0, 0, 0, v), rcs)
    rng = np.random.default_rng(5)
    snr = [model.detect(sc, T_WS_FIXED, V_ZERO, rng)[0]["snr"] for _ in range(400)]
    return float(np.median(np.concatenate(snr)))


def test_mean_subtraction_weakens_slow_targets_by_one_minus_sinc_squared() -> None:
    # A target exactly at zero Doppler vanishes; at delta bins it keeps 1 - sinc^2(delta):
    # 0.01 m/s is 0.1075 bin -> 3.7 % of its power (-14.3 dB); from one bin on nothing is lost.
    assert EXACT.static_removal == "mean"
    assert detect_one(EXACT, 3.0, 0.0, 0.0, 0.0, rcs=1e4)[0].size == 0
    fast = _median_snr(EXACT, 0.2, 1e3)
    slow = _median_snr(EXACT, 0.01, 1e3)
    delta = 0.01 / EXACT.doppler_resolution_mps
    expected = 10 * np.log10(1 - np.sinc(delta) ** 2)
    assert slow - fast == pytest.approx(expected, abs=0.5)
    # What survives is reported in the first Doppler bin, never at zero velocity.
    pts, _ = detect_one(EXACT, 3.0, 0.0, 0.0, 0.02, rcs=1e4)
    assert pts.size == 1
    assert pts["doppler"][0] == pytest.approx(EXACT.doppler_resolution_mps, abs=1e-6)


def test_azimuth_fov_drops_and_elevation_clips() -> None:
    assert detect_one(EXACT, 3.0, 70.0, 0.0, 1.0)[0].size == 0
    pts, _ = detect_one(EXACT, 2.0, 0.0, 40.0, 1.0, rcs=1e4)
    assert pts.size == 1
    _, _, el = cartesian_to_spherical(np.array([[pts["x"][0], pts["y"][0], pts["z"][0]]]))
    assert np.rad2deg(el[0]) == pytest.approx(EXACT.elevation_fov_deg, abs=1e-3)


def test_elevation_bias_reads_low_targets_high_far_away() -> None:
    cfg = replace(EXACT, elevation_bias_deg_per_m=1.0)
    pts, _ = detect_one(cfg, 5.0, 0.0, -8.0, 1.0, rcs=1e3)
    _, _, el = cartesian_to_spherical(np.array([[pts["x"][0], pts["y"][0], pts["z"][0]]]))
    assert np.rad2deg(el[0]) == pytest.approx(-8.0 + 5.0 * 1.0, abs=0.2)


def test_same_cell_merges_to_the_strongest() -> None:
    p = world_of_sensor(3.0, 5.0, 0.0)
    v = radial_velocity_w(3.0, 5.0, 0.0, 1.0)
    sc = Scatterers.concat([point_target(p, v, 10.0, 1), point_target(p + 0.01, v, 1e4, 2)])
    pts, labels = RadarModel(EXACT).detect(sc, T_WS_FIXED, V_ZERO, np.random.default_rng(0))
    assert pts.size == 1
    assert labels["object_id"][0] == 2
    two = replace(EXACT, detections_per_cell=2, cell_integration=False)
    pts, labels = RadarModel(two).detect(sc, T_WS_FIXED, V_ZERO, np.random.default_rng(0))
    assert pts.size == 2
    assert labels["object_id"][0] == 2


def test_cell_integration_adds_weak_scatterers_of_one_cell() -> None:
    # 40 scatterers in one cell, each ~10 dB under the threshold on its own: with cell
    # integration their powers add (+16 dB: mean 6 dB over the threshold, so an Exp(1) cell
    # passes ~78 % of frames);
    # thresholding each scatterer alone detects it rarely.
    r = 5.0
    rcs_one = 10 ** ((EXACT.detection_threshold_db - 10.0 - EXACT.snr_reference_db) / 10) * r**4
    p = world_of_sensor(r, 0.0, 0.0)
    v = radial_velocity_w(r, 0.0, 0.0, 1.0)
    sc = Scatterers.concat([point_target(p + 0.002 * i, v, rcs_one, 1) for i in range(40)])
    rng = np.random.default_rng(0)
    together = RadarModel(EXACT)
    alone = RadarModel(replace(EXACT, cell_integration=False))
    n_together = sum(together.detect(sc, T_WS_FIXED, V_ZERO, rng)[0].size for _ in range(100))
    n_alone = sum(min(1, alone.detect(sc, T_WS_FIXED, V_ZERO, rng)[0].size) for _ in range(100))
    assert n_together >= 75
    assert n_together <= 100  # one detection per cell
    assert n_alone < n_together / 2


def test_cap_keeps_the_strongest() -> None:
    cfg = replace(EXACT, max_points=10)
    rcs = np.geomspace(10.0, 1e4, 40)
    parts = [
        point_target(world_of_sensor(1.0 + 0.15 * i, 0.0, 0.0), np.array([1.0, 0, 0]), a, i)
        for i, a in enumerate(rcs)
    ]
    sc = Scatterers.concat(parts)
    pts, _labels = RadarModel(cfg).detect(sc, T_WS_FIXED, V_ZERO, np.random.default_rng(0))
    assert pts.size == 10
    # The same draws without the cap: the capped frame is exactly its 10 strongest points,
    # in the uncapped order.
    full = RadarModel(EXACT).detect(sc, T_WS_FIXED, V_ZERO, np.random.default_rng(0))[0]
    assert full.size > 10
    strongest = np.sort(np.argsort(-full["snr"], kind="stable")[:10])
    assert pts.tobytes() == full[strongest].tobytes()


def test_same_seed_same_points() -> None:
    cfg = SimRadarConfig()
    model = RadarModel(cfg)
    sc = walker(0.3)
    a = model.detect(sc, T_WS_FIXED, V_ZERO, np.random.default_rng(9))
    b = model.detect(sc, T_WS_FIXED, V_ZERO, np.random.default_rng(9))
    assert a[0].tobytes() == b[0].tobytes()
    assert a[1].tobytes() == b[1].tobytes()


def test_extra_loss_removes_points_and_length_is_checked() -> None:
    model = RadarModel(EXACT)
    sc = point_target(world_of_sensor(3.0, 0, 0), radial_velocity_w(3.0, 0, 0, 1.0), 10.0)
    rng = np.random.default_rng(0)
    assert model.detect(sc, T_WS_FIXED, V_ZERO, rng, extra_loss_db=np.array([80.0]))[0].size == 0
    with pytest.raises(ValueError, match=r"extra_loss_db must have one value per scatterer \(1\)"):
        model.detect(sc, T_WS_FIXED, V_ZERO, rng, extra_loss_db=np.zeros(2))


def test_noise_field_when_reported() -> None:
    pts, _ = detect_one(replace(EXACT, report_noise=True, noise_floor_db=37.0), 3.0, 0, 0, 1.0)
    assert pts["noise"][0] == pytest.approx(37.0)


def test_empty_input() -> None:
    pts, labels = RadarModel(EXACT).detect(
        Scatterers.empty(), T_WS_FIXED, V_ZERO, np.random.default_rng(0)
    )
    assert pts.size == 0
    assert labels.size == 0


def _walk_frames(i: int, rng: np.random.Generator):
    t = (i * 0.055) % 6.0
    if t < 3.0:
        sc = walker(t, (3.5, -1.5), np.pi / 2, 1.0, rng)
    else:
        sc = walker(t - 3.0, (3.5, 1.5), -np.pi / 2, 1.0, rng)
    return sc, T_WS_FIXED, V_ZERO


def test_synthetic_walker_at_3_to_4_m_matches_table_a() -> None:
    # Self-check of the chain with the test walker (0.75 m^2, like the body model's 0.7)
    # at the calibrated defaults.
    (row,) = sweep_calibration(SimRadarConfig(), _walk_frames, n_frames=240, seed=1)
    assert 3.0 <= row.points_p50 <= 6.0
    assert 7.0 <= row.points_p90 <= 12.0
    assert 0.08 <= row.empty_share <= 0.30
    assert 7.0 <= row.snr_p50_db <= 11.0
    assert row.snr_p10_db - row.detection_threshold_db <= 3.0
    assert row.min_abs_doppler_mps >= 0.06


def test_sweep_raises_points_with_the_reference() -> None:
    rows = sweep_calibration(
        SimRadarConfig(), _walk_frames, snr_reference_db=[46.0, 58.0], n_frames=60
    )
    assert rows[0].points_mean < rows[1].points_mean


def test_bad_config_values_name_the_key() -> None:
    with pytest.raises(
        ConfigError, match=r"config key 'sim\.radar\.detections_per_cell' must be in \[1, 16\]"
    ):
        load_config_dict({"sim": {"radar": {"detections_per_cell": 0}}})
    with pytest.raises(
        ConfigError, match=r"config key 'sim\.radar\.object_fading_db' must be in \[0\.0, 20\.0\]"
    ):
        load_config_dict({"sim": {"radar": {"object_fading_db": -1.0}}})
    with pytest.raises(ConfigError, match=r"config key 'sim\.radar\.max_range_m' must be > "):
        load_config_dict({"sim": {"radar": {"max_range_m": 0.2}}})
    with pytest.raises(ConfigError, match=r"RadarModel needs a SimRadarConfig; got dict"):
        RadarModel({})  # type: ignore[arg-type]
