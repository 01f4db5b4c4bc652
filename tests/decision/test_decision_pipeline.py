"""The decision wiring inside Pipeline.step: one alert per FallEvent, stable ids, second path."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pytest
from decision_fixtures import event, track

from emfall.config import EmfallConfig, load_config_dict
from emfall.decision import DecisionStage, PlanState
from emfall.pipeline import Pipeline
from emfall.types import FallEvent, RadarFrame, Track


class ScriptedDetector:
    """A fake fall stage: returns the given events at the given frame numbers."""

    def __init__(self, script: dict[int, tuple[FallEvent, ...]]) -> None:
        self.script = script
        self.k = 0

    def update(self, tracks: Sequence[Track], t_s: float) -> tuple[FallEvent, ...]:
        out = self.script.get(self.k, ())
        self.k += 1
        return out

    def reset(self) -> None:
        self.k = 0


def _run(pipe: Pipeline, n: int) -> list[tuple[int, object]]:
    out = []
    for k in range(n):
        res = pipe.step(RadarFrame(frame_number=k, timestamp_s=k * 0.055))
        out.extend((k, a) for a in res.decisions)
    return out


def _pipeline(
    script: dict[int, tuple[FallEvent, ...]], cfg: EmfallConfig | None = None
) -> Pipeline:
    pipe = Pipeline.from_config(cfg or EmfallConfig())
    pipe.fall = ScriptedDetector(script)  # type: ignore[assignment]
    return pipe


SCRIPT = {
    5: (event(3, 1.0),),
    9: (event(3, 1.0, "long_lie"), event(4, 2.0)),  # two events in one frame
    12: (event(7, 3.5),),
}


def test_every_fall_event_yields_exactly_one_alert_with_a_stable_id() -> None:
    got = _run(_pipeline(SCRIPT), 20)
    kinds = [(k, a.kind, a.alert_id) for k, a in got]  # type: ignore[attr-defined]
    assert kinds == [
        (5, "alert", "fall-3-1000"),
        (9, "escalate", "long_lie-3-1000"),
        (9, "alert", "fall-4-2000"),
        (12, "alert", "fall-7-3500"),
    ]
    again = _run(_pipeline(SCRIPT), 20)
    assert [a.alert_id for _, a in again] == [a for _, _, a in kinds]  # type: ignore[attr-defined]


def test_alert_ids_are_unique_per_event_and_prefixed() -> None:
    cfg = load_config_dict({"decision": {"alert_id_prefix": "robot7/"}})
    ids = [a.alert_id for _, a in _run(_pipeline(SCRIPT, cfg), 20)]  # type: ignore[attr-defined]
    assert len(set(ids)) == len(ids) == 4
    assert all(i.startswith("robot7/") for i in ids)


def test_timing_has_a_decision_entry() -> None:
    res = _pipeline({0: (event(),)}).step(RadarFrame(frame_number=0, timestamp_s=0.0))
    assert {"perception", "inference", "decision", "total"} <= set(res.timing_s)
    assert res.decisions[0].kind == "alert"
    assert res.decisions[0].timestamp_s == 0.0


def test_a_failing_decision_stage_still_alerts(caplog: pytest.LogCaptureFixture) -> None:
    pipe = _pipeline({2: (event(5, 4.0),)})

    def broken(*args: object, **kwargs: object) -> tuple[()]:
        raise RuntimeError("a bug")

    assert pipe.decision is not None
    pipe.decision.step = broken  # type: ignore[method-assign]
    got = _run(pipe, 4)
    assert [(k, a.kind, a.alert_id) for k, a in got] == [(2, "alert", "fall-5-4000")]  # type: ignore[attr-defined]
    assert pipe.health["errors"] >= 1
    assert "decision failed" in caplog.text


def test_decision_off_gives_no_decisions_but_keeps_events() -> None:
    cfg = load_config_dict({"decision": {"enabled": False}})
    pipe = _pipeline({1: (event(),)}, cfg)
    assert pipe.decision is None
    res = [pipe.step(RadarFrame(frame_number=k, timestamp_s=k * 0.1)) for k in range(3)]
    assert len(res[1].events) == 1
    assert all(r.decisions == () for r in res)


def test_follow_is_rate_limited_and_uses_the_plan() -> None:
    stage = DecisionStage(EmfallConfig().decision)
    stage.set_plan(PlanState(cmd_vel=(0.4, 0.0, 0.1), subgoal_xy=(1.0, 0.0), leader_id=3))
    moving = (track(3, vx=0.8), track(9, vx=1.2, human=False))
    out = [stage.step(t, moving, ()) for t in np.arange(0.0, 2.0, 0.1)]
    follows = [a for acts in out for a in acts]
    assert [round(a.timestamp_s, 1) for a in follows] == [0.0, 0.5, 1.0, 1.5]
    assert all(a.track_id == 3 and a.cmd_vel == (0.4, 0.0, 0.1) for a in follows)
    # the clock going back restarts the limit instead of silencing follow for good
    assert len(stage.step(0.05, moving, ())) == 1


def test_nobody_or_a_still_person_gives_no_decision() -> None:
    stage = DecisionStage(EmfallConfig().decision)
    assert stage.step(0.0, (), ()) == ()
    assert stage.step(1.0, (track(3, vx=0.05),), ()) == ()
    assert stage.step(2.0, (track(9, vx=1.0, human=False),), ()) == ()


def test_event_of_a_lost_track_still_alerts() -> None:
    stage = DecisionStage(EmfallConfig().decision)
    acts = stage.step(5.0, (track(1, vx=1.0),), (event(42, 3.0),))
    assert [(a.kind, a.track_id) for a in acts] == [("alert", 42)]
    assert "(2.00, 0.50) m" in acts[0].message


def test_relative_state_uses_the_robot_pose() -> None:
    from emfall.decision import build_inputs
    from emfall.geometry import se2_transform
    from emfall.types import RobotState

    robot = RobotState(0.0, se2_transform(1.0, 0.5, np.pi / 2), vx=0.5)
    (x,) = build_inputs(0.0, (track(3, x=4.0, y=4.5, vx=0.0),), (), EmfallConfig().decision, robot)
    assert x.distance_m == pytest.approx(5.0)
    # robot heading +y at 0.5 m/s: relative velocity (0, -0.5), closing at 0.5 * 4/5
    assert x.relative_velocity_mps == pytest.approx((0.0, -0.5), abs=1e-9)
    assert x.closing_speed_mps == pytest.approx(0.4)
