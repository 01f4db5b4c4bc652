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
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from emfall.errors import ConfigError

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

F64 = NDArray[np.float64]

WallSide = Literal["x0", "x1", "y0", "y1"]
_WALL_SIDES: tuple[WallSide, ...] = ("x0", "x1", "y0", "y1")


@dataclass(frozen=True, slots=True)
class Material:
    """Radar properties of a surface material at 60 GHz (engineering estimates).

    Parameters
    ----------
    name
        Material name, e.g. ``"painted_wall"``.
    reflectivity
        Amplitude reflection coefficient |Γ| (0..1) for specular reflection (multipath).
    transmission_loss_db
        One-way loss of a ray passing through an object made of it (dB, >= 0).
    backscatter_db
        Diffuse backscatter relative to a painted wall (dB); scales static clutter.
    reflectivity_range, transmission_loss_range_db
        Ranges that ``sampled`` draws from (radar-facts.md §3).
    """

    name: str
    reflectivity: float
    transmission_loss_db: float
    backscatter_db: float = 0.0
    reflectivity_range: tuple[float, float] = (0.0, 0.0)
    transmission_loss_range_db: tuple[float, float] = (0.0, 0.0)

    def __post_init__(self) -> None:
        if not 0.0 <= self.reflectivity <= 1.0:
            raise ConfigError(
                f"material '{self.name}' reflectivity must be in [0, 1]; got {self.reflectivity}"
            )
        if self.transmission_loss_db < 0.0:
            raise ConfigError(
                f"material '{self.name}' transmission_loss_db must be >= 0; "
                f"got {self.transmission_loss_db}"
            )

    def sampled(self, rng: np.random.Generator) -> Material:
        """A copy with reflectivity and loss drawn uniformly inside their ranges."""
        lo, hi = self.reflectivity_range
        refl = float(rng.uniform(lo, hi)) if hi > lo else self.reflectivity
        lo, hi = self.transmission_loss_range_db
        loss = float(rng.uniform(lo, hi)) if hi > lo else self.transmission_loss_db
        return replace(self, reflectivity=refl, transmission_loss_db=loss)


def _mat(
    name: str,
    refl: tuple[float, float],
    loss_db: tuple[float, float],
    backscatter_db: float = 0.0,
) -> Material:
    return Material(
        name,
        0.5 * (refl[0] + refl[1]),
        0.5 * (loss_db[0] + loss_db[1]),
        backscatter_db,
        refl,
        loss_db,
    )


#: Standard materials. Walls are never traversed in this model (nothing lies behind them),
#: so their transmission loss only matters for interior partitions.
MATERIALS: dict[str, Material] = {
    m.name: m
    for m in (
        _mat("painted_wall", (0.3, 0.5), (15.0, 25.0)),
        _mat("tile_wall", (0.4, 0.6), (15.0, 25.0), 1.0),
        _mat("glass", (0.5, 0.7), (2.0, 4.0), -6.0),
        _mat("metal", (0.9, 1.0), (40.0, 40.0), 6.0),
        _mat("tile_floor", (0.35, 0.45), (20.0, 20.0)),
        _mat("wood_floor", (0.2, 0.35), (20.0, 20.0)),
        _mat("carpet", (0.05, 0.15), (20.0, 20.0), -6.0),
        _mat("wood", (0.15, 0.3), (8.0, 15.0)),
        _mat("upholstery", (0.05, 0.15), (5.0, 12.0), -3.0),
        _mat("mattress", (0.05, 0.15), (5.0, 12.0), -3.0),
        _mat("fabric", (0.02, 0.08), (1.0, 3.0), -6.0),
        _mat("ceramic", (0.3, 0.5), (6.0, 10.0)),
        _mat("plant", (0.05, 0.1), (2.0, 5.0), -6.0),
    )
}


@dataclass(frozen=True, slots=True)
class Box:
    """One piece of furniture: an axis-aligned box in the world frame {W}.

    Parameters
    ----------
    name
        Unique name inside the room, e.g. ``"sofa"``.
    kind
        ``"chair"``, ``"sofa"``, ``"armchair"``, ``"bed"``, ``"table"``, ``"cabinet"``,
        ``"wardrobe"``, ``"fridge"``, ``"counter"``, ``"tv"``, ``"bathtub"``, ``"toilet"``,
        ``"plant"``, ...
    min_m, max_m
        ``(3,)`` corners (m, world frame).
    material
        What it is made of (occlusion loss, reflectivity, clutter).
    surface_z_m
        Height of the sitting / lying surface for seats and beds (m), ``None`` otherwise.
    usable_xy_m
        ``(xmin, xmax, ymin, ymax)`` of the usable sitting / lying area (m); defaults to the
        footprint shrunk by 0.1 m when ``surface_z_m`` is set.
    """

    name: str
    kind: str
    min_m: tuple[float, float, float]
    max_m: tuple[float, float, float]
    material: Material
    surface_z_m: float | None = None
    usable_xy_m: tuple[float, float, float, float] | None = None

    def __post_init__(self) -> None:
        if any(hi <= lo for lo, hi in zip(self.min_m, self.max_m, strict=True)):
            raise ConfigError(
                f"box '{self.name}' must have max_m > min_m on every axis; "
                f"got min {self.min_m}, max {self.max_m}"
            )
        if self.surface_z_m is not None and self.usable_xy_m is None:
            x0, y0, _ = self.min_m
            x1, y1, _ = self.max_m
            m = min(0.1, 0.25 * (x1 - x0), 0.25 * (y1 - y0))
            object.__setattr__(self, "usable_xy_m", (x0 + m, x1 - m, y0 + m, y1 - m))

    @property
    def centre_m(self) -> F64:
        """``(3,)`` centre of the box (m)."""
        out: F64 = 0.5 * (np.asarray(self.min_m) + np.asarray(self.max_m))
        return out

    @property
    def usable_centre_xy_m(self) -> F64:
        """``(2,)`` centre of the usable surface (m); the footprint centre when unset."""
        if self.usable_xy_m is None:
            return self.centre_m[:2]
        x0, x1, y0, y1 = self.usable_xy_m
        return np.array([0.5 * (x0 + x1), 0.5 * (y0 + y1)])

    def contains_xy(self, xy_m: ArrayLike, margin_m: float = 0.0) -> NDArray[np.bool_]:
        """Whether points ``(N, 2)`` lie inside the footprint grown by ``margin_m``."""
        xy = np.asarray(xy_m, dtype=np.float64).reshape(-1, 2)
        return (
            (xy[:, 0] >= self.min_m[0] - margin_m)
            & (xy[:, 0] <= self.max_m[0] + margin_m)
            & (xy[:, 1] >= self.min_m[1] - margin_m)
            & (xy[:, 1] <= self.max_m[1] + margin_m)
        )


@dataclass(frozen=True, slots=True)
class Opening:
    """A door or window on a wall: a rectangle with its own material.

    ``u_min_m .. u_max_m`` runs along the wall (x for walls ``y0``/``y1``, y for ``x0``/``x1``),
    ``z_min_m .. z_max_m`` is the height span.
    """

    name: str
    wall: WallSide
    u_min_m: float
    u_max_m: float
    z_min_m: float
    z_max_m: float
    material: Material


@dataclass(frozen=True, slots=True, eq=False)
class Reflectors:
    """``K`` axis-aligned planar reflecting patches (struct of arrays).

    Attributes
    ----------
    name
        ``K`` names, e.g. ``"wall_y1"``, ``"door_glass"``, ``"floor"``, ``"fridge+x"``.
    axis
        ``(K,)`` int: the axis the patch is normal to (0 = x, 1 = y, 2 = z).
    coord_m
        ``(K,)`` position of the plane along ``axis`` (m).
    side
        ``(K,)`` +1 / -1: the reflecting half-space is ``side * (p[axis] - coord) > 0``.
    lo_m, hi_m
        ``(K, 2)`` extent along the two other axes, in increasing axis order (m).
    reflectivity
        ``(K,)`` |Γ|.
    """

    name: tuple[str, ...]
    axis: NDArray[np.int64]
    coord_m: F64
    side: F64
    lo_m: F64
    hi_m: F64
    reflectivity: F64

    def __len__(self) -> int:
        return len(self.name)


def _other_axes(axis: int) -> tuple[int, int]:
    return ((1, 2), (0, 2), (0, 1))[axis]


def _rect_minus(
    outer: tuple[float, float, float, float], holes: list[tuple[float, float, float, float]]
) -> list[tuple[float, float, float, float]]:
    """Split rectangle ``(u0, u1, v0, v1)`` minus non-overlapping holes into rectangles."""
    pieces = [outer]
    for hu0, hu1, hv0, hv1 in holes:
        out: list[tuple[float, float, float, float]] = []
        for u0, u1, v0, v1 in pieces:
            cu0, cu1 = max(u0, hu0), min(u1, hu1)
            cv0, cv1 = max(v0, hv0), min(v1, hv1)
            if cu0 >= cu1 or cv0 >= cv1:
                out.append((u0, u1, v0, v1))
                continue
            if u0 < cu0:
                out.append((u0, cu0, v0, v1))
            if cu1 < u1:
                out.append((cu1, u1, v0, v1))
            if v0 < cv0:
                out.append((cu0, cu1, v0, cv0))
            if cv1 < v1:
                out.append((cu0, cu1, cv1, v1))
        pieces = out
    return pieces


@dataclass(frozen=True, slots=True, eq=False)
class Room:
    """A furnished room in the world frame {W}: ``[0, Lx] x [0, Ly] x [0, H]``.

    Parameters
    ----------
    name
        Room name (``ROOM_NAMES``).
    size_m
        ``(Lx, Ly, H)`` (m).
    walls
        Material of each wall side ``"x0"``, ``"x1"``, ``"y0"``, ``"y1"``.
    floor
        Floor material.
    furniture
        The boxes.
    openings
        Doors and windows on the walls.
    ceiling
        Ceiling material; ``None`` leaves the ceiling out of multipath.
    radar_pose_xy_yaw
        A suggested stand pose for a fixed radar ``(x, y, yaw_rad)``: near a wall, looking in.
    """

    name: str
    size_m: tuple[float, float, float]
    walls: dict[WallSide, Material]
    floor: Material
    furniture: tuple[Box, ...] = ()
    openings: tuple[Opening, ...] = ()
    ceiling: Material | None = None
    radar_pose_xy_yaw: tuple[float, float, float] = (0.2, 0.0, 0.0)
    _box_min: F64 = field(init=False, repr=False)
    _box_max: F64 = field(init=False, repr=False)
    _box_loss: F64 = field(init=False, repr=False)
    _box_min_t: F64 = field(init=False, repr=False)
    _box_max_t: F64 = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if any(s <= 0 for s in self.size_m):
            raise ConfigError(f"room '{self.name}' size_m must be positive; got {self.size_m}")
        missing = [s for s in _WALL_SIDES if s not in self.walls]
        if missing:
            raise ConfigError(
                f"room '{self.name}' walls must name {', '.join(_WALL_SIDES)}; missing {missing}"
            )
        names = [b.name for b in self.furniture]
        if len(set(names)) != len(names):
            raise ConfigError(f"room '{self.name}' furniture names must be unique; got {names}")
        bmin = np.array([b.min_m for b in self.furniture], dtype=np.float64).reshape(-1, 3)
        bmax = np.array([b.max_m for b in self.furniture], dtype=np.float64).reshape(-1, 3)
        loss = np.array([b.material.transmission_loss_db for b in self.furniture], np.float64)
        for arr in (bmin, bmax, loss):
            arr.flags.writeable = False
        object.__setattr__(self, "_box_min", bmin)
        object.__setattr__(self, "_box_max", bmax)
        object.__setattr__(self, "_box_loss", loss)
        object.__setattr__(self, "_box_min_t", np.ascontiguousarray(bmin.T))
        object.__setattr__(self, "_box_max_t", np.ascontiguousarray(bmax.T))

    # ------------------------------------------------------------------ occlusion

    def attenuation_db(self, origin_w: ArrayLike, targets_w: ArrayLike) -> F64:
        """One-way transmission loss of straight rays through the furniture.

        Parameters
        ----------
        origin_w
            ``(3,)`` or ``(N, 3)`` ray origins (m, world frame), e.g. the antenna.
        targets_w
            ``(N, 3)`` ray ends (m, world frame).

        Returns
        -------
        ndarray
            ``(N,)`` sum of the transmission losses (dB, >= 0) of every box the segment
            origin → target passes through for more than 1 mm. A box that the segment only
            touches (a target on its face) does not count.
        """
        targets = np.asarray(targets_w, dtype=np.float64).reshape(-1, 3)
        n = targets.shape[0]
        if n == 0 or self._box_loss.size == 0:
            return np.zeros(n)
        origin = np.asarray(origin_w, dtype=np.float64)
        o = origin.reshape(-1, 3)  # (1 or N, 3)
        d = targets - o  # (N, 3)
        # Broad phase: ray-box pairs whose bounding boxes overlap, on (B, N) boolean arrays
        # (long inner axis: fast numpy loops).
        seg_lo = np.minimum(o, targets)
        seg_hi = np.maximum(o, targets)
        near = (seg_lo[:, 0] < self._box_max_t[0][:, None]) & (
            seg_hi[:, 0] > self._box_min_t[0][:, None]
        )
        for ax in (1, 2):
            near &= seg_lo[:, ax] < self._box_max_t[ax][:, None]
            near &= seg_hi[:, ax] > self._box_min_t[ax][:, None]
        box_i, ray_i = np.nonzero(near)
        if box_i.size == 0:
            return np.zeros(n)
        # Narrow phase: slab test on the candidate pairs, segment parameter clipped to
        # [0, 1]. A ray parallel to a slab gets +-inf bounds; 0 * inf = NaN on a slab
        # boundary is ignored by fmin / fmax.
        o_p = o[ray_i] if o.shape[0] > 1 else o
        d_p = d[ray_i]
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            inv = 1.0 / d_p
            t1 = (self._box_min[box_i] - o_p) * inv
            t2 = (self._box_max[box_i] - o_p) * inv
        lo = np.fmin(t1, t2)
        hi = np.fmax(t1, t2)
        t_enter = np.fmax(np.fmax(np.fmax(lo[:, 0], lo[:, 1]), lo[:, 2]), 0.0)
        t_exit = np.fmin(np.fmin(np.fmin(hi[:, 0], hi[:, 1]), hi[:, 2]), 1.0)
        length = np.sqrt(np.einsum("ij,ij->i", d_p, d_p))
        crossed = (t_exit - t_enter) * length > 1e-3
        out: F64 = np.bincount(
            ray_i[crossed], weights=self._box_loss[box_i[crossed]], minlength=n
        ).astype(np.float64)
        return out

    # ------------------------------------------------------------------ multipath

    def reflectors(self, min_furniture_reflectivity: float = 0.5) -> Reflectors:
        """Non-overlapping planar patches that reflect: walls (minus openings), openings,
        floor, ceiling (when set) and the faces of furniture at least this reflective.

        Furniture faces are the four vertical faces and the top, reflecting outward.
        """
        Lx, Ly, H = self.size_m
        names: list[str] = []
        rows: list[tuple[int, float, float, float, float, float, float, float]] = []

        def add(
            name: str, axis: int, coord: float, side: float, rect: tuple[float, ...], g: float
        ) -> None:
            names.append(name)
            rows.append((axis, coord, side, rect[0], rect[2], rect[1], rect[3], g))

        wall_geom: dict[WallSide, tuple[int, float, float, float]] = {
            "x0": (0, 0.0, 1.0, Ly),
            "x1": (0, Lx, -1.0, Ly),
            "y0": (1, 0.0, 1.0, Lx),
            "y1": (1, Ly, -1.0, Lx),
        }
        for side_name, (axis, coord, side, length) in wall_geom.items():
            holes = [
                (o.u_min_m, o.u_max_m, o.z_min_m, o.z_max_m)
                for o in self.openings
                if o.wall == side_name
            ]
            for k, rect in enumerate(_rect_minus((0.0, length, 0.0, H), holes)):
                add(
                    f"wall_{side_name}.{k}",
                    axis,
                    coord,
                    side,
                    rect,
                    self.walls[side_name].reflectivity,
                )
            for o in self.openings:
                if o.wall == side_name:
                    rect = (o.u_min_m, o.u_max_m, o.z_min_m, o.z_max_m)
                    add(o.name, axis, coord, side, rect, o.material.reflectivity)
        add("floor", 2, 0.0, 1.0, (0.0, Lx, 0.0, Ly), self.floor.reflectivity)
        if self.ceiling is not None:
            add("ceiling", 2, H, -1.0, (0.0, Lx, 0.0, Ly), self.ceiling.reflectivity)
        for b in self.furniture:
            g = b.material.reflectivity
            if g < min_furniture_reflectivity or g <= 0.0:
                continue
            for axis in (0, 1, 2):
                a, c = _other_axes(axis)
                rect = (b.min_m[a], b.max_m[a], b.min_m[c], b.max_m[c])
                if axis != 2:
                    add(f"{b.name}-{'xyz'[axis]}", axis, b.min_m[axis], -1.0, rect, g)
                add(f"{b.name}+{'xyz'[axis]}", axis, b.max_m[axis], 1.0, rect, g)
        arr = np.array(rows, dtype=np.float64).reshape(-1, 8)
        return Reflectors(
            name=tuple(names),
            axis=arr[:, 0].astype(np.int64),
            coord_m=arr[:, 1].copy(),
            side=arr[:, 2].copy(),
            lo_m=arr[:, 3:5].copy(),
            hi_m=arr[:, 5:7].copy(),
            reflectivity=arr[:, 7].copy(),
        )

    # ------------------------------------------------------------------ free space

    def inside(self, xyz_w: ArrayLike, margin_m: float = 0.0) -> NDArray[np.bool_]:
        """Whether points ``(N, 3)`` (or ``(N, 2)``, xy only) lie inside the walls."""
        p = np.asarray(xyz_w, dtype=np.float64)
        p = p.reshape(-1, p.shape[-1])
        ok = np.ones(p.shape[0], dtype=bool)
        for i in range(min(p.shape[1], 3)):
            ok &= (p[:, i] >= margin_m) & (p[:, i] <= self.size_m[i] - margin_m)
        return ok

    def is_free_xy(self, xy_m: ArrayLike, margin_m: float = 0.3) -> NDArray[np.bool_]:
        """Whether floor points ``(N, 2)`` are inside the walls and clear of every footprint
        by ``margin_m``."""
        xy = np.asarray(xy_m, dtype=np.float64).reshape(-1, 2)
        ok = self.inside(xy, margin_m)
        for b in self.furniture:
            ok &= ~b.contains_xy(xy, margin_m)
        return ok

    def random_free_xy(
        self, rng: np.random.Generator, margin_m: float = 0.3, tries: int = 2000
    ) -> F64:
        """A uniformly drawn ``(2,)`` floor point clear of walls and furniture by ``margin_m``.

        Raises
        ------
        ConfigError
            When no free point is found (the room is too full for the margin).
        """
        Lx, Ly, _ = self.size_m
        for _ in range(max(1, tries // 64)):
            cand = rng.uniform((0.0, 0.0), (Lx, Ly), size=(64, 2))
            ok = np.flatnonzero(self.is_free_xy(cand, margin_m))
            if ok.size:
                return np.asarray(cand[ok[0]], dtype=np.float64)
        raise ConfigError(
            f"room '{self.name}' has no free floor point {margin_m} m clear of walls and furniture"
        )

    def boxes(self, kind: str) -> tuple[Box, ...]:
        """All furniture of ``kind``."""
        return tuple(b for b in self.furniture if b.kind == kind)

    def seat(self, kind: str) -> Box:
        """The first seat / bed of ``kind`` (a box with a surface height).

        Raises
        ------
        ConfigError
            When the room has none; the message lists the kinds it has.
        """
        for b in self.furniture:
            if b.kind == kind and b.surface_z_m is not None:
                return b
        have = sorted({b.kind for b in self.furniture if b.surface_z_m is not None})
        raise ConfigError(
            f"room '{self.name}' has no seat of kind '{kind}'; it has: {', '.join(have) or 'none'}"
        )


# --------------------------------------------------------------------------- standard rooms


def _box(
    name: str,
    kind: str,
    lo: tuple[float, float, float],
    hi: tuple[float, float, float],
    material: str,
    surface_z_m: float | None = None,
) -> Box:
    return Box(name, kind, lo, hi, MATERIALS[material], surface_z_m)


def _living_room() -> Room:
    return Room(
        name="living_room",
        size_m=(5.5, 4.5, 2.6),
        walls={w: MATERIALS["painted_wall"] for w in _WALL_SIDES},
        floor=MATERIALS["wood_floor"],
        furniture=(
            _box("sofa", "sofa", (1.6, 3.6, 0.0), (3.8, 4.45, 0.85), "upholstery", 0.45),
            _box("armchair", "armchair", (4.5, 2.2, 0.0), (5.4, 3.1, 0.9), "upholstery", 0.45),
            _box("coffee_table", "table", (2.1, 2.4, 0.0), (3.3, 3.0, 0.45), "wood"),
            _box("tv_cabinet", "cabinet", (1.8, 0.05, 0.0), (3.6, 0.5, 0.55), "wood"),
            _box("tv", "tv", (2.2, 0.15, 0.55), (3.2, 0.25, 1.15), "metal"),
            _box("plant", "plant", (5.0, 0.2, 0.0), (5.4, 0.6, 1.2), "plant"),
        ),
        openings=(Opening("door_glass", "x1", 0.4, 1.8, 0.0, 2.2, MATERIALS["glass"]),),
        radar_pose_xy_yaw=(0.15, 2.25, 0.0),
    )


def _bedroom() -> Room:
    return Room(
        name="bedroom",
        size_m=(4.2, 3.6, 2.5),
        walls={w: MATERIALS["painted_wall"] for w in _WALL_SIDES},
        floor=MATERIALS["wood_floor"],
        furniture=(
            _box("bed", "bed", (2.1, 1.0, 0.0), (4.15, 2.6, 0.55), "mattress", 0.55),
            _box("wardrobe", "wardrobe", (0.1, 3.0, 0.0), (1.9, 3.58, 2.1), "wood"),
            _box("nightstand", "cabinet", (3.65, 2.65, 0.0), (4.15, 3.1, 0.55), "wood"),
            _box("chair", "chair", (0.4, 0.3, 0.0), (0.85, 0.75, 0.9), "wood", 0.45),
        ),
        openings=(Opening("window", "y0", 2.4, 3.8, 0.9, 2.2, MATERIALS["glass"]),),
        radar_pose_xy_yaw=(0.15, 1.8, 0.0),
    )


def _kitchen() -> Room:
    return Room(
        name="kitchen",
        size_m=(4.0, 3.5, 2.5),
        walls={w: MATERIALS["painted_wall"] for w in _WALL_SIDES},
        floor=MATERIALS["tile_floor"],
        furniture=(
            _box("fridge", "fridge", (3.3, 2.8, 0.0), (3.95, 3.45, 1.85), "metal"),
            _box("counter", "counter", (0.6, 2.85, 0.0), (3.2, 3.45, 0.9), "wood"),
            _box("table", "table", (1.4, 1.0, 0.0), (2.6, 1.8, 0.75), "wood"),
            _box("chair_1", "chair", (1.75, 0.45, 0.0), (2.2, 0.9, 0.9), "wood", 0.45),
            _box("chair_2", "chair", (1.75, 1.9, 0.0), (2.2, 2.35, 0.9), "wood", 0.45),
        ),
        openings=(Opening("window", "y0", 2.6, 3.6, 1.0, 2.1, MATERIALS["glass"]),),
        radar_pose_xy_yaw=(0.15, 1.5, 0.0),
    )


def _bathroom() -> Room:
    return Room(
        name="bathroom",
        size_m=(2.8, 2.2, 2.4),
        walls={w: MATERIALS["tile_wall"] for w in _WALL_SIDES},
        floor=MATERIALS["tile_floor"],
        furniture=(
            _box("bathtub", "bathtub", (1.1, 1.45, 0.0), (2.75, 2.15, 0.55), "ceramic"),
            _box("toilet", "toilet", (2.25, 0.1, 0.0), (2.7, 0.75, 0.75), "ceramic", 0.42),
            _box("sink_cabinet", "cabinet", (0.9, 0.05, 0.0), (1.6, 0.5, 0.85), "wood"),
        ),
        radar_pose_xy_yaw=(0.15, 1.0, 0.0),
    )


def _corridor() -> Room:
    return Room(
        name="corridor",
        size_m=(6.0, 1.5, 2.5),
        walls={w: MATERIALS["painted_wall"] for w in _WALL_SIDES},
        floor=MATERIALS["tile_floor"],
        furniture=(_box("shoe_cabinet", "cabinet", (2.0, 1.15, 0.0), (3.2, 1.48, 1.0), "wood"),),
        openings=(Opening("door", "y0", 3.8, 4.7, 0.0, 2.1, MATERIALS["wood"]),),
        radar_pose_xy_yaw=(0.15, 0.75, 0.0),
    )


_BUILDERS = {
    "living_room": _living_room,
    "bedroom": _bedroom,
    "kitchen": _kitchen,
    "bathroom": _bathroom,
    "corridor": _corridor,
}
#: Names accepted by ``make_room``.
ROOM_NAMES: tuple[str, ...] = tuple(_BUILDERS)


def _jitter_box(b: Box, room_size: tuple[float, float, float], rng: np.random.Generator) -> Box:
    """Shift a box by up to 0.15 m in x and y, kept inside the room."""
    lo = np.asarray(b.min_m)
    hi = np.asarray(b.max_m)
    shift = rng.uniform(-0.15, 0.15, size=2)
    shift = np.clip(shift, -lo[:2], np.asarray(room_size[:2]) - hi[:2])
    new_lo = (float(lo[0] + shift[0]), float(lo[1] + shift[1]), float(lo[2]))
    new_hi = (float(hi[0] + shift[0]), float(hi[1] + shift[1]), float(hi[2]))
    return Box(b.name, b.kind, new_lo, new_hi, b.material.sampled(rng), b.surface_z_m)


def make_room(name: str, rng: np.random.Generator | None = None) -> Room:
    """One of the standard furnished rooms.

    Parameters
    ----------
    name
        One of ``ROOM_NAMES``: ``living_room`` (sofa, armchair, coffee table, TV cabinet and
        TV, glass door), ``bedroom`` (bed, wardrobe, nightstand, chair, window), ``kitchen``
        (metal fridge, counter, table, two chairs, window), ``bathroom`` (tiled, bathtub,
        toilet, sink cabinet), ``corridor`` (narrow, shoe cabinet, door).
    rng
        ``None`` gives the nominal room. A generator samples every material inside its range
        (wall reflectivity included) and shifts furniture by up to 0.15 m.

    Raises
    ------
    ConfigError
        For an unknown name (the message lists the allowed ones).
    """
    try:
        builder = _BUILDERS[name]
    except KeyError:
        raise ConfigError(f"unknown room '{name}'; allowed: {', '.join(ROOM_NAMES)}") from None
    room = builder()
    if rng is None:
        return room
    return Room(
        name=room.name,
        size_m=room.size_m,
        walls={side: m.sampled(rng) for side, m in room.walls.items()},
        floor=room.floor.sampled(rng),
        furniture=tuple(_jitter_box(b, room.size_m, rng) for b in room.furniture),
        openings=tuple(replace(o, material=o.material.sampled(rng)) for o in room.openings),
        ceiling=None if room.ceiling is None else room.ceiling.sampled(rng),
        radar_pose_xy_yaw=room.radar_pose_xy_yaw,
    )
