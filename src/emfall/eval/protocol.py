"""The paper's evaluation protocol (Sec. IV-A/B) and sequence-level detection.

Per scenario type, ``splits`` random splits of the fall and non-fall sequences into
20 + 20 train, 5 + 5 validation and 5 + 5 test (scaled down when a type has fewer than 30 per
class). Each split trains the drop detector on its train part, runs the online
``FallDetector`` over every test sequence, and scores sequences: predicted fall = at least one
``fall`` event; the ranking score = the best judged candidate's fused score (``rule.decide``),
or the sequence's largest drop probability × 0.5 when no candidate was judged. Metrics with
scikit-learn, mean ± std over splits. Latency = first fall event's ``t_confirmed`` − the
simulated impact time.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from emfall.config import InferenceConfig
from emfall.eval.tracks import SequenceTracks
from emfall.eval.training import RowsCache, train_models
from emfall.inference.detector import FallDetector
from emfall.inference.mlp import DropMLP

__all__ = [
    "METRICS",
    "METRIC_TITLES",
    "PAPER_TABLE",
    "SCENARIO_TITLES",
    "SequenceOutcome",
    "Split",
    "SplitResult",
    "detect_sequence",
    "holdout",
    "make_splits",
    "metrics",
    "run_protocol",
    "split_sizes",
    "summarise",
]

#: Metric names in the paper's table order.
METRICS: tuple[str, ...] = ("accuracy", "tpr", "fpr", "f1", "auroc", "auprc", "mcc")

#: Column titles of the metrics, as the paper prints them.
METRIC_TITLES: dict[str, str] = {
    "accuracy": "Accuracy",
    "tpr": "TPR",
    "fpr": "FPR",
    "f1": "F1-Score",
    "auroc": "AUROC",
    "auprc": "AUPRC",
    "mcc": "MCC",
}

#: The paper's names of the three scenario types.
SCENARIO_TITLES: dict[str, str] = {
    "normal": "Normal Lighting",
    "low_visibility": "Low Visibility",
    "occlusion": "Occlusion",
}

#: The paper's "Ours" rows (Table II), in percent.
PAPER_TABLE: dict[str, dict[str, float]] = {
    "normal": {
        "accuracy": 100.0,
        "tpr": 100.0,
        "fpr": 0.0,
        "f1": 100.0,
        "auroc": 100.0,
        "auprc": 100.0,
        "mcc": 100.0,
    },
    "low_visibility": {
        "accuracy": 97.0,
        "tpr": 100.0,
        "fpr": 6.0,
        "f1": 97.1,
        "auroc": 97.0,
        "auprc": 94.3,
        "mcc": 94.2,
    },
    "occlusion": {
        "accuracy": 94.7,
        "tpr": 100.0,
        "fpr": 10.7,
        "f1": 94.9,
        "auroc": 94.7,
        "auprc": 90.4,
        "mcc": 89.8,
    },
}

ProgressFn = Callable[[Iterable[Any], int], Iterable[Any]]


@dataclass(frozen=True, slots=True)
class SequenceOutcome:
    """The detector's verdict on one sequence."""

    seq_id: str
    activity: str
    is_fall: bool
    predicted: bool
    score: float
    events: int
    latency_s: float  # first fall event after the simulated impact; NaN when none
    t_first_event_s: float


def detect_sequence(data: SequenceTracks, detector: FallDetector) -> SequenceOutcome:
    """Run ``detector`` (after ``reset``) over one sequence's tracks."""
    detector.reset()
    first = float("nan")
    n_fall = 0
    for t, frame in zip(data.t, data.frames, strict=True):
        for ev in detector.update(frame, float(t)):
            if ev.kind == "fall":
                n_fall += 1
                if first != first:
                    first = ev.t_confirmed_s
    scores = [j[2] for j in detector.judged]
    score = max(scores) if scores else 0.5 * detector.max_probability
    if n_fall:
        score = max(score, 0.5 + 1e-6)
    latency = first - data.t_impact_s if n_fall and data.info.is_fall else float("nan")
    return SequenceOutcome(
        seq_id=data.info.seq_id,
        activity=data.info.activity,
        is_fall=bool(data.info.is_fall),
        predicted=n_fall > 0,
        score=float(score),
        events=n_fall,
        latency_s=float(latency),
        t_first_event_s=first,
    )


def metrics(outcomes: Sequence[SequenceOutcome]) -> dict[str, float]:
    """Accuracy, TPR, FPR, F1, AUROC, AUPRC, MCC (fractions; NaN where undefined)."""
    from sklearn.metrics import (  # type: ignore[import-untyped]
        accuracy_score,
        average_precision_score,
        confusion_matrix,
        f1_score,
        matthews_corrcoef,
        roc_auc_score,
    )

    y = np.array([o.is_fall for o in outcomes], dtype=int)
    p = np.array([o.predicted for o in outcomes], dtype=int)
    s = np.array([o.score for o in outcomes], dtype=float)
    tn, fp, fn, tp = confusion_matrix(y, p, labels=[0, 1]).ravel()
    both = 0 < y.sum() < y.shape[0]
    return {
        "accuracy": float(accuracy_score(y, p)),
        "tpr": float(tp / (tp + fn)) if tp + fn else float("nan"),
        "fpr": float(fp / (fp + tn)) if fp + tn else float("nan"),
        "f1": float(f1_score(y, p, zero_division=0.0)),
        "auroc": float(roc_auc_score(y, s)) if both else float("nan"),
        "auprc": float(average_precision_score(y, s)) if both else float("nan"),
        "mcc": float(matthews_corrcoef(y, p)),
    }


@dataclass(frozen=True, slots=True)
class Split:
    """Indices (into the scenario type's sequence list) of one split."""

    train: tuple[int, ...]
    val: tuple[int, ...]
    test: tuple[int, ...]


def split_sizes(n: int) -> tuple[int, int, int]:
    """``(train, validation, test)`` sequences per class out of ``n``: 20 / 5 / 5 of 30,
    scaled down for fewer."""
    if n < 3:
        raise ValueError(f"a split needs >= 3 sequences per class; got {n}")
    test = max(1, round(n * 5 / 30))
    val = max(1, round(n * 5 / 30))
    return min(n - test - val, 20), val, test


def make_splits(labels: Sequence[bool], n_splits: int, rng: np.random.Generator) -> list[Split]:
    """Random stratified splits, 20 + 20 / 5 + 5 / 5 + 5 of 30 + 30 (scaled if fewer)."""
    pos = np.flatnonzero(np.asarray(labels, dtype=bool))
    neg = np.flatnonzero(~np.asarray(labels, dtype=bool))
    sizes = split_sizes
    out: list[Split] = []
    for _ in range(n_splits):
        parts: list[list[int]] = [[], [], []]
        for group in (pos, neg):
            tr, va, te = sizes(group.shape[0])
            perm = rng.permutation(group)
            parts[0] += perm[:tr].tolist()
            parts[1] += perm[tr : tr + va].tolist()
            parts[2] += perm[tr + va : tr + va + te].tolist()
        out.append(Split(tuple(parts[0]), tuple(parts[1]), tuple(parts[2])))
    return out


@dataclass(slots=True)
class SplitResult:
    """Scores of one split."""

    scenario_type: str
    split: int
    test: dict[str, float]
    val: dict[str, float]
    outcomes: list[SequenceOutcome] = field(default_factory=list)


def _split_job(
    job: tuple[str, int, Split, InferenceConfig, dict[str, DropMLP] | None],
) -> tuple[SplitResult, dict[str, DropMLP]]:
    """One split of :func:`run_protocol` (in a worker or this process): train unless the
    models are given, then detect on the test and validation sequences."""
    from emfall.eval.parallel import shared

    stype, i, split, config, trained = job
    datas = shared("by_type")[stype]
    val = [datas[j] for j in split.val]
    if trained is None:
        trained = train_models(
            [datas[j] for j in split.train], config, val=val, modes=("points",),
            rows_cache=shared("rows_cache"),
        )  # fmt: skip
    models: dict[str, DropMLP] = dict(shared("track_models") or {})
    models.update(trained)
    detector = FallDetector(config, models)
    test_out = [detect_sequence(datas[j], detector) for j in split.test]
    val_out = [detect_sequence(d, detector) for d in val]
    return SplitResult(stype, i, metrics(test_out), metrics(val_out), test_out), trained


def run_protocol(
    by_type: Mapping[str, Sequence[SequenceTracks]],
    config: InferenceConfig,
    *,
    n_splits: int,
    seed: int,
    progress: ProgressFn | None = None,
    track_models: Mapping[str, DropMLP] | None = None,
    draw_splits: int | None = None,
    model_cache: dict[tuple[Any, ...], dict[str, DropMLP]] | None = None,
    workers: int = 1,
    rows_cache: RowsCache | None = None,
) -> list[SplitResult]:
    """Train and test on ``n_splits`` splits per scenario type (module docstring).

    ``track_models`` (optional) adds a fixed track-only model to each split's detector.
    ``draw_splits`` (≥ ``n_splits``): draw that many splits per type, as a run with
    ``n_splits = draw_splits`` does, and run the first ``n_splits`` of each: the same splits
    as that run's first ones (the ablations use the main protocol's first splits).
    ``model_cache``: trained models by (scenario type, split, training sequences, MLP and
    feature settings), shared between calls: a setting that changes only the decision rule
    reuses the models instead of training again. ``workers`` > 1: the splits run in that many
    forked processes (:mod:`emfall.eval.parallel`), with the same results in the same order.
    ``rows_cache``: each sequence's training rows, computed once for every split and call
    that shares it (:func:`emfall.eval.training.training_rows`; a new one per call if None).
    """
    from emfall.eval.parallel import ordered_map

    rng = np.random.default_rng(seed)
    jobs: list[tuple[str, int, Split]] = []
    drawn = max(n_splits, draw_splits or 0)
    for stype, datas in by_type.items():
        splits = make_splits([bool(d.info.is_fall) for d in datas], drawn, rng)
        jobs += [(stype, i, s) for i, s in enumerate(splits[:n_splits])]
    keys = [
        (stype, i, split.train, split.val, repr(config.mlp), repr(config.features))
        for stype, i, split in jobs
    ]
    cached = [model_cache.get(k) if model_cache is not None else None for k in keys]
    work = [(stype, i, split, config, c) for (stype, i, split), c in zip(jobs, cached, strict=True)]
    it: Iterable[tuple[SplitResult, dict[str, DropMLP]]] = ordered_map(
        _split_job, work, workers=workers,
        inputs={
            "by_type": by_type, "track_models": track_models,
            "rows_cache": {} if rows_cache is None else rows_cache,
        },
    )  # fmt: skip
    if progress is not None:
        it = progress(it, len(jobs))
    results: list[SplitResult] = []
    for key, (result, trained) in zip(keys, it, strict=True):
        if model_cache is not None:
            model_cache.setdefault(key, trained)
        results.append(result)
    return results


def summarise(results: Sequence[SplitResult]) -> dict[str, dict[str, Any]]:
    """Per scenario type: mean and std of each metric over splits, latency, counts."""
    out: dict[str, dict[str, Any]] = {}
    for stype in dict.fromkeys(r.scenario_type for r in results):
        rs = [r for r in results if r.scenario_type == stype]
        entry: dict[str, Any] = {"splits": len(rs)}
        for m in METRICS:
            vals = np.array([r.test[m] for r in rs], dtype=float)
            entry[m] = {
                "mean": float(np.nanmean(vals)) if np.any(np.isfinite(vals)) else float("nan"),
                "std": float(np.nanstd(vals)) if np.any(np.isfinite(vals)) else float("nan"),
            }
        lat: NDArray[np.float64] = np.array(
            [o.latency_s for r in rs for o in r.outcomes if o.is_fall and o.predicted]
        )
        entry["latency_s"] = {
            "mean": float(lat.mean()) if lat.size else float("nan"),
            "p50": float(np.median(lat)) if lat.size else float("nan"),
            "p90": float(np.percentile(lat, 90)) if lat.size else float("nan"),
            "n": int(lat.size),
        }
        missed: dict[str, int] = {}
        false_alarms: dict[str, int] = {}
        for r in rs:
            for o in r.outcomes:
                if o.is_fall and not o.predicted:
                    missed[o.activity] = missed.get(o.activity, 0) + 1
                if not o.is_fall and o.predicted:
                    false_alarms[o.activity] = false_alarms.get(o.activity, 0) + 1
        entry["missed_by_activity"] = missed
        entry["false_alarms_by_activity"] = false_alarms
        out[stype] = entry
    return out


def holdout(
    datas: Sequence[SequenceTracks], seed: int
) -> tuple[list[SequenceTracks], list[SequenceTracks]]:
    """``(train, validation)``: per scenario type the protocol's 5 + 5 validation sequences
    (one seeded split), everything else for training (``emfall train``)."""
    rng = np.random.default_rng(seed)
    train: list[SequenceTracks] = []
    val: list[SequenceTracks] = []
    types = list(dict.fromkeys(d.info.scenario_type for d in datas))
    for stype in types:
        group = [d for d in datas if d.info.scenario_type == stype]
        labels = [bool(d.info.is_fall) for d in group]
        if min(sum(labels), len(labels) - sum(labels)) < 3:
            train += group
            continue
        split = make_splits(labels, 1, rng)[0]
        val_idx = set(split.val)
        val += [group[i] for i in sorted(val_idx)]
        train += [g for i, g in enumerate(group) if i not in val_idx]
    return train, val
