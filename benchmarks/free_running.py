"""False alarms per 8 hours and missed falls on free-running simulated days (issue 11 §3,
``emfall.eval.free_running``). Prints one JSON object.

Usage::

    python benchmarks/free_running.py [--minutes 10] [--seed 1] [--fall-probability 0.5]
        [--dataset DIR] [--methods all|none|4d_image,...] [--segments FILE] [--figure PNG]

Without ``--dataset`` only the shipped EM-Fall model is run (key ``emfall``). With it,
EM-Fall trained on the whole dataset (``emfall``), the shipped model (``emfall_shipped``)
and every baseline in ``--methods`` (trained on the same sequences, their default training
settings) are run over the same simulated minutes.
``--segments FILE`` keeps the simulated, perceived segments: read from FILE when it exists
(same minutes, seed and fall probability, checked), else simulated and written there, so
the detectors can be measured again after a detector change without simulating again (a
free-running minute costs about 25 s of CPU; perception must not have changed in between).
The file is a local pickle cache: only load files this script wrote. ``--figure`` writes the
false-alarm / missed-fall bar chart.
"""

from __future__ import annotations

import argparse
import json
import os
import pickle
import time
from pathlib import Path
from typing import Any

from emfall.config import load_config_dict
from emfall.eval.free_running import run_free_days, simulate_day, write_free_running_figure
from emfall.inference.detector import FallDetector


def _segments(args: argparse.Namespace, cfg: Any) -> tuple[list[Any], float | None]:
    key = {"minutes": args.minutes, "seed": args.seed, "fall_probability": args.fall_probability}
    path = Path(args.segments) if args.segments else None
    if path is not None and path.exists():
        saved = pickle.loads(path.read_bytes())
        if saved.get("key") != key:
            raise SystemExit(f"{path} holds segments of {saved.get('key')}; asked for {key}")
        return list(saved["segments"]), None
    t0 = time.perf_counter()
    segs = simulate_day(
        cfg, minutes=args.minutes, segment_s=120.0, seed=args.seed,
        fall_probability=args.fall_probability,
    )  # fmt: skip
    simulate_s = time.perf_counter() - t0
    if path is not None:
        path.write_bytes(pickle.dumps({"key": key, "segments": segs}))
    return segs, simulate_s


def _trained(dataset: str, methods: str, cfg: Any) -> tuple[dict[str, Any], dict[str, Any]]:
    """EM-Fall's models and the fitted baselines, trained on every sequence of ``dataset``."""
    from emfall.baselines import BASELINES, make_baseline
    from emfall.eval.comparison import person_sequences, with_tracked_subject
    from emfall.eval.data import load_sequence_tracks
    from emfall.eval.training import train_models

    names = list(BASELINES) if methods == "all" else [] if methods == "none" else methods.split(",")
    datas = with_tracked_subject(load_sequence_tracks(dataset, load_config_dict({})))
    labels = [bool(d.info.is_fall) for d in datas]
    persons = person_sequences(datas)
    fitted = {m: make_baseline(m).fit(persons, labels, seed=0) for m in names}
    return train_models(datas, cfg.inference, modes=("points",)), fitted


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--minutes", type=float, default=10.0)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--fall-probability", type=float, default=0.5)
    ap.add_argument("--dataset", default=None, help="train EM-Fall and the baselines on it")
    ap.add_argument("--methods", default="all", help="baselines with --dataset (all)")
    ap.add_argument("--segments", default=None, help="cache of the simulated segments")
    ap.add_argument("--figure", default=None, help="write the bar chart here (PNG)")
    args = ap.parse_args()
    cfg = load_config_dict({"radar": {"frame_period_s": 0.1}})
    segs, simulate_s = _segments(args, cfg)
    shipped = FallDetector.from_config(cfg.inference)
    out: dict[str, Any] = {"load_average_1min": os.getloadavg()[0], "simulate_s": simulate_s}
    t0 = time.perf_counter()
    if args.dataset:
        ours, fitted = _trained(args.dataset, args.methods, cfg)
        out["train_s"] = time.perf_counter() - t0
        res = run_free_days(
            segs, cfg.inference, ours, fitted, extra_detectors={"emfall_shipped": shipped}
        )
    else:
        res = run_free_days(segs, cfg.inference, shipped.models, {})
    out["segments"] = [{"family": s.family, "pet": s.pet, "falls_s": s.falls_s} for s in segs]
    out["hours"] = res["emfall"].hours
    # with --dataset "emfall" is trained on it and "emfall_shipped" is the shipped model (what
    # a user runs); without, "emfall" is the shipped model
    out["methods"] = {m: r.as_json() for m, r in res.items()}
    out["shipped_model"] = out["methods"]["emfall_shipped" if args.dataset else "emfall"]
    if args.figure:
        write_free_running_figure(res, Path(args.figure))
        out["figure"] = args.figure
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
