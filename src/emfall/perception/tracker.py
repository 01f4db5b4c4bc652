"""Multi-target tracker in the world frame: ids, gating, GNN association and the life cycle.

The maths lives in :mod:`emfall.perception.ekf`; this module owns the bookkeeping.

Per frame (:meth:`MultiTargetTracker.step`):

1. Predict every track to the frame time. A track without a measurement for longer than
   ``coast_after_s`` gets a zero-velocity prior (velocity decays with ``exp(−dt/τ)``, the
   position moves by the decayed velocity's integral only, and its position uncertainty grows
   slowly and is capped) so a person lying still does not drift away.
2. Gate every (track, cluster) pair by the Mahalanobis distance of the centroid innovation
   (chi-square, 3 degrees of freedom); a coasting track also accepts a cluster within
   ``reacquire_m`` horizontally (its points came back).
3. Global nearest neighbour: ``scipy.optimize.linear_sum_assignment`` on the gated distances.
4. Update assigned tracks (centroid and, as a nonlinear measurement, the mean radial
   Doppler); run eq. (5) (:mod:`emfall.perception.ghosts`) and the non-human vote
   (:mod:`emfall.perception.nonhuman`).
5. Clusters left over: next to a live track their points join that track's stack (a body
   split into two clusters); elsewhere, when they pass the screening, a tentative track is
   born.

Life cycle: ``tentative`` → ``confirmed`` (eq. 5 reaches ``s1``) → ``coasting`` (no
measurement for ``coast_after_s``) → ``deleted``. A tentative track dies when eq. (5) falls
back to zero or after ``tentative_timeout_s`` without points; a coasting track dies after
``moving_coast_s`` when it was moving when lost, after ``still_coast_s`` when it was still,
low or descending (a fallen, seated or sleeping person) and had held the human verdict long
enough to latch it (:class:`~emfall.perception.nonhuman.HumanVoter`). Ids are never reused.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import linear_sum_assignment

from emfall.perception import ekf
from emfall.perception.ghosts import GhostConfidence, mirror_ghost, single_bounce_ghost
from emfall.perception.nonhuman import HumanVoter, visible_band
from emfall.types import POINT_DTYPE, Track, TrackStatus, readonly

__all__ = ["ClusterMeasurement", "MultiTargetTracker", "TrackerParams"]

F64 = NDArray[np.float64]
_EMPTY_POINTS = readonly(np.zeros(0, dtype=POINT_DTYPE))
_BIG = 1e9


_VOID = np.dtype((np.void, POINT_DTYPE.itemsize))
#: A down (fallen) track stays within this of where it went down (m): a lying body's
#: points move with its limbs, not the body.
_DOWN_RADIUS_M = 0.4
#: ... once it has settled this long after going down (s).
_DOWN_SETTLE_S = 2.0
#: A track lost while falling settles toward this centre height (m; a body on the floor,
#: calibration.md E: the tracker's z settles at 0.30 m) with this time constant (s).
_LYING_CENTRE_M = 0.3
_SETTLE_TAU_S = 0.4
#: The single-bounce ghost score (share of frames at an older track's single-bounce spot) is a
#: running mean over this (s; a plain mean while the track is younger); at or above
#: _BOUNCE_SHARE the track is a ghost for now.
_BOUNCE_TAU_S = 1.0
_BOUNCE_SHARE = 0.5
#: Time constant (s) with which the human vote's reference point rate forgets.
_RATE_MEMORY_S = 10.0


def concat_points(parts: list[NDArray[np.void]]) -> NDArray[np.void]:
    """Concatenate ``POINT_DTYPE`` arrays as raw rows (numpy's structured concatenate
    promotes field by field and costs ~10x more), read-only."""
    out = np.concatenate([p.view(_VOID) for p in parts]).view(POINT_DTYPE)
    return readonly(out)


@dataclass(frozen=True, slots=True)
class TrackerParams:
    """Tracker settings (``PerceptionConfig`` in seconds; ``s1, s2`` in frames)."""

    accel_noise_horizontal_mps2: float = 2.0
    accel_noise_vertical_mps2: float = 4.0
    position_noise_horizontal_m: float = 0.12
    position_noise_vertical_m: float = 0.3
    doppler_noise_mps: float = 0.35
    use_doppler: bool = True
    gate_chi2: float = 16.0
    reacquire_m: float = 1.0
    birth_exclusion_m: float = 0.7
    s1: int = 7
    s2: int = 18
    coast_after_s: float = 0.3
    tentative_timeout_s: float = 0.6
    moving_coast_s: float = 2.5
    still_coast_s: float = 600.0
    still_speed_mps: float = 0.5
    coast_velocity_tau_s: float = 0.3
    stack_window_s: float = 0.6
    #: Eq. (5) counts a track as detected while its last screened cluster is this recent (s):
    #: the cluster window (a walking person's single frame is empty 23 % of the time).
    detection_window_s: float = 0.3
    height_percentile: float = 90.0
    human_min_height_m: float = 1.05
    human_min_median_m: float = 0.8
    #: Fewest points in the vote stack for a vote (fewer abstain).
    human_min_points: int = 4
    #: The vote stack: the newest frames of the track until it holds this many points ...
    human_stack_points: int = 10
    #: ... looking back at most this far (s).
    human_stack_max_s: float = 2.0
    #: Fewest votes in the voting window for a human verdict.
    human_min_votes: int = 3
    #: The vote thresholds are lowered where the field of view cuts the body, never below
    #: these (m): above the tallest pet.
    human_floor_height_m: float = 0.75
    human_floor_median_m: float = 0.45
    #: Half elevation field of view of the radar (deg, fovCfg).
    elevation_fov_deg: float = 20.0
    #: A human vote also needs the track's point rate over human_stack_max_s (points/s) to
    #: reach this, or human_min_rate_share of the densest track's rate lately (decaying over
    #: 10 s) when that is lower (a sparse cloud).
    human_min_points_per_s: float = 15.0
    human_min_rate_share: float = 0.3
    vote_window_s: float = 2.0
    vote_share: float = 0.6
    #: Latch time of the human verdict on a fixed radar, and on a robot (``on_robot``).
    human_latch_s: float = 1.0
    human_latch_robot_s: float = 1.5
    #: A track is reported human (``Track.is_human``) once its human verdict has held this
    #: long (s) or latched: a ghost or clutter blip that reads tall for a few frames is not
    #: a person.
    human_report_s: float = 0.15
    #: A latched human track whose centre is below this (m) is down (fallen, lying on the
    #: floor): its horizontal velocity is zeroed and it is anchored where it lies.
    down_centre_z_m: float = 0.5
    #: Position random walk of a coasting track (m²/s) and the cap of its position variance.
    coast_position_rate_m2ps: float = 0.002
    #: Initial velocity standard deviation of a new track (m/s).
    initial_velocity_std_mps: float = 1.0
    #: Prior standard deviation of a coasting track's velocity (m/s).
    coast_velocity_std_mps: float = 0.2
    #: A younger track this close (m, horizontal) to an older one without its own cluster is
    #: deleted as a duplicate of it.
    merge_m: float = 0.5
    #: A cluster with points within this (m) of two or more established tracks is split
    #: between them point by point.
    split_m: float = 0.45
    #: A track lost further off boresight than this (deg) or further than exit_range_m (m)
    #: left the field of view: it coasts moving_coast_s only.
    exit_azimuth_deg: float = 50.0
    exit_range_m: float = 6.5
    #: Height below which a lost track counts as low (lying, sitting): kept as still (m).
    low_height_m: float = 1.0
    #: Range tolerance (m) of the single-bounce ghost rule (with a room map; 0 = off).
    mirror_single_tolerance_m: float = 0.2


@dataclass(frozen=True, slots=True, eq=False)
class ClusterMeasurement:
    """One cluster as the tracker sees it.

    Attributes
    ----------
    centroid
        ``(3,)`` mean of this frame's points of the cluster (world, m).
    variance
        ``(3,)`` measurement variance of the centroid (m²).
    doppler
        Mean ego-compensated radial Doppler of this frame's points (m/s), NaN for none.
    points
        This frame's points of the cluster (``POINT_DTYPE``, world frame).
    window_points
        Points of the cluster over the whole cluster window (screening).
    window_snr_db
        Summed SNR (dB) over the window's points (screening).
    passes_screening
        The ghost filter's point-count / SNR screening.
    can_birth
        False for loose points collected for a coasting track (never start a track).
    """

    centroid: F64
    variance: F64
    doppler: float
    points: NDArray[np.void]
    window_points: int
    window_snr_db: float
    passes_screening: bool = True
    can_birth: bool = True


@dataclass(slots=True, eq=False)
class _Live:
    """Mutable tracker-side state of one track."""

    track_id: int
    x: F64
    P: F64
    born_s: float
    last_update_s: float
    ghost: GhostConfidence
    voter: HumanVoter
    status: TrackStatus = "tentative"
    height_m: float = math.nan
    is_human: bool = False
    still_when_lost: bool = False
    #: Where a still (fallen, seated) person was lost: until the track looks tall again it
    #: only takes measurements within reacquire_m of here, so a pet walking past cannot
    #: drag the person's track away.
    anchor: F64 | None = None
    anchor_s: float = -math.inf
    frame_points: NDArray[np.void] = field(default_factory=lambda: _EMPTY_POINTS)
    stack: deque[tuple[float, NDArray[np.void]]] = field(default_factory=deque)
    stacked: NDArray[np.void] | None = None
    #: World z of the track's points per frame over human_stack_max_s (the vote stack).
    zhist: deque[tuple[float, NDArray[np.float64]]] = field(default_factory=deque)
    zhist_points: int = 0
    #: Points per second over human_stack_max_s (or the track's age when younger).
    rate_pps: float = 0.0
    #: Lost while descending (a fall): while coasting its centre settles to the floor.
    fell: bool = False
    #: (time, horizontal speed, vz, z) of the updates of the last second.
    speeds: deque[tuple[float, float, float, float]] = field(default_factory=deque)
    was_high: bool = False
    mirror_ghost: bool = False
    #: Share of recent frames at an older track's single-bounce ghost spot, frames scored,
    #: and whether the share makes the track a ghost now.
    bounce_score: float = 0.0
    bounce_frames: int = 0
    bounce_ghost: bool = False
    last_detected_s: float = -math.inf
    duplicate: bool = False


def _mahalanobis3(
    y0: float,
    y1: float,
    y2: float,
    a: float,
    b: float,
    c: float,
    d: float,
    e: float,
    f: float,
) -> float:
    """``yᵀ S⁻¹ y`` for the symmetric ``S = [[a, b, c], [b, d, e], [c, e, f]]`` (adjugate)."""
    A = d * f - e * e
    B = c * e - b * f
    C = b * e - c * d
    det = a * A + b * B + c * C
    if det <= 0.0:
        return _BIG
    D = a * f - c * c
    E = b * c - a * e
    F = a * d - b * b
    q = A * y0 * y0 + D * y1 * y1 + F * y2 * y2 + 2.0 * (B * y0 * y1 + C * y0 * y2 + E * y1 * y2)
    return q / det


class MultiTargetTracker:
    """World-frame multi-target EKF tracker (see the module docstring)."""

    def __init__(
        self, params: TrackerParams, walls: F64 | None = None, mirror_tolerance_m: float = 0.0
    ) -> None:
        self.params = params
        self.walls = walls
        self.mirror_tolerance_m = mirror_tolerance_m
        self._tracks: list[_Live] = []
        self._next_id = 0
        self._t: float | None = None
        #: The radar rides a robot (frames come with odometry): new tracks latch after
        #: ``human_latch_robot_s`` instead of ``human_latch_s``. Set by the stage.
        self.on_robot = False
        self.births = 0
        self.deaths = 0
        self._fq: dict[float, tuple[F64, F64]] = {}
        self._T_WS: F64 | None = None
        #: Eq. (5)'s detection window now (s): the stage sets it to the cluster window it
        #: used for this frame (longer when the cloud is sparse).
        self.detection_window_s = params.detection_window_s
        #: Moving points per second of the whole cloud lately and the frame period (s): the
        #: stage sets them every frame (the human vote's rate floor scales with them).
        self.period_s = 0.055
        #: The reference point rate (points/s): the densest track's lately (decaying).
        self._max_rate_pps = 0.0

    # ------------------------------------------------------------------ state

    def reset(self) -> None:
        """Forget every track (ids keep counting up: never reused within one run)."""
        self._tracks.clear()
        self._t = None

    @property
    def num_tracks(self) -> int:
        """Live tracks."""
        return len(self._tracks)

    def reacquire_anchors(self) -> list[tuple[float, float]]:
        """Horizontal positions of the confirmed (ever) tracks: loose points near one of
        them become a weak measurement (no birth)."""
        return [(tr.x[0], tr.x[1]) for tr in self._tracks if tr.ghost.ever_confirmed]

    def apply_mirror_rule(
        self, walls: F64, sensor_xy: F64, tolerance_m: float, dt_s: float | None = None
    ) -> None:
        """Mark tracks at a multipath ghost position of a stronger track off a wall.

        "Stronger" = older (an image appears after its real target). A track at the mirror
        image (double bounce, within ``tolerance_m``) is a ghost for good: never human again.
        With ``mirror_single_tolerance_m`` > 0 a track is also scored, frame by frame (``dt_s``,
        default the frame period), for sitting where an older track's single-bounce ghost
        appears (:func:`~emfall.perception.ghosts.single_bounce_ghost`); while that share of
        its recent frames is at least one half it is a ghost: not human, and its human
        verdict's latch clock restarts (a real person walking through such a spot is human
        again once they leave it). A track that has already latched the human verdict is
        never marked: the rules run from a track's first frame, so an image is caught long
        before it could latch, while a latched person who comes to stand where an older
        track's image would be is a map error (walls given in another frame, a wall a little
        off), not a ghost.
        """
        tracks = self._tracks
        single = self.params.mirror_single_tolerance_m
        dt = self.period_s if dt_s is None else dt_s
        for a in tracks:
            if a.mirror_ghost or a.voter.latched:
                a.bounce_ghost = False
                continue
            hit = False
            for b in tracks:
                if b is a or b.born_s >= a.born_s or b.mirror_ghost or b.bounce_ghost:
                    continue
                if mirror_ghost(a.x[:2], b.x[:2], walls, sensor_xy, tolerance_m):
                    a.mirror_ghost = True
                    a.is_human = False
                    break
                if single > 0.0 and not hit:
                    hit = single_bounce_ghost(a.x[:2], b.x[:2], walls, sensor_xy, single)
            if a.mirror_ghost or single <= 0.0:
                a.bounce_ghost = False
                continue
            if a.frame_points.shape[0] == 0:
                continue  # no points of its own this frame: no evidence either way
            a.bounce_frames += 1
            w = max(1.0 / a.bounce_frames, min(1.0, dt / _BOUNCE_TAU_S))
            a.bounce_score += w * (float(hit) - a.bounce_score)
            a.bounce_ghost = a.bounce_score >= _BOUNCE_SHARE
            if a.bounce_ghost:
                a.is_human = False
                a.voter.restart()

    # ------------------------------------------------------------------ step

    def step(
        self,
        t_s: float,
        clusters: list[ClusterMeasurement],
        sensor_w: F64,
        frame_time_s: float,
        T_WS: F64 | None = None,
    ) -> tuple[Track, ...]:
        """Advance to ``t_s`` (the tracker's monotonic clock) and take this frame's clusters.

        Parameters
        ----------
        t_s
            Monotonic tracker time (s): never goes back.
        clusters
            This frame's cluster measurements (world frame).
        sensor_w
            ``(3,)`` antenna position in {W} (for the Doppler measurement).
        frame_time_s
            The frame's own timestamp, copied to ``Track.timestamp_s``.
        T_WS
            ``(4, 4)`` sensor pose: a track lost at the edge of the field of view left it
            (short coasting), one lost inside it went still (long coasting).

        Returns
        -------
        The live tracks after the frame, plus the tracks deleted in it (status ``deleted``,
        reported once).
        """
        prm = self.params
        dt = 0.0 if self._t is None else max(0.0, t_s - self._t)
        self._t = t_s
        self._T_WS = T_WS
        tracks = self._tracks
        # the reference rate: the densest track's lately, decaying with time constant
        # _RATE_MEMORY_S (a person lying still gives no points, a pet about must still be
        # compared with what the person gave)
        mr = self._max_rate_pps * math.exp(-dt / _RATE_MEMORY_S)
        for tr in tracks:
            self._predict(tr, t_s, dt)
            tr.frame_points = _EMPTY_POINTS
            if tr.rate_pps > mr:
                mr = tr.rate_pps
        self._max_rate_pps = mr
        clusters = self._split_shared(tracks, clusters)
        assigned_t, assigned_c = self._associate(tracks, clusters, t_s)
        used = [False] * len(clusters)
        for ti, ci in zip(assigned_t, assigned_c, strict=True):
            tr, cl = tracks[ti], clusters[ci]
            used[ci] = True
            self._update(tr, cl, t_s, sensor_w)
            if cl.passes_screening:
                tr.last_detected_s = t_s
        # leftovers: join a nearby live track or start a new one
        for ci, cl in enumerate(clusters):
            if used[ci]:
                continue
            near = self._nearest(tracks, cl.centroid, prm.birth_exclusion_m)
            if near is not None:
                tr = tracks[near]
                if tr.last_update_s == t_s and cl.points.shape[0]:
                    tr.frame_points = concat_points([tr.frame_points, cl.points])
                    tr.stack[-1] = (t_s, tr.frame_points)
                    tr.stacked = None
                continue
            if cl.can_birth and cl.passes_screening:
                tracks.append(self._birth(cl, t_s, sensor_w))
        self._merge_duplicates(tracks, t_s)
        removed: list[_Live] = []
        keep: list[_Live] = []
        for tr in tracks:
            if tr.duplicate:
                tr.status = "deleted"
                removed.append(tr)
                continue
            # i ∈ I_t: a screened cluster of the track within the cluster window ending now
            seen = t_s - tr.last_detected_s <= self.detection_window_s
            if not self._life(tr, seen, t_s):
                tr.status = "deleted"
                removed.append(tr)
            else:
                keep.append(tr)
        self._tracks = keep
        self.deaths += len(removed)
        if self.walls is not None and (
            self.mirror_tolerance_m > 0.0 or prm.mirror_single_tolerance_m > 0.0
        ):
            self.apply_mirror_rule(
                self.walls, sensor_w[:2], self.mirror_tolerance_m, dt if dt > 0.0 else None
            )
        out = [self._emit(tr, t_s, frame_time_s) for tr in keep]
        out.extend(self._emit(tr, t_s, frame_time_s) for tr in removed)
        return tuple(out)

    # ------------------------------------------------------------------ parts

    def _predict(self, tr: _Live, t_s: float, dt: float) -> None:
        if dt <= 0.0:
            return
        prm = self.params
        since = t_s - tr.last_update_s
        if since > prm.coast_after_s and tr.status != "tentative":
            tau = prm.coast_velocity_tau_s
            decay = math.exp(-dt / tau)
            x, P = tr.x, tr.P
            F = np.eye(6)
            F[0, 3] = F[1, 4] = F[2, 5] = tau * (1.0 - decay)
            F[3, 3] = F[4, 4] = F[5, 5] = decay
            xn = F @ x
            Pn = F @ P @ F.T
            qv = prm.coast_velocity_std_mps**2 * (1.0 - decay * decay)
            qp = prm.coast_position_rate_m2ps * dt
            Pn[0, 0] += qp
            Pn[1, 1] += qp
            Pn[2, 2] += qp
            Pn[3, 3] += qv
            Pn[4, 4] += qv
            Pn[5, 5] += qv
            cap = prm.reacquire_m * prm.reacquire_m
            for k in range(3):
                if Pn[k, k] > cap:
                    s = math.sqrt(cap / Pn[k, k])
                    Pn[k, :] *= s
                    Pn[:, k] *= s
            if tr.fell and xn[2] > _LYING_CENTRE_M:
                # lost while falling: the body went on to the floor, below the points
                # (static clutter removal takes a still body); the centre settles there
                xn[2] = _LYING_CENTRE_M + (xn[2] - _LYING_CENTRE_M) * math.exp(-dt / _SETTLE_TAU_S)
                xn[5] = 0.0
            tr.x, tr.P = xn, 0.5 * (Pn + Pn.T)
        else:
            FQ = self._fq.get(dt)
            if FQ is None:
                Q = ekf.process_noise(
                    dt, prm.accel_noise_horizontal_mps2, prm.accel_noise_vertical_mps2
                )
                FQ = (ekf.transition(dt), Q)
                if len(self._fq) > 64:
                    self._fq.clear()
                self._fq[dt] = FQ
            tr.x, tr.P = ekf.predict_with(tr.x, tr.P, FQ[0], FQ[1])

    def _associate(
        self, tracks: list[_Live], clusters: list[ClusterMeasurement], t_s: float
    ) -> tuple[list[int], list[int]]:
        nt, nc = len(tracks), len(clusters)
        if nt == 0 or nc == 0:
            return [], []
        prm = self.params
        if nt * nc <= 4:
            return self._associate_small(tracks, clusters, t_s)
        X = np.array([tr.x[:3] for tr in tracks])  # (T, 3)
        Pp = np.array([tr.P[:3, :3] for tr in tracks])  # (T, 3, 3)
        C = np.array([cl.centroid for cl in clusters])  # (C, 3)
        V = np.array([cl.variance for cl in clusters])  # (C, 3)
        Y = C[None, :, :] - X[:, None, :]  # (T, C, 3)
        S = Pp[:, None, :, :] + V[None, :, None, :] * np.eye(3)[None, None]
        Sinv = np.linalg.inv(S)
        d2 = np.einsum("tci,tcij,tcj->tc", Y, Sinv, Y)
        cost = np.where(d2 <= prm.gate_chi2, d2, _BIG)
        coasting = np.array(
            [
                tr.status == "coasting" or (t_s - tr.last_update_s) > prm.coast_after_s
                for tr in tracks
            ]
        )
        if coasting.any():
            horiz = np.hypot(Y[..., 0], Y[..., 1])
            reacq = coasting[:, None] & (horiz <= prm.reacquire_m)
            cost = np.where(reacq & (cost >= _BIG), prm.gate_chi2 + horiz, cost)
        for i, tr in enumerate(tracks):
            a = tr.anchor
            if a is not None:
                far = np.hypot(C[:, 0] - a[0], C[:, 1] - a[1]) > prm.reacquire_m
                cost[i, far] = _BIG
        if nt == 1 and nc == 1:
            return ([0], [0]) if cost[0, 0] < _BIG else ([], [])
        rows, cols = linear_sum_assignment(cost)
        ok = cost[rows, cols] < _BIG
        return rows[ok].tolist(), cols[ok].tolist()

    def _split_shared(
        self, tracks: list[_Live], clusters: list[ClusterMeasurement]
    ) -> list[ClusterMeasurement]:
        """A cluster that reaches two or more established tracks (people passing close merge
        into one cloud) is split: each point goes to the nearest of those tracks."""
        est = [tr for tr in tracks if tr.ghost.ever_confirmed]
        if len(est) < 2 or not clusters:
            return clusters
        prm = self.params
        out: list[ClusterMeasurement] = []
        for cl in clusters:
            n = int(cl.points.shape[0])
            if n < 2:
                out.append(cl)
                continue
            px = np.asarray(cl.points["x"], dtype=np.float64)
            py = np.asarray(cl.points["y"], dtype=np.float64)
            near = [
                tr
                for tr in est
                if float(np.min(np.hypot(px - tr.x[0], py - tr.x[1]))) <= prm.split_m
            ]
            if len(near) < 2:
                out.append(cl)
                continue
            T = np.array([tr.x[:2] for tr in near])
            d = np.hypot(px[:, None] - T[None, :, 0], py[:, None] - T[None, :, 1])
            owner = d.argmin(axis=1)
            for j in range(len(near)):
                sel = owner == j
                if sel.any():
                    out.append(self._sub_measurement(cl, cl.points[sel]))
        return out

    def _sub_measurement(
        self, parent: ClusterMeasurement, pts: NDArray[np.void]
    ) -> ClusterMeasurement:
        prm = self.params
        xyz = np.column_stack([pts["x"], pts["y"], pts["z"]]).astype(np.float64)
        n = xyz.shape[0]
        var = (xyz.var(axis=0) if n >= 2 else np.zeros(3)) / n
        var[0] += prm.position_noise_horizontal_m**2
        var[1] += prm.position_noise_horizontal_m**2
        var[2] += prm.position_noise_vertical_m**2
        return ClusterMeasurement(
            centroid=xyz.mean(axis=0),
            variance=var,
            doppler=float(np.mean(pts["doppler"])),
            points=readonly(pts),
            window_points=parent.window_points,
            window_snr_db=parent.window_snr_db,
            passes_screening=parent.passes_screening,
            can_birth=False,
        )

    def _merge_duplicates(self, tracks: list[_Live], t_s: float) -> None:
        """A younger, not yet latched track within ``merge_m`` of an older one that did not
        get its own cluster this frame is the same body (a cloud that split for a while):
        drop it. Two established people passing close keep both tracks."""
        r = self.params.merge_m
        if len(tracks) < 2 or r <= 0.0:
            return
        for a in tracks:
            if a.duplicate or a.last_update_s == t_s or a.voter.latched:
                continue
            for b in tracks:
                if b is a or b.duplicate or b.born_s >= a.born_s:
                    continue
                if math.hypot(a.x[0] - b.x[0], a.x[1] - b.x[1]) <= r:
                    a.duplicate = True
                    break

    def _associate_small(
        self, tracks: list[_Live], clusters: list[ClusterMeasurement], t_s: float
    ) -> tuple[list[int], list[int]]:
        """The same gating and assignment in plain floats for a handful of pairs (the
        one-person case: numpy's per-call cost dominates at this size)."""
        prm = self.params
        gate = prm.gate_chi2
        cost: list[list[float]] = []
        for tr in tracks:
            x, P = tr.x, tr.P
            coasting = tr.status == "coasting" or (t_s - tr.last_update_s) > prm.coast_after_s
            row = []
            for cl in clusters:
                c, v = cl.centroid, cl.variance
                y0, y1, y2 = c[0] - x[0], c[1] - x[1], c[2] - x[2]
                d2 = _mahalanobis3(
                    y0,
                    y1,
                    y2,
                    P[0, 0] + v[0],
                    P[0, 1],
                    P[0, 2],
                    P[1, 1] + v[1],
                    P[1, 2],
                    P[2, 2] + v[2],
                )
                a = tr.anchor
                if a is not None and math.hypot(c[0] - a[0], c[1] - a[1]) > prm.reacquire_m:
                    row.append(_BIG)
                elif d2 <= gate:
                    row.append(d2)
                elif coasting and math.hypot(y0, y1) <= prm.reacquire_m:
                    row.append(gate + math.hypot(y0, y1))
                else:
                    row.append(_BIG)
            cost.append(row)
        if len(tracks) == 1 and len(clusters) == 1:
            return ([0], [0]) if cost[0][0] < _BIG else ([], [])
        C = np.array(cost)
        rows, cols = linear_sum_assignment(C)
        ok = C[rows, cols] < _BIG
        return rows[ok].tolist(), cols[ok].tolist()

    def _update(self, tr: _Live, cl: ClusterMeasurement, t_s: float, sensor_w: F64) -> None:
        prm = self.params
        use_d = prm.use_doppler and math.isfinite(cl.doppler)
        tr.x, tr.P, _ = ekf.update(
            tr.x,
            tr.P,
            cl.centroid,
            cl.variance,
            doppler=cl.doppler if use_d else None,
            doppler_var=prm.doppler_noise_mps**2,
            sensor_w=sensor_w,
        )
        tr.last_update_s = t_s
        tr.frame_points = cl.points
        tr.fell = False
        self._stack(tr, t_s, cl.points)
        if tr.voter.latched and tr.x[2] < prm.down_centre_z_m:
            # down on the floor: a lying body does not slide (the fall's forward surge would
            # carry the track off at 1-2 m/s), and it stays where it lies until it rises
            x = tr.x.copy()
            x[3:] = 0.0
            if x[2] < 0.0:
                x[2] = 0.0
            P = tr.P.copy()
            v2 = prm.coast_velocity_std_mps**2
            P[3:, :] = 0.0
            P[:, 3:] = 0.0
            P[3, 3] = P[4, 4] = P[5, 5] = v2
            if tr.anchor is None:
                tr.anchor = x[:2].copy()
                tr.anchor_s = t_s
            elif t_s - tr.anchor_s < _DOWN_SETTLE_S:
                tr.anchor = x[:2].copy()  # still settling: the end of the fall moves it
            else:
                # points of a pet passing the lying body nudge the track, never drag it
                off = x[:2] - tr.anchor
                d = math.hypot(off[0], off[1])
                if d > _DOWN_RADIUS_M:
                    x[:2] = tr.anchor + off * (_DOWN_RADIUS_M / d)
            tr.x, tr.P = x, P
        elif (
            tr.anchor is not None
            and tr.voter.last_yes_s > tr.anchor_s
            and tr.x[2] >= prm.down_centre_z_m + 0.2
        ):
            tr.anchor = None  # tall again: the person got up
        speed = math.hypot(tr.x[3], tr.x[4])
        tr.speeds.append((t_s, speed, tr.x[5], tr.x[2]))
        while tr.speeds and tr.speeds[0][0] < t_s - 1.0:
            tr.speeds.popleft()

    def _stack(self, tr: _Live, t_s: float, points: NDArray[np.void]) -> None:
        prm = self.params
        st = tr.stack
        st.append((t_s, points))
        cutoff = t_s - prm.stack_window_s
        while st and st[0][0] < cutoff:
            st.popleft()
        tr.stacked = None
        zh = tr.zhist
        if points.shape[0]:
            zh.append((t_s, np.asarray(points["z"], dtype=np.float64)))
            tr.zhist_points += int(points.shape[0])
        cutoff = t_s - prm.human_stack_max_s
        while zh and zh[0][0] < cutoff:
            tr.zhist_points -= zh.popleft()[1].shape[0]
        span = min(prm.human_stack_max_s, t_s - tr.born_s) + self.period_s
        tr.rate_pps = tr.zhist_points / span
        if not zh:
            return
        # the vote stack: newest frames first until it holds human_stack_points points
        parts: list[NDArray[np.float64]] = []
        n = 0
        for _, z in reversed(zh):
            parts.append(z)
            n += z.shape[0]
            if n >= prm.human_stack_points:
                break
        floor = min(prm.human_min_points_per_s, prm.human_min_rate_share * self._max_rate_pps)
        z = parts[0] if len(parts) == 1 else np.concatenate(parts)
        median = vote_height = math.nan
        if n >= 3:
            k = min(n - 1, round(prm.height_percentile / 100.0 * (n - 1)))
            m = (n - 1) // 2
            part = np.partition(z, (m, k))
            vote_height = float(part[k])
            median = float(part[m])
        # Track.height_m follows the body quickly: the same percentile over the last
        # stack_window_s when that holds 3 points, else the vote stack's
        recent = self._stacked(tr)
        if recent.shape[0] >= 3:
            zr = np.asarray(recent["z"], dtype=np.float64)
            kr = min(zr.shape[0] - 1, round(prm.height_percentile / 100.0 * (zr.shape[0] - 1)))
            tr.height_m = float(np.partition(zr, kr)[kr])
        elif math.isfinite(vote_height):
            tr.height_m = vote_height
        if not math.isfinite(vote_height):
            return
        if tr.height_m >= prm.low_height_m:
            tr.was_high = True
        h_thr, m_thr = self._thresholds(tr)
        if tr.rate_pps < floor:
            # too few points for a body (a pet reads as tall as a person at range, where
            # the elevation is coarse, but gives a fraction of its points): cannot vote yes
            h_thr = math.inf
        human = tr.voter.vote(t_s, vote_height, median, n, h_thr, m_thr)
        tr.is_human = (
            human and tr.ghost.ever_confirmed and not tr.mirror_ghost and not tr.bounce_ghost
        )

    def _thresholds(self, tr: _Live) -> tuple[float, float]:
        """The vote's height and median thresholds at the track's place (m).

        The configured ones, lowered where the vertical field of view cuts a standing body
        (a low, tilted radar sees no head near it; a high one no feet). Of the part of a
        1.75 m body inside the band, the top threshold sits at 60 % of its extent and the
        median one 0.075 m under its middle: both give the configured 1.05 / 0.8 m for a
        whole body in view; never below the floors (above any pet).
        """
        prm = self.params
        T = self._T_WS
        if T is None:
            return prm.human_min_height_m, prm.human_min_median_m
        d = tr.x[:2] - T[:2, 3]
        r = math.hypot(d[0], d[1])
        tilt = -math.degrees(math.asin(max(-1.0, min(1.0, T[2, 1]))))
        lo, hi = visible_band(T[2, 3], tilt, prm.elevation_fov_deg, r)
        top = min(1.75, hi)
        bottom = max(0.0, lo)
        h_thr = max(
            prm.human_floor_height_m, min(prm.human_min_height_m, bottom + 0.6 * (top - bottom))
        )
        m_thr = max(
            prm.human_floor_median_m, min(prm.human_min_median_m, 0.5 * (bottom + top) - 0.075)
        )
        return h_thr, m_thr

    def _stacked(self, tr: _Live) -> NDArray[np.void]:
        if tr.stacked is None:
            parts = [p for _, p in tr.stack if p.shape[0]]
            if not parts:
                tr.stacked = _EMPTY_POINTS
            elif len(parts) == 1:
                tr.stacked = parts[0]
            else:
                tr.stacked = concat_points(parts)
        return tr.stacked

    def _nearest(self, tracks: list[_Live], p: F64, radius: float) -> int | None:
        best, best_d = None, radius
        for i, tr in enumerate(tracks):
            d = math.hypot(tr.x[0] - p[0], tr.x[1] - p[1])
            if d <= best_d:
                best, best_d = i, d
        return best

    def _birth(self, cl: ClusterMeasurement, t_s: float, sensor_w: F64) -> _Live:
        prm = self.params
        x = np.zeros(6)
        x[:3] = cl.centroid
        P = np.zeros((6, 6))
        P[:3, :3] = np.diag(cl.variance)
        v0 = prm.initial_velocity_std_mps**2
        P[3, 3] = P[4, 4] = P[5, 5] = v0
        if prm.use_doppler and math.isfinite(cl.doppler):
            # the radial Doppler initialises the velocity along the line of sight
            d = cl.centroid - sensor_w
            r = float(np.linalg.norm(d))
            if r > 1e-6:
                u = d / r
                x[3:] = cl.doppler * u
        tr = _Live(
            track_id=self._next_id,
            x=x,
            P=P,
            born_s=t_s,
            last_update_s=t_s,
            ghost=GhostConfidence(prm.s1, prm.s2),
            voter=HumanVoter(
                prm.human_min_height_m,
                prm.human_min_median_m,
                prm.human_min_points,
                prm.vote_window_s,
                prm.vote_share,
                prm.human_latch_robot_s if self.on_robot else prm.human_latch_s,
                prm.human_min_votes,
            ),
        )
        self._next_id += 1
        self.births += 1
        if cl.passes_screening:
            tr.last_detected_s = t_s
        tr.frame_points = cl.points
        self._stack(tr, t_s, cl.points)
        return tr

    def _life(self, tr: _Live, detected: bool, t_s: float) -> bool:
        """Eq. (5) and the status transitions; False when the track dies now."""
        prm = self.params
        tr.ghost.step(detected)
        since = t_s - tr.last_update_s
        if tr.status == "tentative":
            if tr.ghost.confirmed:
                tr.status = "confirmed"
            elif tr.ghost.is_ghost or since > prm.tentative_timeout_s:
                return False
            return True
        if since > prm.coast_after_s:
            if tr.status != "coasting":
                tr.status = "coasting"
                tr.still_when_lost = self._was_still(tr)
                tr.fell = (
                    tr.is_human
                    and tr.voter.latched
                    and bool(tr.speeds)
                    and (
                        any(vz < -0.4 for _, _, vz, _ in tr.speeds)
                        or max(z for *_, z in tr.speeds) - tr.x[2] >= 0.25
                    )
                )
                if tr.still_when_lost and tr.anchor is None:
                    tr.anchor = tr.x[:2].copy()
                    tr.anchor_s = t_s
            life = prm.still_coast_s if tr.still_when_lost else prm.moving_coast_s
            return since <= life
        tr.status = "confirmed"
        # trim the stack of a track that is seen again
        return True

    def _was_still(self, tr: _Live) -> bool:
        prm = self.params
        if not (tr.is_human and tr.voter.latched):
            return False
        T = self._T_WS
        if T is not None:
            d = tr.x[:3] - T[:3, 3]
            p = T[:3, :3].T @ d  # sensor frame: y is boresight
            az = math.degrees(math.atan2(p[0], p[1]))
            if abs(az) > prm.exit_azimuth_deg or math.hypot(p[0], p[1]) > prm.exit_range_m:
                return False
        if math.isfinite(tr.height_m) and tr.height_m < prm.low_height_m:
            return True
        if not tr.speeds:
            return True
        if any(vz < -0.5 for _, _, vz, _ in tr.speeds):
            return True  # descending when lost: a fall
        # the mean speed of the last second: a person who stood up and walked off is not
        # still although the first steps were slow
        mean = sum(speed for _, speed, _, _ in tr.speeds) / len(tr.speeds)
        return mean < prm.still_speed_mps

    def _emit(self, tr: _Live, t_s: float, frame_time_s: float) -> Track:
        st = tr.stack
        cutoff = t_s - self.params.stack_window_s
        if st and st[0][0] < cutoff:
            while st and st[0][0] < cutoff:
                st.popleft()
            tr.stacked = None
        return Track(
            track_id=tr.track_id,
            state=tr.x,  # never modified in place: every step makes new arrays
            covariance=tr.P,
            points=tr.frame_points,
            # an unlatched verdict is not carried through coasting: a short-lived split or
            # ghost must not stay "human" for seconds without points
            is_human=tr.is_human
            and (
                tr.voter.latched
                or (
                    t_s - tr.last_update_s
                    <= max(self.params.coast_after_s, self.detection_window_s)
                    and tr.voter.held_s(t_s) >= self.params.human_report_s
                )
            ),
            confidence=tr.ghost.confidence,
            age_s=t_s - tr.born_s,
            status=tr.status,
            timestamp_s=frame_time_s,
            height_m=tr.height_m,
            stacked_points=self._stacked(tr),
            time_since_update_s=t_s - tr.last_update_s,
            source="points",
        )
