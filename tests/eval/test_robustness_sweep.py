"""The robustness sweep's building blocks: fixed-radar specs and the track-only log."""

from __future__ import annotations

import dataclasses

import numpy as np

from emfall.config import EmfallConfig
from emfall.eval.robustness import radar_config, sweep_specs, track_only_frames
from emfall.perception.stage import mount_of
from emfall.pipeline import Pipeline
from emfall.types import RadarFrame, Track, empty_points


def test_sweep_specs_are_fixed_radars_at_the_mount_and_deterministic() -> None:
    a = sweep_specs(2.2, 15.0, 0.1, falls=3, negatives=9, seed=4)
    b = sweep_specs(2.2, 15.0, 0.1, falls=3, negatives=9, seed=4)
    assert [c.spec for c in a] == [c.spec for c in b]
    assert sum(c.is_fall for c in a) == 3
    names = {c.name for c in a if not c.is_fall}
    assert {"sit_chair", "squat", "bend", "lie_bed", "walk_pet"} <= names
    for c in a:
        s = c.spec.setup
        assert (s.platform, s.height_m, s.tilt_deg, s.frame_period_s) == ("fixed", 2.2, 15.0, 0.1)
    other = sweep_specs(1.2, 15.0, 0.1, falls=3, negatives=9, seed=4)
    assert [c.spec.seed for c in other] != [c.spec.seed for c in a]


def test_track_only_log_reads_back_at_the_same_world_position() -> None:
    cfg = radar_config(EmfallConfig(), 1.7, 8.0, 0.1)
    cfg = dataclasses.replace(cfg, inference=dataclasses.replace(cfg.inference, enabled=False))
    radar_cfg = dataclasses.replace(
        cfg, perception=dataclasses.replace(cfg.perception, source="radar")
    )
    frames, tracks = [], []
    for i in range(30):
        t = 0.1 * i
        frames.append(RadarFrame(frame_number=i, timestamp_s=t))
        state = np.array([0.5, 3.0, 0.9 - 0.01 * i, 0.0, 0.2, -0.1])
        tracks.append(
            (
                Track(7, state, np.eye(6), empty_points(), True, 1.0, t, "confirmed", t, 1.6),
                Track(8, state, np.eye(6), empty_points(), True, 1.0, t, "tentative", t),
            )
        )
    log = track_only_frames(frames, tracks, mount_of(cfg))
    assert all(f.points.shape[0] == 0 and f.tracks.shape[0] == 1 for f in log)
    assert float(log[0].heights[0]["max_z"]) == np.float32(1.6)
    pipe = Pipeline.from_config(radar_cfg)
    out = [pipe.step(f, None).tracks for f in log]
    last = [tr for tr in out[-1] if tr.status != "deleted"]
    assert len(last) == 1
    assert last[0].source == "radar"
    np.testing.assert_allclose(last[0].state[:3], tracks[-1][0].state[:3], atol=1e-4)
