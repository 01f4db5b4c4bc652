"""False alarms per hour and missed falls of the shipped detector on free-running simulated
days (issue 11 §3, ``emfall.eval.free_running``). Prints one JSON object.

Usage: ``python benchmarks/free_running.py [--minutes 10] [--seed 1] [--fall-probability 0.5]``.

Only the shipped EM-Fall model is run (no dataset needed). ``emfall evaluate --dataset DIR
--day-minutes M`` runs the same days for EM-Fall trained on the dataset and every baseline.
"""

from __future__ import annotations

import argparse
import json
import os
import time

from emfall.config import load_config_dict
from emfall.eval.free_running import run_free_days, simulate_day
from emfall.inference.detector import FallDetector


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--minutes", type=float, default=10.0)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--fall-probability", type=float, default=0.5)
    args = ap.parse_args()
    cfg = load_config_dict({"radar": {"frame_period_s": 0.1}})
    t0 = time.perf_counter()
    segs = simulate_day(
        cfg, minutes=args.minutes, segment_s=120.0, seed=args.seed,
        fall_probability=args.fall_probability,
    )  # fmt: skip
    simulate_s = time.perf_counter() - t0
    det = FallDetector.from_config(cfg.inference)
    res = run_free_days(segs, cfg.inference, det.models, {})
    out = {
        "load_average_1min": os.getloadavg()[0],
        "simulate_s": simulate_s,
        "segments": [{"family": s.family, "pet": s.pet, "falls_s": s.falls_s} for s in segs],
        "shipped_model": res["emfall"].as_json(),
    }
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
