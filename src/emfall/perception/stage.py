"""The perception stage: one radar frame (+ odometry) in, world-frame ``Track``s out.

Per frame:

1. Odometry: the robot state (if any) joins an :class:`OdometryBuffer`; the sensor pose at
   the frame time is ``T_WS = T_WR(t) · T_RS`` (eq. 1). Without any robot state the radar is
   fixed and the world frame is the floor under the mount (``T_WR = I``).
2. Points: non-finite rows and leakage inside ``min_range_m`` are dropped (counted); the rest
   go to {W}; Doppler is ego-compensated.
3. Clustering over the frames of the last ``cluster_window_s`` (world positions, so a walking
   robot's stack stays aligned); a cluster that has points in this frame is a measurement.
   Loose points of this frame near a confirmed track become a weak measurement for it (a
   lying person's single returning point).
4. Tracking, eq. (5), non-human voting (:mod:`emfall.perception.tracker`), or, with
   ``source = "radar"``, TI's own tracks (:mod:`emfall.perception.radar_tracks`).

Bad input never raises out of :meth:`PerceptionStage.step`: it is counted in
:attr:`PerceptionStage.health` and logged once per kind.
"""

from __future__ import annotations

import logging
import math
from collections import deque
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from emfall.config import EmfallConfig, PerceptionConfig
from emfall.geometry import RadarMount
from emfall.perception.clustering import Clusterer, make_clusterer
from emfall.perception.egomotion import (
    EgoPose,
    OdometryBuffer,
    compensate_doppler,
    ransac_ego_velocity,
)
from emfall.perception.ghosts import cluster_passes_screening
from emfall.perception.radar_tracks import RadarTrackSource
from emfall.perception.tracker import ClusterMeasurement, MultiTargetTracker, TrackerParams
from emfall.types import POINT_DTYPE, RadarFrame, RobotState, Track, readonly

__all__ = ["PerceptionHealth", "PerceptionStage", "mount_of"]

log = logging.getLogger(__name__)
F64 = NDArray[np.float64]
_ITEM = POINT_DTYPE.itemsize
_EMPTY_W = np.zeros((0, 6))
_EMPTY_POINTS = readonly(np.zeros(0, dtype=POINT_DTYPE))
_FIELDS: Any = POINT_DTYPE.fields or {}
if [_FIELDS[k][1] for k in ("x", "y", "z", "doppler", "snr", "noise", "track_id")] != [
    0,
    4,
    8,
    12,
    16,
    20,
    24,
]:  # _unpack / _pack read the packed layout
    raise TypeError("POINT_DTYPE layout changed; update emfall.perception.stage._unpack")
#: Sensor speed (m/s) from which static_doppler_moving_mps applies in full.
_FULL_THRESHOLD_SPEED_MPS = 0.3
#: RANSAC ego-velocity replaces odometry with at least this many static inliers ...
_RANSAC_MIN_INLIERS = 10
#: ... when within this of the odometry's velocity (m/s); beyond, odometry is kept.
_RANSAC_MAX_DISAGREEMENT_MPS = 0.3
#: Below this odometry speed (m/s) a fit beyond _RANSAC_MAX_DISAGREEMENT_MPS is not counted
#: as odometry disagreeing: a radar standing still has removed most of the static world, so
#: such a fit is to movers (a walking person), not the sensor (simulated S5 days with a
#: following robot: below 0.05 m/s 35 of 170 checks "disagreed" by up to 7 m/s; above it 3 of
#: 939). A fit within the band is still used: while odometry reads (nearly) still the sensor
#: may move all the same (odometry error, the start or end of a step) and the static world
#: is then in the cloud; not compensating it lets that clutter onto the tracks (the walking
#: scenes of benchmarks/perception.py without such fits: false human tracks 3.4 -> 9.8 per
#: minute, MOTA 0.38 -> -0.11).
_RANSAC_MIN_ODOM_SPEED_MPS = 0.05
#: While odometry reads still (_RANSAC_MIN_ODOM_SPEED_MPS), a RANSAC fit counts only when its
#: inliers' azimuths spread at least this much (standard deviation, degrees): one body moving
#: rigidly fits a "sensor velocity" too (a person walking slower than
#: _RANSAC_MAX_DISAGREEMENT_MPS towards a still robot, the static world gone, would be
#: compensated away), but it spans a few degrees; the static scene spans the view. Simulated
#: walking scenes (benchmarks/perception.py S1-S4, radar on the following robot): of 1,772
#: fits, 88 spread under 12 deg with a median fitted speed of 0.6-1.0 m/s (movers); 1,581
#: spread over 20 deg with a median 0.2 m/s (the static scene). Not applied while odometry
#: reads motion: on the walking scenes S1-S8 that cost recall 0.889 -> 0.879 and MOTA
#: 0.380 -> 0.320 (narrow fits while starting and stopping are mostly the static scene seen
#: through a narrow sector).
_RANSAC_MIN_SPREAD_DEG = 12.0
#: Horizontal variance floor (m²) of a measurement made of loose, unclustered points.
_LOOSE_VAR_M2 = 0.4**2


def mount_of(config: EmfallConfig) -> RadarMount:
    """The ``RadarMount`` of ``[radar.mount]``."""
    m = config.radar.mount
    return RadarMount(
        height_m=m.height_m,
        azimuth_tilt_deg=m.azimuth_tilt_deg,
        elevation_tilt_deg=m.elevation_tilt_deg,
        x_m=m.x_m,
        y_m=m.y_m,
    )


@dataclass(slots=True)
class PerceptionHealth:
    """Counters of degraded input (all start at 0; ``reset`` clears them)."""

    frames: int = 0
    empty_frames: int = 0
    bad_points: int = 0
    leakage_points: int = 0
    static_points: int = 0
    time_went_back: int = 0
    repeated_timestamps: int = 0
    bad_timestamps: int = 0
    odometry_missing: int = 0
    odometry_extrapolated: int = 0
    odometry_rejected: int = 0
    bad_radar_tracks: int = 0
    #: Frames read through the radar-track source by ``source = "auto"``.
    auto_radar_frames: int = 0
    errors: int = 0
    #: Last RANSAC ego-velocity estimate minus the odometry's (m/s, sensor frame norm).
    ego_velocity_disagreement_mps: float = math.nan
    #: Frames in which the RANSAC estimate could be compared with odometry.
    ego_velocity_checks: int = 0
    #: Frames compensated with the RANSAC estimate rather than odometry.
    ego_velocity_from_points: int = 0
    #: Frames in which RANSAC and odometry disagree by more than 0.3 m/s (slip, bad odometry).
    ego_velocity_conflicts: int = 0
    _logged: set[str] = field(default_factory=set)

    def note(self, kind: str, message: str) -> None:
        """Log ``message`` the first time ``kind`` happens (the counters keep counting)."""
        if kind not in self._logged:
            self._logged.add(kind)
            log.warning("perception: %s (further cases are counted, not logged)", message)

    def as_dict(self) -> dict[str, float]:
        """Counters as a dict (for reports)."""
        return {k: float(getattr(self, k)) for k in self.__slots__ if not k.startswith("_")}


def _frames_of(seconds: float, period_s: float) -> int:
    return max(1, round(seconds / period_s))


class PerceptionStage:
    """Frame → tracks (see the module docstring).

    Parameters
    ----------
    config
        The whole configuration (``[perception]``, ``[radar]`` and ``[radar.mount]``).
    walls
        Optional room map for the mirror-image ghost rule: ``(K, 4)`` wall segments
        ``[ax, ay, bx, by]`` in the world frame (m).
    """

    def __init__(self, config: EmfallConfig, walls: F64 | None = None) -> None:
        self.config = config
        pc: PerceptionConfig = config.perception
        self.pc = pc
        self.mount = mount_of(config)
        self._T_RS = self.mount.T_RS
        self.period_s = config.radar.frame_period_s
        self.clusterer: Clusterer = make_clusterer(pc.clusterer, pc.eps_m, pc.min_samples)
        self.walls = None if walls is None else np.asarray(walls, dtype=np.float64)
        self.health = PerceptionHealth()
        self._rng = np.random.default_rng(0)
        self._build()

    def _build(self) -> None:
        pc = self.pc
        s1 = _frames_of(pc.ghost_confirm_s, self.period_s)
        s2 = max(0, round(pc.ghost_margin_s / self.period_s))
        self.params = TrackerParams(
            accel_noise_horizontal_mps2=pc.accel_noise_horizontal_mps2,
            accel_noise_vertical_mps2=pc.accel_noise_vertical_mps2,
            position_noise_horizontal_m=pc.position_noise_horizontal_m,
            position_noise_vertical_m=pc.position_noise_vertical_m,
            doppler_noise_mps=pc.doppler_noise_mps,
            use_doppler=pc.use_doppler,
            gate_chi2=pc.gate_chi2,
            reacquire_m=pc.reacquire_m,
            birth_exclusion_m=pc.birth_exclusion_m,
            s1=s1,
            s2=s2,
            coast_after_s=pc.coast_after_s,
            tentative_timeout_s=pc.tentative_timeout_s,
            moving_coast_s=pc.moving_coast_s,
            still_coast_s=pc.still_coast_s,
            still_speed_mps=pc.still_speed_mps,
            coast_velocity_tau_s=pc.coast_velocity_tau_s,
            stack_window_s=pc.stack_window_s,
            detection_window_s=pc.cluster_window_s,
            height_percentile=pc.height_percentile,
            human_min_height_m=pc.human_min_height_m,
            human_min_median_m=pc.human_min_median_m,
            human_min_points=pc.human_min_points,
            human_stack_points=pc.human_stack_points,
            human_stack_max_s=pc.human_stack_max_s,
            human_min_votes=pc.human_min_votes,
            human_floor_height_m=pc.human_floor_height_m,
            human_floor_median_m=pc.human_floor_median_m,
            human_min_points_per_s=pc.human_min_points_per_s,
            human_min_rate_share=pc.human_min_rate_share,
            elevation_fov_deg=pc.elevation_fov_deg,
            down_centre_z_m=pc.down_centre_z_m,
            vote_window_s=pc.vote_window_s,
            vote_share=pc.vote_share,
            human_latch_s=pc.human_latch_s,
            human_latch_robot_s=pc.human_latch_robot_s,
            human_report_s=pc.human_report_s,
            mirror_single_tolerance_m=pc.mirror_single_tolerance_m,
        )
        self.tracker = MultiTargetTracker(self.params, self.walls, pc.mirror_tolerance_m)
        self.radar_source = RadarTrackSource(self.params, self.walls, pc.mirror_tolerance_m)
        self.odometry = OdometryBuffer(self.mount)
        self._had_odometry = False
        self._fixed_pose = EgoPose(self._T_RS, np.zeros(3))
        self._stack: deque[tuple[float, F64, F64]] = deque()
        self._clock = 0.0
        self._last_frame_t: float | None = None
        #: Frame period the eq. (5) counts were derived with, and the last gaps seen (s).
        self._period_used_s = self.period_s
        self._gaps: deque[float] = deque(maxlen=15)
        self._gap_count = 0
        # source = "auto": reading TI's tracks now; last frame with points; first frame of the
        # current run of frames with tracks and no points (NaN: none)
        self._auto_on = False
        self._auto_last_point_t = math.nan
        self._auto_tracks_since = math.nan
        self.tracker.period_s = self.period_s

    def _observe_period(self, frame: RadarFrame, dt: float | None) -> None:
        """Re-derive eq. (5)'s ``s1, s2`` (frames) when the frames come at another period
        than ``[radar] frame_period_s`` says (a 100 ms recording read with the 55 ms
        default): the median gap between the last frames' timestamps, or before five gaps
        are known the frame's own ``frame_period_s`` when it carries one. New tracks get
        the new counts."""
        if dt is not None and 0.005 <= dt <= 2.0:
            self._gaps.append(dt)
        fp = frame.frame_period_s
        if len(self._gaps) >= 5:
            self._gap_count += 1
            if self._gap_count % 8 != 1:
                return  # the median of the last gaps, re-read every 8 frames
            est = float(np.median(np.asarray(self._gaps)))
        elif fp is not None and math.isfinite(fp) and 0.005 <= fp <= 2.0:
            est = float(fp)
        else:
            return
        if abs(est / self._period_used_s - 1.0) <= 0.2:
            return
        self._period_used_s = est
        self.tracker.period_s = est
        pc = self.pc
        self.params = replace(
            self.params,
            s1=_frames_of(pc.ghost_confirm_s, est),
            s2=max(0, round(pc.ghost_margin_s / est)),
        )
        self.tracker.params = self.params
        self.radar_source.params = self.params

    def reset(self) -> None:
        """Forget tracks, stacks, odometry and counters (track ids keep counting up)."""
        next_id = self.tracker._next_id
        self._build()
        self.tracker._next_id = next_id
        self.health = PerceptionHealth()

    # ------------------------------------------------------------------ per frame

    def add_odometry(self, state: RobotState) -> None:
        """Feed an odometry sample (any rate; interpolated to each frame's time)."""
        if self.odometry.add(state):
            self._had_odometry = True
        else:
            self.health.odometry_rejected += 1
            self.health.note("odometry", "an odometry sample with non-finite values was ignored")

    def _advance_clock(self, t: float) -> float:
        """The monotonic tracker clock for a frame stamped ``t``."""
        h = self.health
        last = self._last_frame_t
        if not math.isfinite(t):
            h.bad_timestamps += 1
            h.note("timestamp", f"frame timestamp {t} is not finite; the nominal period is used")
            self._clock += self.period_s
            return self._clock
        if last is None:
            self._last_frame_t = t
            self._clock = t
            return t
        dt = t - last
        self._last_frame_t = t
        if dt < 0.0:
            h.time_went_back += 1
            h.note("time_back", f"frame time went back by {-dt:.3f} s; the nominal period is used")
            self._clock += self.period_s
        elif dt == 0.0:
            h.repeated_timestamps += 1
            h.note("time_repeat", "two frames carry the same timestamp; the nominal period is used")
            self._clock += self.period_s
        else:
            self._clock += dt
        return self._clock

    def _pose(self, t_frame: float, robot_state: RobotState | None) -> EgoPose:
        h = self.health
        if robot_state is not None:
            self.add_odometry(robot_state)
        if not self._had_odometry:
            return self._fixed_pose
        if robot_state is None:
            h.odometry_missing += 1
            h.note("odom_missing", "a frame came without odometry; the pose is extrapolated")
        t = t_frame if math.isfinite(t_frame) else self.odometry._times[-1]
        pose = self.odometry.pose(t)
        if pose.extrapolated_s > self.pc.odometry_max_age_s:
            h.odometry_extrapolated += 1
            h.note(
                "odom_old",
                f"odometry is {pose.extrapolated_s:.2f} s older than the frame; extrapolated",
            )
        return pose

    def step(self, frame: RadarFrame, robot_state: RobotState | None = None) -> tuple[Track, ...]:
        """Tracks after ``frame`` (never raises on bad input; see ``health``)."""
        self.health.frames += 1
        t_frame = float(frame.timestamp_s)
        last = self._clock if self._last_frame_t is not None else None
        clock = self._advance_clock(t_frame)
        self._observe_period(frame, None if last is None else clock - last)
        pose = self._pose(t_frame, robot_state)
        self.tracker.on_robot = self.radar_source.on_robot = self._had_odometry
        if self.pc.source == "radar" or (
            self.pc.source == "auto" and self._auto_radar(frame, t_frame)
        ):
            return self.radar_source.step(frame, pose, clock, t_frame, self.health)
        W, world = self._world_points(frame.points, pose)
        clusters = self._clusters(clock, W, world)
        return self.tracker.step(clock, clusters, pose.T_WS[:3, 3], t_frame, pose.T_WS)

    def _auto_radar(self, frame: RadarFrame, t: float) -> bool:
        """``source = "auto"``: read this frame through the radar-track source?

        Yes while the frames carry TI tracks and the cloud has been silent long enough
        (``auto_radar_after_s`` before any point was seen, ``auto_points_silence_s`` after);
        the first frame with points goes back to the points path. Track ids stay unique
        across the switch (both sources count from the higher of their next ids).
        """
        if not math.isfinite(t):
            return self._auto_on
        if frame.points.shape[0]:
            self._auto_last_point_t = t
            self._auto_tracks_since = math.nan
            if self._auto_on:
                self._auto_on = False
                self.tracker._next_id = max(self.tracker._next_id, self.radar_source._next_id)
            return False
        if frame.tracks.shape[0] == 0 and not self._auto_on:
            return False
        if self._auto_tracks_since != self._auto_tracks_since:
            self._auto_tracks_since = t
        if not self._auto_on:
            seen = self._auto_last_point_t == self._auto_last_point_t
            wait = self.pc.auto_points_silence_s if seen else self.pc.auto_radar_after_s
            since = self._auto_last_point_t if seen else self._auto_tracks_since
            if t - since < wait:
                return False
            self._auto_on = True
            self.radar_source._next_id = max(self.radar_source._next_id, self.tracker._next_id)
            self.health.note(
                "auto_radar",
                "source = auto: the frames carry TI tracks but no points; reading TI's tracks",
            )
        self.health.auto_radar_frames += 1
        return True

    # ------------------------------------------------------------------ points

    def _world_points(
        self, points: NDArray[np.void], pose: EgoPose
    ) -> tuple[F64, NDArray[np.void]]:
        """Finite, non-leakage, moving points in {W} with ego-compensated Doppler.

        Returns ``(W, world)``: ``W`` ``(M, 6)`` float64 ``x, y, z, doppler, snr, noise`` and
        the same rows as ``POINT_DTYPE`` (``track_id`` kept).
        """
        h = self.health
        n = int(points.shape[0])
        if n == 0:
            h.empty_frames += 1
            return _EMPTY_W, points
        F, tid = _unpack(points)
        ok = np.isfinite(F[:, :4]).all(axis=1)
        if not ok.all():
            h.bad_points += int((~ok).sum())
            h.note("bad_points", "points with NaN or inf coordinates or Doppler were dropped")
        xyz_s = F[:, :3]
        r2 = np.einsum("ij,ij->i", xyz_s, xyz_s)
        near = r2 < self.pc.min_range_m**2
        keep = ok & ~near
        if not keep.all():
            h.leakage_points += int((near & ok).sum())
            F, tid = F[keep], tid[keep]
            xyz_s = F[:, :3]
        if F.shape[0] == 0:
            return _EMPTY_W, _EMPTY_POINTS
        T = pose.T_WS
        R = T[:3, :3]
        v_s = R.T @ pose.v_sensor_w
        if v_s[0] != 0.0 or v_s[1] != 0.0 or v_s[2] != 0.0:
            d = F[:, 3]
            v_use = self._check_ego_velocity(xyz_s, d, v_s)
            dc = compensate_doppler(xyz_s, d, v_use)
            F[:, 3] = dc
            # the residual of static clutter grows with the speed (odometry scale error,
            # gait bob): the full threshold from _FULL_THRESHOLD_SPEED_MPS up, a share of it
            # below (a robot turning on the spot leaves almost none)
            speed = float(np.sqrt(v_use @ v_use))
            share = min(1.0, speed / _FULL_THRESHOLD_SPEED_MPS)
            thr = max(self.pc.static_doppler_mps, self.pc.static_doppler_moving_mps * share)
        else:
            thr = self.pc.static_doppler_mps
        if thr > 0.0:
            moving = np.abs(F[:, 3]) >= thr
            if not moving.all():
                h.static_points += int((~moving).sum())
                F, tid = F[moving], tid[moving]
                if F.shape[0] == 0:
                    return _EMPTY_W, _EMPTY_POINTS
        F[:, :3] = F[:, :3] @ R.T + T[:3, 3]
        return F, _pack(F, tid)

    def _check_ego_velocity(self, xyz_s: F64, d: F64, v_odom_s: F64) -> F64:
        """The sensor velocity (sensor frame) to compensate with.

        The RANSAC estimate from the static points when it is supported by at least
        ``_RANSAC_MIN_INLIERS`` points and agrees with odometry within
        ``_RANSAC_MAX_DISAGREEMENT_MPS`` (it sees the gait bob and wheel slip that odometry
        misses, also while odometry reads still); odometry otherwise. The
        disagreement is reported in ``health``, except for a fit beyond the band while
        odometry says the sensor is (nearly) still (``_RANSAC_MIN_ODOM_SPEED_MPS``): that is a
        fit to movers, the static world having been removed. A fit whose inliers spread less
        than ``_RANSAC_MIN_SPREAD_DEG`` in azimuth is no fit at all (one body, not the scene).
        """
        pc = self.pc
        if pc.ransac_iterations <= 0 or xyz_s.shape[0] < 8:
            return v_odom_s
        planar = bool(np.all(xyz_s[:, 2] == 0.0))
        still = float(v_odom_s @ v_odom_s) < _RANSAC_MIN_ODOM_SPEED_MPS**2
        est = ransac_ego_velocity(
            xyz_s,
            d,
            self._rng,
            iterations=pc.ransac_iterations,
            inlier_mps=pc.ransac_inlier_mps,
            planar=planar,
            min_spread_deg=_RANSAC_MIN_SPREAD_DEG if still else 0.0,
        )
        if est is None:
            return v_odom_s
        v, inliers = est
        ref = v_odom_s.copy()
        if planar:
            ref[2] = 0.0
            v[2] = v_odom_s[2]
        gap = float(np.linalg.norm(v - ref))
        if gap > _RANSAC_MAX_DISAGREEMENT_MPS and still:
            return v_odom_s  # standing still: a fit to movers, not a disagreement
        self.health.ego_velocity_disagreement_mps = gap
        self.health.ego_velocity_checks += 1
        if inliers >= _RANSAC_MIN_INLIERS and gap <= _RANSAC_MAX_DISAGREEMENT_MPS:
            self.health.ego_velocity_from_points += 1
            return v
        if gap > _RANSAC_MAX_DISAGREEMENT_MPS:
            self.health.ego_velocity_conflicts += 1
            self.health.note(
                "ego_conflict",
                f"the static points say the sensor moves {gap:.2f} m/s off the odometry",
            )
        return v_odom_s

    # ------------------------------------------------------------------ clusters

    def _clusters(self, clock: float, W: F64, world: NDArray[np.void]) -> list[ClusterMeasurement]:
        pc = self.pc
        st = self._stack
        if W.shape[0]:
            f = W[:, :4].copy()
            f[:, 2] *= pc.z_scale
            f[:, 3] *= pc.doppler_scale_m_per_mps
            st.append((clock, W, f))
        cutoff = clock - max(pc.cluster_window_s, pc.cluster_window_max_s) - 1e-9
        while st and st[0][0] < cutoff:
            st.popleft()
        n_now = int(W.shape[0])
        if n_now == 0 or not st:
            return []
        # newest frames first, up to max_cluster_points (the current frame always): every
        # frame of the last cluster_window_s, then older ones while the stack holds fewer
        # than cluster_stack_points points (a sparse cloud stacks up to cluster_window_max_s)
        use = 1
        total = n_now
        base = clock - pc.cluster_window_s - 1e-9
        oldest = clock
        for j in range(len(st) - 2, -1, -1):
            tj = st[j][0]
            m = st[j][1].shape[0]
            if total + m > pc.max_cluster_points:
                break
            if tj < base and total >= pc.cluster_stack_points:
                break
            total += m
            use += 1
            oldest = tj
        self.tracker.detection_window_s = max(pc.cluster_window_s, clock - oldest)
        if use == 1:
            feats, Wall = st[-1][2], W
        else:
            sel = [st[j] for j in range(len(st) - use, len(st))]
            feats = np.concatenate([e[2] for e in sel])
            Wall = np.concatenate([e[1] for e in sel])
        labels = self.clusterer.fit_predict(feats)
        now = labels[labels.shape[0] - n_now :]
        out: list[ClusterMeasurement] = []
        if now.max() >= 0:
            snr_all = Wall[:, 4]
            for k in np.unique(now[now >= 0]):
                sel_now = now == k
                in_window = labels == k
                cnt = int(np.count_nonzero(in_window))
                snr_sum = float(snr_all[in_window].sum())
                out.append(
                    _measure(
                        W[sel_now],
                        world[sel_now],
                        Wall[in_window],
                        cnt,
                        snr_sum,
                        cluster_passes_screening(
                            cnt, snr_sum, pc.min_cluster_points, pc.min_cluster_snr_db
                        ),
                        True,
                        pc,
                    )
                )
        loose = now < 0
        if loose.any():
            out.extend(self._loose(W[loose], world[loose]))
        return out

    def _loose(self, W: F64, pts: NDArray[np.void]) -> list[ClusterMeasurement]:
        """Unclustered points of this frame near a confirmed track: weak measurements."""
        anchors = self.tracker.reacquire_anchors()
        if not anchors:
            return []
        A = np.asarray(anchors)
        dist = np.hypot(W[:, None, 0] - A[None, :, 0], W[:, None, 1] - A[None, :, 1])
        best = dist.argmin(axis=1)
        ok = dist[np.arange(W.shape[0]), best] <= self.pc.reacquire_m
        out: list[ClusterMeasurement] = []
        for a in np.unique(best[ok]):
            sel = ok & (best == a)
            sub = W[sel]
            out.append(
                _measure(
                    sub,
                    pts[sel],
                    sub,
                    int(sub.shape[0]),
                    float(sub[:, 4].sum()),
                    True,
                    False,
                    self.pc,
                    _LOOSE_VAR_M2,
                )
            )
        return out


def _unpack(points: NDArray[np.void]) -> tuple[F64, NDArray[np.int16]]:
    """``POINT_DTYPE`` rows → ``(N, 6)`` float64 ``x, y, z, doppler, snr, noise`` and ids.

    One byte-level copy instead of six field reads (the fields are packed float32 first).
    """
    n = points.shape[0]
    raw = np.ascontiguousarray(points).view(np.uint8).reshape(n, _ITEM)
    F = raw[:, :24].copy().view("<f4").astype(np.float64)
    tid = raw[:, 24:26].copy().view("<i2").ravel()
    snr = F[:, 4]
    bad = ~np.isfinite(snr)
    if bad.any():  # e.g. log10(0) in TI's gtrack vectors: no SNR evidence
        snr[bad] = 0.0
    return F, tid


def _pack(F: F64, tid: NDArray[np.int16]) -> NDArray[np.void]:
    """Inverse of :func:`_unpack` (float64 → the float32 fields)."""
    n = F.shape[0]
    out = np.empty(n, dtype=POINT_DTYPE)
    raw = out.view(np.uint8).reshape(n, _ITEM)
    raw[:, :24] = F.astype("<f4").view(np.uint8).reshape(n, 24)
    raw[:, 24:26] = np.ascontiguousarray(tid, dtype="<i2").view(np.uint8).reshape(n, 2)
    return readonly(out)


def _measure(
    now: F64,
    now_points: NDArray[np.void],
    window: F64,
    count: int,
    snr_sum: float,
    passes: bool,
    can_birth: bool,
    pc: PerceptionConfig,
    min_var_m2: float = 0.0,
) -> ClusterMeasurement:
    n = int(now.shape[0])
    c = now[:, :3].sum(axis=0) / n
    spread = window[:, :3].var(axis=0) if window.shape[0] >= 2 else np.zeros(3)
    h2 = pc.position_noise_horizontal_m**2
    var = spread / n
    var[0] += h2
    var[1] += h2
    var[2] += pc.position_noise_vertical_m**2
    if min_var_m2 > 0.0:
        # a loose point says little about where a body is: it nudges, never drags, a track
        var[:2] = np.maximum(var[:2], min_var_m2)
    dop = float(now[:, 3].sum()) / n
    return ClusterMeasurement(
        centroid=c,
        variance=var,
        doppler=dop,
        points=now_points,
        window_points=count,
        window_snr_db=snr_sum,
        passes_screening=passes,
        can_birth=can_birth,
    )
