"""Load a dataset directory as ``SequenceTracks`` (perception run once per sequence)."""

from __future__ import annotations

from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any, Literal

from emfall.config import EmfallConfig
from emfall.eval.tracks import SequenceTracks, oracle_tracks, pipeline_tracks, sequence_tracks

__all__ = ["TrackSourceName", "dataset_radar", "load_dataset", "load_sequence_tracks"]

TrackSourceName = Literal["pipeline", "oracle"]
ProgressFn = Callable[[Iterable[Any], int], Iterable[Any]]


def load_dataset(root: str | Path, *, default_period_s: float | None = None) -> Any:
    """The dataset at ``root``: EM-Fall-Home-sim (``SimDataset``) when it has a
    ``manifest.json``, otherwise a directory of labelled recordings
    (``emfall.eval.recorded.RecordedDataset``); raises ``DatasetError``.

    ``default_period_s``: recordings only, the frame period of raw 3D People Tracking
    captures (no CPU-cycle time) whose label gives none; pass the config's
    ``radar.frame_period_s``."""
    from emfall.sim.scenes.dataset import load

    root = Path(root)
    if root.is_dir() and not (root / "manifest.json").exists():
        from emfall.eval.recorded import load_recorded

        return load_recorded(root, default_period_s=default_period_s)
    return load(root)


def dataset_radar(ds: Any, config: EmfallConfig) -> EmfallConfig:
    """``config`` with the ``[radar]`` section the dataset was simulated with (its mount and
    frame period, from the manifest's generator record), so perception puts the points where
    the simulator had them; unchanged when the manifest does not record it."""
    import dataclasses

    from emfall.config import load_config_dict
    from emfall.errors import ConfigError

    recorded = (getattr(ds, "manifest", {}).get("generator") or {}).get("config", {}).get("radar")
    if not isinstance(recorded, dict):
        return config
    try:
        radar = load_config_dict({"radar": recorded}).radar
    except ConfigError:  # a manifest from another version: keep the caller's radar
        return config
    return dataclasses.replace(config, radar=radar)


def load_sequence_tracks(
    root: str | Path,
    config: EmfallConfig,
    *,
    tracks: TrackSourceName = "pipeline",
    progress: ProgressFn | None = None,
    thin: Any = None,
    workers: int = 1,
) -> list[SequenceTracks]:
    """Every sequence of the dataset at ``root`` with the tracks ``tracks`` gives.

    ``thin`` (pipeline tracks only): an ``emfall.eval.sparse.ThinningSpec``; each cloud is
    thinned (seeded per sequence) before perception. ``workers`` > 1: the sequences are
    perceived in that many forked processes (:mod:`emfall.eval.parallel`; each sequence gets
    its own ``Pipeline``, so the tracks are the same), in the dataset's order.
    """
    ds = load_dataset(root, default_period_s=config.radar.frame_period_s)
    if tracks == "oracle" and not hasattr(ds, "manifest"):
        from emfall.errors import DatasetError

        raise DatasetError(
            f"{root} holds recordings: oracle tracks need the simulator's per-point truth; "
            "use --tracks pipeline"
        )
    config = dataset_radar(ds, config)
    source: Any = pipeline_tracks if tracks == "pipeline" else oracle_tracks
    if thin is not None and tracks == "pipeline":
        import functools

        source = functools.partial(pipeline_tracks, thin=thin)
    from emfall.eval.parallel import ordered_map

    it: Iterable[SequenceTracks] = ordered_map(
        _perceive, range(len(ds)), workers=workers,
        inputs={"dataset": ds, "config": config, "source": source},
    )  # fmt: skip
    if progress is not None:
        it = progress(it, len(ds))
    return list(it)


def _perceive(index: int) -> SequenceTracks:
    """Perception over sequence ``index`` of the running :func:`load_sequence_tracks`."""
    from emfall.eval.parallel import shared

    return sequence_tracks(shared("dataset")[index], shared("config"), shared("source"))
