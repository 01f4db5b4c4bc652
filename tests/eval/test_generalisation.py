"""Leave-group-out folds never leak a group; bootstrap intervals behave."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from emfall.eval.generalisation import (
    auroc,
    average_precision,
    bootstrap_ci,
    classification_metrics,
    group_k_folds,
    leave_group_out,
)


@settings(max_examples=50, deadline=None)
@given(st.lists(st.tuples(st.sampled_from("ABCDE"), st.booleans()), min_size=4, max_size=40))
def test_folds_never_share_a_group_and_test_each_sequence_once(
    rows: list[tuple[str, bool]],
) -> None:
    groups = [g for g, _ in rows]
    labels = [y for _, y in rows]
    if len(set(groups)) < 2:
        with pytest.raises(ValueError, match="at least 2 groups"):
            leave_group_out(groups, labels)
        return
    folds = leave_group_out(groups, labels)
    tested: list[int] = []
    for fold in folds:
        assert {groups[i] for i in fold.test} == {fold.group}
        assert fold.group not in {groups[i] for i in fold.train}
        assert set(fold.train).isdisjoint(fold.test)
        assert len(fold.train) + len(fold.test) == len(rows)
        train_labels = {labels[i] for i in fold.train}
        assert train_labels == {True, False}
        tested += fold.test
    assert len(tested) == len(set(tested))


def test_max_folds_picks_groups_with_the_rng() -> None:
    groups = ["a", "b", "c", "d"] * 3
    labels = [True, False] * 6
    folds = leave_group_out(groups, labels, max_folds=2, rng=np.random.default_rng(0))
    assert len(folds) == 2
    again = leave_group_out(groups, labels, max_folds=2, rng=np.random.default_rng(0))
    assert [f.group for f in folds] == [f.group for f in again]
    with pytest.raises(ValueError, match="needs rng"):
        leave_group_out(groups, labels, max_folds=2)


def accuracy(y: np.ndarray, p: np.ndarray, s: np.ndarray) -> dict[str, float]:
    return {"acc": float(np.mean(y == p))}


def test_bootstrap_interval_contains_the_value_and_narrows_with_more_data() -> None:
    rng = np.random.default_rng(0)
    small_y = rng.random(20) < 0.5
    small_p = np.where(rng.random(20) < 0.8, small_y, ~small_y)
    big_y = rng.random(2000) < 0.5
    big_p = np.where(rng.random(2000) < 0.8, big_y, ~big_y)
    s = bootstrap_ci(small_y, small_p, small_p * 1.0, accuracy, n_boot=300, rng=rng)
    b = bootstrap_ci(big_y, big_p, big_p * 1.0, accuracy, n_boot=300, rng=rng)
    v, lo, hi = s["acc"]
    assert lo <= v <= hi
    assert b["acc"][2] - b["acc"][1] < hi - lo
    assert b["acc"][1] < 0.8 < b["acc"][2]


def test_bootstrap_constant_predictions_have_a_zero_width_interval() -> None:
    y = np.array([True, False, True, False])
    out = bootstrap_ci(y, y, y * 1.0, accuracy, n_boot=50, rng=np.random.default_rng(1))
    assert out["acc"] == (1.0, 1.0, 1.0)
    with pytest.raises(ValueError, match="equal, non-zero lengths"):
        bootstrap_ci(y, y[:2], y * 1.0, accuracy, rng=np.random.default_rng(1))


def test_classification_metrics_against_a_hand_computed_confusion_matrix() -> None:
    # 4 falls, 6 non-falls; predicted: TP 3, FN 1, FP 2, TN 4
    y = np.array([1, 1, 1, 1, 0, 0, 0, 0, 0, 0], dtype=bool)
    p = np.array([1, 1, 1, 0, 1, 1, 0, 0, 0, 0], dtype=bool)
    s = np.array([0.9, 0.8, 0.7, 0.2, 0.75, 0.6, 0.3, 0.1, 0.1, 0.05])
    m = classification_metrics(y, p, s)
    assert m["accuracy"] == pytest.approx(7 / 10)
    assert m["tpr"] == pytest.approx(3 / 4)
    assert m["fpr"] == pytest.approx(2 / 6)
    assert m["f1"] == pytest.approx(2 * 3 / (2 * 3 + 2 + 1))
    assert m["mcc"] == pytest.approx((3 * 4 - 2 * 1) / np.sqrt(5 * 4 * 6 * 5))
    # ROC: of the 24 (fall, non-fall) pairs the fall scores higher in 20 (0.7 < 0.75: 1 lost
    # per fall below it; 0.2 beats only the 0.1, 0.1, 0.05 -> 3 of 6)
    assert m["auroc"] == pytest.approx((6 + 6 + 5 + 3) / 24)
    # AP: thresholds 0.9 (P 1, R .25), 0.8 (1, .5), 0.75 (2/3, .5), 0.7 (3/4, .75), 0.6,
    # 0.3, 0.2 (4/7, 1): 0.25 * 1 + 0.25 * 1 + 0.25 * 0.75 + 0.25 * 4/7
    assert m["auprc"] == pytest.approx(0.25 + 0.25 + 0.25 * 0.75 + 0.25 * 4 / 7)
    from sklearn.metrics import average_precision_score, matthews_corrcoef, roc_auc_score

    assert m["auroc"] == pytest.approx(roc_auc_score(y, s))
    assert m["auprc"] == pytest.approx(average_precision_score(y, s))
    assert m["mcc"] == pytest.approx(matthews_corrcoef(y, p))


def test_metrics_with_ties_and_one_class() -> None:
    from sklearn.metrics import average_precision_score, roc_auc_score

    y = np.array([1, 0, 1, 0, 1], dtype=bool)
    s = np.array([0.5, 0.5, 0.2, 0.2, 0.9])
    assert auroc(y, s) == pytest.approx(roc_auc_score(y, s))
    assert average_precision(y, s) == pytest.approx(average_precision_score(y, s))
    one = classification_metrics(np.ones(3, bool), np.ones(3, bool), np.ones(3))
    assert np.isnan(one["auroc"])
    assert np.isnan(one["fpr"])
    assert one["tpr"] == 1.0


@settings(max_examples=50, deadline=None)
@given(
    st.lists(st.tuples(st.sampled_from("ABCDEFGH"), st.booleans()), min_size=4, max_size=60),
    st.integers(2, 6),
    st.integers(0, 3),
)
def test_group_k_folds_hold_out_whole_groups_and_test_each_sequence_once(
    rows: list[tuple[str, bool]], k: int, seed: int
) -> None:
    groups = [g for g, _ in rows]
    labels = [y for _, y in rows]
    if len(set(groups)) < 2:
        with pytest.raises(ValueError, match="at least 2 groups"):
            group_k_folds(groups, labels, k, rng=np.random.default_rng(seed))
        return
    folds = group_k_folds(groups, labels, k, rng=np.random.default_rng(seed))
    assert len(folds) <= min(k, len(set(groups)))
    tested: list[int] = []
    for fold in folds:
        held = set(fold.group.split("+"))
        assert {groups[i] for i in fold.test} == held
        assert held.isdisjoint({groups[i] for i in fold.train})
        assert len(fold.train) + len(fold.test) == len(rows)
        assert {labels[i] for i in fold.train} == {True, False}
        tested += fold.test
    assert len(tested) == len(set(tested))


def test_group_k_folds_test_everything_in_balanced_folds() -> None:
    groups = [f"P{i % 12:02d}" for i in range(180)]
    labels = [i % 2 == 0 for i in range(180)]
    folds = group_k_folds(groups, labels, 4, rng=np.random.default_rng(0))
    assert len(folds) == 4
    assert sorted(i for f in folds for i in f.test) == list(range(180))
    assert [len(f.test) for f in folds] == [45, 45, 45, 45]
    again = group_k_folds(groups, labels, 4, rng=np.random.default_rng(0))
    assert [f.group for f in folds] == [f.group for f in again]
    with pytest.raises(ValueError, match="k >= 2"):
        group_k_folds(groups, labels, 1, rng=np.random.default_rng(0))
