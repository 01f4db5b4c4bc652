"""``perception.source = "auto"`` (the default): a track-only log (TLV 1010/1012, no points)
fed to the default pipeline is read through TI's tracks; a cloud goes through the points path;
explicit "points" keeps ignoring the TI tracks."""

from __future__ import annotations

import dataclasses

import numpy as np

from emfall.config import EmfallConfig
from emfall.pipeline import Pipeline
from emfall.types import HEIGHT_DTYPE, POINT_DTYPE, TRACK_DTYPE, RadarFrame, readonly


def _frame(i: int, period: float, *, points: int = 0, tracks: bool = True) -> RadarFrame:
    rows = np.zeros(1 if tracks else 0, dtype=TRACK_DTYPE)
    hts = np.zeros(1 if tracks else 0, dtype=HEIGHT_DTYPE)
    if tracks:
        rows[0]["tid"] = 3
        rows[0]["y"], rows[0]["z"] = 3.0, -0.6
        hts[0] = (3, 1.7, 0.0)
    pts = np.zeros(points, dtype=POINT_DTYPE)
    if points:
        rng = np.random.default_rng(i)
        pts["x"] = rng.normal(0.0, 0.1, points)
        pts["y"] = 3.0 + rng.normal(0.0, 0.1, points)
        pts["z"] = rng.normal(0.0, 0.3, points)
        pts["doppler"] = 0.5
        pts["snr"] = 10.0
    return RadarFrame(
        frame_number=i,
        timestamp_s=i * period,
        points=readonly(pts),
        tracks=readonly(rows),
        heights=readonly(hts),
    )


def _run(cfg: EmfallConfig, frames: list[RadarFrame]) -> tuple[list[set[str]], Pipeline]:
    pipe = Pipeline.from_config(cfg)
    out = []
    for f in frames:
        tracks = pipe.step(f, None).tracks
        out.append({tr.source for tr in tracks if tr.status != "deleted"})
    return out, pipe


def test_default_pipeline_reads_a_track_only_log_through_ti_tracks() -> None:
    cfg = EmfallConfig()
    assert cfg.perception.source == "auto"
    for period in (0.055, 0.1):
        frames = [_frame(i, period) for i in range(round(3.0 / period))]
        sources, pipe = _run(cfg, frames)
        switch = cfg.perception.auto_radar_after_s
        assert all(not s for s, f in zip(sources, frames, strict=True) if f.timestamp_s < switch)
        assert sources[-1] == {"radar"}
        assert pipe.perception.health.auto_radar_frames > 0


def test_points_bring_the_points_path_back_and_silence_within_the_window_does_not_switch() -> None:
    cfg = EmfallConfig()
    period = 0.1
    # 5 s of a cloud with TI tracks, then 5 s of frames with tracks and no points: shorter
    # than auto_points_silence_s, so the points path keeps the frames (a still person)
    frames = [_frame(i, period, points=4) for i in range(50)]
    frames += [_frame(i, period) for i in range(50, 100)]
    _sources, pipe = _run(cfg, frames)
    assert pipe.perception.health.auto_radar_frames == 0
    # after the silence window the TI tracks take over; the next cloud switches back
    frames += [_frame(i, period) for i in range(100, 160)]
    frames += [_frame(i, period, points=4) for i in range(160, 165)]
    sources, pipe = _run(cfg, frames)
    assert pipe.perception.health.auto_radar_frames > 0
    assert "radar" in sources[155]
    assert "radar" not in sources[-1]


def test_explicit_points_source_ignores_ti_tracks() -> None:
    cfg = EmfallConfig()
    cfg = dataclasses.replace(cfg, perception=dataclasses.replace(cfg.perception, source="points"))
    frames = [_frame(i, 0.1) for i in range(30)]
    sources, pipe = _run(cfg, frames)
    assert all(not s for s in sources)
    assert pipe.perception.health.auto_radar_frames == 0
