"""The fall detector on recordings drawn from real radars' statistics (``emfall.eval.realistic``).

A second yardstick beside ``benchmarks/robustness.py`` (which uses the physics simulator):
fixed radars at {1.2, 1.7, 2.2} m × {0, 8, 15}° down-tilt × {55, 100} ms frames, each
activity of ``emfall.eval.realistic.ACTIVITIES`` (three kinds of fall, seven non-falls, hard
ones included) seen by an IWR6843 3D People Tracking cloud (``3dpt``), an IWRL6432
pose-and-fall cloud (``pose``), and as a track-only log (TI TLV 1010/1012, ``track``). Every
recording goes through ``Pipeline.from_config`` / ``step(frame, None)`` with the mount and
frame period set in the config (and ``perception.source = "radar"`` for track-only logs).

Prints one JSON object: TPR / FPR / F1 overall, by variant, by mount height, tilt, frame
period and activity, events per caught fall, latency after the impact (p50 / p90 / max), and
the run time. ``--quick`` runs 4 mounts × 1 seed (CI-sized, about a minute); the default runs
all 18 mounts × ``--reps`` seeds.

Opt-in extras beyond the default grid (kept out of it so numbers stay comparable across
sessions): ``--variants ...,lowpower`` (an IWRL6432 at 1-5 points a frame that keeps still
people) and ``--extra`` (adds a fall in mid-stride, ``fall_walking``).

Run: ``PYTHONPATH=src nice -n 10 python benchmarks/realistic.py [--quick] [--reps N]
[--variants 3dpt,pose,track,lowpower] [--extra] [--config FILE]``.
"""

from __future__ import annotations

import argparse
import itertools
import json
import time
from collections import defaultdict
from collections.abc import Iterable
from typing import Any

import numpy as np

from emfall.config import load_config
from emfall.eval.realistic import (
    ACTIVITIES,
    ALL_ACTIVITIES,
    CaseResult,
    RealisticCase,
    run_case,
)

HEIGHTS = (1.2, 1.7, 2.2)
TILTS = (0.0, 8.0, 15.0)
PERIODS = (0.055, 0.1)
#: variant name -> (profile, source)
VARIANTS: dict[str, tuple[str, str]] = {
    "3dpt": ("3dpt", "points"),
    "pose": ("pose", "points"),
    "track": ("3dpt", "track"),
    "lowpower": ("lowpower", "points"),
}
QUICK_MOUNTS = ((1.2, 0.0, 0.055), (1.7, 8.0, 0.1), (2.2, 15.0, 0.055), (2.2, 8.0, 0.1))


def _rates(results: Iterable[CaseResult]) -> dict[str, Any]:
    rs = list(results)
    pos = [r for r in rs if r.case.is_fall]
    neg = [r for r in rs if not r.case.is_fall]
    tp = sum(r.caught for r in pos)
    fp = sum(r.false_alarm for r in neg)
    tpr = tp / len(pos) if pos else float("nan")
    fpr = fp / len(neg) if neg else float("nan")
    prec = tp / (tp + fp) if tp + fp else float("nan")
    f1 = 2 * prec * tpr / (prec + tpr) if tp else 0.0
    out: dict[str, Any] = {
        "falls": len(pos),
        "negatives": len(neg),
        "tpr": round(tpr, 3),
        "fpr": round(fpr, 3),
        "f1": round(f1, 3),
    }
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="4 mounts, 1 seed")
    ap.add_argument("--reps", type=int, default=1, help="seeds per mount and activity")
    ap.add_argument("--variants", default="3dpt,pose,track", help="comma list of variants")
    ap.add_argument("--config", default=None, help="a TOML config to start from")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--extra", action="store_true", help="add the mid-stride fall (fall_walking)")
    ap.add_argument(
        "--keep-period",
        action="store_true",
        help="leave radar.frame_period_s at the config's value and send frames without a "
        "period (as decoded TI frames arrive): a user who does not set it",
    )
    ap.add_argument(
        "--keep-source",
        action="store_true",
        help="track-only recordings with the config's perception.source (default auto) "
        "instead of source = radar",
    )
    args = ap.parse_args()

    base = load_config(args.config) if args.config else load_config()
    variants = [v.strip() for v in args.variants.split(",") if v.strip()]
    for v in variants:
        if v not in VARIANTS:
            raise SystemExit(f"unknown variant {v!r}; expected one of {sorted(VARIANTS)}")
    mounts = QUICK_MOUNTS if args.quick else tuple(itertools.product(HEIGHTS, TILTS, PERIODS))
    reps = 1 if args.quick else args.reps
    activities = ALL_ACTIVITIES if args.extra else ACTIVITIES

    t0 = time.perf_counter()
    results: list[CaseResult] = []
    variant_of: dict[int, str] = {}
    for (height, tilt, period), variant, act, rep in itertools.product(
        mounts, variants, activities, range(reps)
    ):
        profile, source = VARIANTS[variant]
        case = RealisticCase(
            act,
            height,
            tilt,
            period,
            profile,
            source,
            seed=args.seed * 1000 + rep,  # type: ignore[arg-type]
        )
        res = run_case(case, base, set_period=not args.keep_period, set_source=not args.keep_source)
        variant_of[id(res)] = variant
        results.append(res)
    elapsed = time.perf_counter() - t0

    def group(key: Any) -> dict[str, Any]:
        groups: dict[str, list[CaseResult]] = defaultdict(list)
        for r in results:
            groups[str(key(r))].append(r)
        return {k: _rates(v) for k, v in sorted(groups.items())}

    by_activity: dict[str, dict[str, float]] = {}
    for act in activities:
        rs = [r for r in results if r.case.activity == act]
        rate = (
            sum(r.caught for r in rs) / len(rs)
            if rs and rs[0].case.is_fall
            else sum(r.false_alarm for r in rs) / max(len(rs), 1)
        )
        key = "caught" if rs and rs[0].case.is_fall else "false_alarm"
        by_activity[act] = {"n": len(rs), key: round(rate, 3)}
    by_act_variant: dict[str, dict[str, float]] = {}
    for v in variants:
        for act in activities:
            rs = [r for r in results if variant_of[id(r)] == v and r.case.activity == act]
            if not rs:
                continue
            if rs[0].case.is_fall:
                by_act_variant[f"{v}/{act}"] = {"caught": round(np.mean([r.caught for r in rs]), 3)}
            else:
                by_act_variant[f"{v}/{act}"] = {
                    "false_alarm": round(np.mean([r.false_alarm for r in rs]), 3)
                }
    caught = [r for r in results if r.caught]
    lat = np.array([r.latency_s for r in caught]) if caught else np.zeros(0)
    report = {
        "benchmark": "realistic",
        "quick": args.quick,
        "mounts": len(mounts),
        "reps": reps,
        "seed": args.seed,
        "activities": list(activities),
        "period_set": not args.keep_period,
        "source_set": not args.keep_source,
        "recordings": len(results),
        "overall": _rates(results),
        "by_variant": group(lambda r: variant_of[id(r)]),
        "by_height": group(lambda r: r.case.height_m),
        "by_tilt": group(lambda r: r.case.tilt_deg),
        "by_period": group(lambda r: r.case.frame_period_s),
        "by_mount": group(lambda r: f"{r.case.height_m:g}m/{r.case.tilt_deg:g}deg"),
        "by_activity": by_activity,
        "by_variant_activity": by_act_variant,
        "one_event_per_caught_fall": round(
            float(np.mean([r.events == 1 for r in caught])) if caught else float("nan"), 3
        ),
        "latency_after_impact_s": {
            "p50": round(float(np.percentile(lat, 50)), 2) if lat.size else None,
            "p90": round(float(np.percentile(lat, 90)), 2) if lat.size else None,
            "max": round(float(lat.max()), 2) if lat.size else None,
        },
        "seconds": round(elapsed, 1),
    }
    print(json.dumps(report, indent=1))


if __name__ == "__main__":
    main()
