"""A four-room apartment for the radar simulator: interior walls that occlude the radar,
doorways, furniture and a bathroom (issue 12 §3).

The simulator's ``Room`` is one box ``[0, Lx] x [0, Ly] x [0, H]`` whose furniture boxes
attenuate every ray that crosses them (``Room.attenuation_db``: direct returns, multipath
ghosts and static clutter alike). An apartment is that box around the whole flat with its
interior walls as floor-to-ceiling boxes of ``painted_wall`` (one-way loss 15–25 dB, so a
return through a wall loses 30–50 dB: a person behind one gives no points at the usual
ranges) and door gaps 1 m wide. The wall faces reflect like walls (multipath), and an
occupancy map built from the footprints (``emfall.sim.robot.sim_robot.room_footprints``)
has the walls as obstacles, so a planner routes through the doors.

The plan (8.6 m x 7.6 m, walls 0.1 m): living room (SW, 5.0 x 4.0 m), kitchen (SE), bedroom
(NW), bathroom (NE) and a closet block beside it; doorways living–kitchen, living–bedroom and
kitchen–bathroom. ``APARTMENT_PLAN`` holds it as plain numbers; the continuity experiment's
floor-plan model (``emfall.eval.continuity_home``) reads the same plan.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from emfall.sim.home.materials import MATERIALS
from emfall.sim.home.room import Room
from emfall.sim.home.room_parts import Box

__all__ = ["APARTMENT_PLAN", "ApartmentPlan", "FurnitureSpec", "apartment_room", "door_route"]

F64 = NDArray[np.float64]
Rect = tuple[float, float, float, float]


@dataclass(frozen=True, slots=True)
class FurnitureSpec:
    """One piece of furniture on the plan: footprint, height, kind, material."""

    name: str
    kind: str
    footprint: Rect  # (xmin, xmax, ymin, ymax) m
    height_m: float
    material: str
    surface_z_m: float | None = None


@dataclass(frozen=True, slots=True)
class ApartmentPlan:
    """A flat: outer bounds, interior wall footprints (door gaps between them), furniture,
    rooms, doors (room, room, door centre) and places to go (x, y, activity) per room."""

    bounds: Rect
    height_m: float
    walls: tuple[Rect, ...]
    furniture: tuple[FurnitureSpec, ...]
    rooms: dict[str, Rect]
    doors: tuple[tuple[str, str, tuple[float, float]], ...]
    places: dict[str, tuple[tuple[float, float, str], ...]]

    def room_of(self, xy: ArrayLike) -> str:
        """The room containing ``xy`` ``(2,)`` (the nearest room for a point in a doorway)."""
        p = np.asarray(xy, dtype=np.float64)
        best, best_d = "", np.inf
        for name, (x0, x1, y0, y1) in self.rooms.items():
            dx = max(x0 - p[0], 0.0, p[0] - x1)
            dy = max(y0 - p[1], 0.0, p[1] - y1)
            d = float(np.hypot(dx, dy))
            if d < best_d:
                best, best_d = name, d
        return best


APARTMENT_PLAN = ApartmentPlan(
    bounds=(0.0, 8.6, 0.0, 7.6),
    height_m=2.6,
    walls=(
        (5.0, 5.1, 0.0, 1.45),
        (5.0, 5.1, 2.45, 4.1),
        (5.0, 5.1, 4.1, 7.6),  # bedroom | bathroom: no door
        (0.0, 1.95, 4.0, 4.1),
        (2.95, 5.95, 4.0, 4.1),
        (6.95, 8.6, 4.0, 4.1),
        (7.6, 8.6, 4.1, 7.6),  # closet block beside the bathroom
    ),
    furniture=(
        FurnitureSpec("sofa", "sofa", (0.2, 1.9, 3.1, 3.9), 0.85, "upholstery", 0.42),
        FurnitureSpec("coffee_table", "table", (0.6, 1.6, 1.9, 2.4), 0.45, "wood"),
        FurnitureSpec("tv_cabinet", "cabinet", (3.9, 4.9, 0.1, 0.5), 0.5, "wood"),
        FurnitureSpec("kitchen_table", "table", (6.3, 7.5, 1.5, 2.3), 0.75, "wood"),
        FurnitureSpec("counter", "counter", (5.2, 8.5, 0.1, 0.7), 0.9, "wood"),
        FurnitureSpec("bed", "bed", (0.3, 2.3, 5.6, 7.4), 0.55, "mattress", 0.52),
        FurnitureSpec("wardrobe", "wardrobe", (3.6, 4.9, 7.0, 7.5), 2.0, "wood"),
        FurnitureSpec("bathtub", "bathtub", (5.2, 7.4, 6.8, 7.5), 0.55, "ceramic"),
    ),
    rooms={
        "living_room": (0.0, 5.0, 0.0, 4.0),
        "kitchen": (5.1, 8.6, 0.0, 4.0),
        "bedroom": (0.0, 5.0, 4.1, 7.6),
        "bathroom": (5.1, 7.6, 4.1, 7.6),
    },
    doors=(
        ("living_room", "kitchen", (5.05, 1.95)),
        ("living_room", "bedroom", (2.45, 4.05)),
        ("kitchen", "bathroom", (6.45, 4.05)),
    ),
    places={
        "living_room": ((1.1, 2.8, "sit"), (3.5, 1.5, "stand"), (4.2, 3.0, "stand")),
        "kitchen": ((6.9, 1.1, "stand"), (6.9, 2.7, "sit"), (8.0, 3.2, "stand")),
        "bedroom": ((1.3, 5.9, "bed"), (3.8, 6.3, "stand"), (3.0, 5.0, "stand")),
        "bathroom": ((6.3, 5.4, "stand"), (5.8, 6.2, "sit")),
    },
)


def apartment_room(plan: ApartmentPlan = APARTMENT_PLAN, *, name: str = "apartment") -> Room:
    """The plan as a simulator ``Room`` (module docstring): interior walls as ``painted_wall``
    boxes from floor to ceiling, furniture as boxes of their materials.

    The radar pose it suggests is the living room's corner looking into it.
    """
    x0, x1, y0, y1 = plan.bounds
    H = plan.height_m
    wall = MATERIALS["painted_wall"]
    boxes = [
        Box(f"wall_{k}", "wall", (wx0, wy0, 0.0), (wx1, wy1, H), wall)
        for k, (wx0, wx1, wy0, wy1) in enumerate(plan.walls)
    ]
    for f in plan.furniture:
        fx0, fx1, fy0, fy1 = f.footprint
        boxes.append(
            Box(
                f.name,
                f.kind,
                (fx0, fy0, 0.0),
                (fx1, fy1, f.height_m),
                MATERIALS[f.material],
                surface_z_m=f.surface_z_m,
            )
        )
    lx0, lx1, ly0, ly1 = plan.rooms["living_room"]
    corner = (lx0 + 0.15, ly0 + 0.15)
    yaw = float(np.arctan2(ly1 - ly0, lx1 - lx0))
    return Room(
        name=name,
        size_m=(x1 - x0, y1 - y0, H),
        walls={s: wall for s in ("x0", "x1", "y0", "y1")},
        floor=MATERIALS["wood_floor"],
        furniture=tuple(boxes),
        radar_pose_xy_yaw=(corner[0], corner[1], yaw),
    )


def door_route(plan: ApartmentPlan, a_xy: ArrayLike, b_xy: ArrayLike) -> F64:
    """``(K, 2)`` waypoints from ``a`` to ``b`` through door centres (rooms graph, BFS)."""
    a = np.asarray(a_xy, dtype=np.float64)[:2]
    b = np.asarray(b_xy, dtype=np.float64)[:2]
    ra, rb = plan.room_of(a), plan.room_of(b)
    prev: dict[str, tuple[str, tuple[float, float]] | None] = {ra: None}
    queue = deque([ra])
    while queue:
        r = queue.popleft()
        for u, v, c in plan.doors:
            for x, y in ((u, v), (v, u)):
                if x == r and y not in prev:
                    prev[y] = (r, c)
                    queue.append(y)
    pts: list[tuple[float, float]] = []
    r = rb
    while True:
        entry = prev.get(r)
        if entry is None:
            break
        r, c = entry
        pts.append(c)
    return np.array([tuple(a), *reversed(pts), tuple(b)], dtype=np.float64)
