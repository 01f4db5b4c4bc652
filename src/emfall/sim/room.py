"""Rooms: walls, floor, furniture boxes with materials, occlusion and reflecting planes.

A room is the axis-aligned box ``[0, Lx] x [0, Ly] x [0, H]`` in the world frame {W} (floor at
z = 0). Walls are named by the side they close: ``"x0"`` (x = 0), ``"x1"`` (x = Lx), ``"y0"``,
``"y1"``. Doors and windows are ``Opening`` rectangles on a wall with their own material.
Furniture is a set of axis-aligned ``Box`` es.

Material values are engineering estimates from radar-facts.md §3: reflectivity |Γ| of a
painted wall 0.3–0.5, glass 0.5–0.7, metal 0.9–1.0, tile floor 0.4; one-way transmission loss
of metal 40 dB, wood 8–15 dB, upholstery or mattress 5–12 dB, fabric 1–3 dB.

``Room.attenuation_db`` is the one-way loss of straight rays through furniture (a vectorised
ray–box slab test); the radar model applies it twice (out and back). ``Room.reflectors`` gives
the non-overlapping planar patches that make multipath ghosts (``emfall.sim.multipath``).

This module gathers the public names; the code lives in ``emfall.sim.materials``,
``emfall.sim.room_parts`` (boxes, openings, reflectors), ``emfall.sim.furnished_room``
(``Room``) and ``emfall.sim.standard_rooms`` (``make_room``).
"""

from __future__ import annotations

from emfall.sim.furnished_room import Room
from emfall.sim.materials import MATERIALS, Material
from emfall.sim.room_parts import WALL_SIDES as WALL_SIDES
from emfall.sim.room_parts import Box, Opening, Reflectors
from emfall.sim.room_parts import WallSide as WallSide
from emfall.sim.standard_rooms import ROOM_NAMES, make_room

__all__ = [
    "MATERIALS",
    "ROOM_NAMES",
    "Box",
    "Material",
    "Opening",
    "Reflectors",
    "Room",
    "make_room",
]

#: The wall sides every room names (kept under its old private name).
_WALL_SIDES = WALL_SIDES
