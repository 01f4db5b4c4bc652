"""The paper's comparison, its ablations and the generalisation folds, on the protocol's splits.

- :func:`run_baselines`: each baseline (``emfall.baselines``) trained and tested on exactly
  the splits :func:`emfall.eval.protocol.run_protocol` uses for EM-Fall (same seed, same
  order of scenario types, same ``make_splits`` calls), on the person sequence perception's
  tracks give inside each sequence's 3 s event window (:mod:`emfall.eval.person`). A
  sequence is predicted a fall when the baseline's probability is ≥ 0.5; the probability is
  its ranking score.
- :func:`run_ablations`: EM-Fall's protocol again with the paper's ablation settings
  (Tables IV-VI): the temporal stages, the MLP depth, the temporal window.
- :func:`run_group_folds`: leave-subject-out or leave-room-out folds (k folds of whole
  subjects or ``room_id`` values) over all scenario types pooled, for EM-Fall and the
  baselines; every sequence is tested once.

Results come as the protocol's ``SplitResult`` values, so ``summarise`` and the report
treat every method alike.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from functools import partial
from typing import Any

import numpy as np

from emfall.baselines import BASELINES, PersonSequence, make_baseline
from emfall.config import InferenceConfig
from emfall.eval.generalisation import group_k_folds
from emfall.eval.person import person_sequence
from emfall.eval.protocol import (
    SequenceOutcome,
    SplitResult,
    detect_sequence,
    make_splits,
    metrics,
)
from emfall.eval.tracks import SequenceTracks
from emfall.eval.training import RowsCache, train_models
from emfall.inference.detector import FallDetector

__all__ = [
    "ABLATIONS",
    "EMFALL",
    "METHOD_NAMES",
    "PAPER_BASELINES",
    "baseline_outcomes",
    "person_sequences",
    "protocol_splits",
    "run_ablations",
    "run_baselines",
    "run_group_folds",
    "with_tracked_subject",
]

ProgressFn = Callable[[Iterable[Any], int], Iterable[Any]]

#: Our method's key in result mappings.
EMFALL = "emfall"

#: Method key → the name the report prints.
METHOD_NAMES: dict[str, str] = {
    **{key: cls.display_name for key, cls in BASELINES.items()},
    EMFALL: "EM-Fall (ours)",
}

#: The paper's Table II rows of the five baselines (percent), by scenario type.
PAPER_BASELINES: dict[str, dict[str, dict[str, float]]] = {
    "4d_image": {
        "normal": dict(accuracy=95.0, tpr=96.7, fpr=6.7, f1=95.1, auroc=99.0, auprc=99.0, mcc=90.1),
        "low_visibility": dict(accuracy=96.3, tpr=100.0, fpr=7.3, f1=96.5, auroc=99.5,
                               auprc=99.3, mcc=92.9),
        "occlusion": dict(accuracy=94.0, tpr=96.7, fpr=8.7, f1=94.2, auroc=99.1, auprc=99.1,
                          mcc=88.1),
    },
    "elder_fall": {
        "normal": dict(accuracy=86.0, tpr=99.3, fpr=27.3, f1=87.6, auroc=83.6, auprc=73.2,
                       mcc=74.7),
        "low_visibility": dict(accuracy=82.7, tpr=97.3, fpr=32.0, f1=84.9, auroc=80.7,
                               auprc=71.6, mcc=68.3),
        "occlusion": dict(accuracy=72.9, tpr=90.7, fpr=46.7, f1=77.7, auroc=70.7, auprc=67.7,
                          mcc=47.8),
    },
    "lt_fall": {
        "normal": dict(accuracy=97.3, tpr=94.7, fpr=0.0, f1=97.3, auroc=97.3, auprc=97.3, mcc=94.8),
        "low_visibility": dict(accuracy=93.7, tpr=98.0, fpr=10.7, f1=93.9, auroc=93.7,
                               auprc=89.4, mcc=87.7),
        "occlusion": dict(accuracy=86.0, tpr=86.0, fpr=14.0, f1=86.0, auroc=86.0, auprc=81.0,
                          mcc=72.0),
    },
    "bilstm": {
        "normal": dict(accuracy=85.7, tpr=96.0, fpr=24.7, f1=87.0, auroc=96.8, auprc=97.0,
                       mcc=72.9),
        "low_visibility": dict(accuracy=91.7, tpr=94.0, fpr=10.7, f1=91.9, auroc=91.8,
                               auprc=92.2, mcc=83.4),
        "occlusion": dict(accuracy=84.7, tpr=99.3, fpr=30.0, f1=86.6, auroc=96.2, auprc=94.0,
                          mcc=72.5),
    },
    "stgcn": {
        "normal": dict(accuracy=98.0, tpr=98.7, fpr=2.7, f1=98.0, auroc=99.8, auprc=99.8, mcc=96.0),
        "low_visibility": dict(accuracy=90.0, tpr=92.0, fpr=12.0, f1=90.2, auroc=95.0,
                               auprc=93.9, mcc=80.1),
        "occlusion": dict(accuracy=94.3, tpr=92.7, fpr=4.0, f1=94.2, auroc=98.6, auprc=98.9,
                          mcc=88.7),
    },
}  # fmt: skip


def person_sequences(datas: Sequence[SequenceTracks]) -> list[PersonSequence]:
    """The baselines' input of each sequence: its main person inside the event window."""
    return [
        person_sequence(d.t, d.frames, (d.info.event_window_s[0], d.info.event_window_s[1]))
        for d in datas
    ]


def protocol_splits(
    by_type: Mapping[str, Sequence[SequenceTracks]], n_splits: int, seed: int
) -> list[tuple[str, int, Any]]:
    """``(scenario type, split index, Split)`` exactly as ``run_protocol`` draws them."""
    rng = np.random.default_rng(seed)
    jobs: list[tuple[str, int, Any]] = []
    for stype, datas in by_type.items():
        splits = make_splits([bool(d.info.is_fall) for d in datas], n_splits, rng)
        jobs += [(stype, i, s) for i, s in enumerate(splits)]
    return jobs


def baseline_outcomes(
    datas: Sequence[SequenceTracks], probabilities: Sequence[float]
) -> list[SequenceOutcome]:
    """Protocol outcomes of a baseline: fall when the probability is ≥ 0.5."""
    return [
        SequenceOutcome(
            seq_id=d.info.seq_id,
            activity=d.info.activity,
            is_fall=bool(d.info.is_fall),
            predicted=bool(p >= 0.5),
            score=float(p),
            events=int(p >= 0.5),
            latency_s=float("nan"),
            t_first_event_s=float("nan"),
        )
        for d, p in zip(datas, probabilities, strict=True)
    ]


def _fit_predict(
    name: str,
    params: Mapping[str, Any],
    train: Sequence[int],
    tests: Sequence[Sequence[int]],
    persons: Sequence[PersonSequence],
    labels: Sequence[bool],
    seed: int,
) -> tuple[list[np.ndarray[Any, Any]], float]:
    model = make_baseline(name, **params)
    model.fit([persons[j] for j in train], [labels[j] for j in train], seed=seed)
    return [model.predict_proba([persons[j] for j in t]) for t in tests], model.fit_time_s_


def _baseline_job(
    job: tuple[str, int, Any, str, Mapping[str, Any], int],
) -> tuple[SplitResult, float]:
    """One (scenario type, split, baseline) of :func:`run_baselines`, in a worker or here."""
    from emfall.eval.parallel import shared

    stype, i, split, name, params, seed = job
    datas = shared("by_type")[stype]
    (p_test, p_val), fit_s = _fit_predict(
        name, params, split.train, (split.test, split.val), shared("persons")[stype],
        shared("labels")[stype], seed,
    )  # fmt: skip
    test_out = baseline_outcomes([datas[j] for j in split.test], p_test.tolist())
    val_out = baseline_outcomes([datas[j] for j in split.val], p_val.tolist())
    return SplitResult(stype, i, metrics(test_out), metrics(val_out), test_out), fit_s


def run_baselines(
    by_type: Mapping[str, Sequence[SequenceTracks]],
    methods: Sequence[str],
    *,
    n_splits: int,
    seed: int,
    params: Mapping[str, Mapping[str, Any]] | None = None,
    progress: ProgressFn | None = None,
    workers: int = 1,
) -> tuple[dict[str, list[SplitResult]], dict[str, list[float]]]:
    """Every baseline in ``methods`` on the protocol's splits.

    ``workers`` > 1: the (split, method) fits run in that many forked processes
    (:mod:`emfall.eval.parallel`); the results are the same, in the same order.

    Returns
    -------
    results, fit_times
        Per method, one ``SplitResult`` per (scenario type, split) in the protocol's order,
        and the training time of each fit (s).
    """
    from emfall.eval.parallel import ordered_map

    unknown = [m for m in methods if m not in BASELINES]
    if unknown:
        raise ValueError(f"unknown baselines {unknown}; expected some of {list(BASELINES)}")
    persons = {stype: person_sequences(datas) for stype, datas in by_type.items()}
    labels = {stype: [bool(d.info.is_fall) for d in ds] for stype, ds in by_type.items()}
    jobs = [
        (stype, i, split, name, (params or {}).get(name, {}), seed + i)
        for stype, i, split in protocol_splits(by_type, n_splits, seed)
        for name in methods
    ]
    results: dict[str, list[SplitResult]] = {m: [] for m in methods}
    times: dict[str, list[float]] = {m: [] for m in methods}
    it: Iterable[tuple[SplitResult, float]] = ordered_map(
        _baseline_job, jobs, workers=workers,
        inputs={"by_type": by_type, "persons": persons, "labels": labels},
    )  # fmt: skip
    if progress is not None:
        it = progress(it, len(jobs))
    for job, (result, fit_s) in zip(jobs, it, strict=True):
        results[job[3]].append(result)
        times[job[3]].append(fit_s)
    return results, times


def _with_depth(c: InferenceConfig, depth: int) -> InferenceConfig:
    return dataclasses.replace(c, mlp=dataclasses.replace(c.mlp, depth=depth))


def _with_window(c: InferenceConfig, window_s: float) -> InferenceConfig:
    return dataclasses.replace(c, features=dataclasses.replace(c.features, delta_window_s=window_s))


#: The paper's ablation rows (Tables IV-VI): setting name → how it changes the config.
ABLATIONS: dict[str, dict[str, Callable[[InferenceConfig], InferenceConfig]]] = {
    "temporal analysis": {
        "without temporal analysis": lambda c: dataclasses.replace(
            c, rule=dataclasses.replace(c.rule, use_pre_fall=False, use_post_fall=False)
        ),
        "without post-fall": lambda c: dataclasses.replace(
            c, rule=dataclasses.replace(c.rule, use_post_fall=False)
        ),
        "without pre-fall": lambda c: dataclasses.replace(
            c, rule=dataclasses.replace(c.rule, use_pre_fall=False)
        ),
        "complete temporal analysis": lambda c: c,
    },
    "MLP depth": {f"{d} layers": partial(_with_depth, depth=d) for d in (2, 3, 4)},
    "temporal window": {f"{w} s": partial(_with_window, window_s=w) for w in (0.5, 1.0, 1.5)},
}  # fmt: skip

#: The paper's ablation numbers (percent): table → setting → metric.
PAPER_ABLATIONS: dict[str, dict[str, dict[str, float]]] = {
    "temporal analysis": {
        "without temporal analysis": dict(f1=96.6, auprc=93.4, mcc=93.1),
        "without post-fall": dict(f1=96.9, auprc=93.9, mcc=93.8),
        "without pre-fall": dict(f1=97.0, auprc=94.1, mcc=94.0),
        "complete temporal analysis": dict(f1=97.3, auprc=94.7, mcc=94.6),
    },
    "MLP depth": {
        "2 layers": dict(f1=90.7, auroc=89.9, auprc=83.4, mcc=81.1),
        "3 layers": dict(f1=97.3, auroc=97.2, auprc=94.7, mcc=94.6),
        "4 layers": dict(f1=96.2, auroc=96.1, auprc=92.9, mcc=92.4),
    },
    "temporal window": {
        "0.5 s": dict(f1=95.9, auroc=95.8, auprc=92.2, mcc=91.9),
        "1.0 s": dict(f1=97.3, auroc=97.2, auprc=94.7, mcc=94.6),
        "1.5 s": dict(f1=95.0, auroc=94.9, auprc=91.4, mcc=90.0),
    },
}


def run_ablations(
    by_type: Mapping[str, Sequence[SequenceTracks]],
    config: InferenceConfig,
    *,
    n_splits: int,
    seed: int,
    run: Callable[..., list[SplitResult]],
    progress: ProgressFn | None = None,
    main: Sequence[SplitResult] | None = None,
    main_splits: int | None = None,
    model_cache: dict[Any, Any] | None = None,
) -> dict[str, dict[str, list[SplitResult]]]:
    """EM-Fall's protocol under every ablation setting: table → setting → split results.

    ``run`` is ``emfall.eval.protocol.run_protocol``. Settings equal to the default config
    are run once. With ``main`` (the main protocol's results, drawn with ``main_splits``
    splits per type and the same seed) the ablations use the first ``n_splits`` of those
    splits: the default setting's rows are ``main``'s, and with ``model_cache`` (the one the
    main run filled) the settings that change only the decision rule (the temporal-analysis
    table) reuse its trained models; only the MLP-depth and window rows train again.
    """
    cache: dict[str, list[SplitResult]] = {}
    if main is not None:
        cache[repr(config)] = [r for r in main if r.split < n_splits]
    out: dict[str, dict[str, list[SplitResult]]] = {}
    settings = [(t, s, f) for t, rows in ABLATIONS.items() for s, f in rows.items()]
    it: Iterable[tuple[str, str, Callable[[InferenceConfig], InferenceConfig]]] = settings
    if progress is not None:
        it = progress(settings, len(settings))
    for table, setting, change in it:
        cfg = change(config)
        key = repr(cfg)
        if key not in cache:
            cache[key] = run(
                by_type, cfg, n_splits=n_splits, seed=seed,
                draw_splits=main_splits if main is not None else None, model_cache=model_cache,
            )  # fmt: skip
        out.setdefault(table, {})[setting] = cache[key]
    return out


def _emfall_fold(
    datas: Sequence[SequenceTracks], train: Sequence[int], test: Sequence[int],
    config: InferenceConfig, rows_cache: RowsCache | None = None,
) -> list[SequenceOutcome]:  # fmt: skip
    models = train_models([datas[j] for j in train], config, modes=("points",),
                          rows_cache=rows_cache)  # fmt: skip
    detector = FallDetector(config, models)
    return [detect_sequence(datas[j], detector) for j in test]


def _fold_job(job: tuple[int, Any, str, Mapping[str, Any], int]) -> list[SequenceOutcome]:
    """One (fold, method) of :func:`run_group_folds`, in a worker or here."""
    from emfall.eval.parallel import shared

    k, fold, name, params, seed = job
    datas = shared("datas")
    if name == EMFALL:
        return _emfall_fold(datas, fold.train, fold.test, shared("config"), shared("rows_cache"))
    (p,), _ = _fit_predict(
        name, params, fold.train, (fold.test,), shared("persons"), shared("labels"), seed + k
    )
    return baseline_outcomes([datas[j] for j in fold.test], p.tolist())


def run_group_folds(
    datas: Sequence[SequenceTracks],
    group_of: Callable[[Any], str],
    methods: Sequence[str],
    config: InferenceConfig,
    *,
    seed: int,
    n_folds: int = 4,
    params: Mapping[str, Mapping[str, Any]] | None = None,
    progress: ProgressFn | None = None,
    workers: int = 1,
    persons: Sequence[PersonSequence] | None = None,
    rows_cache: RowsCache | None = None,
) -> dict[str, list[SequenceOutcome]]:
    """Leave-group-out over ``datas`` (all scenario types pooled), ``n_folds`` folds of whole
    groups (:func:`emfall.eval.generalisation.group_k_folds`).

    ``group_of(info)`` names a sequence's group (e.g. ``lambda i: i.subject_id``);
    ``methods`` may hold ``EMFALL`` and baseline keys. Returns every method's outcomes over
    all folds (each sequence tested once, by a model that never saw its group).
    ``workers`` > 1: the (fold, method) fits run in that many forked processes, with the same
    results. ``persons``: ``person_sequences(datas)`` when the caller has them (with one
    worker the baselines' encodings cached on them serve the second grouping too);
    ``rows_cache``: EM-Fall's training rows (:func:`emfall.eval.training.training_rows`).
    """
    from emfall.eval.parallel import ordered_map

    labels = [bool(d.info.is_fall) for d in datas]
    folds = group_k_folds(
        [group_of(d.info) for d in datas], labels, n_folds, rng=np.random.default_rng(seed)
    )
    if persons is None:
        persons = person_sequences(datas)
    jobs = [
        (k, fold, name, (params or {}).get(name, {}), seed)
        for k, fold in enumerate(folds)
        for name in methods
    ]
    out: dict[str, list[SequenceOutcome]] = {m: [] for m in methods}
    it: Iterable[list[SequenceOutcome]] = ordered_map(
        _fold_job, jobs, workers=workers,
        inputs={
            "datas": datas, "persons": persons, "labels": labels, "config": config,
            "rows_cache": {} if rows_cache is None else rows_cache,
        },
    )  # fmt: skip
    if progress is not None:
        it = progress(it, len(jobs))
    for job, outcomes in zip(jobs, it, strict=True):
        out[job[2]] += outcomes
    return out


def timed(fn: Callable[[], Any]) -> tuple[Any, float]:
    """``(fn(), seconds)``."""
    start = time.perf_counter()
    value = fn()
    return value, time.perf_counter() - start


def with_tracked_subject(datas: Sequence[SequenceTracks]) -> list[SequenceTracks]:
    """Recordings have no truth of where the subject is: take the main person track's
    centre (:func:`emfall.eval.person.main_person`) in the event window as the subject,
    where the truth is missing, so a fall recording's drop frames can train the MLP."""
    from emfall.eval.person import main_person

    out = []
    for d in datas:
        if np.isfinite(d.subject_xy).any():
            out.append(d)
            continue
        window = (d.info.event_window_s[0], d.info.event_window_s[1])
        tid = main_person(d.t, d.frames, window)
        xy = np.full_like(d.subject_xy, np.nan)
        for i, frame in enumerate(d.frames):
            for tr in frame:
                if tr.track_id == tid:
                    xy[i] = tr.state[:2]
        out.append(dataclasses.replace(d, subject_xy=xy))
    return out
