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

    def fake_train(train, config, *, val=(), modes=("points",), progress=None, rows_cache=None):  # type: ignore[no-untyped-def]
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


@needs_fork
def test_perception_with_two_workers_gives_the_same_tracks(tmp_path: Any) -> None:
    from emfall.config import load_config_dict
    from emfall.eval.data import load_sequence_tracks
    from emfall.sim.scenes.generate import make_dataset

    make_dataset(tmp_path / "ds", seed=2, per_class=1, workers=1)
    cfg = load_config_dict({})
    one = load_sequence_tracks(tmp_path / "ds", cfg)
    two = load_sequence_tracks(tmp_path / "ds", cfg, workers=2)
    assert [d.info.seq_id for d in two] == [d.info.seq_id for d in one]
    for a, b in zip(one, two, strict=True):
        assert np.array_equal(a.t, b.t)
        assert np.array_equal(a.drop, b.drop)
        assert [[(tr.track_id, tr.is_human, tr.status) for tr in f] for f in a.frames] == [
            [(tr.track_id, tr.is_human, tr.status) for tr in f] for f in b.frames
        ]
        states_a = [tr.state for f in a.frames for tr in f]
        states_b = [tr.state for f in b.frames for tr in f]
        assert all(np.array_equal(x, y) for x, y in zip(states_a, states_b, strict=True))
        assert sum(len(f) for f in a.frames) > 0


def test_cached_training_rows_are_the_rows_of_the_whole_set() -> None:
    """Per-sequence rows from a shared cache, concatenated per split, equal the rows of the
    split computed in one go (augmented copies too), and a second split reuses them."""
    from emfall.config import load_config_dict
    from emfall.eval.tracks import SequenceTracks
    from emfall.eval.training import training_rows
    from emfall.types import POINT_DTYPE, Track

    rng = np.random.default_rng(0)
    datas = []
    for k in range(4):
        t = np.arange(60) * 0.1
        frames = []
        for ti in t:
            z = 1.0 if (k % 2 or ti < 3.0) else max(0.2, 1.0 - (ti - 3.0))
            pts = np.zeros(8, dtype=POINT_DTYPE)
            pts["x"], pts["y"] = rng.normal(0, 0.1, 8), rng.normal(2, 0.1, 8)
            pts["z"] = np.clip(z + rng.normal(0, 0.3, 8), 0, None)
            state = np.array([0.0, 2.0, z, 0, 0, 0])
            tr = Track(
                1, state, np.eye(6), pts, True, 1.0, ti, "confirmed", timestamp_s=ti,
                height_m=z + 0.6,
            )  # fmt: skip
            frames.append((tr,))
        drop = (t >= 3.0) & (t < 3.8) if k % 2 == 0 else np.zeros(60, bool)
        info = SimpleNamespace(is_fall=k % 2 == 0, seq_id=f"seq{k}")
        datas.append(SequenceTracks(info, t, frames, drop, np.tile([0.0, 2.0], (60, 1)), 3.5))
    cfg = load_config_dict({}).inference
    cache: dict[Any, Any] = {}
    for split in ([0, 1, 2], [3, 1, 0]):
        part = [datas[j] for j in split]
        for augment in (False, True):
            whole = training_rows(part, cfg, "points", augment=augment)
            cached = training_rows(part, cfg, "points", augment=augment, cache=cache)
            assert whole.y.any()
            assert np.array_equal(whole.X, cached.X)
            assert np.array_equal(whole.y, cached.y)
            assert np.array_equal(whole.standing, cached.standing, equal_nan=True)
    assert len(cache) == 8  # 4 sequences x (plain, augmented), each computed once
