"""Beyond the paper's random splits: leave-one-group-out folds and bootstrap intervals.

The paper tests each split on 5 + 5 sequences drawn at random, so the same subject and room
appear in training and test. Here:

- :func:`leave_group_out` holds out every sequence of one group (a subject, a room) per
  fold and trains on all the others: each sequence is tested exactly once, by a model that
  never saw its subject (or room). Pooled over the folds, the test set is the whole data
  set (180 sequences for EM-Fall-Home-sim, 18× the paper's 10 per split).
- :func:`group_k_folds` holds out a share of the groups per fold (k folds, groups dealt
  out so the folds hold about equal numbers of sequences): every sequence is still tested
  exactly once by a model that never saw its group, at k trainings instead of one per group
  (the simulator has 12 subjects and 32 ``room_id`` values).
- :func:`bootstrap_ci` gives percentile bootstrap confidence intervals of any metric over
  such a pooled test set (resampling sequences with replacement).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "GroupFold",
    "auroc",
    "average_precision",
    "bootstrap_ci",
    "classification_metrics",
    "group_k_folds",
    "leave_group_out",
]


@dataclass(frozen=True, slots=True)
class GroupFold:
    """One fold: the held-out group and the indices of its train and test sequences."""

    group: str
    train: tuple[int, ...]
    test: tuple[int, ...]


def leave_group_out(
    groups: Sequence[str],
    labels: Sequence[bool],
    *,
    max_folds: int | None = None,
    rng: np.random.Generator | None = None,
) -> list[GroupFold]:
    """One fold per group: test on its sequences, train on every other group's.

    Parameters
    ----------
    groups
        ``(N,)`` group of each sequence (e.g. its ``subject_id``).
    labels
        ``(N,)`` fall labels; a fold whose training part lacks a class is skipped.
    max_folds
        Keep at most this many folds (drawn with ``rng``; all when ``None``).
    rng
        Needed with ``max_folds``.

    Raises
    ------
    ValueError
        Fewer than two groups, or lengths that differ.
    """
    g = np.asarray([str(x) for x in groups])
    y = np.asarray(labels, dtype=bool)
    if g.shape[0] != y.shape[0]:
        raise ValueError(f"leave_group_out got {g.shape[0]} groups for {y.shape[0]} labels")
    names = sorted(set(g.tolist()))
    if len(names) < 2:
        raise ValueError(f"leave_group_out needs at least 2 groups; got {names}")
    if max_folds is not None and max_folds < len(names):
        if rng is None:
            raise ValueError("leave_group_out needs rng to pick max_folds of the groups")
        names = sorted(rng.choice(names, size=max_folds, replace=False).tolist())
    folds: list[GroupFold] = []
    for name in names:
        test = np.flatnonzero(g == name)
        train = np.flatnonzero(g != name)
        if y[train].all() or not y[train].any():
            continue
        folds.append(GroupFold(name, tuple(train.tolist()), tuple(test.tolist())))
    return folds


def group_k_folds(
    groups: Sequence[str],
    labels: Sequence[bool],
    k: int,
    *,
    rng: np.random.Generator,
) -> list[GroupFold]:
    """``k`` folds over whole groups: each fold tests the sequences of its groups and trains
    on every other group's; every sequence is in exactly one fold's test part.

    The groups are shuffled with ``rng``, then dealt, largest first, to the fold with the
    fewest sequences so far (folds of about equal size). ``k`` larger than the number of
    groups gives one group per fold. A fold whose training part lacks a class is dropped
    (its sequences then go untested). ``GroupFold.group`` lists the fold's groups joined by
    ``+``.

    Raises
    ------
    ValueError
        Fewer than two groups, ``k < 2``, or lengths that differ.
    """
    g = np.asarray([str(x) for x in groups])
    y = np.asarray(labels, dtype=bool)
    if g.shape[0] != y.shape[0]:
        raise ValueError(f"group_k_folds got {g.shape[0]} groups for {y.shape[0]} labels")
    if k < 2:
        raise ValueError(f"group_k_folds needs k >= 2; got {k}")
    names = sorted(set(g.tolist()))
    if len(names) < 2:
        raise ValueError(f"group_k_folds needs at least 2 groups; got {names}")
    order = [names[i] for i in rng.permutation(len(names))]
    sizes = {name: int(np.count_nonzero(g == name)) for name in names}
    order.sort(key=lambda name: -sizes[name])  # stable: ties keep the shuffled order
    k = min(k, len(names))
    members: list[list[str]] = [[] for _ in range(k)]
    load = [0] * k
    for name in order:
        j = int(np.argmin(load))
        members[j].append(name)
        load[j] += sizes[name]
    folds: list[GroupFold] = []
    for names_j in members:
        held = np.isin(g, names_j)
        test = np.flatnonzero(held)
        train = np.flatnonzero(~held)
        if y[train].all() or not y[train].any():
            continue
        folds.append(
            GroupFold("+".join(sorted(names_j)), tuple(train.tolist()), tuple(test.tolist()))
        )
    return folds


Metrics = Callable[[NDArray[np.bool_], NDArray[np.bool_], NDArray[np.float64]], Mapping[str, float]]


def bootstrap_ci(
    y: NDArray[np.bool_],
    predicted: NDArray[np.bool_],
    score: NDArray[np.float64],
    metrics: Metrics,
    *,
    n_boot: int = 1000,
    level: float = 0.95,
    rng: np.random.Generator,
) -> dict[str, tuple[float, float, float]]:
    """``{name: (value, low, high)}``: each metric ``metrics(y, predicted, score)`` returns
    (e.g. :func:`classification_metrics`) and its percentile bootstrap interval.

    Resamples the ``N`` sequences with replacement ``n_boot`` times; a resample where a
    metric is undefined (NaN, e.g. AUROC with one class) is left out of that metric's
    percentiles.
    """
    y = np.asarray(y, dtype=bool)
    predicted = np.asarray(predicted, dtype=bool)
    score = np.asarray(score, dtype=np.float64)
    n = y.shape[0]
    if not (predicted.shape[0] == score.shape[0] == n) or n == 0:
        raise ValueError(f"bootstrap_ci needs equal, non-zero lengths; got {n}, "
                         f"{predicted.shape[0]}, {score.shape[0]}")  # fmt: skip
    if not 0 < level < 1:
        raise ValueError(f"The 'level' parameter must be in (0, 1). Got {level} instead.")
    idx = rng.integers(0, n, size=(n_boot, n))
    out: dict[str, tuple[float, float, float]] = {}
    alpha = (1 - level) / 2
    values = metrics(y, predicted, score)
    boots = [metrics(y[i], predicted[i], score[i]) for i in idx]
    for name, value in values.items():
        draws = np.array([b[name] for b in boots], dtype=np.float64)
        draws = draws[np.isfinite(draws)]
        if draws.size:
            lo, hi = np.quantile(draws, [alpha, 1 - alpha])
            out[name] = (float(value), float(lo), float(hi))
        else:
            out[name] = (float(value), float("nan"), float("nan"))
    return out


def _counts(y: NDArray[np.bool_], p: NDArray[np.bool_]) -> tuple[int, int, int, int]:
    tp = int(np.count_nonzero(y & p))
    fp = int(np.count_nonzero(~y & p))
    fn = int(np.count_nonzero(y & ~p))
    tn = int(np.count_nonzero(~y & ~p))
    return tp, fp, fn, tn


def _ratio(a: float, b: float) -> float:
    return a / b if b else float("nan")


def auroc(y: NDArray[np.bool_], score: NDArray[np.float64]) -> float:
    """Area under the ROC curve (Mann-Whitney U with ties counted half); NaN with one class."""
    pos, neg = score[y], score[~y]
    if not pos.size or not neg.size:
        return float("nan")
    from scipy.stats import rankdata

    ranks = rankdata(np.concatenate([pos, neg]))
    u = ranks[: pos.size].sum() - pos.size * (pos.size + 1) / 2
    return float(u / (pos.size * neg.size))


def average_precision(y: NDArray[np.bool_], score: NDArray[np.float64]) -> float:
    """Average precision (scikit-learn's AUPRC: sum over thresholds of ΔRecall × precision,
    tied scores taken together); NaN without positives."""
    n_pos = int(np.count_nonzero(y))
    if not n_pos:
        return float("nan")
    order = np.argsort(-score, kind="stable")
    s, t = score[order], y[order]
    last = np.r_[np.flatnonzero(np.diff(s)), s.size - 1]  # end of each group of ties
    tp = np.cumsum(t)[last]
    fp = (last + 1) - tp
    precision = tp / (tp + fp)
    recall = tp / n_pos
    return float(np.sum(np.diff(np.r_[0.0, recall]) * precision))


def classification_metrics(
    y: NDArray[np.bool_], predicted: NDArray[np.bool_], score: NDArray[np.float64]
) -> dict[str, float]:
    """Accuracy, TPR, FPR, F1, AUROC, AUPRC, MCC (fractions; NaN where undefined), in numpy
    (fast enough to bootstrap)."""
    tp, fp, fn, tn = _counts(y, predicted)
    n = tp + fp + fn + tn
    den = np.sqrt(float(tp + fp) * (tp + fn) * (tn + fp) * (tn + fn))
    return {
        "accuracy": _ratio(tp + tn, n),
        "tpr": _ratio(tp, tp + fn),
        "fpr": _ratio(fp, fp + tn),
        "f1": _ratio(2 * tp, 2 * tp + fp + fn) if (2 * tp + fp + fn) else 0.0,
        "auroc": auroc(y, score),
        "auprc": average_precision(y, score),
        "mcc": float((tp * tn - fp * fn) / den) if den else 0.0,
    }
