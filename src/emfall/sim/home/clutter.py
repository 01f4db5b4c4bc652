"""Static clutter of a room and the radar's false alarms.

Static clutter
    Walls, openings, floor and every furniture face are sampled ONCE per room on a grid of
    ``clutter_spacing_m`` (``ClutterField``). Each sample is a scatterer at rest in the world
    frame with a diffuse RCS ``σ0 · area · cos²(incidence)`` (``σ0`` from
    ``clutter_rcs_db_per_m2`` plus the material's ``backscatter_db``; back faces do not
    scatter). At rest they are removed by static clutter removal; they reach the cloud only
    through the radar's own motion — a radar moving at ``v`` sees a wall at azimuth ``θ``
    with Doppler ``−v cos θ`` (radar-facts.md §3) — and, on a fixed radar, as a small residue:
    ``clutter_residue_per_frame`` scatterers per frame (Poisson) get a radial wobble of 1–2.5
    Doppler bins (vibration, curtains, fans).

False alarms (``FalseAlarmModel``), calibration.md B
    Empty room: ≈ 3.45 points per frame (Poisson), about half at the leakage range
    (r ≈ 0.25 m, the close-range cloud of Tx→Rx coupling) and half in the last three range
    bins (≈ 7.0–7.15 m), SNR just above the threshold (≈ 5.3 dB), Doppler uniform over the
    unambiguous interval (|v| p50 ≈ 2.2 m/s), angles uniform in the field of view.
    With a person or pet in view the rate drops to ``false_alarms_active_per_frame``: the
    ISK recordings with a person (calibration.md A) show ≈ 0.15 leakage points per frame
    (3.3 % of 4.3 walking, 5.8 % of 2.7 sitting) and ≈ 0.2 stray points per frame beyond
    1 m. Whether that difference comes from the module (ISK vs AOP) or from the CFAR seeing
    a target is not known; we model it as a presence-dependent rate.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from emfall.config import SimRadarConfig
from emfall.geometry import spherical_to_cartesian
from emfall.sim.home.materials import MATERIALS
from emfall.sim.home.room import Room
from emfall.sim.radar.model import min_detectable_rcs_r4
from emfall.sim.radar.scatterers import BodyPart, ObjectKind, Scatterers
from emfall.sim.scenes.truth import LABEL_DTYPE
from emfall.types import POINT_DTYPE

__all__ = ["ClutterField", "FalseAlarmModel"]

F64 = NDArray[np.float64]

#: Clutter samples sit this far in front of their surface (m), so a ray to a visible
#: furniture face does not count the box it sits on as an occluder.
_STANDOFF_M = 0.01


def _grid(lo: float, hi: float, spacing: float) -> F64:
    n = max(1, round((hi - lo) / spacing))
    out: F64 = lo + (np.arange(n) + 0.5) * (hi - lo) / n
    return out


class ClutterField:
    """Static scatterers of one room, sampled once.

    Parameters
    ----------
    room
        The room.
    cfg
        ``clutter_spacing_m``, ``clutter_rcs_db_per_m2``, ``clutter_residue_per_frame`` and
        the SNR knobs (for pruning) are used.

    Attributes
    ----------
    position_w, normal_w
        ``(C, 3)`` sample positions (m) and outward unit normals, world frame.
    rcs_normal_m2
        ``(C,)`` RCS at normal incidence (m²).
    """

    def __init__(self, room: Room, cfg: SimRadarConfig) -> None:
        self.room = room
        self.cfg = cfg
        s = cfg.clutter_spacing_m
        pos: list[F64] = []
        nrm: list[F64] = []
        area: list[F64] = []
        bs: list[F64] = []

        def patch(
            axis: int, coord: float, side: float, lo: ArrayLike, hi: ArrayLike, bs_db: float
        ) -> None:
            a, b = ((1, 2), (0, 2), (0, 1))[axis]
            lo_a, lo_b = np.asarray(lo, dtype=np.float64)
            hi_a, hi_b = np.asarray(hi, dtype=np.float64)
            ga = _grid(lo_a, hi_a, s)
            gb = _grid(lo_b, hi_b, s)
            A, B = np.meshgrid(ga, gb, indexing="ij")
            p = np.zeros((A.size, 3))
            p[:, axis] = coord + side * _STANDOFF_M
            p[:, a] = A.ravel()
            p[:, b] = B.ravel()
            n = np.zeros((A.size, 3))
            n[:, axis] = side
            pos.append(p)
            nrm.append(n)
            cell = (hi_a - lo_a) / ga.size * (hi_b - lo_b) / gb.size
            area.append(np.full(A.size, cell))
            bs.append(np.full(A.size, bs_db))

        # Walls, openings, floor (and ceiling): the room's own reflector patches.
        refl = room.reflectors(min_furniture_reflectivity=2.0)  # excludes furniture
        opening_bs = {o.name: o.material.backscatter_db for o in room.openings}
        for k, name in enumerate(refl.name):
            if name.startswith("wall_"):
                bs_db = room.walls[name[5:7]].backscatter_db  # type: ignore[index]
            elif name == "floor":
                bs_db = room.floor.backscatter_db
            elif name == "ceiling" and room.ceiling is not None:
                bs_db = room.ceiling.backscatter_db
            else:
                bs_db = opening_bs.get(name, MATERIALS["painted_wall"].backscatter_db)
            patch(
                int(refl.axis[k]),
                float(refl.coord_m[k]),
                float(refl.side[k]),
                refl.lo_m[k],
                refl.hi_m[k],
                bs_db,
            )
        # Every furniture face but the bottom.
        for box in room.furniture:
            lo3, hi3 = np.asarray(box.min_m), np.asarray(box.max_m)
            for axis in (0, 1, 2):
                a, b = ((1, 2), (0, 2), (0, 1))[axis]
                lo2, hi2 = (lo3[a], lo3[b]), (hi3[a], hi3[b])
                bs_db = box.material.backscatter_db
                if axis != 2:
                    patch(axis, float(lo3[axis]), -1.0, lo2, hi2, bs_db)
                patch(axis, float(hi3[axis]), 1.0, lo2, hi2, bs_db)
        self.position_w: F64 = np.concatenate(pos)
        self.normal_w: F64 = np.concatenate(nrm)
        self.rcs_normal_m2: F64 = np.concatenate(area) * 10.0 ** (
            (cfg.clutter_rcs_db_per_m2 + np.concatenate(bs)) / 10.0
        )
        self._min_rcs_r4 = min_detectable_rcs_r4(cfg)

    def __len__(self) -> int:
        return int(self.rcs_normal_m2.shape[0])

    def scatterers(
        self,
        radar_w: ArrayLike,
        rng: np.random.Generator,
        *,
        residue: bool = True,
        occlusion: bool = True,
    ) -> tuple[Scatterers, F64 | None]:
        """The clutter seen from ``radar_w`` this frame, with its two-way occlusion loss.

        Parameters
        ----------
        radar_w
            ``(3,)`` antenna position (m, world frame).
        rng
            Draws the residue (which samples wobble, and how fast).
        residue
            Add the clutter-removal residue (``clutter_residue_per_frame``).
        occlusion
            Cast the occlusion rays; ``False`` returns ``None`` for ``loss_db`` (the caller
            casts them together with its own: ``2 * room.attenuation_db(radar_w, position_w)``).

        Returns
        -------
        scatterers
            Clutter scatterers (``ObjectKind.CLUTTER``, object id −1) that could be
            detected: facing the radar and strong enough. Velocity 0 except the residue.
        loss_db
            ``(M,)`` two-way occlusion loss (dB), or ``None`` without ``occlusion``.
        """
        p_r = np.asarray(radar_w, dtype=np.float64).reshape(3)
        d = p_r - self.position_w
        r2 = np.einsum("ij,ij->i", d, d)
        cos_inc = np.einsum("ij,ij->i", d, self.normal_w) / np.sqrt(np.maximum(r2, 1e-12))
        rcs = self.rcs_normal_m2 * cos_inc**2
        keep = np.flatnonzero((cos_inc > 0.0) & (rcs >= self._min_rcs_r4 * r2 * r2))
        n = keep.size
        pos = self.position_w[keep]
        vel = np.zeros((n, 3))
        if residue and n and self.cfg.clutter_residue_per_frame > 0.0:
            k = min(n, int(rng.poisson(self.cfg.clutter_residue_per_frame)))
            if k:
                pick = rng.choice(n, size=k, replace=False)
                u = -d[keep[pick]] / np.sqrt(r2[keep[pick], None])  # radar → point
                speed = (
                    rng.uniform(1.0, 2.5, k)
                    * self.cfg.doppler_resolution_mps
                    * rng.choice((-1.0, 1.0), k)
                )
                vel[pick] = speed[:, None] * u
        loss = 2.0 * self.room.attenuation_db(p_r, pos) if occlusion else None
        sc = Scatterers(
            position_w=pos,
            velocity_w=vel,
            rcs_m2=rcs[keep],
            object_id=np.full(n, -1, dtype=np.int32),
            kind=np.full(n, ObjectKind.CLUTTER, dtype=np.uint8),
            part=np.full(n, BodyPart.NONE, dtype=np.uint8),
        )
        return sc, loss


class FalseAlarmModel:
    """False-alarm points of the 3DPT chain, drawn directly in the sensor frame {S}.

    Parameters
    ----------
    cfg
        ``false_alarms_per_frame`` (empty room), ``false_alarms_active_per_frame`` (someone
        in view), ``false_alarm_leakage_share``, ``leakage_range_m``,
        ``false_alarm_snr_excess_db`` and the grid settings.
    """

    def __init__(self, cfg: SimRadarConfig) -> None:
        self.cfg = cfg
        res = cfg.range_resolution_m
        self._leak_bin = max(1, round(cfg.leakage_range_m / res))
        last = int(np.floor(cfg.max_range_m / res))
        self._far_bins = np.arange(max(self._leak_bin + 1, last - 2), last + 1)
        self._half_doppler = max(1, round(cfg.max_velocity_mps / cfg.doppler_resolution_mps))
        self._snr_scale_db = cfg.false_alarm_snr_excess_db / np.log(2.0)

    def sample(
        self, rng: np.random.Generator, *, active: bool
    ) -> tuple[NDArray[np.void], NDArray[np.void]]:
        """False alarms of one frame.

        Parameters
        ----------
        rng
            Random source.
        active
            Whether a person or pet is in view (lower rate, see the module docstring).

        Returns
        -------
        points, labels
            ``POINT_DTYPE`` (sensor frame) and ``LABEL_DTYPE`` (kind NOISE, object id −1).
        """
        cfg = self.cfg
        rate = cfg.false_alarms_active_per_frame if active else cfg.false_alarms_per_frame
        n = int(rng.poisson(rate))
        points = np.zeros(n, dtype=POINT_DTYPE)
        labels = np.zeros(n, dtype=LABEL_DTYPE)
        if n == 0:
            return points, labels
        res = cfg.range_resolution_m
        leak = rng.random(n) < cfg.false_alarm_leakage_share
        bins = np.where(leak, self._leak_bin, rng.choice(self._far_bins, n))
        r = bins * res + rng.normal(0.0, cfg.range_noise_bins * res, n)
        r = np.maximum(r, 0.5 * res)
        az = np.deg2rad(rng.uniform(-cfg.azimuth_fov_deg, cfg.azimuth_fov_deg, n))
        el = np.deg2rad(rng.uniform(-cfg.elevation_fov_deg, cfg.elevation_fov_deg, n))
        dbin = rng.integers(1, self._half_doppler + 1, n) * rng.choice((-1, 1), n)
        x, y, z = spherical_to_cartesian(r, az, el)
        points["x"] = x
        points["y"] = y
        points["z"] = z
        points["doppler"] = dbin * cfg.doppler_resolution_mps
        points["snr"] = cfg.detection_threshold_db + rng.exponential(self._snr_scale_db, n)
        points["noise"] = cfg.noise_floor_db if cfg.report_noise else np.nan
        points["track_id"] = -1
        labels["object_id"] = -1
        labels["kind"] = ObjectKind.NOISE
        labels["part"] = BodyPart.NONE
        return points, labels
