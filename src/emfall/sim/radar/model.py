"""Detection-level model of a TI IWR6843ISK running 3D People Tracking.

Scatterers (world frame) → detections (sensor frame {S}), one frame at a time:

1. Transform positions and velocities relative to the antenna into {S}; TI spherical
   coordinates (``emfall.geometry``): range, azimuth (+ toward +x), elevation (+ up).
2. Radar equation with one calibration constant: mean SNR
   ``snr_reference_db + 10 log10(rcs) − 40 log10(R) − extra_loss_db − pattern_loss``
   (``extra_loss_db`` is the two-way occlusion loss; the antenna pattern costs
   ``fov_edge_loss_db`` at each FOV edge, quadratic in angle). Candidates whose mean SNR is
   ``PRUNE_MARGIN_DB`` (20 dB) under the threshold are dropped first (they cannot be
   detected; this keeps the model fast).
3. Field of view: candidates beyond ±``azimuth_fov_deg`` are dropped (the angle FFT has no
   bins there). Elevation is NOT a hard cut: targets above or below the elevation FOV are
   still detected (weakened by the pattern) but their reported elevation is clipped at
   ±``elevation_fov_deg``, as the 3DPT elevation search is limited by ``fovCfg``
   (calibration.md G: "Point elevations are clipped at the configured elevation FOV").
4. Fluctuation: the linear power is multiplied by an Exp(1) draw per candidate (Swerling-1
   per scatterer), and every object (people, pets, their ghosts) fades as a whole by a
   log-normal ``object_fading_db`` per frame, which gives the empty frames of real data.
5. Radial Doppler ``(v_point − v_radar) · û`` wrapped into ±``max_velocity_mps``; static
   clutter removal weakens slow targets (``1 − sinc²`` of their speed in Doppler bins;
   ``static_removal = "hard"``: drops ``|v| < static_removal_bins × doppler_resolution_mps``).
   The ``"minor_motion"`` profile (TI's low-power and pose-and-fall firmwares) removes
   clutter over ``minor_motion_frames`` frames, i.e. on a finer speed grid, so still and
   lying people keep points.
6. CFAR-like threshold at ``detection_threshold_db``.
7. Cell merging: candidates in the same range bin × Doppler bin × azimuth cell × elevation
   cell (angle cells uniform in sine, as FFT bins are) collapse to the strongest
   ``detections_per_cell``. This is what makes real clouds sparse.
8. Measurement: range = bin centre + Gaussian noise (``range_noise_bins``); Doppler = bin
   centre (on the ISK grid, never below one bin after clutter removal); azimuth + Gaussian
   noise ``azimuth_noise_deg / cos(az)`` (worse at the FOV edges); elevation + a bias
   ``elevation_bias_deg_per_m × R`` (low targets read high far away) + large Gaussian noise,
   clipped to the elevation FOV. The points of an upright person also read
   ``upright_bias_m`` higher (an empirical calibration to tables D, E and H, ``upright_bias``),
   as an elevation offset before the clip.
9. Cap at ``max_points`` keeping the strongest.

Per point: SNR in dB; the noise field is NaN (3DPT TLV 1020 has none) unless
``report_noise`` is set (then ``noise_floor_db``); ``track_id`` −1.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from emfall.config import SimRadarConfig
from emfall.errors import ConfigError
from emfall.geometry import spherical_to_cartesian
from emfall.sim.radar.scatterers import ObjectKind, Scatterers
from emfall.sim.scenes.truth import LABEL_DTYPE
from emfall.types import POINT_DTYPE

__all__ = [
    "AZIMUTH_NOISE_COS_FLOOR",
    "DROPOUT_DEPTH_DB",
    "PREBUILD_PRUNE_MARGIN_DB",
    "PRUNE_MARGIN_DB",
    "UPRIGHT_RAMP_M",
    "RadarModel",
    "merge_detections",
    "min_detectable_rcs_r4",
    "upright_bias",
]

F64 = NDArray[np.float64]

#: Candidates whose mean SNR lies this far below the detection threshold are dropped by
#: ``RadarModel.detect`` before the random draws: they cannot be detected. The Exp(1) power
#: fluctuation exceeds +12 dB over its mean with probability exp(-10^1.2) = 1.3e-7, and the
#: whole-object fade adds up to +8 dB (3.2 sigma of the default ``object_fading_db``,
#: 2.5 dB): 20 dB.
PRUNE_MARGIN_DB = 20.0
#: The cheaper margin at which ``MultipathModel`` and ``ClutterField`` skip ghosts and clutter
#: scatterers before building them (through ``min_detectable_rcs_r4``): it covers the Exp(1)
#: fluctuation of one scatterer (+12 dB: probability 1.3e-7) but neither the object fade nor
#: the power a cell sums. A speed choice, measured: building them down to the 20 dB of
#: ``PRUNE_MARGIN_DB`` made ``emfall sim calibrate --quick`` about 20 % slower (user CPU
#: 19.6 -> 23.8 s) and moved every table-A statistic only within its run-to-run noise.
PREBUILD_PRUNE_MARGIN_DB = 12.0
#: Depth of an object drop-out (dB): deep enough that the object leaves no point in that
#: frame (its mean SNR at 1-7 m sits 3-10 dB above the threshold, calibration.md A), which is
#: what the real clouds' empty frames look like (23 % while walking). Set with
#: ``object_dropout_prob`` in the calibration sweep (docs/calibration.md).
DROPOUT_DEPTH_DB = 20.0
#: Floor of the cosine in the azimuth noise ``azimuth_noise_deg / cos(az)``: the angle
#: FFT's beam widens as 1/cos(az) toward the FOV edge; the floor (cos 72.5 deg, beyond the
#: 60 deg FOV) only guards the division for candidates at the edge.
AZIMUTH_NOISE_COS_FLOOR = 0.3
#: Candidates closer than this to the antenna are ignored (m).
MIN_RANGE_M = 0.05
#: Height (m) over which the upright bias ramps in above ``upright_top_m``.
UPRIGHT_RAMP_M = 0.3


def min_detectable_rcs_r4(cfg: SimRadarConfig) -> float:
    """Linear ``rcs / R⁴`` (m² / m⁴) below which a scatterer cannot reach the threshold.

    From the radar equation of ``RadarModel.mean_snr_db`` without losses, at
    ``PREBUILD_PRUNE_MARGIN_DB`` under ``detection_threshold_db``: the bound
    ``MultipathModel`` and ``ClutterField`` use to skip candidates before building them.
    """
    return float(
        10.0
        ** ((cfg.detection_threshold_db - PREBUILD_PRUNE_MARGIN_DB - cfg.snr_reference_db) / 10.0)
    )


def upright_bias(cfg: SimRadarConfig, scatterers_w: Scatterers, chosen: NDArray[np.intp]) -> F64:
    """Height offset (m) of the detections from candidates ``chosen`` of ``scatterers_w``.

    An empirical calibration, not a mechanism: real clouds read an upright person far above
    the height of the body's reflecting area (standing 1.66 m in table D, 1.46 m before the
    fall in table H, tracker 1.76 m in table E; the simulated scatterers that reach the
    cloud sit at 0.9-1.0 m), while a lying person reads at their height (D: 0.22 m). Every
    point of a person whose highest scatterer (world z, above the floor) is at least
    ``upright_top_m + UPRIGHT_RAMP_M`` reads ``upright_bias_m`` higher; the bias ramps in
    linearly from ``upright_top_m`` (a seated person's head), so it fades as a person goes
    down. Pets, ghosts and clutter get none.
    """
    out = np.zeros(chosen.size)
    if cfg.upright_bias_m <= 0.0 or chosen.size == 0:
        return out
    person = scatterers_w.kind == ObjectKind.PERSON
    src_person = person[chosen]
    if not src_person.any():
        return out
    oid = scatterers_w.object_id
    z = scatterers_w.position_w[:, 2]
    for o in np.unique(oid[chosen[src_person]]):
        top = float(z[person & (oid == o)].max())
        w = min(max((top - cfg.upright_top_m) / UPRIGHT_RAMP_M, 0.0), 1.0)
        if w > 0.0:
            out[src_person & (oid[chosen] == o)] = cfg.upright_bias_m * w
    return out


def merge_detections(
    points_a: NDArray[np.void],
    labels_a: NDArray[np.void],
    points_b: NDArray[np.void],
    labels_b: NDArray[np.void],
    max_points: int,
) -> tuple[NDArray[np.void], NDArray[np.void]]:
    """Concatenate two detection lists and cap at ``max_points`` keeping the strongest."""
    points = np.concatenate([points_a, points_b])
    labels = np.concatenate([labels_a, labels_b])
    if points.shape[0] > max_points:
        keep = np.sort(np.argpartition(-points["snr"], max_points - 1)[:max_points])
        points, labels = points[keep], labels[keep]
    return points, labels


class RadarModel:
    """The IWR6843ISK 3D People Tracking detection chain (see the module docstring).

    Parameters
    ----------
    cfg
        ``SimRadarConfig``; the calibration knobs are ``snr_reference_db`` and
        ``detection_threshold_db``.
    """

    def __init__(self, cfg: SimRadarConfig) -> None:
        if not isinstance(cfg, SimRadarConfig):
            raise ConfigError(f"RadarModel needs a SimRadarConfig; got {type(cfg).__name__}")
        self.cfg = cfg
        self._az_fov = np.deg2rad(cfg.azimuth_fov_deg)
        self._el_fov = np.deg2rad(cfg.elevation_fov_deg)
        self._sin_az_cell = np.sin(np.deg2rad(cfg.azimuth_cell_deg))
        self._sin_el_cell = np.sin(np.deg2rad(min(cfg.elevation_cell_deg, 89.0)))
        self._n_doppler = max(2, round(2.0 * cfg.max_velocity_mps / cfg.doppler_resolution_mps))
        # Cell key strides: every index is shifted to start at 0 and packed in its own exact
        # span, so no two cells share a key (angle indices from sines in [-1, 1]).
        self._az_lo = int(np.floor(-1.0 / self._sin_az_cell))
        self._n_az = int(np.floor(1.0 / self._sin_az_cell)) - self._az_lo + 1
        self._el_lo = int(np.floor(-1.0 / self._sin_el_cell))
        self._n_el = int(np.floor(1.0 / self._sin_el_cell)) - self._el_lo + 1
        n_range = int(np.rint(cfg.max_range_m / cfg.range_resolution_m)) + 1
        n_cells = float(n_range) * self._n_doppler * self._n_az * self._n_el
        if n_cells >= 2.0**62:
            raise ConfigError(
                f"sim.radar: {n_cells:.3g} range x Doppler x azimuth x elevation cells do not "
                "fit the 63-bit cell key; coarsen range_resolution_m, doppler_resolution_mps, "
                "azimuth_cell_deg or elevation_cell_deg"
            )
        self._min_abs_doppler = cfg.static_removal_bins * cfg.doppler_resolution_mps
        self._az_noise = np.deg2rad(cfg.azimuth_noise_deg)
        self._el_noise = np.deg2rad(cfg.elevation_noise_deg)
        self._el_bias = np.deg2rad(cfg.elevation_bias_deg_per_m)
        # Radial-speed resolution of static clutter removal: one Doppler bin on 3DPT; the
        # minor-motion chain integrates minor_motion_frames frames, so it resolves (and
        # keeps) speeds that many times slower.
        self._removal_resolution_mps = cfg.doppler_resolution_mps / (
            cfg.minor_motion_frames if cfg.profile == "minor_motion" else 1
        )

    @property
    def num_doppler_bins(self) -> int:
        """Doppler bins across ±max_velocity_mps (index range −n/2 … n/2 − 1)."""
        return self._n_doppler

    def wrap_doppler(self, doppler_mps: ArrayLike) -> F64:
        """Wrap radial speeds into the unambiguous interval [−v_max, v_max)."""
        vmax = self.cfg.max_velocity_mps
        out: F64 = np.mod(np.asarray(doppler_mps, dtype=np.float64) + vmax, 2.0 * vmax) - vmax
        return out

    def detect(
        self,
        scatterers_w: Scatterers,
        T_WS: ArrayLike,
        v_sensor_w: ArrayLike,
        rng: np.random.Generator,
        *,
        extra_loss_db: ArrayLike | None = None,
    ) -> tuple[NDArray[np.void], NDArray[np.void]]:
        """Detections of one frame (the steps of the module docstring, in order).

        Parameters
        ----------
        scatterers_w
            ``N`` scatterers, world frame {W}.
        T_WS
            ``(4, 4)`` sensor {S} → world {W} at this frame.
        v_sensor_w
            ``(3,)`` velocity of the antenna in the world frame (m/s).
        rng
            Source of the fluctuation and measurement noise.
        extra_loss_db
            ``(N,)`` two-way extra loss per scatterer (occlusion, ghost paths), dB; ``None``
            for none.

        Returns
        -------
        points
            ``(M,)`` ``POINT_DTYPE`` in the sensor frame {S}, ``M <= max_points``.
        labels
            ``(M,)`` ``LABEL_DTYPE`` aligned with ``points``.
        """
        T = np.asarray(T_WS, dtype=np.float64)
        R = T[:3, :3]
        n_in = len(scatterers_w)
        loss_all = None
        if extra_loss_db is not None:
            loss_all = np.asarray(extra_loss_db, dtype=np.float64).reshape(-1)
            if loss_all.shape[0] != n_in:
                raise ValueError(
                    f"extra_loss_db must have one value per scatterer ({n_in}); "
                    f"got {loss_all.shape[0]}"
                )
        if n_in == 0:
            return _no_detections()

        # 1-2: sensor frame, range, mean SNR; prune what cannot be detected.
        p_s = (scatterers_w.position_w - T[:3, 3]) @ R
        r = np.sqrt(np.einsum("ij,ij->i", p_s, p_s))
        mean_snr = self.mean_snr_db(scatterers_w.rcs_m2, r, loss_all)
        idx = np.flatnonzero(self._detectable(p_s, r, mean_snr))
        if idx.size == 0:
            return _no_detections()
        p_s, r, mean_snr = p_s[idx], r[idx], mean_snr[idx]

        # 3: field of view and antenna pattern; 4: per-object fading.
        az, el, sin_el = _angles(p_s, r)
        in_fov = np.abs(az) <= self._az_fov
        mean_snr = mean_snr - self._pattern_loss_db(az, el)
        if self.cfg.object_fading_db > 0.0:
            mean_snr = self._fade_objects(mean_snr, scatterers_w.object_id[idx], rng)

        # 5: radial Doppler relative to the moving antenna, wrapped; clutter removal.
        v_s = (scatterers_w.velocity_w[idx] - np.asarray(v_sensor_w, dtype=np.float64)) @ R
        dop = self.wrap_doppler(np.einsum("ij,ij->i", v_s, p_s) / r)
        mean_snr, moving = self._remove_static_clutter(mean_snr, dop)
        live = np.flatnonzero(in_fov & moving)
        if live.size == 0:
            return _no_detections()
        idx, r, az, el, sin_el, mean_snr, dop = (
            idx[live],
            r[live],
            az[live],
            el[live],
            sin_el[live],
            mean_snr[live],
            dop[live],
        )

        # 6-7: threshold and cells.
        rbin, dbin, key = self._cells(r, dop, az, sin_el)
        if self.cfg.cell_integration:
            chosen, snr = self._detect_integrated_cells(key, mean_snr, rng)
        else:
            chosen, snr = self._detect_per_scatterer(key, mean_snr, rng)
        if chosen.size == 0:
            return _no_detections()
        # 9 (early): cap at max_points, strongest kept, cell order kept.
        chosen = _strongest(chosen, snr[chosen], self.cfg.max_points)

        # 8: measurement on the ISK grid plus noise.
        src = idx[chosen]
        el_c = el[chosen]
        lift_m = upright_bias(self.cfg, scatterers_w, src)
        if lift_m.any():
            el_c = el_c + np.arctan2(lift_m, r[chosen])
        points = self._measure(
            rbin[chosen], dbin[chosen], r[chosen], az[chosen], el_c, dop[chosen], rng
        )
        points["snr"] = snr[chosen]
        labels = np.zeros(chosen.size, dtype=LABEL_DTYPE)
        labels["object_id"] = scatterers_w.object_id[src]
        labels["kind"] = scatterers_w.kind[src]
        labels["part"] = scatterers_w.part[src]
        return points, labels

    # ------------------------------------------------------------------ the named steps

    def mean_snr_db(self, rcs_m2: F64, r_m: F64, extra_loss_db: F64 | None = None) -> F64:
        """Mean SNR (dB) of scatterers of ``rcs_m2`` at range ``r_m``, before angle and fading.

        The radar equation with one calibration constant, ``snr_reference_db + 10 log10(rcs)
        − 40 log10(R)`` (two-way spreading R⁻⁴), minus the two-way ``extra_loss_db``
        (occlusion, ghost paths), minus the near-range noise term when
        ``near_noise_range_m > 0``: ``10 log10(1 + (R_n / R)^k)`` models a CFAR noise floor
        that rises toward the radar (TX leakage, phase-noise skirts of close clutter,
        range-dependent CFAR thresholds), so detections stay just above threshold at every
        range as in real 3DPT clouds (calibration.md A: SNR flat from 0.3 to 7 m).
        """
        cfg = self.cfg
        with np.errstate(divide="ignore"):
            mean_snr: F64 = cfg.snr_reference_db + 10.0 * np.log10(rcs_m2) - 40.0 * np.log10(r_m)
        if extra_loss_db is not None:
            mean_snr -= extra_loss_db
        if cfg.near_noise_range_m > 0.0:
            with np.errstate(divide="ignore"):
                mean_snr -= 10.0 * np.log10(
                    1.0
                    + (cfg.near_noise_range_m / np.maximum(r_m, 1e-3)) ** cfg.near_noise_exponent
                )
        return mean_snr

    def _detectable(self, p_s: F64, r: F64, mean_snr: F64) -> NDArray[np.bool_]:
        """Candidates that can be detected at all: in front of the antenna (y > 0 in {S}),
        within ``MIN_RANGE_M`` … ``max_range_m``, and with a mean SNR no more than
        ``PRUNE_MARGIN_DB`` under the threshold (the fluctuation cannot lift them further).
        """
        cfg = self.cfg
        ok: NDArray[np.bool_] = (
            (r > MIN_RANGE_M)
            & (r <= cfg.max_range_m)
            & (mean_snr > cfg.detection_threshold_db - PRUNE_MARGIN_DB)
            & (p_s[:, 1] > 0.0)
        )
        return ok

    def _pattern_loss_db(self, az: F64, el: F64) -> F64:
        """Two-way antenna pattern loss (dB): ``fov_edge_loss_db`` at each FOV edge, quadratic
        in angle (a parabolic fit of the main lobe), the azimuth and elevation terms added."""
        loss: F64 = self.cfg.fov_edge_loss_db * (
            (az / self._az_fov) ** 2 + (el / self._el_fov) ** 2
        )
        return loss

    def _fade_objects(
        self, mean_snr: F64, object_id: NDArray[np.int32], rng: np.random.Generator
    ) -> F64:
        """Whole-object fading: every object (a person, a pet, their ghosts share the id)
        fades by one log-normal ``object_fading_db`` draw per frame, and with probability
        ``object_dropout_prob`` drops out by ``DROPOUT_DEPTH_DB`` (a frame without its points,
        as in real clouds). Scatterers without an object (id < 0) do not fade.
        """
        cfg = self.cfg
        objects = object_id >= 0
        if not objects.any():
            return mean_snr
        uniq, inverse = np.unique(object_id[objects], return_inverse=True)
        fade = rng.normal(0.0, cfg.object_fading_db, uniq.size)
        if cfg.object_dropout_prob > 0.0:
            fade -= np.where(rng.random(uniq.size) < cfg.object_dropout_prob, DROPOUT_DEPTH_DB, 0.0)
        mean_snr[objects] += fade[inverse]
        return mean_snr

    def _remove_static_clutter(self, mean_snr: F64, dop: F64) -> tuple[F64, NDArray[np.bool_]]:
        """Static clutter removal: ``(mean SNR after it, which candidates survive)``.

        ``"mean"`` (TI's ``clutterRemoval``): each range bin's mean over the chirps of a frame
        is subtracted, which leaves ``1 − sinc²(δ)`` of the power of a target moving ``δ``
        Doppler bins (all of it from one bin on): slow micro-motion is weakened, not cut.
        Otherwise a hard cut: ``|v| < static_removal_bins`` Doppler bins are removed.
        On the ``"minor_motion"`` profile the mean is taken over ``minor_motion_frames``
        frames, so ``δ`` counts bins that many times finer: breathing (≈ 8 mm/s) and small
        limb movements survive, as on TI's minor-motion detection.
        """
        cfg = self.cfg
        if cfg.static_removal == "mean":
            delta = np.abs(dop) / self._removal_resolution_mps
            residual = np.where(delta < 1.0, 1.0 - np.sinc(delta) ** 2, 1.0)
            with np.errstate(divide="ignore"):
                mean_snr = mean_snr + 10.0 * np.log10(residual)
            moving: NDArray[np.bool_] = residual > 0.0
        else:
            moving = np.abs(dop) >= self._min_abs_doppler * (
                self._removal_resolution_mps / cfg.doppler_resolution_mps
            )
        return mean_snr, moving

    def _cells(
        self, r: F64, dop: F64, az: F64, sin_el: F64
    ) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.int64]]:
        """``(range bin, Doppler bin, cell key)`` of each candidate.

        A cell is range bin × Doppler bin × azimuth cell × elevation cell, the angle cells
        uniform in sine as FFT bins are; the key packs the four indices into one integer,
        each in its own exact span (checked to fit 63 bits at construction), so keys sort
        like ``(range, Doppler, azimuth, elevation)`` and two cells never share one.
        """
        cfg = self.cfg
        rbin = np.rint(r / cfg.range_resolution_m).astype(np.int64)
        half = self._n_doppler // 2
        dbin = (np.rint(dop / cfg.doppler_resolution_mps).astype(np.int64) + half) % (
            self._n_doppler
        ) - half
        abin = np.floor(np.sin(az) / self._sin_az_cell).astype(np.int64)
        ebin = np.floor(sin_el / self._sin_el_cell).astype(np.int64)
        key = ((rbin * self._n_doppler + (dbin + half)) * self._n_az + (abin - self._az_lo)) * (
            self._n_el
        ) + (ebin - self._el_lo)
        return rbin, dbin, key

    def _detect_integrated_cells(
        self, key: NDArray[np.int64], mean_snr: F64, rng: np.random.Generator
    ) -> tuple[NDArray[np.intp], F64]:
        """``cell_integration`` detection: ``(chosen candidates, SNR per candidate)``.

        Scatterers sharing a cell add up with random phases: the cell power is the sum of
        their mean powers times one Exp(1) draw (Swerling 1 on the cell), thresholded at
        ``detection_threshold_db``; a detected cell takes the geometry of its strongest
        contributor. This, not per-scatterer thresholds, sets how point counts fall with
        range: far away one angle cell holds more of the body.
        """
        lin = 10.0 ** (0.1 * mean_snr)
        order = np.lexsort((-lin, key))
        first = _first_of_runs(key[order])
        starts = np.flatnonzero(first)
        cell_lin = np.add.reduceat(lin[order], starts)
        cell_snr = 10.0 * np.log10(cell_lin * rng.exponential(size=starts.size) + 1e-300)
        rep = order[starts]
        passed = cell_snr >= self.cfg.detection_threshold_db
        chosen = rep[passed]
        snr = np.zeros(key.size)
        snr[chosen] = cell_snr[passed]
        return chosen, snr

    def _detect_per_scatterer(
        self, key: NDArray[np.int64], mean_snr: F64, rng: np.random.Generator
    ) -> tuple[NDArray[np.intp], F64]:
        """Per-scatterer detection: ``(chosen candidates, SNR per candidate)``.

        Each scatterer fluctuates on its own (Swerling 1: power × Exp(1)), is thresholded at
        ``detection_threshold_db``, and each cell keeps its ``detections_per_cell``
        strongest detections.
        """
        cfg = self.cfg
        snr = mean_snr + 10.0 * np.log10(rng.exponential(size=key.size) + 1e-300)
        sel = np.flatnonzero(snr >= cfg.detection_threshold_db)
        if sel.size == 0:
            return sel, snr
        order = sel[np.lexsort((-snr[sel], key[sel]))]
        first = _first_of_runs(key[order])
        if cfg.detections_per_cell == 1:
            return order[first], snr
        pos = np.arange(order.size)
        start = np.maximum.accumulate(np.where(first, pos, 0))
        return order[(pos - start) < cfg.detections_per_cell], snr

    def _measure(
        self,
        rbin: NDArray[np.int64],
        dbin: NDArray[np.int64],
        r: F64,
        az: F64,
        el: F64,
        dop: F64,
        rng: np.random.Generator,
    ) -> NDArray[np.void]:
        """Reported points (SNR left to the caller) of the detected candidates.

        Range: the bin centre plus Gaussian noise of ``range_noise_bins`` bins, never below
        half a bin. Azimuth: Gaussian noise ``azimuth_noise_deg / cos(az)`` (the angle FFT's
        beam widens as ``1 / cos``; the cosine floored at ``AZIMUTH_NOISE_COS_FLOOR``), clipped
        to the FOV. Elevation: a bias ``elevation_bias_deg_per_m × R`` plus Gaussian noise,
        clipped to the elevation FOV. Doppler: the bin centre; bin 0 was emptied by clutter
        removal, so what survives there shows in the first bin on its side (on the
        ``"minor_motion"`` profile: on the finer grid of its clutter removal, so slow points
        read a few cm/s).
        """
        cfg = self.cfg
        m = rbin.size
        r_m = rbin * cfg.range_resolution_m
        if cfg.range_noise_bins > 0.0:
            r_m = r_m + rng.normal(0.0, cfg.range_noise_bins * cfg.range_resolution_m, m)
        r_m = np.maximum(r_m, 0.5 * cfg.range_resolution_m)
        az_noise = self._az_noise / np.maximum(np.cos(az), AZIMUTH_NOISE_COS_FLOOR)
        az_m = np.clip(az + rng.normal(0.0, 1.0, m) * az_noise, -self._az_fov, self._az_fov)
        el_m = el + self._el_bias * r + rng.normal(0.0, self._el_noise, m)
        el_m = np.clip(el_m, -self._el_fov, self._el_fov)
        db = np.where(dbin == 0, np.where(dop >= 0.0, 1, -1), dbin)

        x, y, z = spherical_to_cartesian(r_m, az_m, el_m)
        points = np.zeros(m, dtype=POINT_DTYPE)
        points["x"] = x
        points["y"] = y
        points["z"] = z
        doppler = db * cfg.doppler_resolution_mps
        fine = self._removal_resolution_mps
        if fine < cfg.doppler_resolution_mps:
            slow = dbin == 0
            steps = np.maximum(np.rint(np.abs(dop[slow]) / fine), 1.0)
            doppler[slow] = np.where(dop[slow] >= 0.0, 1.0, -1.0) * steps * fine
        points["doppler"] = doppler
        points["noise"] = cfg.noise_floor_db if cfg.report_noise else np.nan
        points["track_id"] = -1
        return points


def _no_detections() -> tuple[NDArray[np.void], NDArray[np.void]]:
    """An empty frame: no points, no labels."""
    return np.zeros(0, POINT_DTYPE), np.zeros(0, LABEL_DTYPE)


def _angles(p_s: F64, r: F64) -> tuple[F64, F64, F64]:
    """``(azimuth, elevation, sin elevation)`` of sensor-frame positions at range ``r`` (TI
    convention: azimuth + toward +x from boresight +y, elevation + up)."""
    az = np.arctan2(p_s[:, 0], p_s[:, 1])
    sin_el = p_s[:, 2] / r
    return az, np.arcsin(sin_el), sin_el


def _first_of_runs(sorted_keys: NDArray[np.int64]) -> NDArray[np.bool_]:
    """True where a sorted key differs from its predecessor (the first of each cell)."""
    first = np.empty(sorted_keys.size, dtype=bool)
    first[0] = True
    np.not_equal(sorted_keys[1:], sorted_keys[:-1], out=first[1:])
    return first


def _strongest(chosen: NDArray[np.intp], snr: F64, max_points: int) -> NDArray[np.intp]:
    """``chosen`` capped at ``max_points``, keeping the strongest (``snr`` aligned with it) in
    their original order: the firmware reports at most ``max_points`` per frame."""
    if chosen.size <= max_points:
        return chosen
    top = np.argpartition(-snr, max_points - 1)[:max_points]
    return chosen[np.sort(top)]
