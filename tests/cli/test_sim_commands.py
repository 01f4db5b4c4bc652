"""``emfall simulate | dataset | sim calibrate | demo``: outputs and one-line failures."""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from emfall.cli import main
from emfall.io.ti import FrameStream
from emfall.sim.scenes.truth import FALL_PHASES

TRUTH_FOLLOWER = ["--follower", "truth"]


def run_cli(argv: list[str]) -> int:
    """``main`` with argparse's SystemExit turned into its exit code."""
    try:
        return main(argv)
    except SystemExit as exc:
        return int(exc.code or 0)


def _read_mcap(path: Path) -> dict[str, Any]:
    """Everything a plain mcap reader sees: schemas per topic, ROS 2 messages, JSON bodies."""
    out: dict[str, Any] = {"schemas": {}, "ros": {}, "json": {}}
    with path.open("rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        assert summary is not None
        for ch in summary.channels.values():
            schema = summary.schemas.get(ch.schema_id)
            out["schemas"][ch.topic] = (schema.name if schema else "", ch.message_encoding)
        f.seek(0)
        for _schema, channel, message in reader.iter_messages():
            if channel.message_encoding == "json":
                out["json"].setdefault(channel.topic, []).append(json.loads(message.data))
        f.seek(0)
        ros_topics = [t for t, (_, enc) in out["schemas"].items() if enc == "cdr"]
        for _schema, channel, _message, value in reader.iter_decoded_messages(topics=ros_topics):
            out["ros"].setdefault(channel.topic, []).append(value)
    return out


@pytest.fixture(scope="module")
def simulated(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path, int]:
    tmp = tmp_path_factory.mktemp("simulate")
    mcap, uart = tmp / "x.mcap", tmp / "x.bin"
    # These tests check the files, so the robot follows the ground truth: whether the
    # default track-following robot moves within a few seconds depends on when perception
    # confirms a human, which changed with each perception landing and broke these tests.
    argv = ["simulate", "--scenario", "S5", "--duration", "6", "--seed", "1", *TRUTH_FOLLOWER]
    code = run_cli([*argv, "--out", str(mcap), "--uart", str(uart)])
    assert code == 0
    return mcap, uart, int(6.0 / 0.055)


def test_simulate_writes_mcap_a_plain_reader_understands(
    simulated: tuple[Path, Path, int], read_with_rosbags: Any
) -> None:
    mcap, _, n_frames = simulated
    got = _read_mcap(mcap)
    schemas = got["schemas"]
    assert schemas["/radar/points"] == ("sensor_msgs/msg/PointCloud2", "cdr")
    assert schemas["/robot/odom"] == ("nav_msgs/msg/Odometry", "cdr")
    assert schemas["/truth/objects"] == ("emfall_msgs/msg/TruthObjects", "cdr")
    assert {enc for _, enc in schemas.values()} == {"cdr"}
    clouds = got["ros"]["/radar/points"]
    assert len(clouds) == n_frames
    assert [f.name for f in clouds[0].fields] == [
        "x",
        "y",
        "z",
        "intensity",
        "velocity",
        "track_id",
    ]
    assert all(c.header.frame_id == "radar" for c in clouds)
    assert all(len(c.data) == c.width * c.point_step for c in clouds)
    assert sum(c.width for c in clouds) > 0
    # a fixed, realistic start (2026-01-01 UTC), not 1970 (issue 7 item 14)
    assert clouds[0].header.stamp.sec == 1_767_225_600
    odom = got["ros"]["/robot/odom"]
    assert len(odom) == n_frames
    # The robot follows the person: its odometry moves.
    xy = np.array([[o.pose.pose.position.x, o.pose.pose.position.y] for o in odom])
    assert np.ptp(xy, axis=0).max() > 0.05
    truth = got["ros"]["/truth/objects"]
    assert len(truth) == n_frames
    kinds = {o.type for t in truth for o in t.objects}
    assert kinds == {"person", "pet"}  # S5 has a cat
    assert all(t.camera_visible is False for t in truth)  # S5 is dark
    assert [len(t.point_kinds) for t in truth] == [c.width for c in clouds]
    assert {o.fall_phase for t in truth for o in t.objects} <= set(FALL_PHASES)

    # rosbags (a ROS 2 bag reader, no emfall code) reads every topic (issue 7 item 13)
    bag = read_with_rosbags(mcap)
    assert set(bag) == set(schemas)
    assert {t: len(v) for t, v in bag.items()} == {t: len(got["ros"][t]) for t in schemas}
    assert bag["/truth/objects"][0].objects[0].type in ("person", "pet")


def test_simulate_uart_bytes_decode_frame_for_frame(simulated: tuple[Path, Path, int]) -> None:
    mcap, uart, n_frames = simulated
    stream = FrameStream()
    frames = stream.feed(uart.read_bytes()) + stream.flush()  # the last frame is held
    assert len(frames) == n_frames
    assert stream.frames_bad == 0
    assert stream.bytes_dropped == 0
    assert [f.frame_number for f in frames] == list(range(n_frames))
    clouds = _read_mcap(mcap)["ros"]["/radar/points"]
    assert [f.num_points for f in frames] == [c.width for c in clouds]
    assert 1020 in {t for f in frames for t in f.tlv_types}


def test_simulate_is_deterministic(simulated: tuple[Path, Path, int], tmp_path: Path) -> None:
    _, uart, _ = simulated
    again = tmp_path / "again.bin"
    argv = ["simulate", "--scenario", "S5", "--duration", "6", "--seed", "1", *TRUTH_FOLLOWER]
    argv.append("--uart")
    assert run_cli([*argv, str(again)]) == 0
    assert again.read_bytes() == uart.read_bytes()
    other = tmp_path / "other.bin"
    assert run_cli([*argv[:6], "2", *TRUTH_FOLLOWER, "--uart", str(other)]) == 0
    assert other.read_bytes() != uart.read_bytes()


def test_dataset_make_and_stats(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "d"
    assert (
        run_cli(["dataset", "make", "--out", str(out), "--per-class", "1", "--workers", "1"]) == 0
    )
    assert "wrote 6 sequences" in capsys.readouterr().out
    assert len(list((out / "sequences").glob("*.npz"))) == 6
    assert not (out / "mcap").exists()

    assert run_cli(["dataset", "stats", str(out)]) == 0
    text = capsys.readouterr().out
    assert "6 sequences" in text
    for scenario in ("normal", "low_visibility", "occlusion"):
        assert any(line.split() == [scenario, "1", "1"] for line in text.splitlines())

    assert run_cli(["dataset", "stats", str(out), "--json"]) == 0
    stats = json.loads(capsys.readouterr().out)
    assert stats["sequences"] == 6
    assert stats["by_scenario_and_class"]["occlusion"] == {"fall": 1, "non_fall": 1}

    # Issue 7 item 2: making into an existing dataset silently replaced it.
    before = sorted(p.name for p in (out / "sequences").iterdir())
    assert run_cli(["dataset", "make", "--out", str(out), "--per-class", "2"]) == 2
    err = capsys.readouterr().err
    assert "is not empty" in err
    assert "--force" in err
    assert err.count("\n") == 1
    assert sorted(p.name for p in (out / "sequences").iterdir()) == before


#: The calibration checks passing today (quick, seed 0); see the file's header.
CALIBRATION_PASSING = Path(__file__).with_name("calibration_passing.txt")


@pytest.mark.slow
def test_sim_drop_study_reports_the_falls_by_set_up(capsys: pytest.CaptureFixture[str]) -> None:
    assert run_cli(["sim", "drop-study", "--per-class", "1", "--setups", "fixed", "--rows"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["all"]["n"] == len([r for r in data["rows"] if r["drop_m"] is not None]) <= 3
    for row in data["rows"]:
        assert row["platform"] == "fixed"
        assert 1.2 <= row["height_m"] <= 2.2
        assert row["module"] in ("isk", "aop")


def test_sim_calibrate_quick_json_has_every_check(capsys: pytest.CaptureFixture[str]) -> None:
    # Structure, and no regression: every check of calibration_passing.txt still passes.
    code = run_cli(["sim", "calibrate", "--quick", "--json"])
    report = json.loads(capsys.readouterr().out)
    assert code == (0 if not report["failed"] else 1)
    checks = report["checks"]
    assert len(checks) >= 10
    for c in checks:
        assert {"section", "name", "measured", "tolerance", "target", "unit", "ok"} <= set(c)
        lo, hi = c["tolerance"]
        assert lo <= hi
        measured = c["measured"]
        if measured is None:  # nothing to measure (e.g. no frames of that kind)
            assert c["ok"] is False
        elif min(abs(measured - lo), abs(measured - hi)) > 1e-4:  # JSON rounds to 4 places
            assert c["ok"] is (lo <= measured <= hi)
    assert report["passed"] + len(report["failed"]) == len(checks)
    assert sorted(report["failed"]) == sorted(
        f"{c['section']}: {c['name']}" for c in checks if not c["ok"]
    )
    sections = {c["section"] for c in checks}
    assert {"A", "E"} <= sections  # points per frame by activity; fall descents

    lines = CALIBRATION_PASSING.read_text(encoding="utf-8").splitlines()
    must_pass = [ln for ln in lines if ln.strip() and not ln.startswith("#")]
    assert len(must_pass) >= 30
    by_name = {f"{c['section']}: {c['name']}": c for c in checks}
    unknown = [name for name in must_pass if name not in by_name]
    assert not unknown, f"checks listed in {CALIBRATION_PASSING.name} but not run: {unknown}"
    regressed = [
        f"{name} (measured {by_name[name]['measured']}, tolerance {by_name[name]['tolerance']})"
        for name in must_pass
        if not by_name[name]["ok"]
    ]
    assert not regressed, f"calibration checks that passed and now fail: {regressed}"


# ------------------------------------------------------------------ one-line failures


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (
            ["simulate", "--scenario", "S9", "--out", "{tmp}/x.mcap"],
            r"unknown scenario 'S9'; allowed: S1, S2, S3, S4, S5, S6, S7, S8",
        ),
        (
            ["simulate", "--duration", "-1", "--out", "{tmp}/x.mcap"],
            r"argument --duration must be a finite number > 0; got -1",
        ),
        (
            ["simulate", "--duration", "inf", "--out", "{tmp}/x.mcap"],
            r"argument --duration must be a finite number > 0; got inf",
        ),
        (
            ["simulate", "--duration", "1e9", "--out", "{tmp}/x.mcap"],
            r"--duration must be at most 3600 s .*; got 1e\+09",
        ),
        (
            ["simulate", "--duration", "abc", "--out", "{tmp}/x.mcap"],
            r"argument --duration: invalid float value: 'abc'",
        ),
        (
            ["simulate", "--fall-probability", "3", "--out", "{tmp}/x.mcap"],
            r"--fall-probability must be in \[0, 1\]; got 3",
        ),
        (["simulate", "--duration", "1"], r"simulate needs --out FILE.mcap and/or --uart FILE.bin"),
        (
            ["simulate", "--duration", "1", "--out", "{tmp}/no/x.mcap"],
            r"cannot create .*no/x.mcap: its folder .*no does not exist",
        ),
        (
            ["simulate", "--duration", "1", "--uart", "{tmp}/no/x.bin"],
            r"cannot create .*no/x.bin: its folder .*no does not exist",
        ),
        (
            ["simulate", "--config", "{tmp}/missing.toml", "--out", "{tmp}/x.mcap"],
            r"config file .*missing.toml not found",
        ),
        (["dataset", "make"], r"the following arguments are required: --out"),
        (
            ["dataset", "make", "--out", "{tmp}/d", "--format", "foo"],
            r"unknown format 'foo'; allowed: npz, mcap",
        ),
        (
            ["dataset", "make", "--out", "{tmp}/d", "--per-class", "0"],
            r"--per-class must be >= 1; got 0",
        ),
        (["dataset", "stats", "{tmp}/nowhere"], r"dataset directory .*nowhere not found"),
        (["dataset", "make", "--out", "{tmp}/file.txt"], r"--out folder: .*file.txt is a file"),
        (
            ["sim", "calibrate", "--quick", "--out", "{tmp}/file.txt/c.json"],
            r"cannot create .*c.json: its folder .*file.txt is a file",
        ),
        (["dataset", "make", "--out", "{tmp}/file.txt/d"], r"--out folder: .*file.txt is a file"),
        (
            ["dataset", "make", "--out", "{tmp}/d", "--modules", "ods"],
            r"set-up mix modules must be some of isk, aop; got ods",
        ),
        (["sim", "drop-study", "--per-class", "0"], r"--per-class must be >= 1; got 0"),
        (
            ["demo", "--out", "{tmp}/file.txt/demo", "--lie", "1"],
            r"cannot create output folder .*file.txt/demo",
        ),
        (["demo", "--lie", "0"], r"argument --lie must be a finite number > 0; got 0"),
    ],
)
def test_bad_arguments_give_one_line_and_exit_2(
    argv: list[str], message: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    (tmp_path / "file.txt").write_text("not a folder")
    code = run_cli([a.replace("{tmp}", str(tmp_path)) for a in argv])
    err = capsys.readouterr().err
    assert code == 2
    assert len(err.strip().splitlines()) == 1
    assert re.search(message, err), err
    assert not (tmp_path / "x.mcap").exists()  # nothing half-written


def test_unknown_config_key_names_the_key_and_the_allowed_ones(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    cfg = tmp_path / "bad.toml"
    cfg.write_text("[sim.radar]\nsnr_reference_dbx = 40.0\n")
    code = run_cli(
        ["simulate", "--config", str(cfg), "--duration", "1", "--out", str(tmp_path / "x.mcap")]
    )
    err = capsys.readouterr().err
    assert code == 2
    assert len(err.strip().splitlines()) == 1
    assert "unknown config key 'sim.radar.snr_reference_dbx'" in err
    assert "allowed:" in err
    assert "snr_reference_db," in err
    assert "detection_threshold_db" in err
    assert str(cfg) in err
    assert not (tmp_path / "x.mcap").exists()


def test_bad_config_value_names_the_key_and_range(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    cfg = tmp_path / "bad.toml"
    cfg.write_text("[radar]\nframe_period_s = -1\n")
    code = run_cli(["dataset", "make", "--out", str(tmp_path / "d"), "--config", str(cfg)])
    err = capsys.readouterr().err
    assert code == 2
    assert len(err.strip().splitlines()) == 1
    assert "'radar.frame_period_s' must be in [" in err
    assert "got -1" in err


@pytest.mark.parametrize(
    "argv",
    [
        [],
        ["demo"],
        ["simulate"],
        ["dataset"],
        ["dataset", "make"],
        ["dataset", "stats"],
        ["sim"],
        ["sim", "calibrate"],
    ],
)
def test_help_has_an_example(argv: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    assert run_cli([*argv, "--help"]) == 0
    assert "example" in capsys.readouterr().out.lower()
