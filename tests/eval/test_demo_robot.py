"""The demo on the robot: it follows the person, verifies the fall, keeps its distance;
``robot=False`` (``emfall demo --fixed``) parks it."""

from __future__ import annotations

import numpy as np

from emfall.config import load_config_dict
from emfall.eval.demo import run_demo


def test_robot_follows_verifies_the_fall_and_keeps_rho() -> None:
    cfg = load_config_dict({"inference": {"alarm": {"long_lie_s": 10.0}}})
    res = run_demo(cfg, None, seed=1, lie_s=14.0)
    assert res.robot
    falls = [e for e in res.events if e.kind == "fall"]
    assert len(falls) == 1, res.timeline
    assert res.robot_travelled_m > 1.0  # it moved with the person
    rho = cfg.control.capture_distance_m
    assert min(res.robot_person_m) >= rho - 0.3
    texts = [text for _t, text in res.timeline]
    assert any(t.startswith("robot follows track") for t in texts)
    t_verify = [t for t, text in res.timeline if text.startswith("robot verifies")]
    assert t_verify
    assert t_verify[0] >= res.t_impact_s
    # the robot is still watching the spot when the person has lain for the long-lie time
    k = int(np.searchsorted(res.t, falls[0].t_drop_s + 10.0))
    assert res.modes[k] == "verify"


def test_fixed_demo_parks_the_robot() -> None:
    cfg = load_config_dict({"inference": {"alarm": {"long_lie_s": 2.0}}})
    res = run_demo(cfg, None, seed=1, lie_s=4.0, robot=False)
    assert not res.robot
    assert res.robot_travelled_m == 0.0
    assert not res.robot_person_m
    assert [e.kind for e in res.events] == ["fall", "long_lie"]
    assert not any(text.startswith("robot") for _t, text in res.timeline)
