"""``emfall sim calibrate``: simulated statistics next to the real-recording targets.

Every target and tolerance comes from ``calibration.md`` (measured on public TI recordings).
The calibration scenes mimic those recordings: a fixed IWR6843ISK on a stand at 2 m with
15° down tilt (TI's wall-mount default ``sensorPosition 2 0 15``; table E's recordings used
the same geometry) in an empty 9 m × 5 m hall, one person walking back and forth from 1.6 m
to 6.8 m, sitting down, falling and lying, standing perfectly still, and the hall empty.

Heights for table E are measured on the radar cloud like a tracker that coasts between
detections (``radar_descent``), and on the true top-of-body height beside it (the
``E-truth`` rows).

How the two knobs were set (``sim.radar.snr_reference_db`` and ``detection_threshold_db``):
the threshold sits at the 5 dB measured from real clouds (SNR piles up just above it, table A
p10 7.2 dB); the reference SNR was then swept until a walker at 3–4 m gives p50 ≈ 4 points per
frame with 10–30 % empty frames. See docs/calibration.md for the sweep and for what
still misses.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from emfall.config import EmfallConfig, MountConfig
from emfall.geometry import transform_points
from emfall.sim.activities import measure_descent
from emfall.sim.falls import FallKind
from emfall.sim.person import Person, Script, Subject, sample_subject
from emfall.sim.robot import Platform
from emfall.sim.room import MATERIALS, Box, Room
from emfall.sim.scatterers import ObjectKind
from emfall.sim.scene import Actor, Scene, SceneRun, SceneSimulator

__all__ = ["CalibrationReport", "Check", "format_report", "run_calibration"]

F64 = NDArray[np.float64]

#: Radar geometry of the real recordings (TI ISK wall-mount default).
CAL_MOUNT = MountConfig(height_m=2.0, elevation_tilt_deg=15.0, x_m=0.0, y_m=0.0)
CAL_RADAR_XY_YAW = (0.2, 2.5, 0.0)


@dataclass(frozen=True, slots=True)
class Check:
    """One statistic next to its target."""

    section: str
    name: str
    measured: float
    lo: float
    hi: float
    target: str
    unit: str = ""
    n: int = 0

    @property
    def ok(self) -> bool:
        """Inside the tolerance band."""
        return bool(np.isfinite(self.measured) and self.lo <= self.measured <= self.hi)

    def to_json(self) -> dict[str, Any]:
        """JSON-ready dict."""
        return {
            "section": self.section,
            "name": self.name,
            "measured": None if not np.isfinite(self.measured) else round(self.measured, 4),
            "tolerance": [self.lo, self.hi],
            "target": self.target,
            "unit": self.unit,
            "n": self.n,
            "ok": self.ok,
        }


@dataclass(slots=True)
class CalibrationReport:
    """All checks plus informative values that have no tolerance."""

    checks: list[Check] = field(default_factory=list)
    info: dict[str, Any] = field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        """JSON-ready dict with pass / fail counts."""
        return {
            "checks": [c.to_json() for c in self.checks],
            "info": self.info,
            "passed": sum(c.ok for c in self.checks),
            "failed": [f"{c.section}: {c.name}" for c in self.checks if not c.ok],
        }


# ------------------------------------------------------------------------ scenes


def calibration_hall() -> Room:
    """An empty 9 m × 5 m hall (painted walls, wooden floor) with one chair."""
    chair = Box("chair", "chair", (3.3, 2.3, 0.0), (3.75, 2.75, 0.9), MATERIALS["wood"], 0.45)
    return Room(
        name="calibration_hall",
        size_m=(9.0, 5.0, 2.7),
        walls={w: MATERIALS["painted_wall"] for w in ("x0", "x1", "y0", "y1")},
        floor=MATERIALS["wood_floor"],
        furniture=(chair,),
        radar_pose_xy_yaw=CAL_RADAR_XY_YAW,
    )


def _simulate(
    config: EmfallConfig, room: Room, actors: list[Actor], duration_s: float, seed: int
) -> SceneRun:
    x, y, yaw = CAL_RADAR_XY_YAW
    scene = Scene(
        name="calibration",
        room=room,
        actors=tuple(actors),
        platform=Platform.fixed(CAL_MOUNT, x, y, yaw),
        duration_s=duration_s,
        frame_period_s=config.radar.frame_period_s,
        radar=config.sim.radar,
    )
    return SceneSimulator(scene, seed=seed).run()


@dataclass(slots=True)
class _Series:
    """Per-frame values of one run."""

    t: F64
    person_pts: list[NDArray[np.void]]  # structured points, world xyz in x/y/z
    all_pts: list[F64]  # (N, 3) world
    all_labels: list[NDArray[np.void]]
    raw: list[NDArray[np.void]]
    centre: F64  # (F, 3) main person's truth centre
    top_z: F64
    activity: list[str]
    radar_xyz: F64

    @property
    def n_person(self) -> NDArray[np.int64]:
        return np.array([len(p) for p in self.person_pts], dtype=np.int64)

    @property
    def n_all(self) -> NDArray[np.int64]:
        return np.array([len(p) for p in self.all_pts], dtype=np.int64)

    def mean_z(self) -> F64:
        return np.array([p["z"].mean() if len(p) else np.nan for p in self.person_pts])


def _series(run: SceneRun) -> _Series:
    person_pts, all_pts, labels, raw = [], [], [], []
    centre, top, acts = [], [], []
    for f, T in zip(run.frames, run.sensor_poses, strict=True):
        p = f.frame.points
        xyz = np.stack([p["x"], p["y"], p["z"]], axis=1).astype(np.float64)
        w = transform_points(T, xyz)
        world = p.copy()
        world["x"], world["y"], world["z"] = w[:, 0], w[:, 1], w[:, 2]
        sel = (f.labels["kind"] == ObjectKind.PERSON) & (f.labels["object_id"] == 0)
        person_pts.append(world[sel])
        all_pts.append(w)
        labels.append(f.labels)
        raw.append(p)
        main = next((o for o in f.truth.objects if o.object_id == 0), None)
        centre.append(main.centre if main is not None else np.full(3, np.nan))
        top.append(main.top_z if main is not None else np.nan)
        acts.append(main.activity if main is not None else "")
    return _Series(
        t=np.array([f.frame.timestamp_s for f in run.frames]),
        person_pts=person_pts,
        all_pts=all_pts,
        all_labels=labels,
        raw=raw,
        centre=np.array(centre).reshape(-1, 3),
        top_z=np.array(top),
        activity=acts,
        radar_xyz=run.sensor_poses[0][:3, 3] if run.sensor_poses else np.zeros(3),
    )


def _pct(values: F64 | NDArray[np.int64], q: float) -> float:
    v = np.asarray(values, dtype=np.float64)
    v = v[np.isfinite(v)]
    return float(np.percentile(v, q)) if v.size else float("nan")


def radar_descent(series: _Series, t_act_s: float) -> tuple[float, float, float, float]:
    """Table-E measures on the radar cloud: ``(before_m, after_m, drop_m, descent_s)``.

    Like a tracker that coasts between detections: ``before`` is the median of the
    per-frame mean point height over the frames with points in the 4 s before the activity
    starts; ``after`` is where the last detections put it: the median of the last three
    frames with points within 6 s after the start (a person who then holds still vanishes
    behind static clutter removal, and a tracker keeps its last height). The 10–90 %
    descent time is read on the per-frame means interpolated across empty frames and
    averaged over 3 frames (the last time above ``before − 10 % drop`` before the first
    time below ``before − 90 % drop``). NaN where the cloud is too thin.
    """
    z, n, t = series.mean_z(), series.n_person, series.t
    seen = n > 0
    pre = seen & (t >= t_act_s - 4.0) & (t < t_act_s)
    post = np.flatnonzero(seen & (t >= t_act_s) & (t <= t_act_s + 6.0))
    nan = float("nan")
    if not pre.any() or post.size < 3:
        return nan, nan, nan, nan
    before, after = float(np.median(z[pre])), float(np.median(z[post[-3:]]))
    drop = before - after
    smooth = np.convolve(np.interp(t, t[seen], z[seen]), np.ones(3) / 3.0, mode="same")
    win = (t >= t_act_s - 1.0) & (t <= t_act_s + 6.0)
    tw, hw = t[win], smooth[win]
    below = np.flatnonzero(hw <= before - 0.9 * drop)
    if drop <= 0 or not below.size:
        return before, after, drop, nan
    above = np.flatnonzero(hw[: below[0]] >= before - 0.1 * drop)
    descent = float(tw[below[0]] - tw[above[-1]]) if above.size else nan
    return before, after, drop, descent


# ------------------------------------------------------------------------ experiments


def _walker(subject: Subject, seed: int, duration_s: float, rng: np.random.Generator) -> Person:
    # Back and forth between 1.6 m and 6.8 m, crossing the hall on the way (real walks are
    # not all radial), with a pause now and then.
    script = Script((6.8, 2.5), np.pi, subject=subject, seed=seed)
    while script.duration_s < duration_s:
        script.walk_to((rng.uniform(3.5, 4.5), rng.uniform(0.8, 4.2)))
        script.walk_to((1.6, rng.uniform(1.5, 3.5)))
        script.walk_to((rng.uniform(3.5, 4.5), rng.uniform(0.8, 4.2)))
        script.walk_to((6.8, rng.uniform(1.2, 3.8)))
    return Person(0, subject, script)


def _walk_checks(rep: CalibrationReport, s: _Series, config: EmfallConfig) -> None:
    horiz = np.hypot(*(s.centre[:, :2] - s.radar_xyz[:2]).T)
    n = s.n_person
    in_view = (horiz >= 1.5) & (horiz <= 7.0)
    nv = n[in_view]
    rep.checks += [
        Check("A", "walking: person points/frame p50", _pct(nv, 50), 3, 6, "0/4/9", "pts", nv.size),
        Check("A", "walking: person points/frame p90", _pct(nv, 90), 7, 12, "9", "pts", nv.size),
        Check(
            "A",
            "walking: empty frames share",
            float(np.mean(nv == 0)),
            0.10,
            0.30,
            "23 %",
            "",
            nv.size,
        ),
    ]
    for lo, hi, p50, (tlo, thi) in (
        (2, 3, 7, (5, 9)),
        (3, 4, 4, (2.5, 5.5)),
        (4, 5, 4, (2.5, 5.5)),
        (5, 7, 3, (1.5, 4.5)),
    ):
        sel = n[(horiz >= lo) & (horiz < hi)]
        rep.checks.append(
            Check(
                "A",
                f"walking {lo}-{hi} m: person points/frame p50",
                _pct(sel, 50),
                tlo,
                thi,
                f"p50 {p50}",
                "pts",
                sel.size,
            )
        )
    pts: NDArray[np.void] = np.concatenate(s.person_pts)
    snr, dop = pts["snr"], np.abs(pts["doppler"])
    thr = config.sim.radar.detection_threshold_db
    rep.checks += [
        Check("A", "person point SNR p50", _pct(snr, 50), 7, 11, "8.4 dB", "dB", snr.size),
        Check(
            "A",
            "person point SNR p10 minus threshold",
            _pct(snr, 10) - thr,
            -3,
            3,
            "p10 within 3 dB of the threshold",
            "dB",
            snr.size,
        ),
        Check(
            "A",
            "person points with |v| < 0.06 m/s",
            float(np.mean(dop < 0.06)),
            0,
            0,
            "none",
            "",
            dop.size,
        ),
        Check("A", "walking |Doppler| p50", _pct(dop, 50), 0.5, 0.9, "0.70 m/s", "m/s", dop.size),
        Check("A", "walking |Doppler| p90", _pct(dop, 90), 0.9, 1.5, "1.18 m/s", "m/s", dop.size),
    ]
    # Leakage and far points over every point of the recording.
    radar = s.radar_xyz
    r_all = np.concatenate([np.linalg.norm(w - radar, axis=1) for w in s.all_pts])
    leak = r_all < 0.3
    d_person = np.concatenate(
        [np.hypot(*(w[:, :2] - c[:2]).T) for w, c in zip(s.all_pts, s.centre, strict=True)]
    )
    non_leak = ~leak
    far = d_person[non_leak] > 1.0
    rep.checks += [
        Check(
            "A",
            "walking: points within 0.3 m of the radar",
            float(leak.mean()),
            0.01,
            0.08,
            "3.3 %",
            "",
            leak.size,
        ),
        Check(
            "A",
            "points > 1 m from the person (non-leakage)",
            float(far.mean()),
            0.01,
            0.08,
            "3.5 %",
            "",
            far.size,
        ),
    ]
    kinds = np.concatenate([lab["kind"] for lab in s.all_labels])
    rep.info["walking_point_shares"] = {
        name.lower(): round(float(np.mean(kinds == k)), 4)
        for name, k in ObjectKind.__members__.items()
    }
    rep.info["walking_person_points_mean"] = round(float(nv.mean()), 3) if nv.size else None


def _recording_checks(
    rep: CalibrationReport,
    s: _Series,
    name: str,
    mean_band: tuple[float, float],
    empty_band: tuple[float, float],
    target: str,
) -> None:
    n = s.n_all
    rep.checks += [
        Check(
            "A",
            f"{name}: all points/frame mean",
            float(n.mean()),
            *mean_band,
            target,
            "pts",
            n.size,
        ),
        Check(
            "A",
            f"{name}: empty frames share",
            float(np.mean(n == 0)),
            *empty_band,
            target,
            "",
            n.size,
        ),
    ]


def run_calibration(
    config: EmfallConfig,
    *,
    seed: int = 0,
    quick: bool = False,
    log: Callable[[str], None] | None = None,
) -> CalibrationReport:
    """Simulate every calibration scene and compare with calibration.md."""
    say = log or (lambda _m: None)
    rng = np.random.default_rng(seed)
    rep = CalibrationReport()
    hall = calibration_hall()
    chair = hall.seat("chair")
    scale = 0.4 if quick else 1.0
    subjects = [sample_subject(rng, f"C{i:02d}") for i in range(8)]

    say("walking")
    walk_s = 60.0 * scale
    walk = _series(_simulate(config, hall, [_walker(subjects[0], seed, walk_s, rng)], walk_s, seed))
    _walk_checks(rep, walk, config)

    say("sitting")
    script = Script((6.0, 2.5), np.pi, subject=subjects[1], seed=seed + 1)
    script.walk_to((4.4, 2.5)).sit_down(chair.usable_centre_xy_m, 0.45, 0.0).sit(10.0)
    script.stand_up().walk_to((6.5, 3.0))
    sit = _series(
        _simulate(config, hall, [Person(0, subjects[1], script)], script.duration_s, seed + 1)
    )
    _recording_checks(
        rep, sit, "sitting down (whole recording)", (1.5, 4.0), (0.20, 0.45), "mean 2.7, 33 % empty"
    )

    say("falls")
    fall_runs = []
    kinds: tuple[FallKind, ...] = ("forward", "backward", "sideways")
    for i, kind in enumerate(kinds):
        sc = Script((6.5, 2.5 + 0.4 * i), np.pi, subject=subjects[2 + i], seed=seed + 10 + i)
        sc.walk_to((3.5 + 0.5 * i, 2.5)).stand(1.0).fall(kind)
        sc.lie(10.0 * max(scale, 0.6), still=False)
        fall_runs.append(
            _series(
                _simulate(
                    config, hall, [Person(0, subjects[2 + i], sc)], sc.duration_s, seed + 10 + i
                )
            )
        )
    merged = _Series(
        t=np.concatenate([r.t for r in fall_runs]),
        person_pts=[p for r in fall_runs for p in r.person_pts],
        all_pts=[p for r in fall_runs for p in r.all_pts],
        all_labels=[p for r in fall_runs for p in r.all_labels],
        raw=[p for r in fall_runs for p in r.raw],
        centre=np.concatenate([r.centre for r in fall_runs]),
        top_z=np.concatenate([r.top_z for r in fall_runs]),
        activity=[a for r in fall_runs for a in r.activity],
        radar_xyz=fall_runs[0].radar_xyz,
    )
    _recording_checks(
        rep,
        merged,
        "falling and lying (whole recordings)",
        (0.7, 2.2),
        (0.35, 0.65),
        "mean 1.3, 51 % empty",
    )

    say("still person")
    sc = Script((6.0, 2.5), np.pi, subject=subjects[5], seed=seed + 20)
    sc.walk_to((3.5, 2.5)).still(8.0)
    still_start = sc.duration_s - 8.0
    still = _series(_simulate(config, hall, [Person(0, subjects[5], sc)], sc.duration_s, seed + 20))
    after = still.t >= still_start + 2.0
    rep.checks.append(
        Check(
            "A",
            "still person, >2 s still: person points/frame mean",
            float(still.n_person[after].mean()),
            0.0,
            1.0,
            "close to none",
            "pts",
            int(after.sum()),
        )
    )

    say("empty room")
    empty = _series(_simulate(config, hall, [], 30.0 * scale, seed + 30))
    rep.checks.append(
        Check(
            "B",
            "empty room: false points/frame mean",
            float(empty.n_all.mean()),
            2.0,
            5.0,
            "3.45",
            "pts",
            empty.n_all.size,
        )
    )

    say("postures")
    _posture_checks(rep, config, hall, subjects[6], seed + 40, walk, scale)
    say("descents")
    _descent_checks(rep, config, hall, subjects, seed + 50, 3 if quick else 6)
    rep.info["setup"] = {
        "radar": "fixed stand, 2.0 m high, 15 deg down tilt, hall 9 x 5 m",
        "snr_reference_db": config.sim.radar.snr_reference_db,
        "detection_threshold_db": config.sim.radar.detection_threshold_db,
        "seed": seed,
        "quick": quick,
    }
    return rep


def _posture_checks(
    rep: CalibrationReport,
    config: EmfallConfig,
    hall: Room,
    subject: Subject,
    seed: int,
    walk: _Series,
    scale: float,
) -> None:
    hold_s = 30.0 if scale >= 1.0 else 12.0
    chair = hall.seat("chair")
    sc = Script((6.0, 2.5), np.pi, subject=subject, seed=seed)
    sc.walk_to((4.0, 2.0)).stand(hold_s)
    t_stand = (sc.duration_s - hold_s, sc.duration_s)
    sc.sit_down(chair.usable_centre_xy_m, 0.45, 0.0).sit(hold_s)
    t_sit = (sc.duration_s - hold_s, sc.duration_s)
    sc.stand_up().walk_to((4.5, 2.5)).lie_down((4.5, 2.5), 0.0, kind="floor").lie(
        hold_s, still=False
    )
    t_lie = (sc.duration_s - hold_s, sc.duration_s)
    s = _series(_simulate(config, hall, [Person(0, subject, sc)], sc.duration_s, seed))
    mz = s.mean_z()
    extent = np.array([np.ptp(p["z"]) if len(p) >= 2 else np.nan for p in s.person_pts])
    targets = {"standing": 1.66, "walking": 1.29, "sitting": 0.91, "lying (floor)": 0.22}
    windows = {"standing": t_stand, "sitting": t_sit, "lying (floor)": t_lie}
    rows: dict[str, Any] = {}
    for name, target in targets.items():
        if name == "walking":
            z, ext = (
                walk.mean_z(),
                np.array([np.ptp(p["z"]) if len(p) >= 2 else np.nan for p in walk.person_pts]),
            )
        else:
            a, b = windows[name]
            sel = (s.t >= a + 1.0) & (s.t < b)
            z, ext = mz[sel], extent[sel]
        rep.checks.append(
            Check(
                "D",
                f"{name}: mean point height p50",
                _pct(z, 50),
                target - 0.25,
                target + 0.25,
                f"{target} m",
                "m",
                int(np.isfinite(z).sum()),
            )
        )
        rows[name] = {
            "p10": _pct(z, 10),
            "p50": _pct(z, 50),
            "p90": _pct(z, 90),
            "extent_p50": _pct(ext, 50),
        }
    a, b = t_stand
    sel = (s.t >= a + 1.0) & (s.t < b)
    jitter = float(np.nanstd(mz[sel])) if np.isfinite(mz[sel]).sum() > 2 else float("nan")
    rep.checks.append(
        Check(
            "D",
            "standing: std of the mean height within 10 s",
            jitter,
            0.2,
            0.5,
            "0.35",
            "m",
            int(np.isfinite(mz[sel]).sum()),
        )
    )
    rep.info["posture_heights_m"] = {
        k: {kk: round(vv, 3) if np.isfinite(vv) else None for kk, vv in v.items()}
        for k, v in rows.items()
    }


_TABLE_E = {
    "fall": (1.55, 1.11),
    "sit down": (0.54, 0.86),
    "squat": (1.11, 1.09),
    "bend": (0.78, 0.92),
}


def _descent_checks(
    rep: CalibrationReport,
    config: EmfallConfig,
    hall: Room,
    subjects: list[Subject],
    seed: int,
    n_clips: int,
) -> None:
    chair = hall.seat("chair")
    info: dict[str, Any] = {}
    fall_kinds: tuple[FallKind, ...] = ("forward", "backward", "sideways", "collapse")
    for name, (drop_t, desc_t) in _TABLE_E.items():
        drops, descents, true_drops, true_desc, peaks = [], [], [], [], []
        for i in range(n_clips):
            subject = subjects[i % len(subjects)]
            sc = Script((6.0, 2.5 + 0.2 * i), np.pi, subject=subject, seed=seed + i)
            # Walk in, stand (with the small movements that keep a standing person
            # visible), do the activity, stay down: like the clips of table E.
            if name == "sit down":
                seat_xy = chair.usable_centre_xy_m
                front = seat_xy + np.array([0.85 * subject.dims.thigh_m, 0.0])
                sc.walk_to(front).turn_to(0.0).stand(4.0)
                t_act = sc.duration_s
                sc.sit_down(seat_xy, 0.45, 0.0).sit(6.0)
            else:
                sc.walk_to((3.2 + 0.3 * i, 2.5)).stand(4.0)
                t_act = sc.duration_s
                if name == "fall":
                    sc.fall(fall_kinds[i % len(fall_kinds)])
                    sc.lie(6.0, still=False)
                elif name == "squat":
                    sc.squat(hold_s=6.0)
                else:
                    sc.bend(hold_s=6.0)
            t0 = t_act - 2.0
            run = _simulate(config, hall, [Person(0, subject, sc)], sc.duration_s, seed + i)
            s = _series(run)
            _before, _after, drop, descent = radar_descent(s, t_act)
            if np.isfinite(drop):
                drops.append(drop)
            if np.isfinite(descent):
                descents.append(descent)
            win = (s.t >= t0) & (s.t <= t_act + 4.5)
            dt = measure_descent(s.t[win], s.top_z[win], baseline_s=1.0)
            true_drops.append(dt.drop_m)
            true_desc.append(dt.descent_s)
            peaks.append(dt.peak_down_mps)
        rep.checks += [
            Check(
                "E",
                f"{name}: drop of the radar centroid height",
                _median(drops),
                0.7 * drop_t,
                1.3 * drop_t,
                f"{drop_t} m",
                "m",
                len(drops),
            ),
            Check(
                "E",
                f"{name}: 10-90 % descent time",
                _median(descents),
                0.7 * desc_t,
                1.3 * desc_t,
                f"{desc_t} s",
                "s",
                len(descents),
            ),
        ]
        rep.checks += [
            Check(
                "E-truth",
                f"{name}: drop of the true top-of-body height",
                _median(true_drops),
                0.7 * drop_t,
                1.3 * drop_t,
                f"{drop_t} m",
                "m",
                len(true_drops),
            ),
            Check(
                "E-truth",
                f"{name}: 10-90 % descent time, true top of body",
                _median(true_desc),
                0.7 * desc_t,
                1.3 * desc_t,
                f"{desc_t} s",
                "s",
                len(true_desc),
            ),
        ]
        info[name] = {
            "truth_top_z_drop_m": round(_median(true_drops), 3),
            "truth_top_z_descent_s": round(_median(true_desc), 3),
            "truth_peak_down_mps": round(_median(peaks), 3),
        }
    rep.info["descent_truth"] = info


def _median(values: list[float]) -> float:
    return float(np.median(values)) if values else float("nan")


def format_report(report: CalibrationReport) -> str:
    """A plain-text table: section, statistic, simulated value, target, tolerance, status."""
    lines = [
        f"{'':2} {'sec':7}  {'statistic':<52} {'simulated':>10}  {'tolerance':>17}  target",
    ]
    for c in report.checks:
        value = f"{c.measured:.3g}" if np.isfinite(c.measured) else "n/a"
        tol = f"[{c.lo:.3g}, {c.hi:.3g}]"
        mark = "ok" if c.ok else "XX"
        lines.append(
            f"{mark:2} {c.section:7}  {c.name:<52} {value:>10}  {tol:>17}  {c.target}"
            f"{'' if not c.unit else ' (' + c.unit + ')'}"
        )
    n_bad = sum(not c.ok for c in report.checks)
    lines.append(f"{len(report.checks) - n_bad}/{len(report.checks)} within tolerance")
    return "\n".join(lines)
