"""Batched pose evaluation (``prefetch``) is a speed-up only: the same numbers come out."""

from __future__ import annotations

import numpy as np
import pytest

from emfall.config import EmfallConfig
from emfall.sim.home.standard_rooms import make_room
from emfall.sim.people.person import Person
from emfall.sim.people.script import Script
from emfall.sim.people.subject import Subject
from emfall.sim.pets.pet import Pet
from emfall.sim.pets.scripts import wandering_pet
from emfall.sim.robot.platform import Platform
from emfall.sim.scenes import scene as scene_module
from emfall.sim.scenes.scene import Scene, SceneSimulator

CFG = EmfallConfig()
SUBJECT = Subject("t01")


def _scene() -> Scene:
    """A person who walks and falls, a cat and a walking robot in the kitchen (2.5 s)."""
    room = make_room("kitchen", np.random.default_rng(4))
    script = (
        Script((3.2, 1.2), np.pi, subject=SUBJECT, seed=2)
        .walk_to((2.0, 0.8))
        .fall("forward")
        .lie(1.0, still=False)
    )
    cat = wandering_pet(1, "cat", room, 2.5, np.random.default_rng(5))
    robot = Platform.on_path(
        CFG.radar.mount, [[0.3, 1.8], [1.5, 1.8]], 0.4, rng=np.random.default_rng(6)
    )
    return Scene(
        "prefetch",
        room,
        (Person(0, SUBJECT, script), cat),
        robot,
        2.5,
        radar=CFG.sim.radar,
    )


def test_prefetched_pairs_equal_the_pairs_evaluated_one_by_one() -> None:
    script = (
        Script((3.0, 1.0), np.pi, subject=SUBJECT, seed=3)
        .walk_to((1.0, 1.0))
        .sit_down((1.0, 1.5), 0.45, 0.0)
    )
    times = np.array([k * 0.055 for k in range(60)])
    one = Person(0, SUBJECT, script)
    many = Person(0, SUBJECT, script)
    many.prefetch(times)
    assert set(many._poses._ahead) == {float(t) for t in times}
    for t in times:
        q1, j1 = one._poses.pair(float(t))
        q2, j2 = many._poses.pair(float(t))
        assert np.array_equal(q1, q2)
        assert np.array_equal(j1, j2)


def test_scene_frames_are_the_same_with_and_without_prefetch(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    fast = SceneSimulator(_scene(), seed=11).run()
    monkeypatch.setattr(scene_module, "PREFETCH_FRAMES", 10)  # batches end mid-scene
    batched = SceneSimulator(_scene(), seed=11).run()
    monkeypatch.delattr(Person, "prefetch")
    monkeypatch.delattr(Pet, "prefetch")
    slow = SceneSimulator(_scene(), seed=11).run()
    assert sum(f.frame.num_points for f in slow.frames) > 0
    for a, b, c in zip(fast.frames, batched.frames, slow.frames, strict=True):
        assert a.frame.points.tobytes() == b.frame.points.tobytes() == c.frame.points.tobytes()
        assert np.array_equal(a.labels, c.labels)
        assert a.truth.objects[0].centre.tobytes() == c.truth.objects[0].centre.tobytes()
