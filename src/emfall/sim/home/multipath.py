"""Multipath ghosts by image sources: single and double bounce off planar reflectors.

For a reflecting plane (a wall, the floor, a glass door, the face of a metal fridge) and a
scatterer ``P`` on the same side as the radar at ``p_r``, let ``P'`` be the mirror image of
``P`` across the plane and ``Q`` the point where the segment ``p_r → P'`` meets the plane.
Ghosts exist only when ``Q`` lies inside the patch (radar-facts.md §3).

Double bounce (radar → Q → P → Q → radar)
    Path length ``2 |P' − p_r|``: the radar sees the ghost exactly at the mirror image ``P'``
    with the mirrored velocity, so its Doppler is that of the image. Amplitude × |Γ|²
    (power × |Γ|⁴).

Single bounce (radar → P → Q → radar and its reverse)
    Path length ``d1 + d2`` with ``d1 = |P − p_r|``, ``d2 = |P' − p_r|``: apparent range
    ``(d1 + d2) / 2`` and Doppler ``½ d(d1 + d2)/dt``. The echo leaves the radar along one leg
    and comes back along the other, so across the MIMO virtual array (Tx phase + Rx phase)
    the angle spectrum peaks between the two directions: we place the ghost on the
    normalised mean of the direct and image unit vectors. Amplitude × |Γ| (power × |Γ|²),
    with the exact bistatic spreading ``d1⁻² d2⁻²`` folded into the RCS. The two reciprocal
    paths have the same length and Doppler; their sum spreads over angle bins, so we count
    the power of one.

Representation: ghosts are returned as ordinary ``Scatterers`` holding **apparent** positions
and velocities — a radar at ``p_r`` moving at ``v_r`` that treats them as direct returns
computes the ghost's range, angle and Doppler. For the single bounce the apparent velocity is
``v_r + D û`` (``û`` the apparent direction, ``D`` the Doppler), valid only for that radar at
that instant. The RCS carries |Γ|, the bistatic spreading and ``ghost_extra_loss_db``; the
returned ``loss_db`` carries the two-way occlusion of the reflected legs. Ghosts keep the
source's ``object_id`` and ``part`` with ``kind = ObjectKind.GHOST``; they follow the source
deterministically, hence are persistent and track-like like real ghosts.

Ghosts are 6–20 dB weaker than the direct return for painted walls and glass, and strongest
when the person is close to the reflector (the extra path is short); closer than ~0.3 m the
ghost falls into the person's own range/angle cells and merges with it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from emfall.config import SimRadarConfig
from emfall.sim.home.room import Room
from emfall.sim.home.room_parts import Reflectors
from emfall.sim.radar.model import min_detectable_rcs_r4
from emfall.sim.radar.scatterers import ObjectKind, Scatterers

__all__ = ["GhostPaths", "GhostSet", "MultipathModel"]

F64 = NDArray[np.float64]

#: Front-to-back ratio of the ISK's patch antennas (dB, per leg; an engineering estimate).
BACK_LOBE_LOSS_DB = 25.0


@dataclass(frozen=True, slots=True, eq=False)
class GhostSet:
    """Ghost scatterers with apparent positions/velocities and their path losses.

    Attributes
    ----------
    scatterers
        ``(M,)`` ghosts (world frame, apparent position and velocity, see the module doc).
    loss_db
        ``(M,)`` two-way occlusion loss of each ghost path (dB), for ``RadarModel.detect``.
    bounces
        ``(M,)`` int8: 1 for single bounce, 2 for double bounce.
    reflector
        ``(M,)`` index into the room's ``Reflectors``.
    """

    scatterers: Scatterers
    loss_db: F64
    bounces: NDArray[np.int8]
    reflector: NDArray[np.int64]

    def __len__(self) -> int:
        return len(self.scatterers)

    @staticmethod
    def empty() -> GhostSet:
        """No ghosts."""
        return GhostSet(
            Scatterers.empty(), np.zeros(0), np.zeros(0, np.int8), np.zeros(0, np.int64)
        )


class MultipathModel:
    """Image-source ghosts of people and pets in one room.

    Parameters
    ----------
    room
        The room (its walls, floor, openings and reflective furniture faces reflect).
    cfg
        Radar model settings: ``ghost_min_reflectivity`` picks reflective furniture,
        ``ghost_extra_loss_db`` weakens every ghost, ``snr_reference_db`` and
        ``detection_threshold_db`` prune ghosts that cannot be detected.
    single_bounce, double_bounce
        Which ghosts to make.
    """

    def __init__(
        self,
        room: Room,
        cfg: SimRadarConfig,
        *,
        single_bounce: bool = True,
        double_bounce: bool = True,
    ) -> None:
        self.room = room
        self.cfg = cfg
        self.single_bounce = single_bounce
        self.double_bounce = double_bounce
        self.reflectors: Reflectors = room.reflectors(cfg.ghost_min_reflectivity)
        self._extra_gain = 10.0 ** (-cfg.ghost_extra_loss_db / 10.0)
        # Linear rcs / R^4 below which a candidate cannot reach the threshold.
        self._min_rcs_r4 = min_detectable_rcs_r4(cfg)
        other = np.array([[1, 2], [0, 2], [0, 1]], dtype=np.int64)
        self._other_axes = other[self.reflectors.axis]  # (K, 2)

    def ghosts(
        self,
        radar_w: ArrayLike,
        radar_velocity_w: ArrayLike,
        sources: Scatterers,
        *,
        direct_loss_db: ArrayLike | None = None,
        boresight_w: ArrayLike | None = None,
    ) -> GhostSet:
        """Ghosts of ``sources`` seen by a radar at ``radar_w`` moving at ``radar_velocity_w``.

        Parameters
        ----------
        radar_w
            ``(3,)`` antenna position (m, world frame).
        radar_velocity_w
            ``(3,)`` antenna velocity (m/s, world frame).
        sources
            Scatterers of people and pets (other kinds are ignored).
        direct_loss_db
            ``(len(sources),)`` one-way occlusion loss of the direct ray radar → source, when
            the caller already has it (saves a ray cast); computed otherwise.
        boresight_w
            ``(3,)`` unit boresight of the antenna in the world frame. Legs that leave or
            reach the antenna from behind (reflection point behind the antenna plane) pay
            ``BACK_LOBE_LOSS_DB`` each: the patch array's front-to-back ratio.

        Returns
        -------
        GhostSet
            Single- and double-bounce ghosts that could reach the detection threshold.
        """
        paths = self.ghost_paths(radar_w, radar_velocity_w, sources)
        if paths is None:
            return GhostSet.empty()
        return self.finish(paths, direct_loss_db=direct_loss_db, boresight_w=boresight_w)

    def ghost_paths(
        self, radar_w: ArrayLike, radar_velocity_w: ArrayLike, sources: Scatterers
    ) -> GhostPaths | None:
        """The first half of :meth:`ghosts`: the ghosts and their reflected legs, before the
        legs' occlusion is cast (``None``: no ghosts). ``GhostPaths.rays`` are those legs,
        for a caller that casts them together with its own rays (one ray cast a frame)."""
        if len(self.reflectors) == 0:
            return None
        p_r = np.asarray(radar_w, dtype=np.float64).reshape(3)
        v_r = np.asarray(radar_velocity_w, dtype=np.float64).reshape(3)
        picked = self._ghosting_sources(p_r, sources)
        if picked is None:
            return None
        src, rows = picked
        pairs = self._mirror_pairs(p_r, src)
        if pairs is None:
            return None

        out_p: list[F64] = []
        out_v: list[F64] = []
        out_rcs: list[F64] = []
        out_sel: list[NDArray[np.intp]] = []
        out_b: list[int] = []
        if self.double_bounce:
            ok, pos, vel, rcs = self._double_bounce(pairs)
            out_p.append(pos)
            out_v.append(vel)
            out_rcs.append(rcs)
            out_sel.append(ok)
            out_b.append(2)
        if self.single_bounce:
            ok, pos, vel, rcs = self._single_bounce(pairs, p_r, v_r)
            out_p.append(pos)
            out_v.append(vel)
            out_rcs.append(rcs)
            out_sel.append(ok)
            out_b.append(1)

        sel = np.concatenate(out_sel)
        if sel.size == 0:
            return None
        bounces = np.concatenate(
            [np.full(s.size, b, dtype=np.int8) for s, b in zip(out_sel, out_b, strict=True)]
        )
        src_idx = pairs.n_idx[sel]
        ghosts = Scatterers(
            position_w=np.concatenate(out_p),
            velocity_w=np.concatenate(out_v),
            rcs_m2=np.concatenate(out_rcs),
            object_id=src.object_id[src_idx],
            kind=np.full(sel.size, ObjectKind.GHOST, dtype=np.uint8),
            part=src.part[src_idx],
        )
        return GhostPaths(
            ghosts, bounces, pairs.k_idx[sel], rows[src_idx], p_r, pairs.q[sel], pairs.p[sel]
        )

    def finish(
        self,
        paths: GhostPaths,
        *,
        direct_loss_db: ArrayLike | None = None,
        boresight_w: ArrayLike | None = None,
        legs_loss_db: F64 | None = None,
    ) -> GhostSet:
        """The second half of :meth:`ghosts`: the ghosts with their path losses.

        ``legs_loss_db``: ``room.attenuation_db`` of ``paths.rays`` when the caller cast
        them; cast here otherwise. ``direct_loss_db`` and ``boresight_w`` as in ``ghosts``.
        """
        direct = None
        if direct_loss_db is not None:
            direct = np.asarray(direct_loss_db, dtype=np.float64).reshape(-1)[paths.source]
        loss = self._path_loss_db(
            paths.radar_w, paths.q, paths.p, paths.bounces, direct, boresight_w, legs_loss_db
        )
        return GhostSet(paths.ghosts, loss, paths.bounces, paths.reflector)

    # ------------------------------------------------------------------ the named steps

    def _ghosting_sources(
        self, p_r: F64, sources: Scatterers
    ) -> tuple[Scatterers, NDArray[np.intp]] | None:
        """People and pets that could make a detectable ghost, with their rows in
        ``sources``; ``None`` when there are none.

        The cheapest bound first: a ghost's path is never shorter than the direct one
        (``d2 >= d1``) and no plane reflects more than the best one, so a source whose
        ``rcs |Γ|max² / d1⁴`` cannot reach the threshold makes no detectable ghost.
        """
        keep = (sources.kind == ObjectKind.PERSON) | (sources.kind == ObjectKind.PET)
        if not keep.any():
            return None
        src = sources if keep.all() else sources.select(keep)
        rows = np.flatnonzero(keep)
        d0 = src.position_w - p_r
        d1_sq_all = np.einsum("ij,ij->i", d0, d0)
        g_max = float(self.reflectors.reflectivity.max())
        strong = src.rcs_m2 * (self._extra_gain * g_max * g_max) >= self._min_rcs_r4 * (
            d1_sq_all * d1_sq_all
        )
        if not strong.any():
            return None
        if not strong.all():
            src = src.select(strong)
            rows = rows[strong]
        return src, rows

    def _mirror_pairs(self, p_r: F64, src: Scatterers) -> _MirrorPairs | None:
        """The (reflector, source) pairs whose image can be seen, with their geometry.

        A pair exists when radar and source are on the reflecting side of the plane and the
        reflection point ``Q`` (a fraction ``t = h_radar / (h_radar + h_src)`` of the way
        from the radar to the image; mirroring keeps in-plane coordinates, so ``Q``'s are a
        blend of the radar's and the source's) lies inside the patch. Pairs too weak to be
        detected are pruned on the (K, N) grid before anything is built: the image
        distance is ``d2² = d1² + 4 h_radar h_src`` and the single bounce (power
        ``|Γ|² / (d1² d2²)``) is always at least as strong as the double (``|Γ|⁴ / d2⁴``).
        """
        refl = self.reflectors
        P, V = src.position_w, src.velocity_w
        axis, coord, side = refl.axis, refl.coord_m, refl.side
        radar_h = side * (p_r[axis] - coord)  # (K,) height of the radar above each plane
        src_h = side[:, None] * (P[:, axis].T - coord[:, None])  # (K, N)
        valid = (radar_h[:, None] > 1e-3) & (src_h > 1e-3)
        if not valid.any():
            return None
        t = radar_h[:, None] / np.where(valid, radar_h[:, None] + src_h, 1.0)  # (K, N)
        oa = self._other_axes
        q0 = p_r[oa[:, 0], None] + t * (P[:, oa[:, 0]].T - p_r[oa[:, 0], None])  # (K, N)
        q1 = p_r[oa[:, 1], None] + t * (P[:, oa[:, 1]].T - p_r[oa[:, 1], None])
        valid &= (q0 >= refl.lo_m[:, 0, None]) & (q0 <= refl.hi_m[:, 0, None])
        valid &= (q1 >= refl.lo_m[:, 1, None]) & (q1 <= refl.hi_m[:, 1, None])
        dd = P - p_r
        d1_sq = np.einsum("ij,ij->i", dd, dd)  # (N,)
        d2_sq = d1_sq[None, :] + 4.0 * radar_h[:, None] * src_h  # (K, N)
        gain = (src.rcs_m2 * self._extra_gain)[None, :] * refl.reflectivity[:, None] ** 2
        valid &= gain >= self._min_rcs_r4 * d1_sq[None, :] * d2_sq
        k_idx, n_idx = np.nonzero(valid)
        if k_idx.size == 0:
            return None

        a = axis[k_idx]
        m = np.arange(k_idx.size)
        p = P[n_idx]
        v = V[n_idx]
        p_img = p.copy()
        p_img[m, a] = 2.0 * coord[k_idx] - p[m, a]
        v_img = v.copy()
        v_img[m, a] = -v[m, a]
        d_dir = p - p_r
        d_img = p_img - p_r
        return _MirrorPairs(
            k_idx=k_idx,
            n_idx=n_idx,
            p=p,
            v=v,
            p_img=p_img,
            v_img=v_img,
            q=p_r + t[k_idx, n_idx, None] * (p_img - p_r),
            gamma=refl.reflectivity[k_idx],
            rcs=src.rcs_m2[n_idx] * self._extra_gain,
            d_dir=d_dir,
            d1=np.sqrt(np.einsum("ij,ij->i", d_dir, d_dir)),
            d_img=d_img,
            d2=np.sqrt(np.einsum("ij,ij->i", d_img, d_img)),
        )

    def _double_bounce(self, pairs: _MirrorPairs) -> tuple[NDArray[np.intp], F64, F64, F64]:
        """Double-bounce ghosts (radar → Q → P → Q → radar): ``(pairs kept, position,
        velocity, RCS)``.

        The path is ``2 |P' − p_r|``, so the ghost sits exactly at the image ``P'`` with the
        mirrored velocity; power × ``|Γ|⁴``. Pairs that cannot reach the threshold are dropped.
        """
        rcs2 = pairs.rcs * pairs.gamma**4
        ok = np.flatnonzero(rcs2 >= self._min_rcs_r4 * pairs.d2**4)
        return ok, pairs.p_img[ok], pairs.v_img[ok], rcs2[ok]

    def _single_bounce(
        self, pairs: _MirrorPairs, p_r: F64, v_r: F64
    ) -> tuple[NDArray[np.intp], F64, F64, F64]:
        """Single-bounce ghosts (radar → P → Q → radar and its reverse): ``(pairs kept,
        apparent position, apparent velocity, RCS)``.

        Apparent range ``(d1 + d2) / 2``, Doppler ``½ d(d1 + d2)/dt``; across the MIMO
        virtual array the angle spectrum peaks between the two legs, so the ghost sits on the
        normalised mean of the direct and image unit vectors. Power × ``|Γ|²`` with the exact
        bistatic spreading ``d1⁻² d2⁻²`` folded into the RCS (the radar model applies
        ``R⁻⁴`` of the apparent range). The apparent velocity ``v_r + D û`` gives that radar
        the ghost's Doppler ``D``.
        """
        d1, d2 = pairs.d1, pairs.d2
        r_app = 0.5 * (d1 + d2)
        rcs1 = pairs.rcs * pairs.gamma**2 * r_app**4 / np.maximum(d1 * d1 * d2 * d2, 1e-12)
        ok = np.flatnonzero(rcs1 >= self._min_rcs_r4 * r_app**4)
        u1 = pairs.d_dir[ok] / np.maximum(d1[ok, None], 1e-9)
        u2 = pairs.d_img[ok] / np.maximum(d2[ok, None], 1e-9)
        um = u1 + u2
        um /= np.maximum(np.linalg.norm(um, axis=1, keepdims=True), 1e-9)
        dop = 0.5 * (
            np.einsum("ij,ij->i", pairs.v[ok] - v_r, u1)
            + np.einsum("ij,ij->i", pairs.v_img[ok] - v_r, u2)
        )
        return ok, p_r + r_app[ok, None] * um, v_r + dop[:, None] * um, rcs1[ok]

    def _path_loss_db(
        self,
        p_r: F64,
        qs: F64,
        ps: F64,
        bounces: NDArray[np.int8],
        direct_one_way: F64 | None,
        boresight_w: ArrayLike | None,
        legs_att: F64 | None = None,
    ) -> F64:
        """Two-way occlusion loss (dB) of each ghost path, from one batched ray cast.

        The reflected legs radar → Q and Q → P (one way each), plus ``BACK_LOBE_LOSS_DB``
        when Q lies behind the antenna plane. A double bounce travels the reflected legs
        twice; a single bounce travels them once and the direct ray radar → P once (cast
        here unless the caller gave it).
        """
        M = qs.shape[0]
        if legs_att is not None and direct_one_way is not None:
            att = legs_att  # cast by the caller: radar -> Q, then Q -> P
            direct = direct_one_way
        elif direct_one_way is None:
            origins = np.concatenate(
                [np.broadcast_to(p_r, (M, 3)), qs, np.broadcast_to(p_r, (M, 3))]
            )
            att = self.room.attenuation_db(origins, np.concatenate([qs, ps, ps]))
            direct = att[2 * M :]
        else:
            origins = np.concatenate([np.broadcast_to(p_r, (M, 3)), qs])
            att = self.room.attenuation_db(origins, np.concatenate([qs, ps]))
            direct = direct_one_way
        legs = att[:M] + att[M : 2 * M]
        if boresight_w is not None:
            ahead = (qs - p_r) @ np.asarray(boresight_w, dtype=np.float64).reshape(3)
            legs = legs + np.where(ahead < 0.0, BACK_LOBE_LOSS_DB, 0.0)
        loss: F64 = np.where(bounces == 2, 2.0 * legs, legs + direct)
        return loss


@dataclass(frozen=True, slots=True, eq=False)
class GhostPaths:
    """Ghosts before their occlusion loss (``MultipathModel.ghost_paths``).

    ``ghosts``, ``bounces``, ``reflector`` as in ``GhostSet``; ``source`` is each ghost's
    row in the sources it came from; ``q`` the reflection points and ``p`` the source
    positions (``(M, 3)``, world) of the reflected legs radar → Q → P, from ``radar_w``.
    """

    ghosts: Scatterers
    bounces: NDArray[np.int8]
    reflector: NDArray[np.int64]
    source: NDArray[np.intp]
    radar_w: F64
    q: F64
    p: F64

    def rays(self) -> tuple[F64, F64]:
        """``(2M, 3)`` origins and targets of the legs: radar → Q, then Q → P."""
        m = self.q.shape[0]
        origins = np.concatenate([np.broadcast_to(self.radar_w, (m, 3)), self.q])
        return origins, np.concatenate([self.q, self.p])


@dataclass(frozen=True, slots=True, eq=False)
class _MirrorPairs:
    """Per visible (reflector ``k_idx``, source ``n_idx``) pair: the source ``p``/``v``, its
    image ``p_img``/``v_img``, the reflection point ``q``, the reflectivity ``gamma``, the
    source RCS with ``ghost_extra_loss_db`` applied, and the direct / image vectors and
    distances from the radar (``d_dir``, ``d1``, ``d_img``, ``d2``)."""

    k_idx: NDArray[np.intp]
    n_idx: NDArray[np.intp]
    p: F64
    v: F64
    p_img: F64
    v_img: F64
    q: F64
    gamma: F64
    rcs: F64
    d_dir: F64
    d1: F64
    d_img: F64
    d2: F64
