"""The drop detector's radar-invariant input: standing-height normalisation and training-time
augmentation (emfall.inference.mlp, emfall.inference.features.standing_series,
emfall.eval.training.augment_series)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from synthetic import fall_profile, person_tracks, rule_model

from emfall.config import FeatureConfig, InferenceConfig, MlpConfig
from emfall.eval.training import augment_series
from emfall.inference.detector import FallDetector
from emfall.inference.features import (
    SlidingP90,
    extract_features,
    series_from_tracks,
    standing_series,
)
from emfall.inference.mlp import DropMLP, load_models, save_models
from emfall.types import Track


def _scaled(frames: list[tuple[float, tuple[Track, ...]]], s: float):
    """The same recording with every height (points and centre) multiplied by ``s``."""
    out = []
    for t, trs in frames:
        new = []
        for tr in trs:
            pts = tr.points.copy()
            pts["z"] = pts["z"] * s
            state = tr.state.copy()
            state[2] *= s
            new.append(dataclasses.replace(tr, points=pts, state=state))
        out.append((t, tuple(new)))
    return out


def _trained(normalise: str) -> DropMLP:
    """A hand-set model (``synthetic.rule_model``) reading raw or normalised rows."""
    m = rule_model()
    m.normalise = normalise
    return m


def _probabilities(model: DropMLP, frames) -> np.ndarray:
    det = FallDetector(InferenceConfig(), {"points": model, "track": model})
    out = []
    for t, trs in frames:
        det.update(trs, t)
        out.append(det.probabilities.get(1, 0.0))
    return np.asarray(out)


def test_normalised_model_reads_the_same_person_on_a_radar_that_reads_taller() -> None:
    # A person read 1.3x taller (a real 3DPT cloud against the simulator): a normalised model
    # gives the same drop probability at every frame; the raw model does not.
    frames = person_tracks(fall_profile(12.0, top=1.2, floor=0.2), 16.0, seed=3)
    tall = _scaled(frames, 1.3)
    norm = _trained("standing")
    a, b = _probabilities(norm, frames), _probabilities(norm, tall)
    # the first frames: the standing height is still the floor of 1 m for the short reading
    late = np.arange(len(frames)) > 40
    np.testing.assert_allclose(a[late], b[late], atol=1e-5)
    raw = _trained("none")
    ra, rb = _probabilities(raw, frames), _probabilities(raw, tall)
    assert np.max(np.abs(ra[late] - rb[late])) > 0.05


def test_standing_series_matches_the_online_detector() -> None:
    frames = person_tracks(fall_profile(11.0), 20.0, seed=1, points_per_frame=2)
    cfg = InferenceConfig()
    rule = cfg.rule
    tracks = [trs[0] for _t, trs in frames]
    feats, age = extract_features(series_from_tracks(tracks), cfg.features)
    t = np.array([tr.timestamp_s for tr in tracks])
    offline = standing_series(t, feats[:, 0], age == 0.0, rule.standing_window_s, 1.0)
    det = FallDetector(cfg, {"points": _trained("standing")})
    online = []
    for tt, trs in frames:
        det.update(trs, tt)
        st = det._states[1]
        online.append(det._standing(st, tt, rule.standing_window_s, 1.0))
    np.testing.assert_allclose(offline, online, rtol=0, atol=1e-12)
    # after the fall the standing height still remembers the upright person
    assert offline[-1] == pytest.approx(1.1, abs=0.1)


@settings(max_examples=200, deadline=None)
@given(
    values=st.lists(
        st.tuples(
            st.floats(0.01, 2.0),  # time step (s)
            st.floats(-1.0, 3.0, allow_nan=False),
            st.booleans(),  # read the percentile after this push
        ),
        min_size=1,
        max_size=120,
    ),
    window_s=st.floats(0.05, 5.0),
)
def test_sliding_p90_is_numpys_percentile_to_the_bit(
    values: list[tuple[float, float, bool]], window_s: float
) -> None:
    """The online standing height must be the very float np.percentile gives (the offline
    training series and the online detector read the same model input)."""
    win = SlidingP90(window_s)
    t = 0.0
    held: list[tuple[float, float]] = []
    for dt, v, read in values:
        t += dt
        win.push(t, v)
        held.append((t, v))
        if read:
            want = [h for tt, h in held if tt >= t - window_s]
            assert win.value(t) == float(np.percentile(want, 90.0))
            assert len(win) == len(want)


def test_standing_series_floor_and_window() -> None:
    t = np.arange(0.0, 30.0, 0.1)
    h = np.where(t < 10.0, 1.6, 0.3)
    fresh = np.ones(t.shape[0], dtype=bool)
    fresh[::3] = False
    s = standing_series(t, h, fresh, 10.0, 1.0)
    assert s[50] == pytest.approx(1.6)
    assert s[-1] == 1.0  # 20 s on the floor: the window forgot the upright person
    none = standing_series(t, h, np.zeros(t.shape[0], dtype=bool), 10.0, 1.0)
    assert np.all(none == 1.0)


def test_normalisation_is_saved_and_applied_after_loading(tmp_path) -> None:
    m = _trained("standing")
    path = tmp_path / "m.safetensors"
    save_models(path, {"points": m})
    back = load_models(path)[0]["points"]
    assert back.normalise == "standing"
    assert back.standing_window_s == m.standing_window_s
    X = np.array([[1.2, -0.4, -0.3, 0.3, 1.0, 0.4], [0.5, -0.9, -0.7, 0.5, 0.8, 0.2]])
    s = np.array([1.5, 1.2])
    np.testing.assert_array_equal(back.predict_proba(X, s), m.predict_proba(X, s))
    assert back.predict_one(X[1], 1.2) == pytest.approx(float(m.predict_proba(X[1:], s[1:])[0]))
    with pytest.raises(ValueError, match="standing_m"):
        m.predict_proba(X)


def test_augmented_copies_vary_heights_density_and_frame_rate() -> None:
    frames = person_tracks(fall_profile(8.0), 12.0, seed=2, points_per_frame=5)
    tracks = [trs[0] for _t, trs in frames]
    base = series_from_tracks(tracks)
    mlp = MlpConfig(augment_mirror_max=0.0)
    rng = np.random.default_rng(5)
    scales, strided, kept = [], 0, []
    for _ in range(40):
        s, frames_kept = augment_series(base, rng, mlp)
        assert s.t.shape[0] == frames_kept.shape[0] == s.centre.shape[0]
        np.testing.assert_array_equal(s.t, base.t[frames_kept])
        strided += frames_kept.shape[0] < base.t.shape[0]
        kept.append(s.xyz.shape[0] / max(np.diff(base.offsets)[frames_kept].sum(), 1))
        scales.append(s.centre[0, 2] - base.centre[0, 2])
        feats, _age = extract_features(s, FeatureConfig())
        assert np.all(np.isfinite(feats))
    assert 5 < strided < 35
    assert min(kept) < 0.5 < max(kept) <= 1.0
    assert np.ptp(scales) > 0.3
    again = augment_series(base, np.random.default_rng(5), mlp)[0]
    first = augment_series(base, np.random.default_rng(5), mlp)[0]
    np.testing.assert_array_equal(again.xyz, first.xyz)


def test_augmented_copies_add_floor_images_of_kept_points() -> None:
    frames = person_tracks(fall_profile(8.0), 12.0, seed=2, points_per_frame=5)
    base = series_from_tracks([trs[0] for _t, trs in frames])
    off = MlpConfig(augment_mirror_max=0.0, augment_stride_share=0.0)
    on = dataclasses.replace(off, augment_mirror_max=1.0)
    images = 0
    for k in range(10):
        plain = augment_series(base, np.random.default_rng(k), off)[0]
        mirrored = augment_series(base, np.random.default_rng(k), on)[0]
        np.testing.assert_array_equal(mirrored.t, plain.t)
        for i in range(plain.t.shape[0]):
            real = plain.xyz[plain.offsets[i] : plain.offsets[i + 1]]
            got = mirrored.xyz[mirrored.offsets[i] : mirrored.offsets[i + 1]]
            # the same kept points first, then floor images (x, y, -z) of some of them
            np.testing.assert_array_equal(got[: real.shape[0]], real)
            extra = got[real.shape[0] :]
            images += extra.shape[0]
            for x, y, z in extra:
                assert np.any(np.all(real == (x, y, -z), axis=1))
        # the track-only copies never get images
        only = augment_series(base, np.random.default_rng(k), on, mirror=False)[0]
        np.testing.assert_array_equal(only.xyz, plain.xyz)
    assert images > 50


def test_a_fallen_person_lying_still_gives_negatives_after_the_drop() -> None:
    from types import SimpleNamespace

    from emfall.eval.tracks import SequenceTracks
    from emfall.eval.training import training_rows

    frames = person_tracks(fall_profile(8.0), 12.0, seed=3, points_per_frame=4)
    t = np.array([tt for tt, _trs in frames])
    drop = (t >= 8.0) & (t <= 8.6)  # fall_profile(8.0): 1.1 m -> 0.2 m over 0.6 s
    data = SequenceTracks(
        info=SimpleNamespace(is_fall=True, seq_id="synthetic-F000"),
        t=t,
        frames=[trs for _tt, trs in frames],
        drop=drop,
        subject_xy=np.tile([2.0, 1.0], (t.shape[0], 1)),
        t_impact_s=8.0,
    )

    def rows(post_s: float):
        mlp = MlpConfig(post_fall_negatives_s=post_s, augment_copies=0)
        return training_rows([data], InferenceConfig(mlp=mlp), "points")

    paper, ours = rows(0.0), rows(1.0)
    # the paper's labelling: the drop phase (delayed by label_delay_s) only, all positive
    assert paper.y.all()
    assert paper.y.sum() == ours.y.sum() == np.count_nonzero(drop)
    # ours: every frame from 1 s after the delayed drop (ends 8.6 + 0.25 s) on is a negative,
    # a person lying low
    negatives = ~ours.y
    expected = np.count_nonzero(t >= 8.6 + 0.25 + 1.0)
    assert expected > 30
    assert abs(np.count_nonzero(negatives) - expected) <= 1  # one frame of the 55 ms grid
    assert np.all(ours.X[negatives, 0] < 0.5)
