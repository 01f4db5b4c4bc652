"""The continuity experiment: view model on hand cases, the apartment, a short day."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from emfall.cli import main
from emfall.config import EmfallConfig, MountConfig
from emfall.eval.continuity import in_view, run_continuity
from emfall.eval.continuity_home import DaySchedule, Segment, default_apartment, make_day

HOME = default_apartment()
WALLS = HOME.wall_map()
MOUNT = MountConfig(height_m=1.1, elevation_tilt_deg=0.0)  # 1.1 m, no tilt


def test_view_model_lying_person_needs_about_3_m_from_a_1_1_m_radar() -> None:
    s = np.array([1.0, 1.0])
    # A person lying (top of body 0.3 m) 2 m ahead: below the -20 deg edge; at 3.2 m: in view.
    assert not in_view(s, 0.0, MOUNT, np.array([3.0, 1.0]), 0.3, WALLS)
    assert in_view(s, 0.0, MOUNT, np.array([4.2, 1.0]), 0.3, WALLS)
    # Standing at 2 m: in view; behind the robot: not (azimuth).
    assert in_view(s, 0.0, MOUNT, np.array([3.0, 1.0]), 1.7, WALLS)
    assert not in_view(s, np.pi, MOUNT, np.array([3.0, 1.0]), 1.7, WALLS)


def test_view_model_walls_block_doorways_do_not() -> None:
    s = np.array([3.5, 1.0])
    assert not in_view(s, 0.0, MOUNT, np.array([7.0, 1.0]), 1.7, WALLS)  # kitchen, wall between
    assert in_view(s, 0.3, MOUNT, np.array([6.5, 2.6]), 1.7, WALLS)  # through the doorway


def test_apartment_paths_go_through_doors_and_the_day_has_the_falls() -> None:
    wp = HOME.path(np.array([3.5, 1.5]), np.array([6.3, 5.4]))  # living room -> bathroom
    np.testing.assert_allclose(wp[1], [5.05, 1.95])
    np.testing.assert_allclose(wp[2], [6.45, 4.05])
    day = make_day(HOME, 900.0, np.random.default_rng(0), n_falls=2)
    assert len(day.falls) == 2
    for t_f, p in day.falls:
        xy, _v, top, kind = day.state(t_f + 5.0)
        assert kind == "floor"
        assert top < 0.5
        np.testing.assert_allclose(xy, p)


def test_a_fall_two_metres_ahead_is_confirmed_only_thanks_to_active_verification() -> None:
    # The person walks away from the robot into the kitchen doorway area and falls there: the
    # follower stands about d = 2 m behind, where a 1.1 m radar does not see the floor.
    segs = (
        Segment(0.0, 3.0, "stand", np.array([[2.5, 1.5]])),
        Segment(3.0, 5.0, "walk", np.array([[2.5, 1.5], [4.3, 2.3]]), 0.985),
        Segment(5.0, 40.0, "floor", np.array([[4.3, 2.3]])),
    )
    day = DaySchedule(segs, ((5.0, np.array([4.3, 2.3])),))
    # A level 1.1 m radar (the default mount before issue 8; the 1.3 m / 10 deg default
    # sees the floor at 2 m, so it confirms this fall without the verification step).
    base = EmfallConfig()
    level = dataclasses.replace(base, radar=dataclasses.replace(base.radar, mount=MOUNT))
    res = run_continuity(duration_s=30.0, seed=1, day=day, config=level)
    a, b, c, c0 = res.settings
    assert "fixed radar, living room" in a.name
    assert "robot" in c.name
    assert np.mean(b.in_view) >= np.mean(a.in_view)
    assert (c.detected, c0.detected) == (1, 0)
    assert res.only_thanks_to_verification == 1
    assert c.latencies_s[0] < 15.0
    assert c.min_person_distance_m >= 1.5 - 0.3
    assert res.table_markdown().count("\n") == 2 + 4


def test_cli_writes_table_json_and_plot(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "cont"
    assert main(["continuity", "--duration", "20", "--falls", "0", "--out", str(out)]) == 0
    data = json.loads((out / "continuity.json").read_text())
    assert [s["setting"][:3] for s in data["settings"]] == ["(a)", "(b)", "(c)", "(c'"]
    assert (out / "coverage.png").stat().st_size > 1000
    assert "time tracked" in capsys.readouterr().out
    assert main(["continuity", "--duration", "-1", "--out", str(out)]) == 2


def test_evaluate_continuity_is_the_same_command(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "cont"
    argv = ["continuity", "--duration", "10", "--falls", "0", "--seed", "3", "--out"]
    assert main(["evaluate", *argv, str(out / "new")]) == 0
    assert main([*argv, str(out / "alias")]) == 0
    new = json.loads((out / "new" / "continuity.json").read_text())
    alias = json.loads((out / "alias" / "continuity.json").read_text())
    assert new == alias
    capsys.readouterr()
    with pytest.raises(SystemExit):
        main(["evaluate", "--help"])
    assert "continuity" in capsys.readouterr().out
    assert main(["evaluate", "continuity", "--duration", "0", "--out", str(out)]) == 2


def test_the_walking_person_steps_around_the_robot_or_waits() -> None:
    from emfall.control import OccupancyMap
    from emfall.eval.continuity_home import MAX_WAIT_S, PERSON_KEEP_M, YieldingWalker

    wp = np.array([[0.5, 2.0], [6.5, 2.0]])
    day = DaySchedule((Segment(0.0, 6.0, "walk", wp, 1.0), Segment(6.0, 60.0, "stand", wp[1:])), ())
    robot = np.array([3.5, 2.0])  # standing on the person's line
    open_room = OccupancyMap.from_boxes((0.0, 7.0, 0.0, 4.0))
    walker = YieldingWalker(day, open_room)
    path = np.array([walker.step(0.05, robot)[0] for _ in range(400)])
    dist = np.hypot(*(path - robot).T)
    assert dist.min() >= PERSON_KEEP_M - 0.06  # around it, not through it
    assert path[-1, 0] == pytest.approx(6.5, abs=0.05)  # and on to the goal
    assert walker.sidestepped_s > 0.0
    # A 1 m corridor (walls at y 1.5 and 2.5): no room to step aside, so the person waits,
    # for at most MAX_WAIT_S, then walks on.
    corridor = OccupancyMap.from_boxes((0.0, 7.0, 0.0, 4.0), [(0, 7, 0, 1.5), (0, 7, 2.5, 4)])
    walker = YieldingWalker(day, corridor)
    path = np.array([walker.step(0.05, robot)[0] for _ in range(200)])
    assert walker.waited_s == pytest.approx(200 * 0.05 - (3.5 - PERSON_KEEP_M - 0.5), abs=0.3)
    assert np.hypot(*(path - robot).T).min() >= PERSON_KEEP_M - 0.06
    path = np.array([walker.step(0.05, robot)[0] for _ in range(400)])
    assert walker.waited_s == pytest.approx(MAX_WAIT_S, abs=0.1)  # no deadlock: on it goes
    assert path[-1, 0] > robot[0]
    # Pushing past from a side-step that runs into a wall: back onto the line, not stuck.
    walker = YieldingWalker(day, corridor, offset=np.array([0.0, 0.4]), waiting_s=MAX_WAIT_S)
    walker.tau_s = 2.0
    xy, *_ = walker.step(0.05, robot)
    assert walker.tau_s > 2.0
    assert xy[1] == pytest.approx(2.0)
