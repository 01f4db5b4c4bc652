"""Scripted event sequences: every fall kind and non-fall class, the scene families' traits."""

from __future__ import annotations

import copy

import numpy as np
import pytest
from numpy.typing import NDArray

from emfall.config import EmfallConfig
from emfall.errors import ConfigError
from emfall.sim.people.falls import FALL_KINDS
from emfall.sim.people.person import Person
from emfall.sim.people.subject import sample_subject
from emfall.sim.pets.pet import Pet
from emfall.sim.scenes.scenarios import SCENES
from emfall.sim.scenes.scene import Scene, SceneSimulator
from emfall.sim.scenes.sequences import (
    EVENT_WINDOW_S,
    NON_FALL_ACTIVITIES,
    POST_CONTEXT_S,
    SequenceSpec,
    build_sequence,
)

CFG = EmfallConfig()
SUBJECT = sample_subject(np.random.default_rng(0), "P01")

#: (label, activity, family): every fall kind and every non-fall class once, spread over
#: all eight families (the corridor S5 has no seat, so no fall from sitting there).
CASES: list[tuple[str, str, str]] = [
    ("fall", "forward", "S1"),
    ("fall", "backward", "S2"),
    ("fall", "sideways", "S3"),
    ("fall", "collapse", "S4"),
    ("fall", "from_sitting", "S7"),
    ("non_fall", "walk", "S6"),
    ("non_fall", "jump", "S7"),
    ("non_fall", "lie_bed", "S2"),
    ("non_fall", "lie_floor", "S1"),
    ("non_fall", "squat", "S5"),
    ("non_fall", "sit_chair", "S3"),
    ("non_fall", "sit_sofa_fast", "S4"),
    ("non_fall", "bend", "S8"),
    ("non_fall", "sit_sofa", "S1"),
    ("non_fall", "lie_sofa", "S3"),
]

#: The activity label the main subject shows inside the window of each non-fall class.
WINDOW_ACTIVITY = {
    "walk": "walk",
    "jump": "jump",
    "lie_bed": "lie_down",
    "lie_floor": "lie_down",
    "squat": "squat",
    "sit_chair": "sit_down",
    "sit_sofa_fast": "sit_down",
    "bend": "bend",
    "sit_sofa": "sit_down",
    "lie_sofa": "lie_down",
}


def _spec(
    label: str, activity: str, family: str, seed: int = 7, motion: str = "parked"
) -> SequenceSpec:
    return SequenceSpec(
        seq_id=f"{family}-{activity}",
        label=label,  # type: ignore[arg-type]
        activity=activity,
        scene=family,
        subject=SUBJECT,
        room_variant=1,
        robot_motion=motion,  # type: ignore[arg-type]
        seed=seed,
    )


def _frame_times(scene: Scene) -> NDArray[np.float64]:
    return np.arange(scene.num_frames) * scene.frame_period_s


def _phases_and_activities(scene: Scene) -> tuple[NDArray[np.str_], NDArray[np.str_]]:
    person = scene.actors[0]
    assert isinstance(person, Person)
    truths = person.truths(_frame_times(scene))
    return np.array([o.fall_phase for o in truths]), np.array([o.activity for o in truths])


def test_every_fall_kind_and_non_fall_class_is_covered() -> None:
    assert {a for lab, a, _ in CASES if lab == "fall"} == set(FALL_KINDS)
    assert {a for lab, a, _ in CASES if lab == "non_fall"} == set(NON_FALL_ACTIVITIES)


@pytest.mark.parametrize(("label", "activity", "family"), CASES)
def test_event_window_holds_the_event(label: str, activity: str, family: str) -> None:
    scene, meta = build_sequence(_spec(label, activity, family), CFG)
    t0, t1 = meta["event_window_s"]
    assert t1 - t0 == pytest.approx(EVENT_WINDOW_S, abs=1e-3)
    assert t0 > 0.0
    assert scene.duration_s - t1 >= POST_CONTEXT_S - 1e-3  # context after the window
    t = _frame_times(scene)
    phase, activities = _phases_and_activities(scene)
    in_window = (t >= t0) & (t <= t1)
    drop = phase == "drop"
    if label == "fall":
        assert drop.sum() >= 3
        assert np.all(in_window[drop])  # the whole drop lies inside the window
        assert f"fall_{activity}" in set(activities[in_window])
        fall = meta["fall"]
        assert fall["kind"] == activity
        assert t0 <= fall["t_drop_start_s"] < fall["t_impact_s"] <= t1
        # Phases come in time order.
        first = {
            p: t[phase == p].min() for p in ("pre_fall", "drop", "impact") if (phase == p).any()
        }
        assert list(first) == sorted(first, key=first.__getitem__)
    else:
        assert not drop.any()
        assert "fall" not in meta
        assert WINDOW_ACTIVITY[activity] in set(activities[in_window])


@pytest.mark.parametrize("family", sorted(SCENES))
def test_family_traits_occluder_pet_and_light(family: str) -> None:
    fam = SCENES[family]
    label, activity = ("fall", "forward") if family in ("S1", "S4", "S7") else ("non_fall", "squat")
    scene, meta = build_sequence(_spec(label, activity, family), CFG)

    occluders = [b for b in scene.room.furniture if b.name.startswith("occluder_")]
    if fam.occluder is None:
        assert occluders == []
        assert meta["occluder"] is None
    else:
        assert [b.kind for b in occluders] == [fam.occluder]
        assert meta["occluder"] == fam.occluder
        # It stands across the line of sight from the radar to the event spot.
        radar_xy = np.array(meta["radar_xy_yaw"][:2])
        event_xy = np.array(meta["event_xy"])
        line = radar_xy + np.linspace(0.0, 1.0, 200)[:, None] * (event_xy - radar_xy)
        assert occluders[0].contains_xy(line).any()

    pets = [a for a in scene.actors if isinstance(a, Pet)]
    if fam.pet is None:
        assert pets == []
        assert meta["pet"] is None
    else:
        assert len(pets) == 1
        assert pets[0].species == fam.pet
        assert meta["pet"] == fam.pet

    assert scene.camera_visible is (not fam.dark)
    assert (fam.scenario_type == "low_visibility") is fam.dark


def test_parked_radar_faces_the_event_and_approach_walks_toward_it() -> None:
    parked, meta = build_sequence(_spec("fall", "forward", "S1", motion="parked"), CFG)
    assert parked.platform.mode == "fixed"
    x, y, yaw = meta["radar_xy_yaw"]
    ex, ey = meta["event_xy"]
    assert np.arctan2(ey - y, ex - x) == pytest.approx(yaw, abs=1e-3)
    assert 1.8 - 1e-3 <= meta["range_to_event_m"] <= 4.0 + 1e-3

    approach, meta = build_sequence(_spec("fall", "forward", "S1", motion="approach"), CFG)
    assert approach.platform.mode == "path"
    platform = copy.deepcopy(approach.platform)  # moving it on must not change the scene
    event = np.array(meta["event_xy"])
    start = np.hypot(*(platform.T_WR()[:2, 3] - event))
    platform.advance_to(approach.duration_s)
    end = np.hypot(*(platform.T_WR()[:2, 3] - event))
    assert end < start
    assert end == pytest.approx(meta["range_to_event_m"], abs=0.05)


def test_same_spec_builds_the_same_sequence() -> None:
    a_scene, a = build_sequence(_spec("fall", "collapse", "S5", seed=3), CFG)
    b_scene, b = build_sequence(_spec("fall", "collapse", "S5", seed=3), CFG)
    assert a == b
    assert a_scene.duration_s == b_scene.duration_s
    _, c = build_sequence(_spec("fall", "collapse", "S5", seed=4), CFG)
    assert c != a


@pytest.mark.parametrize(
    ("label", "activity", "family"),
    [("fall", "sideways", "S3"), ("non_fall", "sit_sofa_fast", "S4")],
)
def test_simulated_sequence_carries_the_scripted_truth(
    label: str, activity: str, family: str
) -> None:
    scene, _ = build_sequence(_spec(label, activity, family, motion="approach"), CFG)
    run = SceneSimulator(scene, seed=5).run()
    assert len(run.frames) == scene.num_frames
    phase, _ = _phases_and_activities(scene)
    sim_phase = np.array([f.truth.objects[0].fall_phase for f in run.frames])
    assert np.array_equal(sim_phase, phase)
    kinds = {o.kind for f in run.frames for o in f.truth.objects}
    assert kinds == ({"person", "pet"} if SCENES[family].pet else {"person"})
    assert all(f.truth.camera_visible is scene.camera_visible for f in run.frames)
    # The robot walks during the sequence: its truth twist is non-zero for a while.
    assert max(f.truth.robot.vx for f in run.frames) > 0.2
    assert sum(f.frame.num_points for f in run.frames) > 0


def test_bad_specs_are_rejected() -> None:
    with pytest.raises(ValueError, match=r"fall activity must be one of .*got 'walk'"):
        build_sequence(_spec("fall", "walk", "S1"), CFG)
    with pytest.raises(ValueError, match=r"unknown non-fall activity 'dance'"):
        build_sequence(_spec("non_fall", "dance", "S1"), CFG)
    with pytest.raises(ConfigError, match=r"unknown scenario 'S9'; allowed: S1, S2, .*S8"):
        build_sequence(_spec("fall", "forward", "S9"), CFG)


@pytest.mark.parametrize(
    ("activity", "family", "low_m", "high_m"),
    [("lie_sofa", "S3", 0.4, 0.75), ("sit_sofa", "S1", 0.5, 0.85)],
)
def test_sofa_activities_end_on_the_sofa(
    activity: str, family: str, low_m: float, high_m: float
) -> None:
    scene, meta = build_sequence(_spec("non_fall", activity, family), CFG)
    assert "substituted" not in meta
    person = scene.actors[0]
    assert isinstance(person, Person)
    end = person.truths(_frame_times(scene)[-1:])[0]
    assert low_m <= end.centre[2] <= high_m  # on the seat, not on the floor
