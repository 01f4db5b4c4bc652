"""``perception.source = "radar"``: TI's on-chip tracks as ``Track``s, with the same filters.

TI 3D People Tracking reports its targets in TLV 1010 (sensor frame, before tilt and height,
radar-facts §1.3) and their heights in TLV 1012 (``max_z`` / ``min_z``, floor-referenced).
Each target goes to the world frame with the frame's ``T_WS`` (eq. 1): position as a point,
velocity as a free vector. TI's targets are reported exactly as TI gives them (one ``Track``
per TLV 1010 row, none added or dropped), so the target count and positions reproduce TI's;
ids are ours (a new id for every TI allocation, since TI reuses its ids).

The filters are the same as for our own tracks: eq. (5) on "reported this frame", the
non-human vote on the height (TLV 1012 ``max_z`` when present, else a high percentile of the
points TI assigned to the target, else carried) and the point count (skipped when the
recording carries no point cloud at all, as in track-only logs), and the mirror rule.
TI tracks are valid in frames that carry no points.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from emfall.perception.ghosts import GhostConfidence, mirror_ghost
from emfall.perception.nonhuman import HumanVoter
from emfall.types import POINT_DTYPE, Track, TrackStatus, readonly

if TYPE_CHECKING:
    from emfall.perception.egomotion import EgoPose
    from emfall.perception.stage import PerceptionHealth
    from emfall.perception.tracker import TrackerParams
    from emfall.types import RadarFrame

__all__ = ["RadarTrackSource"]

F64 = NDArray[np.float64]
_EMPTY = readonly(np.zeros(0, dtype=POINT_DTYPE))
#: Points further than this (m, horizontal) from every TI target are left unassigned.
_ASSIGN_M = 0.8


@dataclass(slots=True, eq=False)
class _RadarLive:
    track_id: int
    tid: int
    born_s: float
    ghost: GhostConfidence
    voter: HumanVoter
    last_points_s: float
    status: TrackStatus = "tentative"
    last_pos: F64 = field(default_factory=lambda: np.zeros(3))
    last_vel: F64 = field(default_factory=lambda: np.zeros(3))
    height_m: float = math.nan
    is_human: bool = False
    mirror_ghost: bool = False
    stack: deque[tuple[float, NDArray[np.void]]] = field(default_factory=deque)


class RadarTrackSource:
    """TI tracks → world-frame ``Track``s (see the module docstring)."""

    def __init__(self, params: TrackerParams, walls: F64 | None, mirror_tol_m: float) -> None:
        self.params = params
        #: The radar rides a robot (frames come with odometry): new tracks latch after
        #: ``human_latch_robot_s`` instead of ``human_latch_s``. Set by the stage.
        self.on_robot = False
        self.walls = walls
        self.mirror_tol_m = mirror_tol_m
        self._live: dict[int, _RadarLive] = {}
        self._next_id = 0
        self._last_cloud_s = -math.inf

    def step(
        self,
        frame: RadarFrame,
        pose: EgoPose,
        clock: float,
        t_frame: float,
        health: PerceptionHealth,
    ) -> tuple[Track, ...]:
        """The ``Track``s of ``frame.tracks`` (see the module docstring)."""
        prm = self.params
        T = pose.T_WS
        R = T[:3, :3]
        raw = frame.tracks
        if raw.shape[0]:
            pos = np.stack([raw["x"], raw["y"], raw["z"]], axis=-1).astype(np.float64)
            vel = np.stack([raw["vx"], raw["vy"], raw["vz"]], axis=-1).astype(np.float64)
            ok = np.isfinite(pos).all(axis=1) & np.isfinite(vel).all(axis=1)
            if not ok.all():
                health.bad_radar_tracks += int((~ok).sum())
                health.note("bad_tracks", "TI tracks with NaN or inf state were dropped")
                raw, pos, vel = raw[ok], pos[ok], vel[ok]
            pos_w = pos @ R.T + T[:3, 3]
            vel_w = vel @ R.T + pose.v_sensor_w  # TI velocities are relative to the sensor
        else:
            pos_w = vel_w = np.zeros((0, 3))
        heights: dict[int, float] = {}
        for row in frame.heights:
            mz = float(row["max_z"])
            if math.isfinite(mz):
                heights[int(row["tid"])] = mz
        pts_w = self._points(frame, pose)
        if pts_w.shape[0]:
            self._last_cloud_s = clock
        assign = self._assign(frame, pts_w, pos_w, raw)
        if self.walls is not None and self.mirror_tol_m > 0.0:
            self._mirror(raw, pos_w, T[:2, 3], self.walls)
        seen: set[int] = set()
        out: list[Track] = []
        for i in range(raw.shape[0]):
            tid = int(raw[i]["tid"])
            if tid in seen:
                health.bad_radar_tracks += 1
                health.note("dup_tid", f"TI track id {tid} twice in one frame; later row dropped")
                continue
            seen.add(tid)
            lv = self._live.get(tid)
            if lv is None:
                lv = _RadarLive(
                    track_id=self._next_id,
                    tid=tid,
                    born_s=clock,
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
                    last_points_s=clock,
                )
                self._next_id += 1
                self._live[tid] = lv
            mine = pts_w[assign == i] if pts_w.shape[0] else _EMPTY
            out.append(self._one(lv, clock, t_frame, pos_w[i], vel_w[i], mine, heights.get(tid)))
        for tid in [t for t in self._live if t not in seen]:
            lv = self._live.pop(tid)
            lv.status = "deleted"
            out.append(self._track(lv, clock, t_frame, lv.last_pos, lv.last_vel, _EMPTY))
        return tuple(out)

    def _mirror(self, raw: NDArray[np.void], pos_w: F64, sensor_xy: F64, walls: F64) -> None:
        """The mirror-image rule over the TI targets known before this frame."""
        known = [
            (self._live[int(t)], pos_w[i]) for i, t in enumerate(raw["tid"]) if int(t) in self._live
        ]
        for a, pa in known:
            if a.mirror_ghost:
                continue
            for b, pb in known:
                if b is a or b.born_s >= a.born_s or b.mirror_ghost:
                    continue
                if mirror_ghost(pa[:2], pb[:2], walls, sensor_xy, self.mirror_tol_m):
                    a.mirror_ghost = True
                    a.is_human = False
                    break

    def _points(self, frame: RadarFrame, pose: EgoPose) -> NDArray[np.void]:
        pts = frame.points
        if pts.shape[0] == 0:
            return _EMPTY
        xyz = np.stack([pts["x"], pts["y"], pts["z"]], axis=-1).astype(np.float64)
        ok = np.isfinite(xyz).all(axis=1) & np.isfinite(pts["doppler"])
        pts, xyz = pts[ok], xyz[ok]
        T = pose.T_WS
        w = xyz @ T[:3, :3].T + T[:3, 3]
        out = np.empty(pts.shape[0], dtype=POINT_DTYPE)
        out["x"], out["y"], out["z"] = w[:, 0], w[:, 1], w[:, 2]
        v_s = T[:3, :3].T @ pose.v_sensor_w
        r = np.linalg.norm(xyz, axis=1)
        proj = np.divide(xyz @ v_s, r, out=np.zeros_like(r), where=r > 1e-6)
        out["doppler"] = pts["doppler"] + proj
        out["snr"], out["noise"], out["track_id"] = pts["snr"], pts["noise"], pts["track_id"]
        return out

    def _assign(
        self, frame: RadarFrame, pts_w: NDArray[np.void], pos_w: F64, raw: NDArray[np.void]
    ) -> NDArray[np.int64]:
        """Index of the TI target each point belongs to (-1 none): TI's labels, else nearest."""
        n = int(pts_w.shape[0])
        out = np.full(n, -1, dtype=np.int64)
        if n == 0 or pos_w.shape[0] == 0:
            return out
        tids = np.asarray(raw["tid"], dtype=np.int64)
        lab = np.asarray(pts_w["track_id"], dtype=np.int64)
        if (lab >= 0).any():
            for i, t in enumerate(tids):
                out[lab == t] = i
            return out
        dx = pts_w["x"][:, None] - pos_w[None, :, 0]
        dy = pts_w["y"][:, None] - pos_w[None, :, 1]
        d = np.hypot(dx, dy)
        best = d.argmin(axis=1)
        ok = d[np.arange(n), best] <= _ASSIGN_M
        out[ok] = best[ok]
        return out

    def _one(
        self,
        lv: _RadarLive,
        clock: float,
        t_frame: float,
        pos: F64,
        vel: F64,
        pts: NDArray[np.void],
        ti_height: float | None,
    ) -> Track:
        prm = self.params
        lv.last_pos, lv.last_vel = pos, vel
        lv.ghost.step(True)
        if pts.shape[0]:
            lv.last_points_s = clock
            lv.stack.append((clock, pts))
        while lv.stack and lv.stack[0][0] < clock - prm.stack_window_s:
            lv.stack.popleft()
        stacked = self._stacked(lv)
        median = math.nan
        if stacked.shape[0] >= 3:
            z = np.sort(np.asarray(stacked["z"], dtype=np.float64))
            k = min(len(z) - 1, round(prm.height_percentile / 100.0 * (len(z) - 1)))
            lv.height_m = float(z[k])
            median = float(z[(len(z) - 1) // 2])
        if ti_height is not None:
            lv.height_m = ti_height
        elif not math.isfinite(lv.height_m) and stacked.shape[0] == 0:
            # track-only log without TLV 1012: TI's centre sits ~0.6 m below the top of body
            lv.height_m = float(pos[2]) + 0.6
        if not math.isfinite(median):
            # no points of its own (track-only logs): TI's centre height (the centroid of the
            # points TI associated: about the body's middle) or half of TI's top-of-body
            # height, whichever is higher. Half the top alone read a 1.45-1.6 m person as
            # 0.73-0.8 m, under human_min_median_m, and the track never turned human.
            centre = float(pos[2])
            median = max(centre, 0.5 * ti_height) if ti_height is not None else centre + 0.25
        cloudless = clock - self._last_cloud_s > prm.vote_window_s
        # TI's own height (TLV 1012) or a log without any cloud: the vote rests on the
        # height, not on a point count
        n = prm.human_min_points if cloudless or ti_height is not None else int(stacked.shape[0])
        if math.isfinite(lv.height_m) and (pts.shape[0] or cloudless or ti_height is not None):
            human = lv.voter.vote(clock, lv.height_m, median, n)
            lv.is_human = human and lv.ghost.ever_confirmed and not lv.mirror_ghost
        if lv.ghost.confirmed or lv.ghost.ever_confirmed:
            since = clock - lv.last_points_s
            lv.status = "coasting" if (since > prm.coast_after_s and not cloudless) else "confirmed"
        else:
            lv.status = "tentative"
        state_pts = pts if pts.shape[0] else _EMPTY
        return self._track(lv, clock, t_frame, pos, vel, state_pts, stacked)

    def _stacked(self, lv: _RadarLive) -> NDArray[np.void]:
        parts = [p for _, p in lv.stack if p.shape[0]]
        if not parts:
            return _EMPTY
        return parts[0] if len(parts) == 1 else np.concatenate(parts)

    def _track(
        self,
        lv: _RadarLive,
        clock: float,
        t_frame: float,
        pos: F64,
        vel: F64,
        pts: NDArray[np.void],
        stacked: NDArray[np.void] | None = None,
    ) -> Track:
        state = np.concatenate([pos, vel])
        return Track(
            track_id=lv.track_id,
            state=state,
            covariance=np.diag([0.1, 0.1, 0.3, 0.3, 0.3, 0.3]) ** 2,
            points=pts,
            is_human=lv.is_human,
            confidence=lv.ghost.confidence,
            age_s=clock - lv.born_s,
            status=lv.status,
            timestamp_s=t_frame,
            height_m=lv.height_m,
            stacked_points=stacked if stacked is not None else _EMPTY,
            time_since_update_s=0.0 if lv.status != "coasting" else clock - lv.last_points_s,
            source="radar",
        )

    def reset(self) -> None:
        """Forget every TI track (our ids keep counting up)."""
        self._live.clear()
        self._last_cloud_s = -math.inf
