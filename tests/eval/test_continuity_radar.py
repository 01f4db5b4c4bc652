"""Scoring of the radar-simulator continuity run on hand-made events (the run itself is a
minutes-long experiment: ``emfall evaluate continuity --model radar``)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from emfall.cli import main
from emfall.eval.continuity_radar import _merged, _Run, _score
from emfall.sim.people.clips import FallTimes
from emfall.types import FallEvent

DT = 0.1


def _event(t_drop: float, xy: tuple[float, float], t_conf: float | None = None) -> FallEvent:
    return FallEvent(
        track_id=1,
        t_drop_s=t_drop,
        t_confirmed_s=t_drop + 2.0 if t_conf is None else t_conf,
        position=np.array([xy[0], xy[1], 0.2]),
        score=0.9,
        evidence={},
    )


def _fall(t_impact: float) -> FallTimes:
    return FallTimes("forward", t_impact - 1.2, t_impact - 0.8, t_impact, t_impact + 1.0, 3.0)


def test_a_fall_counts_when_its_drop_is_raised_near_it_once() -> None:
    n = 600
    points = np.zeros(n, dtype=np.int64)
    points[90:130] = 5  # the first fall is in view, the second is not
    run = _Run(
        tracked=np.arange(n) < 300,
        points=points,
        events=[
            _event(9.5, (2.0, 2.0)),  # the first fall's drop, near where the body rests
            _event(30.0, (5.0, 5.0)),  # nobody fell there: a false alarm
            _event(9.6, (2.1, 2.0)),  # a second event for the first fall: not a second hit
        ],
        robot_xy=np.zeros((n, 2)),
        person_xy=np.tile([1.0, 0.0], (n, 1)),
    )
    falls = [(_fall(10.0), np.array([2.0, 2.2])), (_fall(40.0), np.array([6.0, 1.0]))]
    res = _score("x", run, falls, DT, 1.5)
    assert (res.falls, res.detected) == (2, 1)
    assert res.latencies_s == [pytest.approx(1.5)]  # 11.5 s confirmation - 10 s impact
    assert res.missed_out_of_view == 1  # the second fall, no points around it
    assert res.false_alarms == 2.0
    assert np.mean(res.in_view) == pytest.approx(0.5)
    assert res.min_person_distance_m == pytest.approx(1.0)
    assert res.inside_rho_share == pytest.approx(1.0)  # 1.0 m < 1.5 - 0.3


def test_the_same_fall_from_two_radars_is_one_event() -> None:
    evs = [_event(10.0, (2.0, 2.0)), _event(11.0, (2.5, 2.0)), _event(10.5, (6.0, 2.0))]
    assert [e.position[0] for e in _merged(evs)] == [2.0, 6.0]


def test_cli_rejects_an_unknown_model(tmp_path: Path) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["evaluate", "continuity", "--model", "cad", "--out", str(tmp_path)])
    assert exc.value.code == 2
