"""Calibration tables D and E: point heights per posture, drops and descent times.

Table D compares the mean point height of the person's cloud standing, walking, sitting and
lying with the recordings; table E the drop and the 10–90 % descent time of a fall, sitting
down, a squat and a bend, on the radar cloud (``radar_descent``) and on the true
top-of-body height (``measure_descent``, the ``E-truth`` rows).
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from emfall.config import EmfallConfig
from emfall.sim.calibration.report import CalibrationReport, Check, median, percentile
from emfall.sim.calibration.scenes import FrameSeries, frame_series, radar_descent, simulate
from emfall.sim.home.room import Room
from emfall.sim.people.descent import measure_descent
from emfall.sim.people.falls import FallKind
from emfall.sim.people.person import Person
from emfall.sim.people.script import Script
from emfall.sim.people.subject import Subject
from emfall.sim.scenes.setups import with_module

__all__ = ["descent_checks", "posture_checks"]


def posture_checks(
    rep: CalibrationReport,
    config: EmfallConfig,
    hall: Room,
    subject: Subject,
    seed: int,
    walk: FrameSeries,
    scale: float,
) -> None:
    """Table D: mean point height standing, walking (from ``walk``), sitting, lying."""
    hold_s = 30.0 if scale >= 1.0 else 12.0
    chair = hall.seat("chair")
    sc = Script((6.0, 2.5), np.pi, subject=subject, seed=seed)
    sc.walk_to((4.0, 2.0)).stand(hold_s)
    t_stand = (sc.duration_s - hold_s, sc.duration_s)
    # Seated facing the radar, as in a recording made to measure a seated person.
    sc.sit_down(chair.usable_centre_xy_m, 0.45, np.pi).sit(hold_s)
    t_sit = (sc.duration_s - hold_s, sc.duration_s)
    # A lying person is seen rarely (slow limb movements): hold twice as long for a sample.
    # Lying at the standing posture's range (3.8 m), not farther: at 4.3 m only the moving
    # arms reach the cloud and the range-growing elevation bias lifts them by 0.3 m.
    lie_s = 2.0 * hold_s
    sc.stand_up().walk_to((4.0, 2.5)).lie_down((4.0, 2.5), 0.0, kind="floor").lie(
        lie_s, still=False
    )
    t_lie = (sc.duration_s - lie_s, sc.duration_s)
    s = frame_series(simulate(config, hall, [Person(0, subject, sc)], sc.duration_s, seed))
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
                percentile(z, 50),
                target - 0.25,
                target + 0.25,
                f"{target} m",
                "m",
                int(np.isfinite(z).sum()),
            )
        )
        rows[name] = {
            "p10": percentile(z, 10),
            "p50": percentile(z, 50),
            "p90": percentile(z, 90),
            "extent_p50": percentile(ext, 50),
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


def descent_checks(
    rep: CalibrationReport,
    config: EmfallConfig,
    hall: Room,
    subjects: list[Subject],
    seed: int,
    n_clips: int,
) -> None:
    """Table E: drop and 10-90 % descent time, radar cloud and true top of body.

    Table E was recorded with an IWR6843AOP, so the radar rows are measured on the
    AOP-style module (``emfall.sim.scenes.setups.RADAR_MODULES``) at the same stand.
    """
    config = dataclasses.replace(
        config, sim=dataclasses.replace(config.sim, radar=with_module(config.sim.radar, "aop"))
    )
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
                front = seat_xy - np.array([0.85 * subject.dims.thigh_m, 0.0])
                sc.walk_to(front).turn_to(np.pi).stand(4.0)
                t_act = sc.duration_s
                sc.sit_down(seat_xy, 0.45, np.pi).sit(6.0)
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
            run = simulate(config, hall, [Person(0, subject, sc)], sc.duration_s, seed + i)
            s = frame_series(run)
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
                median(drops),
                0.7 * drop_t,
                1.3 * drop_t,
                f"{drop_t} m",
                "m",
                len(drops),
            ),
            Check(
                "E",
                f"{name}: 10-90 % descent time",
                median(descents),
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
                median(true_drops),
                0.7 * drop_t,
                1.3 * drop_t,
                f"{drop_t} m",
                "m",
                len(true_drops),
            ),
            Check(
                "E-truth",
                f"{name}: 10-90 % descent time, true top of body",
                median(true_desc),
                0.7 * desc_t,
                1.3 * desc_t,
                f"{desc_t} s",
                "s",
                len(true_desc),
            ),
        ]
        info[name] = {
            "truth_top_z_drop_m": round(median(true_drops), 3),
            "truth_top_z_descent_s": round(median(true_desc), 3),
            "truth_peak_down_mps": round(median(peaks), 3),
        }
    rep.info["descent_truth"] = info
