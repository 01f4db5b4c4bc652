"""Simulate the seeded demo scene → Pipeline → decisions: the fall alerted exactly once."""

from __future__ import annotations

import itertools

import pytest

from emfall.config import load_config_dict
from emfall.eval.demo import build_demo_scene
from emfall.pipeline import Pipeline
from emfall.sim.scenes.scene import SceneSimulator
from emfall.types import Action


@pytest.mark.slow
def test_seeded_fall_is_alerted_once_then_escalated_once() -> None:
    cfg = load_config_dict({"inference": {"alarm": {"long_lie_s": 10.0}}})
    scene = build_demo_scene(cfg, seed=1, lie_s=14.0)
    pipe = Pipeline.from_config(cfg)
    decisions: list[Action] = []
    events = 0
    for sim_frame, odom, _pose in SceneSimulator(scene, seed=1).steps():
        res = pipe.step(sim_frame.frame, odom)
        events += len(res.events)
        decisions.extend(res.decisions)
    alerts = [a for a in decisions if a.kind == "alert"]
    escalations = [a for a in decisions if a.kind == "escalate"]
    assert len(alerts) == 1
    assert len(escalations) == 1
    assert events == 2
    assert alerts[0].alert_id != escalations[0].alert_id
    assert alerts[0].message.startswith("FALL ALERT")
    # the person walked before falling: follow decisions, at most one per follow_period_s
    follows = [a.timestamp_s for a in decisions if a.kind == "follow"]
    assert follows
    assert min(b - a for a, b in itertools.pairwise(follows)) >= 0.5 - 1e-9
