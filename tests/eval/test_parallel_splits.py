"""Parallel splits: the same results, in the same order, as one process."""

from __future__ import annotations

import dataclasses
import multiprocessing
import os
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest

from emfall.eval.parallel import ordered_map, shared


def _plain(outcomes: Any) -> list[tuple[Any, ...]]:
    """Outcomes as tuples with NaN as None (NaN != NaN once pickled back from a worker)."""
    return [
        tuple(None if isinstance(v, float) and v != v else v for v in dataclasses.astuple(o))
        for o in outcomes
    ]


needs_fork = pytest.mark.skipif(
    "fork" not in multiprocessing.get_all_start_methods(), reason="no fork on this platform"
)


def _job(k: int) -> tuple[int, int, float]:
    import torch

    torch.manual_seed(k)
    net = torch.nn.Linear(3, 1)  # a seeded torch computation, as the baselines' fits
    x = torch.from_numpy(shared("x")[k % 4])
    return k, os.getpid(), float(net(x).sum().detach())


@needs_fork
def test_ordered_map_keeps_the_order_and_the_values_of_one_process() -> None:
    inputs = {"x": np.arange(12, dtype=np.float32).reshape(4, 3)}
    one = list(ordered_map(_job, list(range(9)), workers=1, inputs=inputs))
    two = list(ordered_map(_job, list(range(9)), workers=2, inputs=inputs))
    assert [r[0] for r in two] == list(range(9))
    assert [(k, v) for k, _, v in two] == [(k, v) for k, _, v in one]
    assert {pid for _, pid, _ in one} == {os.getpid()}
    assert os.getpid() not in {pid for _, pid, _ in two}


def test_shared_inputs_are_gone_after_the_map() -> None:
    assert list(ordered_map(_job, [1], workers=1, inputs={"x": np.ones((4, 3), np.float32)}))
    with pytest.raises(KeyError):
        shared("x")


@needs_fork
def test_run_protocol_with_two_workers_equals_one_and_fills_the_cache(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    import emfall.eval.protocol as protocol
    from emfall.config import InferenceConfig

    def fake_train(train, config, *, val=(), modes=("points",), progress=None):  # type: ignore[no-untyped-def]
        return {"points": ("model of", tuple(sorted(d.info.k for d in train)))}

    def fake_detect(data: Any, detector: Any) -> protocol.SequenceOutcome:
        # a verdict that depends on the sequence and on which model was trained
        model = detector.models["points"][1]
        score = (data.info.k * 7 + sum(model)) % 10 / 10
        return protocol.SequenceOutcome(
            str(data.info.k), "x", data.info.is_fall, score > 0.5, score, 0, 0.0, 0.0
        )

    class FakeDetector:
        def __init__(self, config: Any, models: Any) -> None:
            self.models = models

    monkeypatch.setattr(protocol, "train_models", fake_train)
    monkeypatch.setattr(protocol, "detect_sequence", fake_detect)
    monkeypatch.setattr(protocol, "FallDetector", FakeDetector)
    seqs = [SimpleNamespace(info=SimpleNamespace(is_fall=i % 2 == 0, k=i)) for i in range(12)]
    by_type = {"normal": seqs, "occlusion": seqs[::-1]}
    cfg = InferenceConfig()
    c1: dict[Any, Any] = {}
    c2: dict[Any, Any] = {}
    one = protocol.run_protocol(by_type, cfg, n_splits=3, seed=5, model_cache=c1)  # type: ignore[arg-type]
    two = protocol.run_protocol(by_type, cfg, n_splits=3, seed=5, model_cache=c2, workers=2)  # type: ignore[arg-type]
    assert [(r.scenario_type, r.split) for r in two] == [(r.scenario_type, r.split) for r in one]
    assert [r.outcomes for r in two] == [r.outcomes for r in one]
    assert c1 == c2
    assert len(c2) == 6


@needs_fork
def test_run_baselines_with_two_workers_equals_one(monkeypatch: pytest.MonkeyPatch) -> None:
    import sys
    from pathlib import Path

    import emfall.eval.comparison as comparison

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "baselines"))
    from toy_people import toy_set  # real torch fits of real baselines, on toy people

    persons, labels = toy_set(8, seed=3)
    by_person = {id(p): p for p in persons}
    seqs = [
        SimpleNamespace(
            info=SimpleNamespace(is_fall=bool(y), seq_id=f"s{k}", activity="x"), person=id(p)
        )
        for k, (p, y) in enumerate(zip(persons, labels, strict=True))
    ]
    monkeypatch.setattr(
        comparison, "person_sequences", lambda datas: [by_person[d.person] for d in datas]
    )
    by_type = {"normal": seqs, "occlusion": seqs[::-1]}
    methods = ["elder_fall", "bilstm"]
    params = {m: {"epochs": 2} for m in methods}
    kw: dict[str, Any] = {"n_splits": 2, "seed": 4, "params": params}
    one, t1 = comparison.run_baselines(by_type, methods, **kw)  # type: ignore[arg-type]
    two, t2 = comparison.run_baselines(by_type, methods, workers=2, **kw)  # type: ignore[arg-type]
    for m in methods:
        assert [(r.scenario_type, r.split) for r in two[m]] == [
            (r.scenario_type, r.split) for r in one[m]
        ]
        assert [_plain(r.outcomes) for r in two[m]] == [_plain(r.outcomes) for r in one[m]]
        assert [r.test for r in two[m]] == [r.test for r in one[m]]
        assert len(t2[m]) == len(t1[m]) == 4
