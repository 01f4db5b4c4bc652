"""Tracks of a dataset sequence: what the inference stage sees, frame by frame.

``pipeline_tracks`` runs the real perception (``Pipeline`` with fall inference off) over a
sequence, as the product would: training and evaluation use these. ``oracle_tracks`` builds
tracks straight from the simulator's per-point truth (perfect association, true centres),
an upper bound for ablations and a fake for tests.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from emfall.config import EmfallConfig
from emfall.geometry import transform_points
from emfall.types import POINT_DTYPE, Track

__all__ = [
    "SequenceTracks",
    "TrackSource",
    "oracle_tracks",
    "pipeline_tracks",
    "sequence_config",
    "sequence_tracks",
    "subject_mask",
]

FrameTracks = tuple[Track, ...]
TrackSource = Callable[[Any, EmfallConfig], list[FrameTracks]]


@dataclass(frozen=True, slots=True, eq=False)
class SequenceTracks:
    """One sequence as the inference stage sees it, with the truth needed to score it.

    Attributes
    ----------
    info
        The manifest entry (``emfall.sim`` ``SequenceInfo``).
    t
        ``(F,)`` frame times (s).
    frames
        Per frame, the tracks perception output.
    drop
        ``(F,)`` truth: the main subject is in the drop phase.
    subject_xy
        ``(F, 2)`` truth centre of the main subject in {W} (NaN when absent).
    t_impact_s
        Truth impact time of the fall (NaN for non-fall sequences).
    pet_jump_off_s
        Truth: times a pet starts jumping off furniture (empty without a pet or recording).
    """

    info: Any
    t: NDArray[np.float64]
    frames: list[FrameTracks]
    drop: NDArray[np.bool_]
    subject_xy: NDArray[np.float64]
    t_impact_s: float
    pet_jump_off_s: tuple[float, ...] = ()


def _subject_xy(seq: Any) -> NDArray[np.float64]:
    n = len(seq)
    obj = seq.arrays["objects"]
    out = np.full((n, 2), np.nan)
    main = obj[(obj["object_id"] == 0) & (obj["kind"] == 0)]
    out[main["frame"], 0] = main["cx"]
    out[main["frame"], 1] = main["cy"]
    return out


def _pet_jump_off_s(seq: Any) -> tuple[float, ...]:
    """Frame times at which a pet (object kind != person) starts a ``jump_off`` clip."""
    obj = seq.arrays["objects"]
    vocab = [str(a) for a in seq.arrays.get("activity_vocab", ())]
    if "jump_off" not in vocab:
        return ()
    code = vocab.index("jump_off")
    t = np.asarray(seq.timestamp_s, dtype=np.float64)
    out: list[float] = []
    for oid in np.unique(obj["object_id"][obj["kind"] != 0]):
        rows = obj[(obj["object_id"] == oid)]
        jumping = rows["activity"] == code
        starts = jumping & ~np.concatenate(([False], jumping[:-1]))
        out += [float(t[f]) for f in rows["frame"][starts]]
    return tuple(sorted(out))


def sequence_config(info: Any, config: EmfallConfig) -> EmfallConfig:
    """``config`` with the radar sequence ``info`` was simulated with.

    A dataset drawn from a set-up mix (``emfall dataset make --setups mix``) gives every
    sequence its own mount height, down-tilt and frame period, recorded in its manifest
    entry (``meta["setup"]``). Perception must place the points with that mount (heights
    above the floor) and the features must run on that clock, exactly as a deployment sets
    ``[radar.mount]`` and ``[radar] frame_period_s`` for its own radar. Without a recorded
    set-up ``config`` is returned unchanged.
    """
    setup = (getattr(info, "meta", None) or {}).get("setup")
    if not isinstance(setup, dict):
        return config
    radar = config.radar
    mount = radar.mount
    if "height_m" in setup or "tilt_deg" in setup:
        mount = dataclasses.replace(
            mount,
            height_m=float(setup.get("height_m", mount.height_m)),
            elevation_tilt_deg=float(setup.get("tilt_deg", mount.elevation_tilt_deg)),
        )
    period = float(setup.get("frame_period_s", radar.frame_period_s))
    radar = dataclasses.replace(radar, mount=mount, frame_period_s=period)
    return dataclasses.replace(config, radar=radar)


def sequence_tracks(seq: Any, config: EmfallConfig, source: TrackSource) -> SequenceTracks:
    """Run ``source`` over one loaded ``emfall.sim`` ``Sequence`` with the radar that
    sequence was recorded with (``sequence_config``)."""
    frames = source(seq, sequence_config(seq.info, config))
    fall = seq.info.meta.get("fall") or {}
    t_impact = float(fall.get("t_impact_s", np.nan)) if seq.info.is_fall else float("nan")
    return SequenceTracks(
        info=seq.info,
        t=np.asarray(seq.timestamp_s, dtype=np.float64),
        frames=frames,
        drop=np.asarray(seq.drop, dtype=bool),
        subject_xy=_subject_xy(seq),
        t_impact_s=t_impact,
        pet_jump_off_s=_pet_jump_off_s(seq),
    )


def pipeline_tracks(seq: Any, config: EmfallConfig, thin: Any = None) -> list[FrameTracks]:
    """Tracks out of ``Pipeline`` (perception only) for every frame of ``seq``.

    ``thin``: an ``emfall.eval.sparse.ThinningSpec`` to thin the cloud first (seeded by the
    sequence's id, so the same sequence is always thinned alike), or None.
    """
    from emfall.pipeline import Pipeline

    cfg = dataclasses.replace(
        config, inference=dataclasses.replace(config.inference, enabled=False)
    )
    pipe = Pipeline.from_config(cfg)
    frames: Any = seq.radar_frames()
    if thin is not None:
        import zlib

        from emfall.eval.sparse import thin_frames

        frames = thin_frames(frames, thin, zlib.crc32(str(seq.info.seq_id).encode()))
    out: list[FrameTracks] = []
    for frame, state in zip(frames, seq.robot_states(), strict=True):
        out.append(tuple(pipe.step(frame, state).tracks))
    return out


def oracle_tracks(seq: Any, config: EmfallConfig) -> list[FrameTracks]:
    """Tracks from the simulator's truth: one per person or pet, perfect association."""
    del config
    n = len(seq)
    obj = seq.arrays["objects"]
    T_WS = seq.arrays["T_WS"]
    by_frame = np.searchsorted(obj["frame"], np.arange(n + 1))
    born: dict[int, float] = {}
    last_update: dict[int, float] = {}
    out: list[FrameTracks] = []
    cov = np.eye(6) * 0.01
    for i in range(n):
        t = float(seq.timestamp_s[i])
        pts = seq.frame_points(i)
        lab = seq.frame_labels(i)
        xyz = transform_points(
            T_WS[i], np.stack([pts["x"], pts["y"], pts["z"]], axis=1).astype(np.float64)
        )
        tracks: list[Track] = []
        for r in obj[by_frame[i] : by_frame[i + 1]]:
            oid = int(r["object_id"])
            sel = lab["object_id"] == oid
            mine = np.zeros(int(np.count_nonzero(sel)), dtype=POINT_DTYPE)
            if mine.shape[0]:
                mine["x"], mine["y"], mine["z"] = xyz[sel, 0], xyz[sel, 1], xyz[sel, 2]
                mine["doppler"] = pts["doppler"][sel]
                mine["snr"] = pts["snr"][sel]
                mine["track_id"] = oid
                last_update[oid] = t
            if oid not in born and mine.shape[0]:
                born[oid] = t
            if oid not in born:
                continue
            state = np.array([r["cx"], r["cy"], r["cz"], r["vx"], r["vy"], r["vz"]], float)
            tracks.append(
                Track(
                    track_id=oid,
                    state=state,
                    covariance=cov,
                    points=mine,
                    is_human=bool(r["kind"] == 0),
                    confidence=1.0,
                    age_s=t - born[oid],
                    status="confirmed" if mine.shape[0] else "coasting",
                    timestamp_s=t,
                    height_m=float(r["top_z"]),
                    time_since_update_s=t - last_update.get(oid, t),
                )
            )
        out.append(tuple(tracks))
    return out


def subject_mask(data: SequenceTracks, track_id: int, radius_m: float = 1.0) -> NDArray[np.bool_]:
    """``(F,)`` frames in which track ``track_id`` is the main subject (within ``radius_m``)."""
    n = len(data.frames)
    out = np.zeros(n, dtype=bool)
    for i, frame in enumerate(data.frames):
        for tr in frame:
            if tr.track_id == track_id:
                d = np.hypot(*(tr.state[:2] - data.subject_xy[i]))
                out[i] = bool(d <= radius_m)
    return out
