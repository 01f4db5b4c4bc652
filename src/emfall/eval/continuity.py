"""Continuity experiment (issue 12 §4): a fixed radar in the living room, one fixed radar
per room, and the robot following with ``emfall.control`` — over the same simulated days.

Level of the model (stated plainly): this runs on the floor plan of
``emfall.eval.continuity_home``, not on the radar simulator. A person counts as *in view* of a
radar when the body is within the people-tracking range, inside the azimuth field of view,
with no wall on the line of sight (furniture only attenuates a radar), and when part of the
body (floor to top-of-body height, at least 0.1 m of it) is inside the elevation field of
view at that distance. The robot's controller gets perception-like tracks from that view
model: the person's position with 0.1 m noise while in view, coasting (no measurement) after,
deleted after 5 s (60 s when last seen low, as perception keeps a fallen person); the pet
likewise (``is_human = False``). In the robot settings the person walks around the robot
rather than through it (``YieldingWalker``: a side-step, or a wait of at most 20 s where the
robot blocks a doorway), so their day runs late by the waits; the fixed settings keep the
schedule's clock (nothing is in the way). A fall counts as *detected* when its drop (the second
before and after it) is in view and the person lying on the floor is then in view for
``post_fall_s`` within ``confirm_window_s``; the latency is the time from the drop to that
confirmation. So the fall detector is taken as perfect given the view: the table isolates
what the sensing position contributes. A drop seen by the robot is passed to
``FollowController.notify_drop`` (the fall stage's first stage fires before confirmation).

The robot is taken as localised on its map (the G1 carries a LiDAR), so its odometry is its
true pose and the map, the tracks and the robot share one frame. Fixed radars hang on a wall
at 2.0 m tilted down 15° (a usual people-tracking mount); the robot carries the
``[radar.mount]`` radar (1.1 m, no tilt). Setting (c) runs twice, with and without active
verification, to count the falls confirmed only thanks to it.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from emfall.config import EmfallConfig, MountConfig
from emfall.control import FollowController, OccupancyMap
from emfall.eval.continuity_home import (
    Apartment,
    DaySchedule,
    YieldingWalker,
    default_apartment,
    make_day,
    pet_walk,
)
from emfall.sim.robot.platform import Platform
from emfall.sim.robot.sim_robot import SimRobot
from emfall.types import Track, empty_points

__all__ = ["ContinuityResult", "SettingResult", "in_view", "run_continuity"]

F64 = NDArray[np.float64]

#: People-tracking range of the IWR6843 chirp (m) and the closest usable range (m).
MAX_RANGE_M = 6.0
MIN_RANGE_M = 0.3
#: Fixed wall mount: height (m) and downward tilt (deg).
FIXED_MOUNT = MountConfig(height_m=2.0, elevation_tilt_deg=15.0, x_m=0.0)


def in_view(
    sensor_xy: F64,
    sensor_yaw: float,
    mount: MountConfig,
    person_xy: F64,
    top_m: float,
    walls: OccupancyMap,
    *,
    azimuth_fov_deg: float = 60.0,
    elevation_fov_deg: float = 20.0,
) -> bool:
    """Whether a person (floor to ``top_m``) at ``person_xy`` is in view of a radar."""
    d = person_xy - sensor_xy
    r = float(np.hypot(d[0], d[1]))
    if not MIN_RANGE_M <= r <= MAX_RANGE_M:
        return False
    boresight = sensor_yaw + np.deg2rad(mount.azimuth_tilt_deg)
    az = float(np.angle(np.exp(1j * (np.arctan2(d[1], d[0]) - boresight))))
    if abs(az) > np.deg2rad(azimuth_fov_deg):
        return False
    tilt = np.deg2rad(mount.elevation_tilt_deg)
    fov = np.deg2rad(elevation_fov_deg)
    z_lo = mount.height_m - r * np.tan(fov + tilt)
    z_hi = mount.height_m + r * np.tan(fov - tilt)
    if min(top_m, z_hi) - max(0.0, z_lo) < min(0.1, top_m):
        return False
    return walls.line_of_sight(sensor_xy, person_xy, skip_end_m=0.0)


@dataclass(slots=True)
class SettingResult:
    """One setting's figures over the day."""

    name: str
    in_view: NDArray[np.bool_]
    falls: int = 0
    detected: int = 0
    latencies_s: list[float] = field(default_factory=list)
    missed_out_of_view: int = 0
    distance_travelled_m: float = float("nan")
    min_person_distance_m: float = float("nan")
    #: Share of the time the person was closer than rho - 0.3 m (rho binds the robot; the
    #: person only keeps ``PERSON_KEEP_M`` from it when walking by).
    inside_rho_share: float = float("nan")
    verified: int = 0
    #: 5th percentile of the robot–person distance over the day (m).
    p5_person_distance_m: float = float("nan")
    #: Time the person waited for the robot to clear the way, and walked side-stepped (s).
    person_waited_s: float = float("nan")
    person_sidestepped_s: float = float("nan")
    #: Fall events raised where nobody fell (a real detector only; NaN in the view model).
    false_alarms: float = float("nan")

    def summary(self) -> dict[str, Any]:
        lat = float(np.median(self.latencies_s)) if self.latencies_s else float("nan")
        return {
            "setting": self.name,
            "time_tracked_share": round(float(np.mean(self.in_view)), 4),
            "falls_detected": self.detected,
            "falls_occurred": self.falls,
            "median_detection_latency_s": round(lat, 2),
            "falls_missed_out_of_view": self.missed_out_of_view,
            "robot_distance_travelled_m": round(self.distance_travelled_m, 1),
            "min_robot_person_distance_m": round(self.min_person_distance_m, 2),
            "p5_robot_person_distance_m": round(self.p5_person_distance_m, 2),
            "person_waited_for_robot_s": round(self.person_waited_s, 1),
            "person_sidestepped_s": round(self.person_sidestepped_s, 1),
            "time_closer_than_rho_minus_0.3m_share": round(self.inside_rho_share, 4),
            "drops_sent_to_verification": self.verified,
            "false_fall_alarms": self.false_alarms,
        }


@dataclass(slots=True)
class ContinuityResult:
    """All settings of one experiment, plus the verification ablation."""

    settings: list[SettingResult]
    times_s: F64
    only_thanks_to_verification: int
    verification_latency_added_s: float
    config: dict[str, Any]

    @classmethod
    def from_settings(
        cls,
        settings: list[SettingResult],
        times_s: F64,
        config: dict[str, Any],
    ) -> ContinuityResult:
        """Settings ordered (a), (b), (c), (c'): the ablation is (c) against (c')."""
        c, c0 = settings[2], settings[3]
        only = max(c.detected - c0.detected, 0)
        added = (
            float(np.median(c.latencies_s) - np.median(c0.latencies_s))
            if c.latencies_s and c0.latencies_s
            else float("nan")
        )
        return cls(settings, times_s, only, added, config)

    def table_markdown(self) -> str:
        rows = [s.summary() for s in self.settings]
        head = (
            "| setting | time tracked | falls detected / occurred | median latency (s) | "
            "missed out of view | robot travelled (m) | robot–person min / p5 (m) | "
            "time within rho - 0.3 m | person waited / side-stepped (s) | false alarms |\n"
            "|---|---|---|---|---|---|---|---|---|---|\n"
        )
        body = "".join(
            f"| {r['setting']} | {100 * r['time_tracked_share']:.1f} % | "
            f"{r['falls_detected']} / {r['falls_occurred']} | "
            f"{r['median_detection_latency_s']} | {r['falls_missed_out_of_view']} | "
            f"{r['robot_distance_travelled_m']} | {r['min_robot_person_distance_m']} / "
            f"{r['p5_robot_person_distance_m']} | "
            f"{r['time_closer_than_rho_minus_0.3m_share']} | "
            f"{r['person_waited_for_robot_s']} / {r['person_sidestepped_s']} | "
            f"{r['false_fall_alarms']} |\n"
            for r in rows
        )
        return head + body

    def to_json(self) -> dict[str, Any]:
        return {
            "settings": [s.summary() for s in self.settings],
            "falls_confirmed_only_thanks_to_active_verification": self.only_thanks_to_verification,
            "median_latency_added_by_verification_s": round(self.verification_latency_added_s, 2),
            "config": self.config,
        }


def _score_falls(
    res: SettingResult,
    falls: Sequence[tuple[float, F64]],
    times: F64,
    seen_fn: Callable[[int, float], bool],
    *,
    post_fall_s: float,
    confirm_window_s: float,
    dt: float,
) -> None:
    res.falls = len(falls)
    for t_f, _p in falls:
        drop = (times >= t_f - 1.0) & (times <= t_f + 1.0)
        drop_seen = bool(np.any(res.in_view[drop]))
        acc, t_conf = 0.0, None
        for k in np.flatnonzero((times > t_f + 1.0) & (times <= t_f + confirm_window_s)):
            if seen_fn(int(k), float(times[k])):
                acc += dt
                if acc >= post_fall_s:
                    t_conf = float(times[k])
                    break
        if drop_seen and t_conf is not None:
            res.detected += 1
            res.latencies_s.append(t_conf - t_f)
        else:
            res.missed_out_of_view += 1


def _fixed_setting(
    name: str,
    sensors: list[tuple[F64, float]],
    day: DaySchedule,
    walls: OccupancyMap,
    times: F64,
    cfg: EmfallConfig,
    **score: float,
) -> SettingResult:
    c = cfg.control
    vis = np.zeros(times.shape[0], dtype=bool)
    for k, t in enumerate(times):
        xy, _v, top, _kind = day.state(float(t))
        vis[k] = any(
            in_view(
                s,
                yaw,
                FIXED_MOUNT,
                xy,
                top,
                walls,
                azimuth_fov_deg=c.azimuth_fov_deg,
                elevation_fov_deg=c.elevation_fov_deg,
            )
            for s, yaw in sensors
        )
    res = SettingResult(name, vis)
    _score_falls(
        res, day.falls, times, lambda k, _t: bool(vis[k]), dt=float(times[1] - times[0]), **score
    )
    return res


def _track(tid: int, xy: F64, v: F64, top: float, human: bool, t: float, since: float) -> Track:
    return Track(
        track_id=tid,
        state=np.array([xy[0], xy[1], top / 2.0, v[0], v[1], 0.0]),
        covariance=np.eye(6) * 0.01,
        points=empty_points(),
        is_human=human,
        confidence=0.9,
        age_s=10.0,
        status="confirmed" if since == 0.0 else "coasting",
        timestamp_s=t,
        height_m=top,
        time_since_update_s=since,
    )


def _robot_setting(
    name: str,
    day: DaySchedule,
    pet: DaySchedule,
    home: Apartment,
    times: F64,
    cfg: EmfallConfig,
    rng: np.random.Generator,
    progress: Callable[[int], None] | None,
    **score: float,
) -> SettingResult:
    c = cfg.control
    mount = cfg.radar.mount
    occ = home.occupancy(c.map_resolution_m)
    walls = home.wall_map(c.map_resolution_m)
    ctl = FollowController.from_config(cfg, occupancy=occ, sight=walls)
    start_xy, _v, _top, _k = day.state(0.0)
    platform = Platform(
        mount,
        x_m=float(start_xy[0]) - 2.0,
        y_m=float(start_xy[1]) - 0.3,
        yaw_rad=0.0,
        mode="command",
        rng=np.random.default_rng(rng.integers(2**31)),
    )
    dt = float(times[1] - times[0])
    vis = np.zeros(times.shape[0], dtype=bool)
    lying_seen = np.zeros(times.shape[0], dtype=bool)
    poses = np.zeros((times.shape[0], 2))
    dists = np.zeros(times.shape[0])
    memory: dict[int, tuple[F64, F64, float, float]] = {}  # tid -> (xy, v, top, t_seen)
    # The person steps around the robot (or waits for it): their schedule runs late by the
    # waits, so a fall strikes at its schedule time on the person's clock.
    walker = YieldingWalker(day, occ)
    falls: list[tuple[float, F64]] = []
    pending = list(day.falls)
    notified: set[int] = set()
    # Localised on its map (the G1 carries a LiDAR): odometry = the true pose.
    with SimRobot(platform, truth_odometry=True) as robot:
        for k, t in enumerate(times):
            t = float(t)
            platform.advance_to(t)
            T = platform.T_WR()
            r_xy = T[:2, 3].copy()
            yaw = float(np.arctan2(T[1, 0], T[0, 0]))
            ant = r_xy + mount.x_m * np.array([np.cos(yaw), np.sin(yaw)])
            odo = robot.read_odometry()
            # Odometry drift: tracks are expressed in the odometry frame, like perception's.
            T_err = odo.T_WR @ np.linalg.inv(T)
            tracks: list[Track] = []
            person = walker.step(dt if k else 0.0, r_xy)
            while pending and walker.tau_s >= pending[0][0]:
                falls.append((t, person[0].copy()))
                pending.pop(0)
            for tid, human in ((1, True), (2, False)):
                xy, v, top, kind = person if human else pet.state(t)
                if not human:
                    top = 0.35
                seen = in_view(
                    ant,
                    yaw,
                    mount,
                    xy,
                    top,
                    walls,
                    azimuth_fov_deg=c.azimuth_fov_deg,
                    elevation_fov_deg=c.elevation_fov_deg,
                )
                if human:
                    vis[k] = seen
                    lying_seen[k] = seen and kind == "floor"
                    poses[k] = r_xy
                    dists[k] = float(np.hypot(*(xy - r_xy)))
                if seen:
                    memory[tid] = (xy + rng.normal(0.0, 0.1, 2), v, top, t)
                if tid in memory:
                    m_xy, m_v, m_top, t_seen = memory[tid]
                    since = t - t_seen
                    life = 60.0 if m_top < c.low_height_m else 5.0
                    if since > life:
                        del memory[tid]
                        continue
                    p = (T_err @ np.array([m_xy[0], m_xy[1], 0.0, 1.0]))[:2]
                    vel = T_err[:2, :2] @ (m_v if since == 0.0 else np.zeros(2))
                    tracks.append(_track(tid, p, vel, m_top, human, t, round(since, 6)))
            for i, (t_f, p_f) in enumerate(falls):
                # The drop stage fires 0.5 s after the drop began when the drop was in view.
                if i in notified or not t_f + 0.5 <= t <= t_f + 1.0:
                    continue
                k0 = int(np.searchsorted(times, t_f - 1.0))
                if vis[k0 : k + 1].any():
                    notified.add(i)
                    ctl.notify_drop((T_err @ np.array([p_f[0], p_f[1], 0.0, 1.0]))[:2], t)
            out = ctl.step(t, odo, tracks)
            robot.send_velocity(out.command.vx, out.command.vy, out.command.wz)
            if progress is not None and k % 200 == 0:
                progress(200)
    res = SettingResult(name, vis)
    res.distance_travelled_m = float(np.sum(np.hypot(*np.diff(poses, axis=0).T)))
    res.min_person_distance_m = float(dists.min())
    res.p5_person_distance_m = float(np.percentile(dists, 5.0))
    res.person_waited_s = walker.waited_s
    res.person_sidestepped_s = walker.sidestepped_s
    res.inside_rho_share = float(np.mean(dists < c.capture_distance_m - 0.3))
    res.verified = len(notified)
    _score_falls(res, falls, times, lambda k, _t: bool(lying_seen[k]), dt=dt, **score)
    return res


def _room_sensors(home: Apartment) -> list[tuple[F64, float]]:
    out = []
    for _name, (x0, x1, y0, y1) in home.rooms.items():
        corner = np.array([x0 + 0.15, y0 + 0.15])
        centre = np.array([(x0 + x1) / 2, (y0 + y1) / 2])
        out.append((corner, float(np.arctan2(*(centre - corner)[::-1]))))
    return out


def run_continuity(
    *,
    duration_s: float = 1800.0,
    seed: int = 0,
    n_falls: int = 3,
    config: EmfallConfig | None = None,
    post_fall_s: float = 2.0,
    confirm_window_s: float = 60.0,
    progress: Callable[[int], None] | None = None,
    day: DaySchedule | None = None,
) -> ContinuityResult:
    """Run the three settings (and the no-verification ablation) over one simulated day.

    ``day`` replaces the random schedule (its duration must cover ``duration_s``).
    """
    cfg = config or EmfallConfig()
    rng = np.random.default_rng(seed)
    home = default_apartment()
    if day is None:
        day = make_day(home, duration_s, rng, n_falls=n_falls)
    pet = pet_walk(home, duration_s, rng)
    times = np.arange(0.0, duration_s, cfg.control.observation_period_s)
    walls = home.wall_map(cfg.control.map_resolution_m)
    score = {"post_fall_s": post_fall_s, "confirm_window_s": confirm_window_s}
    lx0, lx1, ly0, ly1 = home.rooms["living_room"]
    living = [(np.array([lx0 + 0.15, ly0 + 0.15]), float(np.arctan2(ly1 - ly0, lx1 - lx0)))]
    a = _fixed_setting("(a) one fixed radar, living room", living, day, walls, times, cfg, **score)
    b = _fixed_setting(
        "(b) one fixed radar per room", _room_sensors(home), day, walls, times, cfg, **score
    )
    c = _robot_setting(
        "(c) robot following",
        day,
        pet,
        home,
        times,
        cfg,
        np.random.default_rng([seed, 1]),
        progress,
        **score,
    )
    no_verify = replace(cfg, control=replace(cfg.control, active_verification=False))
    c0 = _robot_setting(
        "(c') robot following, no active verification",
        day,
        pet,
        home,
        times,
        no_verify,
        np.random.default_rng([seed, 1]),
        progress,
        **score,
    )
    meta = {
        "duration_s": duration_s,
        "seed": seed,
        "n_falls": n_falls,
        "post_fall_s": post_fall_s,
        "confirm_window_s": confirm_window_s,
        "model": "floor-plan view model (module docstring)",
    }
    return ContinuityResult.from_settings([a, b, c, c0], times, meta)


def write_report(result: ContinuityResult, out_dir: Path) -> dict[str, Path]:
    """``continuity.json``, ``continuity.md`` and ``coverage.png`` (rolling 60 s share in view)."""
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = {
        "json": out_dir / "continuity.json",
        "md": out_dir / "continuity.md",
        "png": out_dir / "coverage.png",
    }
    paths["json"].write_text(json.dumps(result.to_json(), indent=2) + "\n", encoding="utf-8")
    md = result.table_markdown() + (
        f"\nFalls confirmed only thanks to active verification: "
        f"{result.only_thanks_to_verification}; median latency added: "
        f"{result.verification_latency_added_s:.2f} s.\n"
    )
    paths["md"].write_text(md, encoding="utf-8")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(9, 3.5))
    dt = float(result.times_s[1] - result.times_s[0])
    w = min(max(round(60.0 / dt), 1), result.times_s.shape[0])
    kernel = np.ones(w) / w
    # Normalised by the window's overlap with the day, so the ends are not pulled to zero.
    norm = np.convolve(np.ones(result.times_s.shape[0]), kernel, "same")
    for s in result.settings:
        share = np.convolve(s.in_view.astype(float), kernel, "same") / norm
        ax.plot(result.times_s / 60.0, share, label=s.name)
    ax.set_xlabel("time of the simulated day (min)")
    ax.set_ylabel("share in view (60 s window)")
    ax.set_ylim(-0.02, 1.02)
    ax.legend(fontsize=7, loc="lower left")
    fig.tight_layout()
    fig.savefig(paths["png"], dpi=120)
    plt.close(fig)
    return paths
