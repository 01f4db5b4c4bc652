"""The continuity experiment's home and day: a four-room apartment plan and a person's
schedule with falls at random times and places (issue 12 §3–4, at floor-plan level).

The apartment (8.6 m x 7.6 m, walls 0.1 m, doorways 1.0 m): living room (SW), kitchen
(SE), bedroom (NW), bathroom (NE), doorways living–kitchen, living–bedroom and
kitchen–bathroom, furniture footprints (sofa, coffee table, kitchen table, bed, wardrobe,
bathtub). The day: the person walks between places along door-to-door paths
(0.6–1.1 m/s), stands, sits, lies in bed and visits the bathroom; ``n_falls`` falls strike
at random times during walks (wherever the person is at that moment, doorways included)
and are followed by a lie on the floor.
A pet wanders between random free spots.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from emfall.control import OccupancyMap
from emfall.sim.home.apartment import APARTMENT_PLAN, ApartmentPlan, door_route

__all__ = [
    "Apartment",
    "DaySchedule",
    "Segment",
    "YieldingWalker",
    "default_apartment",
    "make_day",
    "pet_walk",
]

F64 = NDArray[np.float64]
Box = tuple[float, float, float, float]

#: Top-of-body height by posture (m): standing/walking, seated, lying in bed, on the floor.
TOP_M = {"walk": 1.7, "stand": 1.7, "sit": 1.25, "bed": 0.75, "floor": 0.3}


@dataclass(frozen=True, slots=True)
class Apartment:
    """A floor plan: outer bounds, wall boxes with door gaps, furniture, rooms, doors."""

    bounds: Box
    walls: tuple[Box, ...]
    furniture: tuple[Box, ...]
    rooms: dict[str, Box]
    doors: tuple[tuple[str, str, tuple[float, float]], ...]
    #: Places per room: (x, y, activity) with activity in stand / sit / bed.
    places: dict[str, tuple[tuple[float, float, str], ...]]

    def occupancy(self, resolution_m: float = 0.05) -> OccupancyMap:
        """Walls and furniture: the robot's map."""
        return OccupancyMap.from_boxes(
            self.bounds, [*self.walls, *self.furniture], resolution_m=resolution_m
        )

    def wall_map(self, resolution_m: float = 0.05) -> OccupancyMap:
        """Walls only: what blocks the radar's line of sight (furniture only attenuates)."""
        return OccupancyMap.from_boxes(self.bounds, self.walls, resolution_m=resolution_m)

    def room_of(self, xy: F64) -> str:
        """The room containing ``xy`` (the nearest room for a point in a doorway)."""
        return self._plan().room_of(xy)

    def path(self, a: F64, b: F64) -> F64:
        """``(K, 2)`` waypoints from ``a`` to ``b`` through door centres (rooms graph, BFS)."""
        return door_route(self._plan(), a, b)

    def _plan(self) -> ApartmentPlan:
        return ApartmentPlan(
            self.bounds,
            APARTMENT_PLAN.height_m,
            self.walls,
            (),
            self.rooms,
            self.doors,
            self.places,
        )


def default_apartment() -> Apartment:
    """The four-room apartment of the module docstring: ``emfall.sim.home.apartment``'s
    ``APARTMENT_PLAN`` (the radar simulator's apartment), as a floor plan."""
    plan = APARTMENT_PLAN
    return Apartment(
        plan.bounds,
        plan.walls,
        tuple(f.footprint for f in plan.furniture),
        dict(plan.rooms),
        plan.doors,
        dict(plan.places),
    )


@dataclass(frozen=True, slots=True, eq=False)
class Segment:
    """One stretch of the day: walking a polyline, or staying at a point in a posture."""

    t0_s: float
    t1_s: float
    kind: str  # walk / stand / sit / bed / floor
    waypoints: F64  # (K, 2); one row for a stay
    speed_mps: float = 0.0


@dataclass(frozen=True, slots=True, eq=False)
class DaySchedule:
    """A person's day: segments in time order and the falls (time, floor position)."""

    segments: tuple[Segment, ...]
    falls: tuple[tuple[float, F64], ...]

    @property
    def duration_s(self) -> float:
        return self.segments[-1].t1_s

    def state(self, t_s: float) -> tuple[F64, F64, float, str]:
        """``(xy, velocity_xy, top_of_body_m, kind)`` at ``t_s``."""
        seg = self.segments[-1]
        for s in self.segments:
            if s.t0_s <= t_s < s.t1_s:
                seg = s
                break
        if seg.kind != "walk":
            return seg.waypoints[0].copy(), np.zeros(2), TOP_M[seg.kind], seg.kind
        return (*_along(seg.waypoints, seg.speed_mps * (t_s - seg.t0_s)), TOP_M["walk"], "walk")


def _along(wp: F64, s_m: float) -> tuple[F64, F64]:
    seg = np.diff(wp, axis=0)
    lengths = np.hypot(seg[:, 0], seg[:, 1])
    acc = 0.0
    for k, length in enumerate(lengths):
        if s_m <= acc + length or k == len(lengths) - 1:
            u = seg[k] / max(length, 1e-9)
            frac = min(max(s_m - acc, 0.0), length)
            return wp[k] + u * frac, u.copy()
        acc += length
    return wp[-1].copy(), np.zeros(2)


def make_day(
    home: Apartment,
    duration_s: float,
    rng: np.random.Generator,
    *,
    n_falls: int = 3,
    falls_on_time: bool = False,
) -> DaySchedule:
    """A day of ``duration_s`` with up to ``n_falls`` falls during walks (module docstring).

    A stay may last past a fall's time, which then strikes on the next walk, or never when
    the day ends first. ``falls_on_time`` shortens such stays (to 2 s at least) so every fall
    strikes about on time: short days keep their falls.
    """
    fall_times = sorted(rng.uniform(0.1, 0.85, n_falls) * duration_s)
    dwell = {"stand": (10.0, 60.0), "sit": (30.0, 240.0), "bed": (120.0, 600.0)}
    segs: list[Segment] = []
    falls: list[tuple[float, F64]] = []
    xy = np.array([3.5, 1.5])
    t = 0.0
    segs.append(Segment(0.0, 5.0, "stand", xy[None, :].copy()))
    t = 5.0
    while t < duration_s:
        room = str(rng.choice(list(home.places)))
        px, py, act = home.places[room][int(rng.integers(len(home.places[room])))]
        goal = np.array([px, py]) + rng.normal(0.0, 0.1, 2)
        wp = home.path(xy, goal)
        speed = float(rng.uniform(0.6, 1.1))
        length = float(np.sum(np.hypot(*np.diff(wp, axis=0).T)))
        t_end = t + length / speed
        if fall_times and fall_times[0] < t_end:
            t_f = max(fall_times.pop(0), t)
            p_f, _ = _along(wp, speed * (t_f - t))
            segs.append(Segment(t, t_f, "walk", wp, speed))
            lie = float(rng.uniform(40.0, 90.0))
            segs.append(Segment(t_f, t_f + lie, "floor", p_f[None, :].copy()))
            falls.append((t_f, p_f.copy()))
            xy, t = p_f, t_f + lie
            segs.append(Segment(t, t + 3.0, "stand", xy[None, :].copy()))  # getting up
            t += 3.0
            continue
        segs.append(Segment(t, t_end, "walk", wp, speed))
        xy, t = wp[-1].copy(), t_end
        lo, hi = dwell[act]
        if room == "bathroom":
            lo, hi = 60.0, 240.0
        stay = float(rng.uniform(lo, hi))
        if falls_on_time and fall_times:
            stay = min(stay, max(fall_times[0] - t, 2.0))
        segs.append(Segment(t, t + stay, act, xy[None, :].copy()))
        t += stay
    return DaySchedule(tuple(segs), tuple(falls))


def pet_walk(home: Apartment, duration_s: float, rng: np.random.Generator) -> DaySchedule:
    """A pet trotting between random free spots (0.4–0.8 m/s) with rests."""
    occ = home.occupancy()
    segs: list[Segment] = []
    xy = np.array([2.5, 1.0])
    t = 0.0
    x0, x1, y0, y1 = home.bounds
    while t < duration_s:
        for _ in range(50):
            goal = np.array([rng.uniform(x0, x1), rng.uniform(y0, y1)])
            if occ.clearance(goal) > 0.3:
                break
        wp = home.path(xy, goal)
        speed = float(rng.uniform(0.4, 0.8))
        length = float(np.sum(np.hypot(*np.diff(wp, axis=0).T)))
        segs.append(Segment(t, t + length / speed, "walk", wp, speed))
        t += length / speed
        xy = wp[-1].copy()
        rest = float(rng.uniform(5.0, 60.0))
        segs.append(Segment(t, t + rest, "stand", xy[None, :].copy()))
        t += rest
    return DaySchedule(tuple(segs), ())


#: Closest a walking person lets the robot's centre come before stepping aside or waiting (m):
#: robot radius 0.25 + a shoulder half-width 0.25 + 0.3 m of personal space.
PERSON_KEEP_M = 0.8
#: Largest side-step off the walking line (m; beyond ``PERSON_KEEP_M``, to pass) and the
#: lateral speed of stepping (m/s).
SIDESTEP_MAX_M = 1.0
SIDESTEP_MPS = 0.6
#: Longest a person waits for the robot to clear the way before walking on regardless (s).
MAX_WAIT_S = 20.0


@dataclass(slots=True)
class YieldingWalker:
    """The day's person walking around the robot instead of through it (issue 12 item 2).

    The person keeps their own schedule clock ``tau_s``. On a walk, when the next position
    would come within ``PERSON_KEEP_M`` of the robot and closer than now, they step aside
    (perpendicular to the walking line, away from the robot, up to ``SIDESTEP_MAX_M`` at
    ``SIDESTEP_MPS``, only into free space of ``occupancy``); if that is not enough (a
    doorway the robot stands in), they wait, their clock standing still, for at most
    ``MAX_WAIT_S``. Staying (sitting, lying, a fall) is never interrupted. So the schedule
    runs late by the waits: a fall strikes at schedule time, later in the day's time.
    """

    day: DaySchedule
    occupancy: OccupancyMap
    tau_s: float = 0.0
    offset: F64 = field(default_factory=lambda: np.zeros(2))
    waited_s: float = 0.0
    waiting_s: float = 0.0
    sidestepped_s: float = 0.0

    def step(self, dt_s: float, robot_xy: F64) -> tuple[F64, F64, float, str]:
        """Advance by ``dt_s`` with the robot at ``robot_xy``; ``(xy, v, top, kind)``.

        Candidate moves, in order of preference: on along the schedule drifting back to its
        line (``SIDESTEP_MPS``), on with the side-step held, on stepping further aside, a
        side-step on the spot; the first that lands in free space and keeps
        ``PERSON_KEEP_M`` from the robot (or does not come closer) is taken, else the person
        waits. The schedule's own line counts as free (it is, by construction).
        """
        now_xy, _v, _top, _kind = self.day.state(self.tau_s)
        here = now_xy + self.offset
        xy, v, top, kind = self.day.state(self.tau_s + dt_s)
        d_here = float(np.hypot(*(here - robot_xy)))
        norm = float(np.hypot(*self.offset))
        back = self.offset * (max(norm - SIDESTEP_MPS * dt_s, 0.0) / norm) if norm else self.offset
        pushing = self.waiting_s >= MAX_WAIT_S
        cands: list[tuple[F64, F64, bool]] = [(xy, back, True), (xy, self.offset, True)]
        if pushing:
            cands.append((xy, np.zeros(2), True))  # the line itself is always free
        if kind == "walk" and not pushing:
            n = np.array([-v[1], v[0]])
            side = 1.0 if float(np.dot(here - robot_xy, n)) >= 0.0 else -1.0
            lateral = float(np.dot(self.offset, n)) + side * SIDESTEP_MPS * dt_s
            aside = float(np.clip(lateral, -SIDESTEP_MAX_M, SIDESTEP_MAX_M)) * n
            cands += [(xy, aside, True), (now_xy, aside, False)]
        for base, off, advance in cands:
            pos = base + off
            on_line = float(np.hypot(*off)) < 1e-9
            if not on_line and float(self.occupancy.clearance(pos[None, :])[0]) <= 0.25:
                continue
            d = float(np.hypot(*(pos - robot_xy)))
            keeps = d >= PERSON_KEEP_M or d >= d_here - 1e-9
            if not (keeps or (pushing and advance) or kind != "walk"):
                continue
            self.offset = off
            if float(np.hypot(*off)) > 0.05:
                self.sidestepped_s += dt_s
            if advance:
                self.tau_s += dt_s
                if keeps:
                    self.waiting_s = 0.0  # (pushing past after a too long wait: until clear)
                return pos, v, top, kind
            self.waiting_s += dt_s
            self.waited_s += dt_s
            return pos, np.zeros(2), top, "stand"
        self.waiting_s += dt_s
        self.waited_s += dt_s
        return here, np.zeros(2), top, "stand" if kind == "walk" else kind
