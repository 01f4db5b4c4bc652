from __future__ import annotations

import numpy as np
import pytest

from emfall.eval.protocol import SequenceOutcome, SplitResult, make_splits, metrics, summarise


def _o(is_fall: bool, predicted: bool, score: float, activity: str = "x") -> SequenceOutcome:
    return SequenceOutcome("s", activity, is_fall, predicted, score, int(predicted), 1.0, 0.0)


def test_splits_have_the_papers_sizes_and_are_disjoint() -> None:
    labels = [True] * 30 + [False] * 30
    splits = make_splits(labels, 30, np.random.default_rng(0))
    assert len(splits) == 30
    for s in splits:
        assert (len(s.train), len(s.val), len(s.test)) == (40, 10, 10)
        assert len(set(s.train) | set(s.val) | set(s.test)) == 60
        assert sum(labels[i] for i in s.test) == 5
        assert sum(labels[i] for i in s.train) == 20
    again = make_splits(labels, 30, np.random.default_rng(0))
    assert [s.test for s in again] == [s.test for s in splits]
    assert len({s.test for s in splits}) > 20


def test_splits_scale_down_and_reject_tiny() -> None:
    s = make_splits([True] * 6 + [False] * 6, 1, np.random.default_rng(0))[0]
    assert (len(s.train), len(s.val), len(s.test)) == (8, 2, 2)
    with pytest.raises(ValueError, match=">= 3 sequences per class"):
        make_splits([True, True, False, False, False], 1, np.random.default_rng(0))


def test_metrics_by_hand() -> None:
    outs = [
        _o(True, True, 0.9),
        _o(True, False, 0.4),
        _o(False, False, 0.1),
        _o(False, True, 0.6),
    ]
    m = metrics(outs)
    assert m["accuracy"] == pytest.approx(0.5)
    assert m["tpr"] == pytest.approx(0.5)
    assert m["fpr"] == pytest.approx(0.5)
    assert m["f1"] == pytest.approx(0.5)
    assert m["auroc"] == pytest.approx(0.75)
    assert m["mcc"] == pytest.approx(0.0)
    perfect = metrics([_o(True, True, 0.9), _o(False, False, 0.1)])
    assert perfect["mcc"] == pytest.approx(1.0)
    assert perfect["auprc"] == pytest.approx(1.0)


def test_summary_counts_errors_by_activity() -> None:
    outs = [_o(True, False, 0.4, "forward"), _o(False, True, 0.6, "squat")]
    s = summarise([SplitResult("normal", 0, metrics(outs), {}, outs)])["normal"]
    assert s["missed_by_activity"] == {"forward": 1}
    assert s["false_alarms_by_activity"] == {"squat": 1}
    assert s["tpr"]["mean"] == 0.0


def test_ablations_reuse_the_main_splits_and_train_only_for_model_settings(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    from types import SimpleNamespace

    import emfall.eval.protocol as protocol
    from emfall.config import InferenceConfig
    from emfall.eval.comparison import ABLATIONS, run_ablations

    trained: list[tuple[str, ...]] = []

    def fake_train(train, config, *, val=(), modes=("points",), progress=None, rows_cache=None):  # type: ignore[no-untyped-def]
        trained.append((repr(config.mlp), repr(config.features)))
        return {"points": object()}

    def fake_detect(data, detector):  # type: ignore[no-untyped-def]
        return _o(data.info.is_fall, data.info.is_fall, 0.9 if data.info.is_fall else 0.1)

    monkeypatch.setattr(protocol, "train_models", fake_train)
    monkeypatch.setattr(protocol, "detect_sequence", fake_detect)
    seqs = [SimpleNamespace(info=SimpleNamespace(is_fall=i % 2 == 0)) for i in range(12)]
    by_type = {"normal": seqs, "occlusion": seqs}
    config = InferenceConfig()
    cache: dict[object, object] = {}
    main = protocol.run_protocol(by_type, config, n_splits=4, seed=3, model_cache=cache)  # type: ignore[arg-type]
    assert len(trained) == 2 * 4
    out = run_ablations(
        by_type, config, n_splits=2, seed=3, run=protocol.run_protocol,  # type: ignore[arg-type]
        main=main, main_splits=4, model_cache=cache,
    )  # fmt: skip
    # the default setting's rows are the main run's first two splits per type
    default = out["temporal analysis"]["complete temporal analysis"]
    assert default == [r for r in main if r.split < 2]
    # the rule-only rows drew the same splits (same test sequences as main) and reused the
    # models; only the 2- and 4-layer and the 0.5- and 1.5-s rows trained: 4 × 2 types × 2
    assert len(trained) == 2 * 4 + 4 * 2 * 2
    for setting in ABLATIONS["temporal analysis"]:
        rows = out["temporal analysis"][setting]
        assert [r.outcomes for r in rows] == [r.outcomes for r in default]
