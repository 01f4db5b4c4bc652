"""Stage D alone: how well the MLP's drop probability separates drop frames from the rest.

On both yardsticks (``emfall.eval.realistic``: recordings drawn from real radars' statistics;
``benchmarks/robustness.py``'s simulator sweep), every recording is perceived once by
``Pipeline`` (inference off, a fixed radar, ``step(frame, None)``), then the detector runs over
the tracks and every frame gets a score: the largest drop probability among the tracks the
detector follows (0 when it follows none).

- positives: the frames of fall recordings inside the drop phase (realistic: from the last
  frame at which the drawn height was still within 5 % of its fall from the standing height,
  to the impact; simulator: the dataset's ``drop`` phase, ``t_drop_start_s`` to
  ``t_impact_s``), extended by ``--lag`` seconds (h_avg pools the last 0.5 s, so the features
  see a drop up to that late);
- negatives: every frame of the non-fall recordings (chair, sofa, squat, bend, bed, floor lie,
  walk, pet); the other frames of fall recordings are not used (the training labelling).

Prints one JSON object per yardstick: frame AUROC of ``p_drop`` (overall and per variant),
the share of negative frames with ``p >= threshold`` and of positive frames, and per
recording the share of falls whose drop reaches the threshold and of non-falls in which any
frame does ("D fires").

Run: ``PYTHONPATH=src nice -n 10 python benchmarks/drop_auroc.py [--model M] [--yardstick
realistic|sim|both] [--seed S] [--cache DIR]``. The perception of each yardstick is cached in
``--cache`` (keyed by yardstick and seed), so other models are scored in seconds.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import pickle
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
from sklearn.metrics import roc_auc_score

from emfall.config import EmfallConfig
from emfall.eval.realistic import ACTIVITIES, RealisticCase, make_recording, realistic_config
from emfall.eval.robustness import perceive
from emfall.inference.detector import FallDetector, load_detector_models

REAL_MOUNTS = ((1.2, 0.0, 0.055), (1.7, 8.0, 0.1), (2.2, 15.0, 0.055), (2.2, 8.0, 0.1))
#: --full: every mount of benchmarks/realistic.py's grid.
REAL_MOUNTS_FULL = tuple(
    (h, tilt, p) for h in (1.2, 1.7, 2.2) for tilt in (0.0, 8.0, 15.0) for p in (0.055, 0.1)
)
REAL_VARIANTS = {"3dpt": ("3dpt", "points"), "pose": ("pose", "points"), "track": ("3dpt", "track")}


@dataclasses.dataclass(slots=True)
class Item:
    """One perceived recording with its drop window."""

    variant: str
    mount: tuple[float, float, float]
    radar_x: float
    name: str
    is_fall: bool
    t_drop_start: float
    t_impact: float
    t: list[float]
    frames: list[Any]


def _descent_start(t: np.ndarray, h: np.ndarray, t_impact: float) -> float:
    before = t <= t_impact
    h0 = float(h[0])
    h_imp = float(np.interp(t_impact, t, h))
    level = h0 - 0.05 * (h0 - h_imp)
    high = np.flatnonzero(before & (h >= level))
    return float(t[high[-1]]) if high.size else float(t[0])


def perceive_realistic(
    base: EmfallConfig, seed: int, log: Any, mounts: Any = REAL_MOUNTS
) -> list[Item]:
    out: list[Item] = []
    for mount in mounts:
        for variant, (profile, source) in REAL_VARIANTS.items():
            for act in ACTIVITIES:
                case = RealisticCase(act, *mount, profile, source, seed=seed * 1000)  # type: ignore[arg-type]
                rec = make_recording(case)
                cfg = realistic_config(base, case)
                t = [f.timestamp_s for f in rec.frames]
                t_start = (
                    _descent_start(np.asarray(t), rec.height_m, rec.t_impact_s)
                    if case.is_fall
                    else float("nan")
                )
                tracks = perceive(rec.frames, cfg)
                out.append(
                    Item(
                        variant,
                        mount,
                        0.0,
                        act,
                        case.is_fall,
                        t_start,
                        rec.t_impact_s,
                        t,
                        tracks,
                    )
                )
        log(f"realistic mount {mount}: done")
    return out


def perceive_sim(base: EmfallConfig, seed: int, log: Any) -> list[Item]:
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    import robustness as rob
    from emfall.eval.robustness import sweep_specs
    from emfall.sim.scenes.sequences import build_sequence

    mounts = [(1.2, 8.0, 0.055), (1.2, 8.0, 0.1), (2.2, 8.0, 0.055), (2.2, 8.0, 0.1)]
    items = rob.perceive_sweep(base, mounts, falls=2, negatives=3, seed=seed, log=log)
    starts: dict[str, float] = {}
    for h, tilt, period in mounts:
        cfg = rob.radar_config(base, h, tilt, period)
        for case in sweep_specs(h, tilt, period, falls=2, negatives=3, seed=seed):
            if case.is_fall:
                _scene, meta = build_sequence(case.spec, cfg)
                starts[f"{(h, tilt, period)}{case.name}"] = float(meta["fall"]["t_drop_start_s"])
    out: list[Item] = []
    for p in items:
        key = f"{p.mount}{p.name}"
        out.append(
            Item(
                f"{p.density}/{p.source}",
                p.mount,
                base.radar.mount.x_m,
                p.name,
                p.is_fall,
                starts.get(key, float("nan")),
                p.t_impact_s,
                p.t,
                p.frames,
            )
        )
    return out


def score(items: list[Item], detector: FallDetector, lag: float, fov: float) -> dict[str, Any]:
    thr = detector.config.mlp.threshold
    scores: dict[str, list[tuple[np.ndarray, np.ndarray]]] = {}
    rec_fall: list[float] = []
    rec_neg: list[float] = []
    for it in items:
        detector.reset()
        h, tilt, _period = it.mount
        detector.set_fixed_radar((it.radar_x, 0.0, h), tilt, fov)
        p = np.zeros(len(it.t))
        for i, (t, frame) in enumerate(zip(it.t, it.frames, strict=True)):
            detector.update(frame, t)
            probs = detector.probabilities
            p[i] = max(probs.values()) if probs else 0.0
        ta = np.asarray(it.t)
        if it.is_fall:
            sel = (ta >= it.t_drop_start) & (ta <= it.t_impact + lag)
            if not np.any(sel):
                continue
            y = np.ones(int(sel.sum()), dtype=bool)
            scores.setdefault(it.variant, []).append((p[sel], y))
            rec_fall.append(float(np.max(p[sel])))
        else:
            scores.setdefault(it.variant, []).append((p, np.zeros(p.shape[0], dtype=bool)))
            rec_neg.append(float(np.max(p)) if p.size else 0.0)

    def summary(rows: list[tuple[np.ndarray, np.ndarray]]) -> dict[str, Any]:
        pp = np.concatenate([r[0] for r in rows])
        yy = np.concatenate([r[1] for r in rows])
        pos, neg = pp[yy], pp[~yy]
        auc = float(roc_auc_score(yy, pp)) if pos.size and neg.size else float("nan")
        return {
            "auroc": round(auc, 3),
            "pos_frames": int(pos.size),
            "neg_frames": int(neg.size),
            "pos_frames_over_thr": round(float(np.mean(pos >= thr)), 3) if pos.size else None,
            "neg_frames_over_thr": round(float(np.mean(neg >= thr)), 3) if neg.size else None,
            "neg_p50": round(float(np.median(neg)), 3) if neg.size else None,
            "pos_p50": round(float(np.median(pos)), 3) if pos.size else None,
        }

    every = [r for rows in scores.values() for r in rows]
    return {
        "overall": summary(every),
        "by_variant": {k: summary(v) for k, v in sorted(scores.items())},
        "falls_reaching_thr": round(float(np.mean(np.array(rec_fall) >= thr)), 3)
        if rec_fall
        else None,
        "non_falls_firing_D": round(float(np.mean(np.array(rec_neg) >= thr)), 3)
        if rec_neg
        else None,
        # per recording: the drop window's peak (falls) against the whole recording's peak
        # (non-falls), i.e. how well D alone could veto a non-fall
        "recording_auroc": round(
            float(
                roc_auc_score(
                    np.r_[np.ones(len(rec_fall)), np.zeros(len(rec_neg))], np.r_[rec_fall, rec_neg]
                )
            ),
            3,
        )
        if rec_fall and rec_neg
        else None,
        # the share of non-falls D lets through at the threshold that keeps 95 % of falls
        "non_falls_firing_at_95pct_falls": round(
            float(np.mean(np.array(rec_neg) >= np.percentile(rec_fall, 5.0))), 3
        )
        if rec_fall and rec_neg
        else None,
        "threshold": thr,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--model", default="", help="model file (default: the shipped one)")
    ap.add_argument("--yardstick", choices=("realistic", "sim", "both"), default="both")
    ap.add_argument("--seed", type=int, default=None, help="realistic 0 / sim 11 by default")
    ap.add_argument("--lag", type=float, default=0.5, help="seconds after the impact (0.5)")
    ap.add_argument("--cache", default="", help="directory caching the perception")
    ap.add_argument("--full", action="store_true", help="realistic: all 18 mounts (4 otherwise)")
    args = ap.parse_args()
    base = EmfallConfig()
    inf = dataclasses.replace(
        base.inference, mlp=dataclasses.replace(base.inference.mlp, model_path=args.model)
    )
    detector = FallDetector(inf, load_detector_models(args.model))
    fov = base.perception.elevation_fov_deg
    out: dict[str, Any] = {"benchmark": "drop_auroc", "model": args.model or "shipped"}
    kinds = ("realistic", "sim") if args.yardstick == "both" else (args.yardstick,)
    for kind in kinds:
        seed = args.seed if args.seed is not None else (0 if kind == "realistic" else 11)
        started = time.perf_counter()
        tag = f"{kind}_{seed}" + ("_full" if args.full and kind == "realistic" else "")
        path = Path(args.cache) / f"drop_auroc_{tag}.pkl" if args.cache else None
        if path is not None and path.is_file():
            items = pickle.loads(path.read_bytes())  # our own cache, written below
        else:

            def log(s: str) -> None:
                print(s, file=sys.stderr, flush=True)

            if kind == "realistic":
                mounts = REAL_MOUNTS_FULL if args.full else REAL_MOUNTS
                items = perceive_realistic(base, seed, log, mounts)
            else:
                items = perceive_sim(base, seed, log)
            if path is not None:
                path.parent.mkdir(parents=True, exist_ok=True)
                path.write_bytes(pickle.dumps(items))
        out[kind] = {
            "seed": seed,
            "recordings": len(items),
            **score(items, detector, args.lag, fov),
            "elapsed_s": round(time.perf_counter() - started, 1),
        }
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
