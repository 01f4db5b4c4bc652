"""Robustness sweep of the fall detector along the outside evaluation's axes.

Fixed radar (``robot_state=None``) at mount height {1.2, 1.7, 2.2} m × down-tilt {0, 8, 15}° ×
frame period {0.055, 0.1} s; per mount a set of simulated falls (forward, backward, sideways,
collapse, from sitting) and hard negatives (sit on a chair, sit fast on a sofa, squat, bend,
lie on a bed, lie on the floor, walk, walk with a cat jumping about), each seen four ways:

- density ``sim``: the cloud as simulated (3D People Tracking profile, about 3 points a frame);
- density ``thin``: the same frames thinned to 1–5 points with 20 % extra empty frames
  (``emfall.eval.sparse``, level ``1-5``, seeded), like an IWRL6432 cloud or real 3DPT after
  a fall;
- source ``points``: our perception on the cloud; source ``radar``: a track-only log (TI TLV
  1010/1012 rows made from the tracks perception held on that cloud, no points) read with
  ``perception.source = "radar"``.

Each sequence runs through ``Pipeline`` as the contract calls it (config with the mount and
frame period, ``step(frame, None)``, ``reset`` between recordings; perception and the
detector separately, which is what ``Pipeline.step`` composes). A fall is *caught* when a
``kind="fall"`` event is confirmed after the simulated impact − 0.5 s; a false alarm is any fall
event in a non-fall sequence. Per cell: TPR, FPR, share of caught falls with exactly one event,
confirmation latency after the impact (p50 / max), misses and false alarms by activity; then
the same pooled over each axis, and overall.

Prints one JSON object. The default run (18 mounts × 12 sequences × 4 variants) takes about
8 minutes under ``nice`` on a shared 2-core machine; ``--quick`` is CI-sized (4 mounts × 5).

Run: ``PYTHONPATH=src nice -n 10 python benchmarks/robustness.py [--quick] [--model M]
[--config F]``.
"""

from __future__ import annotations

import argparse
import dataclasses
import itertools
import json
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any

import numpy as np

from emfall.config import EmfallConfig, RuleConfig, load_config
from emfall.eval.robustness import (
    perceive,
    radar_config,
    simulate_case,
    sweep_specs,
    track_only_frames,
)
from emfall.eval.sparse import SPARSE_LEVELS, thin_frames
from emfall.eval.tracks import FrameTracks
from emfall.inference.detector import FallDetector, load_detector_models
from emfall.inference.rule import StageValues, decide, settled_limit
from emfall.perception.stage import mount_of

DENSITIES = ("sim", "thin")
SOURCES = ("points", "radar")
#: An event confirmed this long before the simulated impact is not a detection of it (s).
EARLY_SLACK_S = 0.5


@dataclass(slots=True)
class Perceived:
    """One sequence as one variant sees it."""

    mount: tuple[float, float, float]
    density: str
    source: str
    name: str
    is_fall: bool
    t_impact_s: float
    t: list[float]
    frames: list[FrameTracks]


def perceive_sweep(
    base: EmfallConfig,
    mounts: Iterable[tuple[float, float, float]],
    *,
    falls: int,
    negatives: int,
    seed: int,
    log: Callable[[str], None] = lambda s: None,
) -> list[Perceived]:
    """Simulate every case once and perceive it in the four variants."""
    out: list[Perceived] = []
    for h, tilt, period in mounts:
        cfg = radar_config(base, h, tilt, period)
        cfg_radar = dataclasses.replace(
            cfg, perception=dataclasses.replace(cfg.perception, source="radar")
        )
        started = time.perf_counter()
        cases = sweep_specs(h, tilt, period, falls=falls, negatives=negatives, seed=seed)
        for k, case in enumerate(cases):
            frames, t_impact = simulate_case(case, cfg)
            t = [f.timestamp_s for f in frames]
            for density in DENSITIES:
                cloud = (
                    frames
                    if density == "sim"
                    else list(thin_frames(frames, SPARSE_LEVELS["1-5"], seed * 1000 + k))
                )
                tracks = perceive(cloud, cfg)
                log_only = track_only_frames(cloud, tracks, mount_of(cfg))
                for source in SOURCES:
                    tr = tracks if source == "points" else perceive(log_only, cfg_radar)
                    out.append(
                        Perceived(
                            (h, tilt, period),
                            density,
                            source,
                            case.name,
                            case.is_fall,
                            t_impact,
                            t,
                            tr,
                        )
                    )
        log(f"mount {h} m {tilt} deg {period} s: {len(cases)} sequences, "
            f"{time.perf_counter() - started:.1f} s")  # fmt: skip
    return out


@dataclass(frozen=True, slots=True)
class Outcome:
    """The detector's verdict on one perceived sequence."""

    p: Perceived
    caught: bool
    events: int
    latency_s: float
    #: Why: for a missed fall the stages that said no (``diagnose``), for a false alarm the
    #: evidence that let it through; empty otherwise.
    why: tuple[str, ...] = ()


def failed_stages(
    values: StageValues, rule: RuleConfig, threshold: float, track: bool
) -> list[str]:
    """The stages of ``rule.decide`` that rejected a candidate with these ``values``."""
    fails: list[str] = []
    if rule.use_drop and not (values.p_drop >= threshold or values.physical):
        fails.append("D")
    verdict = decide(values, rule, drop_threshold=threshold, width_available=not track)
    staged = rule.max_descent_s > 0.0 and values.descent_s > rule.max_descent_s
    if not verdict.z1:
        fails.append("descent" if staged else "z1")
    if rule.use_post_fall:
        if values.R_h <= rule.tau_r:
            fails.append("R_h")
        settled = values.settled_m
        if rule.use_settled and settled == settled and not settled < settled_limit(values, rule):
            fails.append("settled")
        if rule.use_width and not track and values.W_max <= rule.tau_w_m:
            fails.append("W_max")
    return fails


def diagnose(p: Perceived, detector: FallDetector, caught: bool) -> tuple[str, ...]:
    """Which stage said no to a missed fall; which evidence raised a false alarm.

    A missed fall with no candidate at all (no drop episode on a human track) is
    ``no_candidate``; otherwise the stages that rejected the judged candidate closest to the
    impact (``failed_stages``). A false alarm lists the stage values of its event's candidate
    (``trigger:mlp|physical``, ``settled<h_th`` or ``settled:unknown``, ``R_h``/``W_max``).
    """
    cfg = detector.config
    track = p.source == "radar"
    judged = detector.judged
    if p.is_fall and not caught:
        near = [j for j in judged if j[1] >= p.t_impact_s - 2.0]
        if not near:
            return ("no_candidate",) if not judged else ("candidate_before_impact",)
        best = min(near, key=lambda j: abs(j[1] - p.t_impact_s))
        return tuple(failed_stages(best[4], cfg.rule, cfg.mlp.threshold, track)) or ("other",)
    if not p.is_fall and caught:
        fired = [j for j in judged if j[3]]
        if not fired:
            return ("unknown",)
        v = fired[0][4]
        trig = "physical" if v.physical and v.p_drop < cfg.mlp.threshold else "mlp"
        settled = "unknown" if v.settled_m != v.settled_m else f"{v.settled_m:.2f}"
        return (
            f"trigger:{trig}",
            f"p_drop:{v.p_drop:.2f}",
            f"drop:{max(v.drop_span_m, v.drop_m, -v.H_avg):.2f}",
            f"R_h:{v.R_h:.2f}",
            f"settled:{settled}",
            f"W_max:{v.W_max:.2f}",
            f"standing:{v.standing_m:.2f}",
            f"descent_s:{v.descent_s:.2f}",
        )
    return ()


def detect(
    items: Iterable[Perceived],
    detector: FallDetector,
    *,
    radar_x: float = EmfallConfig().radar.mount.x_m,
    fov_deg: float = EmfallConfig().perception.elevation_fov_deg,
) -> list[Outcome]:
    """Run ``detector`` (reset before each, told the sequence's fixed mount at ``radar_x``,
    y = 0, as ``Pipeline`` tells it) over every perceived sequence."""
    out: list[Outcome] = []
    for p in items:
        detector.reset()
        h, tilt, _period = p.mount
        detector.set_fixed_radar((radar_x, 0.0, h), tilt, fov_deg)
        times: list[float] = []
        for t, frame in zip(p.t, p.frames, strict=True):
            times.extend(e.t_confirmed_s for e in detector.update(frame, t) if e.kind == "fall")
        if p.is_fall:
            after = [x for x in times if x >= p.t_impact_s - EARLY_SLACK_S]
            lat = after[0] - p.t_impact_s if after else float("nan")
            caught = bool(after)
            out.append(Outcome(p, caught, len(times), lat, diagnose(p, detector, caught)))
        else:
            caught = bool(times)
            why = diagnose(p, detector, caught)
            out.append(Outcome(p, caught, len(times), float("nan"), why))
    return out


def diagnosis(outs: list[Outcome]) -> dict[str, Any]:
    """Per-stage diagnosis: for missed falls, how often each stage said no (by source and
    density, and per fall activity); for false alarms, each one with its evidence."""
    missed: dict[str, dict[str, int]] = {}
    for o in outs:
        if o.p.is_fall and not o.caught:
            for key in ("all", f"{o.p.density}/{o.p.source}", o.p.name):
                row = missed.setdefault(key, {"missed": 0})
                row["missed"] += 1
                for stage in o.why:
                    row[stage] = row.get(stage, 0) + 1
    alarms = [
        {
            "activity": o.p.name,
            "mount": list(o.p.mount),
            "variant": f"{o.p.density}/{o.p.source}",
            "evidence": list(o.why),
        }
        for o in outs
        if not o.p.is_fall and o.caught
    ]
    return {"missed_falls_by_stage": missed, "false_alarms": alarms}


def summary(outs: list[Outcome]) -> dict[str, Any]:
    """TPR, FPR, one-event share, latency, misses and false alarms of a group."""
    falls = [o for o in outs if o.p.is_fall]
    negs = [o for o in outs if not o.p.is_fall]
    caught = [o for o in falls if o.caught]
    lat = sorted(o.latency_s for o in caught)
    return {
        "falls": len(falls),
        "negatives": len(negs),
        "tpr": round(len(caught) / len(falls), 3) if falls else None,
        "fpr": round(sum(o.caught for o in negs) / len(negs), 3) if negs else None,
        "one_event_share": round(sum(o.events == 1 for o in caught) / len(caught), 3)
        if caught
        else None,
        "latency_p50_s": round(float(np.median(lat)), 2) if lat else None,
        "latency_max_s": round(lat[-1], 2) if lat else None,
        "missed": sorted(o.p.name for o in falls if not o.caught),
        "false_alarms": sorted(o.p.name for o in negs if o.caught),
    }


def report(outs: list[Outcome]) -> dict[str, Any]:
    """Per cell, per axis and overall."""
    cells: dict[tuple[Any, ...], list[Outcome]] = {}
    for o in outs:
        cells.setdefault((*o.p.mount, o.p.density, o.p.source), []).append(o)
    rows = []
    for (h, tilt, period, density, source), group in cells.items():
        rows.append(
            {
                "height_m": h,
                "tilt_deg": tilt,
                "frame_period_s": period,
                "density": density,
                "source": source,
                **summary(group),
            }
        )
    axes: dict[str, dict[str, Any]] = {}
    for name, key in (
        ("height_m", lambda o: o.p.mount[0]),
        ("tilt_deg", lambda o: o.p.mount[1]),
        ("frame_period_s", lambda o: o.p.mount[2]),
        ("density", lambda o: o.p.density),
        ("source", lambda o: o.p.source),
        ("density_source", lambda o: f"{o.p.density}/{o.p.source}"),
    ):
        groups: dict[str, list[Outcome]] = {}
        for o in outs:
            groups.setdefault(str(key(o)), []).append(o)
        axes[name] = {k: _short(summary(v)) for k, v in groups.items()}
    by_act: dict[str, list[Outcome]] = {}
    for o in outs:
        by_act.setdefault(o.p.name, []).append(o)
    activities = {
        k: (summary(v)["tpr"] if v[0].p.is_fall else summary(v)["fpr"]) for k, v in by_act.items()
    }
    return {
        "overall": _short(summary(outs)),
        "diagnosis": diagnosis(outs),
        "axes": axes,
        "activity_rate": activities,
        "cells": rows,
    }


def _short(s: dict[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in s.items() if k not in ("missed", "false_alarms")}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="CI-sized: 4 mounts x 5 sequences")
    ap.add_argument("--falls", type=int, default=None, help="falls per mount (4; quick 2)")
    ap.add_argument("--negatives", type=int, default=None, help="negatives per mount (8; quick 3)")
    ap.add_argument("--seed", type=int, default=11, help="sweep seed (11)")
    ap.add_argument("--heights", default=None, help="mount heights (m), default 1.2,1.7,2.2")
    ap.add_argument("--tilts", default=None, help="down-tilts (deg), default 0,8,15")
    ap.add_argument("--periods", default="0.055,0.1", help="frame periods (s)")
    ap.add_argument("--model", default="", help="model file (default: the shipped one)")
    ap.add_argument("--config", default=None, help="a TOML config to start from (defaults)")
    args = ap.parse_args()
    heights = args.heights or ("1.2,2.2" if args.quick else "1.2,1.7,2.2")
    tilts = args.tilts or ("8" if args.quick else "0,8,15")
    falls = args.falls if args.falls is not None else (2 if args.quick else 4)
    negatives = args.negatives if args.negatives is not None else (3 if args.quick else 8)
    mounts = list(
        itertools.product(
            (float(v) for v in heights.split(",")),
            (float(v) for v in tilts.split(",")),
            (float(v) for v in args.periods.split(",")),
        )
    )
    base = load_config(args.config) if args.config else EmfallConfig()
    inf = base.inference
    model = args.model or inf.mlp.model_path
    inf = dataclasses.replace(inf, mlp=dataclasses.replace(inf.mlp, model_path=model))
    base = dataclasses.replace(base, inference=inf)
    started = time.perf_counter()
    items = perceive_sweep(
        base,
        mounts,
        falls=falls,
        negatives=negatives,
        seed=args.seed,
        log=lambda s: print(s, file=__import__("sys").stderr, flush=True),
    )
    detector = FallDetector(inf, load_detector_models(model))
    outs = detect(items, detector)
    result = {
        "benchmark": "robustness",
        "model": model or "shipped",
        "config": args.config or "",
        "seed": args.seed,
        "mounts": len(mounts),
        "falls_per_mount": falls,
        "negatives_per_mount": negatives,
        **report(outs),
        "elapsed_s": round(time.perf_counter() - started, 1),
    }
    print(json.dumps(result, indent=1))


if __name__ == "__main__":
    main()
