"""Procedural human activities: pose-parameter trajectories as functions of time.

Every activity is a :class:`Clip`: a duration, a vectorised function from local time
``(T,)`` to pose parameters ``(T, N_PARAMS)`` (see ``emfall.sim.body.P``) and, for falls,
phase boundaries. Each builder starts exactly from the pose it is given (the end of the
previous clip), so a chain of clips is continuous in position; joint velocities follow by
finite differences of the pose. Falls are built in ``emfall.sim.falls``.

The builders live by role, and every name is re-exported here, so
``from emfall.sim.activities import ...`` keeps working:

- ``emfall.sim.clips``: :class:`Clip`, :class:`Keys`, :class:`FallTimes`, :func:`minjerk`
  and the shared pose helpers (:func:`seated_pose`, :func:`root_height`,
  :func:`support_height`);
- ``emfall.sim.postures``: held postures (:func:`hold`, :func:`stand`, :func:`sit`,
  :func:`lie`);
- ``emfall.sim.gait``: :func:`walk`, :func:`turn`;
- ``emfall.sim.transitions``: :func:`sit_down`, :func:`stand_up`, :func:`lie_down`,
  :func:`get_up`, :func:`squat`, :func:`bend`, :func:`jump`;
- ``emfall.sim.descent``: :class:`DescentStats`, :func:`measure_descent` (table E).

Numbers (radar-facts.md §4 and the literature it cites): walking 0.6–1.4 m/s at 1.8–2.0
steps/s with the swing foot reaching 3–4 m/s; sit down 1.5–2.5 s, stand up 1.7–2.3 s
(Arch Phys Med Rehabil 1993); lying down 2–5 s, on a bed the body ends at the mattress
(0.45–0.6 m), on the floor at 0.1–0.2 m; a 30 cm jump lands at about 2.4 m/s.
"""

from __future__ import annotations

from emfall.sim.clips import (
    Clip,
    FallTimes,
    Keys,
    Posture,
    minjerk,
    root_height,
    seated_pose,
    support_height,
)
from emfall.sim.descent import DescentStats, measure_descent
from emfall.sim.gait import turn, walk
from emfall.sim.postures import hold, lie, sit, stand
from emfall.sim.transitions import bend, get_up, jump, lie_down, sit_down, squat, stand_up

__all__ = [
    "Clip",
    "DescentStats",
    "FallTimes",
    "Keys",
    "Posture",
    "bend",
    "get_up",
    "hold",
    "jump",
    "lie",
    "lie_down",
    "measure_descent",
    "minjerk",
    "root_height",
    "seated_pose",
    "sit",
    "sit_down",
    "squat",
    "stand",
    "stand_up",
    "support_height",
    "turn",
    "walk",
]
