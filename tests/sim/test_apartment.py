"""The radar simulator's four-room apartment: interior walls occlude the radar, doors do not."""

from __future__ import annotations

import dataclasses

import numpy as np

from emfall.closed_loop import room_occupancy, room_sight, room_walls
from emfall.config import EmfallConfig
from emfall.eval.apartment_scene import apartment_scene, room_radar_poses, script_from_day
from emfall.eval.continuity_home import DaySchedule, Segment, default_apartment
from emfall.sim.home.apartment import APARTMENT_PLAN, apartment_room, door_route
from emfall.sim.scenes.scene import SceneSimulator


def _person_points_per_frame(xy: tuple[float, float], *, walls: bool) -> float:
    cfg = EmfallConfig()
    day = DaySchedule((Segment(0.0, 4.0, "stand", np.array([xy])),), ())
    script, subject = script_from_day(day, seed=2)
    pose = room_radar_poses()["living_room"]
    scene = apartment_scene(cfg, script, subject, seed=2, radar=pose, pet=False)
    if not walls:
        room = scene.room
        kept = tuple(b for b in room.furniture if b.kind != "wall")
        scene = dataclasses.replace(scene, room=dataclasses.replace(room, furniture=kept))
    counts = [int(np.sum(f.labels["object_id"] == 0)) for f in SceneSimulator(scene, seed=2)]
    return float(np.mean(counts))


def test_a_wall_hides_the_person_from_the_living_room_radar() -> None:
    # (4.3, 5.5) is in the bedroom; the line from the living-room radar's corner crosses the
    # wall at x = 3.1 m (the doorway is at x 1.95-2.95).
    assert _person_points_per_frame((3.5, 2.5), walls=True) > 0.5  # same room: seen
    assert _person_points_per_frame((4.3, 5.5), walls=True) == 0.0  # behind the wall
    assert _person_points_per_frame((4.3, 5.5), walls=False) > 0.2  # the wall did it


def test_plan_room_maps_and_routes() -> None:
    room = apartment_room()
    assert room.size_m == (8.6, 7.6, 2.6)
    walls = [b for b in room.furniture if b.kind == "wall"]
    assert len(walls) == len(APARTMENT_PLAN.walls)
    assert all(b.max_m[2] == room.size_m[2] for b in walls)  # floor to ceiling
    occ = room_occupancy(room)
    living, bedroom = np.array([2.45, 3.0]), np.array([2.45, 5.0])
    assert not occ.line_of_sight(np.array([1.0, 3.0]), np.array([1.0, 5.0]))  # a wall
    assert occ.line_of_sight(living, bedroom)  # through the doorway
    route = occ.route(np.array([1.0, 1.0]), np.array([6.3, 5.4]), clearance_m=0.25)
    assert route is not None  # living room -> kitchen -> bathroom
    assert float(np.min(occ.clearance(route[1:-1]))) >= 0.25 - 0.05
    sight = room_sight(room)
    assert not sight.line_of_sight(np.array([1.0, 3.0]), np.array([1.0, 5.0]))
    assert sight.line_of_sight(np.array([1.0, 1.0]), np.array([1.0, 3.5]))  # over the sofa
    assert room_walls(room).shape == (4 + 2 * len(walls), 4)
    wp = door_route(APARTMENT_PLAN, (1.0, 1.0), (6.3, 5.4))
    np.testing.assert_allclose(wp[1:-1], [(5.05, 1.95), (6.45, 4.05)])
    # the continuity experiment's floor plan is the same apartment
    home = default_apartment()
    assert home.walls == APARTMENT_PLAN.walls
    np.testing.assert_allclose(home.path(np.array([1.0, 1.0]), np.array([6.3, 5.4])), wp)
