"""``emfall evaluate``: the paper's protocol on a dataset; markdown + JSON report."""

from __future__ import annotations

import argparse
from collections.abc import Callable
from pathlib import Path
from typing import Any

from emfall.cli._common import add_config_argument, progress

EXAMPLE = """examples:
  emfall evaluate --dataset data/emfall-home-sim --out out/eval
  emfall evaluate --dataset /tmp/small --out /tmp/eval --quick
  emfall evaluate decision --quick      (the decision-capacity experiment, see its --help)
  emfall evaluate continuity --out out/continuity   (mobile vs fixed radar, see its --help)

Writes REPORT_DIR/report.md (the paper's Table II layout, the paper's numbers beside ours,
latency, errors by activity), results.json (every number, every split, every sequence) and
config.toml (the resolved config). --quick: 2 splits and 3 epochs (smoke test only).
"""


def register(sub: Any) -> argparse.ArgumentParser:
    p: argparse.ArgumentParser = sub.add_parser(
        "evaluate",
        help="run the paper's evaluation protocol on a dataset",
        description=(
            "Per scenario type, N random splits of 20 + 20 train / 5 + 5 validation / 5 + 5 "
            "test sequences (paper Sec. IV-A): train the drop detector on each split, run the "
            "online detector over the test sequences, report Accuracy, TPR, FPR, F1, AUROC, "
            "AUPRC, MCC (scikit-learn), mean ± std over splits, and detection latency."
        ),
        epilog=EXAMPLE,
    )
    # Not required by argparse: ``emfall evaluate decision`` needs neither (checked in run).
    p.add_argument("--dataset", type=Path, default=None, help="dataset directory (required)")
    p.add_argument("--out", type=Path, default=None, help="report directory (required)")
    p.add_argument("--splits", type=int, default=30, help="splits per scenario type (30)")
    p.add_argument("--seed", type=int, default=0, help="seed of the splits (0)")
    p.add_argument("--quick", action="store_true", help="2 splits, 3 epochs: a smoke test")
    p.add_argument(
        "--methods",
        default="all",
        help="comma-separated baselines to compare with EM-Fall: 4d_image, elder_fall, "
        "lt_fall, bilstm, stgcn; 'all' (default) or 'none'",
    )
    p.add_argument(
        "--ablation-splits",
        type=int,
        default=5,
        help="splits per scenario type for each ablation setting (5; 0 = no ablations)",
    )
    p.add_argument(
        "--group-folds",
        type=int,
        default=4,
        help="folds of leave-subject-out and leave-room-out (by the simulator's room_id): "
        "whole subjects / rooms held out per fold, every sequence tested once (4 each; "
        "0 = none)",
    )
    p.add_argument(
        "--day-minutes",
        type=float,
        default=0.0,
        help="also simulate this many minutes of free-running life (pet, following robot, "
        "a few falls) and report false alarms per hour and missed falls for every method "
        "(0 = off, the default: about 25 s of CPU per simulated minute; --quick caps at 1)",
    )
    p.add_argument(
        "--workers",
        type=int,
        default=1,
        help="processes for perception, the splits, the baselines' fits, the ablations and "
        "the group folds (1; the results are the same for any number: every sequence, split "
        "and method is seeded on its own)",
    )
    p.add_argument(
        "--tracks",
        choices=("pipeline", "oracle"),
        default="pipeline",
        help="tracks from the real perception (default) or from the simulator's truth",
    )
    add_config_argument(p)
    p.set_defaults(func=run)
    from emfall.cli.evaluate_decision import add_subcommand

    add_subcommand(p)  # emfall evaluate decision ...
    from emfall.cli.continuity import add_evaluate_subcommand

    add_evaluate_subcommand(p)  # emfall evaluate continuity ...
    return p


def run(args: argparse.Namespace) -> int:
    import dataclasses
    import time

    from emfall.cli._common import load_cli_config
    from emfall.config import config_to_toml
    from emfall.errors import ConfigError
    from emfall.eval.data import load_sequence_tracks
    from emfall.eval.protocol import run_protocol, summarise
    from emfall.eval.report import write_report

    missing = [f for f in ("dataset", "out") if getattr(args, f) is None]
    if missing:
        raise ConfigError(
            "the following arguments are required: "
            + ", ".join("--" + m for m in missing)
            + " (or 'emfall evaluate decision')"
        )
    if args.splits < 1:
        raise ConfigError(f"argument --splits must be >= 1; got {args.splits}")
    if not 1 <= args.workers <= 16:
        raise ConfigError(f"argument --workers must be in [1, 16]; got {args.workers}")
    config = load_cli_config(args.config)
    splits = args.splits
    if args.quick:
        splits = min(splits, 2)
        inf = config.inference
        config = dataclasses.replace(
            config,
            inference=dataclasses.replace(inf, mlp=dataclasses.replace(inf.mlp, epochs=3)),
        )
    t_perc = time.perf_counter()
    datas = load_sequence_tracks(
        args.dataset,
        config,
        tracks=args.tracks,
        progress=lambda it, n: progress(it, total=n, label="perception"),
        workers=args.workers,
    )
    from emfall.eval.comparison import with_tracked_subject

    datas = with_tracked_subject(datas)
    t_perc = time.perf_counter() - t_perc
    by_type: dict[str, list[Any]] = {}
    for d in datas:
        by_type.setdefault(d.info.scenario_type, []).append(d)
    model_cache: dict[Any, Any] = {}  # trained models, reused by the ablations
    rows_cache: dict[Any, Any] = {}  # each sequence's training rows, for every split
    t_main = time.perf_counter()
    results = run_protocol(
        by_type,
        config.inference,
        n_splits=splits,
        seed=args.seed,
        progress=lambda it, n: progress(it, total=n, label="splits"),
        model_cache=model_cache,
        workers=args.workers,
        rows_cache=rows_cache,
    )
    t_main = time.perf_counter() - t_main
    summary = summarise(results)
    from emfall.eval.protocol import split_sizes

    sizes = {
        stype: split_sizes(
            min(sum(d.info.is_fall for d in ds), sum(not d.info.is_fall for d in ds))
        )
        for stype, ds in by_type.items()
    }
    first = next(iter(sizes.values()))
    header = {
        "split_sizes": " / ".join(f"{n} + {n}" for n in first),
        "dataset": str(args.dataset),
        "splits": splits,
        "seed": args.seed,
        "tracks": args.tracks,
        "quick": bool(args.quick),
    }
    paths = write_report(args.out, summary, results, header, config_to_toml(config))
    for stype, entry in summary.items():
        print(
            f"{stype:15s} TPR {100 * entry['tpr']['mean']:5.1f}%  "
            f"FPR {100 * entry['fpr']['mean']:5.1f}%  F1 {100 * entry['f1']['mean']:5.1f}%  "
            f"latency p50 {entry['latency_s']['p50']:.2f} s"
        )
    stages = {"perception (once per sequence)": t_perc, "EM-Fall protocol (train + detect)": t_main}
    paths += _comparison(
        args, config, by_type, datas, results, splits, (model_cache, rows_cache), stages
    )
    print("wrote " + ", ".join(str(p) for p in paths))
    return 0


def _methods(text: str) -> list[str]:
    from emfall.baselines import BASELINES
    from emfall.errors import ConfigError

    if text == "all":
        return list(BASELINES)
    if text == "none":
        return []
    names = [m.strip() for m in text.split(",") if m.strip()]
    unknown = [m for m in names if m not in BASELINES]
    if unknown:
        raise ConfigError(
            f"argument --methods: unknown {', '.join(unknown)}; expected some of "
            f"{', '.join(BASELINES)}, 'all' or 'none'"
        )
    return names


def _comparison(
    args: argparse.Namespace,
    config: Any,
    by_type: dict[str, list[Any]],
    datas: list[Any],
    results: list[Any],
    splits: int,
    caches: tuple[dict[Any, Any], dict[Any, Any]],
    stages: dict[str, float],
) -> list[Path]:
    """The baselines on the same splits, the ablations, unseen subjects and rooms, the
    figures: appended to report.md and results.json (``emfall.eval.comparison``)."""
    import functools
    import json
    import time

    import numpy as np

    from emfall.errors import ConfigError, RecordingError
    from emfall.eval.comparison import (
        EMFALL,
        person_sequences,
        run_ablations,
        run_baselines,
        run_group_folds,
    )
    from emfall.eval.comparison_report import (
        comparison_json,
        comparison_markdown,
        write_figures,
    )
    from emfall.eval.protocol import run_protocol

    if args.ablation_splits < 0 or args.group_folds < 0:
        raise ConfigError("arguments --ablation-splits and --group-folds must be >= 0")
    methods = _methods(args.methods)
    model_cache, rows_cache = caches
    quick = bool(args.quick)
    params = {m: {"epochs": 5} for m in methods} if quick else {}
    ablation_splits = min(args.ablation_splits, 1) if quick else args.ablation_splits
    ablation_splits = min(ablation_splits, splits)  # the main protocol's first splits
    if args.group_folds == 1:
        raise ConfigError("argument --group-folds must be 0 or >= 2; got 1")
    group_folds = min(args.group_folds, 2) if quick else args.group_folds
    start = time.perf_counter()
    stage_s: dict[str, float] = dict(stages)
    base, fit_times = run_baselines(
        by_type, methods, n_splits=splits, seed=args.seed, params=params,
        progress=lambda it, n: progress(it, total=n, label="baselines"), workers=args.workers,
    )  # fmt: skip
    by_method = {EMFALL: results, **base}
    stage_s["baselines"] = time.perf_counter() - start
    t_stage = time.perf_counter()
    ablations = None
    if ablation_splits:
        ablations = run_ablations(
            by_type, config.inference, n_splits=ablation_splits, seed=args.seed,
            run=functools.partial(run_protocol, workers=args.workers, rows_cache=rows_cache),
            progress=lambda it, n: progress(it, total=n, label="ablations"),
            main=results, main_splits=splits, model_cache=model_cache,
        )  # fmt: skip
    stage_s["ablations"] = time.perf_counter() - t_stage
    t_stage = time.perf_counter()
    groups = {}
    if group_folds:
        groupings: list[tuple[str, Callable[[Any], str]]] = [
            ("Leave-subject-out", lambda i: str(i.subject_id)),
            ("Leave-room-out (room_id)", lambda i: str(getattr(i, "room_id", i.scene))),
        ]
        persons = person_sequences(datas)  # one encoding cache for both groupings
        for title, key in groupings:
            if len({key(d.info) for d in datas}) < 2:
                continue
            groups[title] = run_group_folds(
                datas, key, [EMFALL, *methods], config.inference, seed=args.seed,
                n_folds=group_folds, params=params, workers=args.workers, persons=persons,
                rows_cache=rows_cache,
                progress=lambda it, n: progress(it, total=n, label="folds"),
            )  # fmt: skip
    stage_s["group folds"] = time.perf_counter() - t_stage
    t_stage = time.perf_counter()
    days = _free_running(args, config, datas, methods, params, quick)
    if days is not None:
        stage_s["free-running days"] = time.perf_counter() - t_stage
    elapsed = time.perf_counter() - start
    try:
        figures = write_figures(args.out, by_method)
        md = comparison_markdown(
            by_method, fit_times, ablations, groups,
            {d.info.seq_id: d.info.activity for d in datas},
            {d.info.seq_id: bool(d.info.meta.get("pet")) for d in datas},
            figures, rng=np.random.default_rng(args.seed), n_boot=200 if quick else 1000,
            pet_jump={d.info.seq_id: bool(d.pet_jump_off_s) for d in datas},
        )  # fmt: skip
        md += (
            f"\nComparison, ablations ({ablation_splits} splits per type and setting: the "
            f"main protocol's first) and group folds ({group_folds} per grouping) took "
            f"{elapsed:.0f} s.\n\n| Stage | time (s) |\n|---|---|\n"
            + "".join(f"| {k} | {v:.0f} |\n" for k, v in stage_s.items())
        )
        md += _availability(datas, results)
        if days is not None:
            from emfall.eval.free_running import (
                free_running_markdown,
                write_free_running_figure,
            )

            md += free_running_markdown(days[0], days[1], days[2])
            figures.append(write_free_running_figure(days[0], args.out / "free_running.png"))
        report = args.out / "report.md"
        report.write_text(report.read_text(encoding="utf-8") + md, encoding="utf-8")
        js = args.out / "results.json"
        payload = json.loads(js.read_text(encoding="utf-8"))
        payload["comparison"] = comparison_json(by_method, fit_times, ablations, groups)
        if days is not None:
            payload["comparison"]["free_running"] = {
                "minutes": sum(s.duration_s for s in days[1]) / 60.0,
                "segments": [
                    {"family": s.family, "seed": s.seed, "falls_s": list(s.falls_s)}
                    for s in days[1]
                ],
                "methods": {m: r.as_json() for m, r in days[0].items()},
                "simulate_s": days[2],
            }
        payload["header"]["comparison_s"] = round(elapsed, 1)
        payload["header"]["stage_s"] = {k: round(v, 1) for k, v in stage_s.items()}
        js.write_text(json.dumps(_finite(payload), indent=1), encoding="utf-8")
    except OSError as exc:
        raise RecordingError(f"cannot write the report to {args.out}: {exc}") from exc
    for stype in by_type:
        from emfall.eval.comparison_report import best_baseline

        best = best_baseline(by_method, stype)
        if best is not None:
            mcc = np.nanmean([r.test["mcc"] for r in base[best] if r.scenario_type == stype])
            print(f"{stype:15s} best baseline {best} MCC {100 * mcc:5.1f}%")
    return figures


def _availability(datas: list[Any], results: list[Any]) -> str:
    """The cross-modality availability section (empty for recordings without the
    simulator's poses)."""
    from emfall.eval.availability import availability_markdown, availability_table, radar_verdicts

    rows = availability_table(
        [d.info for d in datas], radar_verdicts([r.outcomes for r in results])
    )
    if not rows:
        return ""
    from emfall.errors import ConfigError
    from emfall.sim.scenes.scenarios import scene_family

    desc = {}
    for r in rows:
        try:
            desc[r.family] = scene_family(r.family).description
        except (ConfigError, KeyError, ValueError):
            desc[r.family] = ""
    return availability_markdown(rows, desc)


def _free_running(
    args: argparse.Namespace,
    config: Any,
    datas: list[Any],
    methods: list[str],
    params: dict[str, Any],
    quick: bool,
) -> tuple[dict[str, Any], list[Any], float] | None:
    """Free-running days (``emfall.eval.free_running``): every method trained on the whole
    dataset, then run over the same simulated minutes. None when ``--day-minutes`` is 0."""
    import dataclasses
    import time

    from emfall.errors import ConfigError

    minutes = float(args.day_minutes)
    if minutes < 0 or minutes > 24 * 60:
        raise ConfigError(f"argument --day-minutes must be in [0, 1440]; got {minutes}")
    if minutes == 0:
        return None
    if quick:
        minutes = min(minutes, 1.0)
    from emfall.baselines import make_baseline
    from emfall.eval.comparison import person_sequences
    from emfall.eval.free_running import run_free_days, simulate_day
    from emfall.eval.training import train_models
    from emfall.inference.detector import FallDetector

    # the 100-ms frames of TI's 3D People Tracking configuration (in the dataset's mix):
    # half the simulation cost of 55-ms frames; every window of the methods is in seconds
    day_cfg = dataclasses.replace(
        config, radar=dataclasses.replace(config.radar, frame_period_s=0.1)
    )
    t0 = time.perf_counter()
    segments = simulate_day(
        day_cfg, minutes=minutes, segment_s=min(120.0, minutes * 60.0), seed=args.seed,
        progress=lambda it, n: progress(it, total=n, label="free-running segments"),
    )  # fmt: skip
    simulate_s = time.perf_counter() - t0
    labels = [bool(d.info.is_fall) for d in datas]
    persons = person_sequences(datas)
    fitted = {
        m: make_baseline(m, **params.get(m, {})).fit(persons, labels, seed=args.seed)
        for m in methods
    }
    ours = train_models(datas, config.inference, modes=("points",))
    extra = {"emfall_shipped": FallDetector.from_config(config.inference)}
    results = run_free_days(segments, config.inference, ours, fitted, extra_detectors=extra)
    for m, r in results.items():
        print(
            f"free-running {m:14s} {r.false_alarms} false alarms in {r.hours:.2f} h, "
            f"{r.missed}/{r.falls} falls missed"
        )
    return results, segments, simulate_s


def _finite(value: Any) -> Any:
    import math

    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_finite(v) for v in value]
    return value
