"""``emfall evaluate decision`` end to end with the rule policy (the LLM runs in the
real-model tests); the old ``emfall evaluate --dataset`` usage keeps working."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from emfall.cli import main


def run_cli(argv: list[str]) -> int:
    try:
        return main(argv)
    except SystemExit as exc:
        return int(exc.code or 0)


@pytest.mark.slow
def test_rule_policy_scores_and_json_has_the_contract_keys(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    pytest.importorskip("sentence_transformers")
    out = tmp_path / "dc"
    argv = ["evaluate", "decision", "--backend", "rule", "--per-case", "5", "--json"]
    assert run_cli([*argv, "--out", str(out)]) == 0
    data = json.loads(capsys.readouterr().out)
    for case in ("fall", "move"):
        entry = data[case]
        assert entry["n"] == 5
        for key in ("decision_accuracy", "similarity", "numerical_accuracy"):
            assert 0.0 <= entry[key] <= 1.0
        # the rule fills the fields from the input: its numbers are right by construction
        assert entry["numerical_accuracy"] == 1.0
        # a templated answer is close to, not equal to, the reference wording
        assert 0.5 < entry["similarity"] < 0.99
    assert data["fall"]["decision_accuracy"] == 1.0
    assert data["fallback_rate"] == 0.0
    assert data["latency_s_p50"] < 0.01
    assert (out / "report.md").read_text().count("| paper (Llama 3.1 8B) |") == 2
    assert json.loads((out / "results.json").read_text())["policy"] == "rule"
    # every fall instance is a different simulated fall, every move from its own scene
    meta = data["instances"]
    assert (meta["fall"], meta["move"], meta["distinct_fall_scenes"]) == (5, 5, 5)
    saved = json.loads((out / "instances.json").read_text())
    assert len({json.dumps(r["input"]["fall"]) for r in saved if r["case"] == "fall"}) == 5
    assert len({r["scene"] for r in saved if r["case"] == "move"}) == 5
    # the saved instances judged again give the same scores without simulating
    again = ["evaluate", "decision", "--backend", "rule", "--json"]
    assert run_cli([*again, "--instances", str(out / "instances.json")]) == 0
    second = json.loads(capsys.readouterr().out)
    for case in ("fall", "move"):
        for key in ("decision_accuracy", "numerical_accuracy", "n"):
            assert second[case][key] == data[case][key]
        # the saved form keeps mm: the messages quoting the numbers barely change
        assert second[case]["similarity"] == pytest.approx(data[case]["similarity"], abs=0.01)


@pytest.mark.parametrize(
    ("argv", "match"),
    [
        (["evaluate", "decision", "--backend", "gpt"], r"--backend: expected 'local', 'rule'"),
        (["evaluate", "decision", "--backend", "server"], r"--backend: expected"),
        (["evaluate", "decision", "--per-case", "0"], r"--per-case must be in \[1, 1000\]"),
        (["evaluate"], r"required: --dataset, --out"),
        (["evaluate", "--dataset", "x"], r"required: --out"),
        (["evaluate", "decision", "--workers", "9"], r"--workers must be in \[0, 8\]"),
        (
            ["evaluate", "decision", "--backend", "rule", "--instances", "{tmp}/none.json"],
            r"none.json: file not found",
        ),
        (
            ["evaluate", "decision", "--backend", "rule", "--instances", "{tmp}/bad.json"],
            r"bad.json: instance 0 needs 'case'",
        ),
    ],
)
def test_bad_arguments_exit_2_with_one_line(
    argv: list[str], match: str, capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    import re

    (tmp_path / "bad.json").write_text('[{"case": "walk"}]')
    assert run_cli([a.replace("{tmp}", str(tmp_path)) for a in argv]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert re.search(match, err), err
