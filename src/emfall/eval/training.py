"""Training rows and models from dataset sequences (paper Sec. III-C and IV-A).

Positives: the drop-phase frames (dataset ``drop``, delayed by ``[inference.mlp]
label_delay_s`` onto the features' clock) of the main subject's track in fall sequences;
negatives: every frame of every followed track in non-fall sequences and, beyond the paper,
the main subject's frames from ``post_fall_negatives_s`` after the (delayed) drop phase's end
on (a person lying still after a fall is not dropping). Other frames of fall sequences are
not used. Features come from the tracks
perception produced (``tracks.pipeline_tracks``), computed exactly as the online detector
computes them: a track is followed from its first human, non-tentative frame on.

Each row carries the track's standing height at that frame (``features.standing_series``),
by which a ``normalise="standing"`` model divides the height columns.

Augmentation (training rows only, ``[inference.mlp] augment_copies`` > 0): every followed
track also enters as ``augment_copies`` altered copies, each seeded from the model seed, the
sequence and the track, so that the model meets what varies between radars and not only
what the simulator drew:

- heights scaled by ``U(augment_scale_min, augment_scale_max)`` and shifted by
  ``U(-augment_offset_m, augment_offset_m)`` (a radar's height bias, its mount and tilt
  error, a taller or shorter person), points and centre alike, and each point's height
  jittered by a Gaussian of a standard deviation ``U(0, augment_noise_m)`` (the spread of
  sparse real clouds);
- each point kept with probability ``U(augment_keep_min, 1)`` and a share
  ``U(0, augment_empty_max)`` of the frames emptied (sparse 1-5 point clouds, the empty
  frames of 3D People Tracking after a fall);
- with probability ``augment_stride_share``, a recording of frames shorter than 80 ms keeps
  every other frame only (55 ms -> 110 ms, the 100 ms profiles);
- (points mode) each kept point also appears at its floor image ``(x, y, -z)`` with a
  probability ``U(0, augment_mirror_max)``: the floor-bounce points a radar reports below the
  floor near a person (they widen ``l_z`` and pull ``h_avg`` down).

The features are recomputed on each copy exactly as the online detector would compute them.

A sequence's rows depend on nothing but the sequence and the settings, so an evaluation that
trains on many splits of the same sequences passes a ``rows_cache`` (:data:`RowsCache`):
each sequence's rows are computed once and concatenated per split, the same arrays.
"""

from __future__ import annotations

import dataclasses
import zlib
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from emfall.config import InferenceConfig, MlpConfig
from emfall.eval.tracks import SequenceTracks
from emfall.inference.features import (
    POINT_COLUMNS,
    TRACK_COLUMNS,
    FeatureMode,
    TrackSeries,
    extract_features,
    series_from_tracks,
    standing_series,
)
from emfall.inference.mlp import DropMLP
from emfall.types import Track

__all__ = [
    "RowsCache",
    "TrainingRows",
    "augment_series",
    "followed_tracks",
    "train_models",
    "training_rows",
]

ProgressFn = Callable[[Iterable[int], int], Iterable[int]]

#: Training rows by (sequence, settings): ``key -> (the sequence, its rows)``; the sequence is
#: kept so that a key (made with its ``id``) can never name another one.
RowsCache = dict[tuple[Any, ...], tuple[SequenceTracks, "TrainingRows"]]


def followed_tracks(data: SequenceTracks) -> dict[int, tuple[NDArray[np.intp], list[Track]]]:
    """Per track id, the frame indices and ``Track`` values the online detector follows."""
    lives: dict[int, tuple[list[int], list[Track]]] = {}
    for i, frame in enumerate(data.frames):
        for tr in frame:
            if tr.status == "deleted":
                continue
            if tr.track_id not in lives:
                if not tr.is_human or tr.status == "tentative":
                    continue
                lives[tr.track_id] = ([], [])
            idx, trs = lives[tr.track_id]
            idx.append(i)
            trs.append(tr)
    return {tid: (np.asarray(idx, dtype=np.intp), trs) for tid, (idx, trs) in lives.items()}


def _mode_of(tracks: Sequence[Track]) -> FeatureMode:
    return "track" if tracks[0].source == "radar" else "points"


@dataclass(frozen=True, slots=True, eq=False)
class TrainingRows:
    """Feature rows ``X`` ``(N, 6)``, drop labels ``y`` ``(N,)`` and each row's standing
    height ``standing`` ``(N,)`` (m)."""

    X: NDArray[np.float64]
    y: NDArray[np.bool_]
    standing: NDArray[np.float64]


def augment_series(
    series: TrackSeries, rng: np.random.Generator, mlp: MlpConfig, *, mirror: bool = True
) -> tuple[TrackSeries, NDArray[np.intp]]:
    """One altered copy of a track's life (module docstring) and the indices of the original
    frames it keeps (``mirror``: floor images may be added, points mode only)."""
    t = series.t
    n = t.shape[0]
    frames = np.arange(n)
    stride = rng.random() < mlp.augment_stride_share
    phase = int(rng.integers(2))
    if stride and n > 2 and float(np.median(np.diff(t))) < 0.08:
        frames = frames[phase::2]
    counts = np.diff(series.offsets)[frames]
    starts = series.offsets[frames]
    take = np.repeat(starts - np.concatenate([[0], np.cumsum(counts)[:-1]]), counts) + np.arange(
        int(counts.sum())
    )
    xyz = series.xyz[take].copy()
    centre = series.centre[frames].copy()
    scale = rng.uniform(mlp.augment_scale_min, mlp.augment_scale_max)
    offset = rng.uniform(-mlp.augment_offset_m, mlp.augment_offset_m)
    xyz[:, 2] = xyz[:, 2] * scale + offset
    centre[:, 2] = centre[:, 2] * scale + offset
    noise = rng.uniform(0.0, mlp.augment_noise_m)
    xyz[:, 2] += rng.normal(0.0, noise, xyz.shape[0])
    keep_p = rng.uniform(mlp.augment_keep_min, 1.0)
    empty_share = rng.uniform(0.0, mlp.augment_empty_max)
    frame_of = np.repeat(np.arange(frames.shape[0]), counts)
    emptied = rng.random(frames.shape[0]) < empty_share
    keep = (rng.random(xyz.shape[0]) < keep_p) & ~emptied[frame_of]
    kept, kept_frame = xyz[keep], frame_of[keep]
    if mirror and mlp.augment_mirror_max > 0.0:
        # floor images (x, y, -z) of a share of the kept points, in their own frames
        share = rng.uniform(0.0, mlp.augment_mirror_max)
        img = rng.random(kept.shape[0]) < share
        images = kept[img].copy()
        images[:, 2] = -images[:, 2]
        kept = np.concatenate([kept, images])
        kept_frame = np.concatenate([kept_frame, kept_frame[img]])
        order = np.argsort(kept_frame, kind="stable")
        kept, kept_frame = kept[order], kept_frame[order]
    new_counts = np.bincount(kept_frame, minlength=frames.shape[0]).astype(np.int64)
    offsets = np.zeros(frames.shape[0] + 1, dtype=np.int64)
    np.cumsum(new_counts, out=offsets[1:])
    return TrackSeries(t[frames].copy(), centre, offsets, kept), frames


def training_rows(
    datas: Sequence[SequenceTracks],
    config: InferenceConfig,
    mode: FeatureMode,
    *,
    radius_m: float = 1.0,
    augment: bool = False,
    cache: RowsCache | None = None,
) -> TrainingRows:
    """The labelled rows of ``datas`` in feature ``mode`` (``points`` or ``track``); with
    ``augment``, also ``[inference.mlp] augment_copies`` altered copies of every track.
    ``cache``: a :data:`RowsCache` shared between calls (module docstring)."""
    if cache is not None:
        return _cached_rows(datas, config, mode, radius_m, augment, cache)
    xs: list[NDArray[np.float64]] = []
    ys: list[NDArray[np.bool_]] = []
    ss: list[NDArray[np.float64]] = []
    rule, mlp = config.rule, config.mlp
    copies = mlp.augment_copies if augment else 0
    for data in datas:
        for tid, (idx, trs) in followed_tracks(data).items():
            if mode == "points" and _mode_of(trs) == "track":
                continue
            if data.info.is_fall:
                centre = np.array([tr.state[:2] for tr in trs]).reshape(-1, 2)
                near = np.hypot(*(centre - data.subject_xy[idx]).T) <= radius_m
                drop = data.drop
                if mlp.label_delay_s > 0.0:
                    j = np.searchsorted(data.t, data.t - mlp.label_delay_s, side="right") - 1
                    drop = np.where(j >= 0, data.drop[np.maximum(j, 0)], False)
                label: NDArray[np.bool_] | None = drop[idx] & near
                post = np.zeros(idx.shape[0], dtype=bool)
                if mlp.post_fall_negatives_s > 0.0 and drop.any():
                    t_end = float(data.t[np.flatnonzero(drop)[-1]])
                    post = (data.t[idx] >= t_end + mlp.post_fall_negatives_s) & near
            else:
                label = post = None
            base = series_from_tracks(trs, mode)
            rng = np.random.default_rng([mlp.seed, zlib.crc32(data.info.seq_id.encode()), tid])
            for copy in range(copies + 1):
                if copy == 0:
                    series, frames = base, np.arange(base.t.shape[0])
                else:
                    series, frames = augment_series(base, rng, mlp, mirror=mode == "points")
                feats, age = extract_features(series, config.features)
                standing = standing_series(
                    series.t, feats[:, 0], age == 0.0, rule.standing_window_s, rule.standing_min_m
                )
                if label is not None and post is not None:
                    keep = label[frames] | post[frames]
                    xs.append(feats[keep])
                    ss.append(standing[keep])
                    ys.append(label[frames][keep])
                else:
                    xs.append(feats)
                    ss.append(standing)
                    ys.append(np.zeros(feats.shape[0], dtype=bool))
    if not xs:
        return TrainingRows(np.zeros((0, 6)), np.zeros(0, dtype=bool), np.zeros(0))
    return TrainingRows(np.concatenate(xs), np.concatenate(ys), np.concatenate(ss))


def _cached_rows(
    datas: Sequence[SequenceTracks],
    config: InferenceConfig,
    mode: FeatureMode,
    radius_m: float,
    augment: bool,
    cache: RowsCache,
) -> TrainingRows:
    # the settings the rows read: every field but the MLP's own training and decision ones
    mlp = dataclasses.replace(
        config.mlp, depth=3, hidden=32, learning_rate=1e-3, batch_size=32, epochs=20,
        threshold=0.5, model_path="", normalise="none",
    )  # fmt: skip
    settings = (mode, radius_m, augment, repr(config.features), repr(config.rule), repr(mlp))
    parts: list[TrainingRows] = []
    for data in datas:
        key = (id(data), *settings)
        hit = cache.get(key)
        if hit is None or hit[0] is not data:
            hit = (data, training_rows([data], config, mode, radius_m=radius_m, augment=augment))
            cache[key] = hit
        if hit[1].y.shape[0]:
            parts.append(hit[1])
    if not parts:
        return TrainingRows(np.zeros((0, 6)), np.zeros(0, dtype=bool), np.zeros(0))
    return TrainingRows(
        np.concatenate([r.X for r in parts]),
        np.concatenate([r.y for r in parts]),
        np.concatenate([r.standing for r in parts]),
    )


def train_models(
    train: Sequence[SequenceTracks],
    config: InferenceConfig,
    *,
    val: Sequence[SequenceTracks] = (),
    modes: Sequence[FeatureMode] = ("points", "track"),
    progress: ProgressFn | None = None,
    rows_cache: RowsCache | None = None,
) -> dict[str, DropMLP]:
    """One ``DropMLP`` per feature mode, trained with the ``[inference.mlp]`` settings
    (``rows_cache``: see :func:`training_rows`)."""
    mlp = config.mlp
    out: dict[str, DropMLP] = {}
    for mode in modes:
        rows = training_rows(train, config, mode, augment=True, cache=rows_cache)
        vrows = training_rows(val, config, mode, cache=rows_cache) if val else None
        model = DropMLP(
            depth=mlp.depth,
            hidden=mlp.hidden,
            learning_rate=mlp.learning_rate,
            batch_size=mlp.batch_size,
            epochs=mlp.epochs,
            seed=mlp.seed,
            columns=POINT_COLUMNS if mode == "points" else TRACK_COLUMNS,
            normalise=mlp.normalise,
            standing_window_s=config.rule.standing_window_s,
            standing_min_m=config.rule.standing_min_m,
        )
        model.fit(
            rows.X,
            rows.y,
            X_val=vrows.X if vrows is not None else None,
            y_val=vrows.y if vrows is not None else None,
            standing_m=rows.standing,
            standing_val_m=vrows.standing if vrows is not None else None,
            progress=progress,
        )
        out[mode] = model
    return out
