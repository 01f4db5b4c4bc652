"""``emfall demo | train | detect | evaluate`` end to end (the product's one job).

The dataset fixture simulates 18 short sequences once per session (about 15 s); it is the
only way to test train → model → detect → evaluate through the real perception.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from emfall.cli import main
from emfall.config import EmfallConfig, load_config_dict
from emfall.eval.demo import run_demo


def run_cli(argv: list[str]) -> int:
    try:
        return main(argv)
    except SystemExit as exc:
        return int(exc.code or 0)


@pytest.fixture(scope="session")
def tiny_dataset(tmp_path_factory: pytest.TempPathFactory) -> Path:
    from emfall.sim.scenes.generate import make_dataset

    root = tmp_path_factory.mktemp("ds") / "ds"
    make_dataset(root, seed=3, per_class=3, workers=1)
    return root


def test_seeded_scene_alerts_once_and_never_on_the_cat() -> None:
    cfg = load_config_dict({"inference": {"alarm": {"long_lie_s": 10.0}}})
    res = run_demo(cfg, None, seed=1, lie_s=14.0)
    falls = [e for e in res.events if e.kind == "fall"]
    lies = [e for e in res.events if e.kind == "long_lie"]
    assert len(falls) == 1, res.timeline
    assert len(lies) == 1
    # confirmed within the verification horizon (+ the drop episode) after the impact
    assert 0.0 < falls[0].t_confirmed_s - res.t_impact_s < 4.0
    assert lies[0].t_confirmed_s == pytest.approx(falls[0].t_drop_s + 10.0, abs=0.1)
    # the alarm is the person's, not the cat's: where the person fell (standing at
    # (3.9, 1.7) m, forward: the body lands up to a stature away)
    assert np.hypot(falls[0].position[0] - 3.9, falls[0].position[1] - 1.7) < 1.8


def test_demo_command(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], read_with_rosbags: Any
) -> None:
    out = tmp_path / "demo"
    cfg = tmp_path / "c.toml"
    cfg.write_text("[inference.alarm]\nlong_lie_s = 6.0\n")
    assert run_cli(["demo", "--out", str(out), "--lie", "8", "--config", str(cfg)]) == 0
    text = capsys.readouterr().out
    assert (out / "demo.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert (out / "demo.mcap").stat().st_size > 1000
    assert "FALL of track" in text
    assert "LONG LIE" in text
    assert "1 fall event(s), 1 long-lie event(s)" in text
    bag = read_with_rosbags(out / "demo.mcap")
    assert bag["/radar/points"]
    assert bag["/emfall/tracks"]
    assert "/emfall/events" in bag


def test_train_twice_identical_then_detect_and_evaluate(
    tiny_dataset: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    cfg = tmp_path / "c.toml"
    cfg.write_text("[inference.mlp]\nepochs = 2\nhidden = 8\n")
    a, b = tmp_path / "a" / "m.safetensors", tmp_path / "b" / "m.safetensors"
    a.parent.mkdir()
    b.parent.mkdir()
    # oracle tracks keep this test short; the pipeline path is the demo tests' job
    base = ["train", "--dataset", str(tiny_dataset), "--config", str(cfg), "--tracks", "oracle"]
    assert run_cli([*base, "--out", str(a)]) == 0
    text = capsys.readouterr().out
    assert "epoch  2: train loss" in text
    assert "validation (sequences)" in text
    assert run_cli([*base, "--out", str(b)]) == 0
    capsys.readouterr()
    assert a.read_bytes() == b.read_bytes()

    cfg2 = tmp_path / "d.toml"
    cfg2.write_text(f'[inference.mlp]\nmodel_path = "{a}"\n')
    seq = next((tiny_dataset / "sequences").glob("*F000*.npz"))
    assert run_cli(["detect", str(seq), "--json", "--config", str(cfg2)]) == 0
    for line in capsys.readouterr().out.splitlines():
        ev = json.loads(line)
        assert ev["kind"] in ("fall", "long_lie")
        assert set(ev["evidence"]) >= {"H_avg"} or ev["kind"] == "long_lie"

    rep = tmp_path / "rep"
    argv = ["evaluate", "--dataset", str(tiny_dataset), "--out", str(rep), "--quick"]
    assert run_cli([*argv, "--tracks", "oracle"]) == 0
    md = (rep / "report.md").read_text()
    assert "| Normal Lighting | EM-Fall (paper, real data) | 100.0%" in md
    assert "emfall (ours, simulated)" in md
    data = json.loads((rep / "results.json").read_text())
    assert data["header"]["splits"] == 2
    assert len(data["splits"]) == 2 * 3
    # the comparison: every method and every ablation row named, the figures written, and
    # the baselines tested on exactly EM-Fall's test sequences, split by split
    for name in ("4D Image", "Elder-Fall", "LT-Fall", "Bi-LSTM", "ST-GCN", "EM-Fall"):
        assert f"| {name}" in md
    for row in ("without temporal analysis", "without post-fall", "without pre-fall",
                "2 layers", "3 layers", "4 layers", "0.5 s", "1.0 s", "1.5 s"):  # fmt: skip
        assert f"| {row} |" in md
    for title in ("Training time per method", "Hard negatives", "Leave-subject-out",
                  "Leave-room-out (room_id)"):  # fmt: skip
        assert title in md
    assert "Cross-modality availability per scene family" in md
    for png in ("roc_pr.png", "latency_hist.png", "confusion.png"):
        assert (rep / png).stat().st_size > 1000
    ours = [[o["seq_id"] for o in s["outcomes"]] for s in data["splits"]]
    for method, splits in data["comparison"]["splits"].items():
        assert [s["test_ids"] for s in splits] == ours, method
    assert (rep / "config.toml").read_text().startswith("[radar]")


def test_evaluate_free_running_days_section(
    tiny_dataset: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    rep = tmp_path / "rep"
    argv = ["evaluate", "--dataset", str(tiny_dataset), "--out", str(rep), "--quick",
            "--tracks", "oracle", "--methods", "lt_fall", "--ablation-splits", "0",
            "--group-folds", "0", "--day-minutes", "0.35"]  # fmt: skip
    # 21 s of free-running life (one segment) for the false-alarms-per-hour section
    assert run_cli(argv) == 0
    assert "free-running emfall" in capsys.readouterr().out
    md = (rep / "report.md").read_text()
    assert "# Free-running days: false alarms per hour and missed falls" in md
    assert "| EM-Fall (shipped model) | 0.01 |" in md
    free = json.loads((rep / "results.json").read_text())["comparison"]["free_running"]
    assert free["minutes"] == pytest.approx(0.35, abs=0.01)
    assert set(free["methods"]) == {"emfall", "emfall_shipped", "lt_fall"}
    for r in free["methods"].values():
        assert r["hours"] == pytest.approx(0.35 / 60, abs=1e-3)
        assert r["detected"] + r["missed"] == r["falls"] == len(free["segments"][0]["falls_s"])
    assert (rep / "free_running.png").stat().st_size > 1000


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["detect", "{tmp}/missing.mcap"], "missing.mcap"),
        (["train", "--dataset", "{tmp}/nope", "--out", "{tmp}/m.safetensors"], "not found"),
        (["evaluate", "--dataset", "{tmp}", "--out", "{tmp}/r", "--splits", "0"], "--splits"),
    ],
)
def test_one_line_failures(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], argv: list[str], message: str
) -> None:
    assert run_cli([a.replace("{tmp}", str(tmp_path)) for a in argv]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert message in err


def test_bad_model_path_is_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    cfg = tmp_path / "c.toml"
    cfg.write_text(f'[inference.mlp]\nmodel_path = "{tmp_path}/none.safetensors"\n')
    seq = tmp_path / "x.bin"
    seq.write_bytes(b"\x00" * 10)
    assert run_cli(["detect", str(seq), "--config", str(cfg)]) == 2
    assert "none.safetensors not found" in capsys.readouterr().err


def test_default_config_loads_the_shipped_model() -> None:
    from emfall.pipeline import Pipeline

    pipe = Pipeline.from_config(EmfallConfig())
    assert pipe.fall is not None
    assert set(pipe.fall.models) == {"points", "track"}


def test_detect_times_a_3dpt_capture_with_the_configured_period(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A raw 3D People Tracking capture records no time (timeCpuCycles 0): ``detect`` must
    time it with the config's ``radar.frame_period_s``, not 55 ms, or a 100 ms fall is
    reported seconds too early."""
    from emfall.eval.realistic import RealisticCase, make_recording
    from emfall.io.ti import encode_frame

    rec = make_recording(RealisticCase("fall_fast", 2.0, 15.0, 0.1, "3dpt", "points", seed=5))
    capture = tmp_path / "capture.dat"
    capture.write_bytes(b"".join(encode_frame(f, demo="3dpt") for f in rec.frames))
    cfg = tmp_path / "my-radar.toml"
    cfg.write_text(
        "[radar]\nframe_period_s = 0.1\n"
        "[radar.mount]\nheight_m = 2.0\nelevation_tilt_deg = 15.0\nx_m = 0.0\ny_m = 0.0\n"
    )
    assert main(["detect", str(capture), "--config", str(cfg), "--json"]) == 0
    events = [json.loads(line) for line in capsys.readouterr().out.splitlines() if line]
    falls = [e for e in events if e["kind"] == "fall"]
    assert len(falls) == 1
    assert rec.t_impact_s - 0.5 <= falls[0]["t_confirmed_s"] <= rec.t_impact_s + 5.0
