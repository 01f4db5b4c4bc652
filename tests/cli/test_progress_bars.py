"""Long commands show a progress bar on a terminal (stderr) and stay quiet otherwise
(ARCHITECTURE.md: "long work shows a progress bar ... quiet when not on a terminal")."""

from __future__ import annotations

import argparse
import io
import sys
from collections.abc import Callable
from typing import Any

import pytest

from emfall.cli import _common


class FakeTerminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def _use(helper: str, terminal: bool, monkeypatch: pytest.MonkeyPatch) -> str:
    err: io.StringIO = FakeTerminal() if terminal else io.StringIO()
    monkeypatch.setattr(sys, "stderr", err)
    if helper == "progress":
        assert list(_common.progress(range(5), total=5, label="frames")) == list(range(5))
    elif helper == "steps":
        with _common.steps("calibration scenes", 3) as step:
            for name in ("walking", "sitting", "falls", "one more than announced"):
                step(name)
    else:
        with _common.counted("robot settings", 400) as advance:
            advance(200)
            advance(200)
    return err.getvalue()


@pytest.mark.parametrize("helper", ["progress", "steps", "counted"])
def test_bars_are_quiet_off_a_terminal(helper: str, monkeypatch: pytest.MonkeyPatch) -> None:
    assert _use(helper, False, monkeypatch) == ""


@pytest.mark.parametrize("helper", ["progress", "steps", "counted"])
def test_bars_draw_on_a_terminal_stderr(
    helper: str, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    drawn = _use(helper, True, monkeypatch)
    assert "━" in drawn  # a bar, not only a spinner
    assert capsys.readouterr().out == ""  # never on stdout, where results go


def test_sim_calibrate_and_mount_study_report_their_steps(monkeypatch: pytest.MonkeyPatch) -> None:
    from emfall.cli import sim

    seen: dict[str, Callable[[str], None]] = {}

    class Stop(Exception):
        pass

    def fake(*_args: Any, log: Callable[[str], None] | None = None, **_kw: Any) -> None:
        assert log is not None
        seen["log"] = log
        log("walking")
        raise Stop

    monkeypatch.setattr("emfall.sim.calibration.calibrate.run_calibration", fake)
    monkeypatch.setattr("emfall.sim.calibration.mount_study.mount_study", fake)
    args = argparse.Namespace(config=None, out=None, plot=None, seed=0, quick=True, json=False)
    with pytest.raises(Stop):
        sim.run_calibrate(args)
    args = argparse.Namespace(config=None, out=None, plot=None, seed=0, people=1)
    with pytest.raises(Stop):
        sim.run_mount_study(args)
    assert "log" in seen


def test_sim_drop_study_counts_its_falls(monkeypatch: pytest.MonkeyPatch) -> None:
    from emfall.cli import sim

    calls: list[int] = []

    def fake(*_args: Any, progress: Callable[[int], None] | None = None, **_kw: Any) -> list[Any]:
        assert progress is not None
        progress(1)
        calls.append(1)
        return []

    monkeypatch.setattr("emfall.sim.calibration.dataset_drop.dataset_drop_study", fake)
    monkeypatch.setattr(sys, "stderr", FakeTerminal())
    args = argparse.Namespace(config=None, seed=7, per_class=1, setups="fixed", rows=False)
    assert sim.run_drop_study(args) == 0
    assert calls == [1]
    assert "falls" in sys.stderr.getvalue()
