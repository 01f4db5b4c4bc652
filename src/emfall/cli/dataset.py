"""``emfall dataset make|stats``: the EM-Fall-Home-sim dataset."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from emfall.cli._common import add_config_argument, progress

EXAMPLE = """examples:
  emfall dataset make --out data/emfall-home-sim --seed 0 --per-class 30
  emfall dataset make --out /tmp/small --per-class 2 --format npz,mcap
  emfall dataset stats data/emfall-home-sim
"""


def register(sub: Any) -> argparse.ArgumentParser:
    p: argparse.ArgumentParser = sub.add_parser(
        "dataset",
        help="make or describe the simulated EM-Fall-Home-sim dataset",
        description=(
            "EM-Fall-Home-sim: for each scenario type (normal, low visibility, occlusion), "
            "N fall and N non-fall sequences (jump, walk, lie, squat, sit and fall-like hard "
            "cases), each a 3 s event window with context, per-frame truth, drop-phase labels, "
            "subject and room ids, and a manifest."
        ),
        epilog=EXAMPLE,
    )
    actions = p.add_subparsers(dest="action", metavar="<action>")
    actions.required = True
    mk = actions.add_parser(
        "make",
        help="simulate and write the dataset",
        epilog=EXAMPLE,
        description="Simulate and write EM-Fall-Home-sim to a directory.",
    )
    mk.add_argument(
        "--out",
        type=Path,
        required=True,
        help="output directory; must be new or empty unless --force",
    )
    mk.add_argument(
        "--force",
        action="store_true",
        help="replace the dataset in a non-empty --out (its sequences are deleted first)",
    )
    mk.add_argument("--seed", type=int, default=0, help="random seed (0)")
    mk.add_argument(
        "--per-class",
        type=int,
        default=30,
        help="fall and non-fall sequences per scenario type (30, as in the paper)",
    )
    mk.add_argument(
        "--format",
        default="npz",
        help="comma-separated formats: npz (always written), mcap (one MCAP per sequence)",
    )
    mk.add_argument("--workers", type=int, default=0, help="processes (0 = all cores)")
    su = mk.add_argument_group(
        "radar set-ups",
        "Each sequence draws its radar from a mix (recorded as 'setup' in the manifest). "
        "Default mix: robot-carried 60 % (0.8-1.3 m) / fixed 40 % (1.4-2.2 m), down-tilt "
        "0-15 deg where the radar still sees a standing head 2 m away and the floor from "
        "3 m on, 3D People Tracking 75 % (55 ms frames 70 %, 100 ms 30 %) / "
        "minor-motion 25 % (100 ms); radar module IWR6843ISK 50 % / AOP-style "
        "wide-elevation 50 %.",
    )
    su.add_argument(
        "--setups",
        choices=("mix", "config"),
        default="mix",
        help="mix: draw set-ups (default); config: every sequence uses the config's radar",
    )
    su.add_argument("--platforms", default="robot,fixed", help="robot,fixed (both)")
    su.add_argument("--robot-height", default="0.8:1.3", help="robot mount heights LO:HI m")
    su.add_argument("--fixed-height", default="1.4:2.2", help="fixed mount heights LO:HI m")
    su.add_argument("--tilt", default="0:15", help="down-tilts LO:HI deg (0:15)")
    su.add_argument("--frame-periods", default="0.055,0.1", help="frame periods, s")
    su.add_argument("--profiles", default="3dpt,minor_motion", help="firmware profiles")
    su.add_argument(
        "--modules",
        default="isk,aop",
        help="radar modules: isk (±20 deg elevation search), aop (wide elevation)",
    )
    add_config_argument(mk)
    mk.set_defaults(func=run_make)
    st = actions.add_parser(
        "stats",
        help="counts per class and scenario",
        epilog=EXAMPLE,
        description="Print counts per class, activity and scenario of a dataset directory.",
    )
    st.add_argument("dir", type=Path, help="dataset directory")
    st.add_argument("--json", action="store_true", help="print JSON instead of a table")
    st.set_defaults(func=run_stats)
    return p


def run_make(args: argparse.Namespace) -> int:
    from emfall.cli._common import check_output_dir, load_cli_config
    from emfall.errors import ConfigError
    from emfall.sim.scenes.generate import make_dataset

    formats = tuple(f.strip() for f in args.format.split(",") if f.strip())
    bad = [f for f in formats if f not in ("npz", "mcap")]
    if bad:
        raise ConfigError(f"argument --format: unknown format {bad[0]!r}; allowed: npz, mcap")
    if args.per_class < 1:
        raise ConfigError(f"argument --per-class must be >= 1; got {args.per_class}")
    setups = _setup_mix(args)
    config = load_cli_config(args.config)
    # Before any work: never replace an existing dataset unasked (issue 7 item 2).
    check_output_dir(args.out, force=args.force)
    result = make_dataset(
        args.out,
        seed=args.seed,
        per_class=args.per_class,
        formats=formats,
        workers=args.workers,
        config=config,
        progress=lambda it, n: progress(it, total=n, label="sequences"),
        setups=setups,
    )
    print(
        f"wrote {result.num_sequences} sequences ({result.num_frames} frames) to {args.out} "
        f"in {result.elapsed_s:.1f} s"
    )
    return 0


def _span(option: str, text: str) -> tuple[float, float]:
    from emfall.errors import ConfigError

    try:
        lo, hi = (float(v) for v in text.split(":"))
    except ValueError:
        raise ConfigError(f"argument {option} must be LO:HI (two numbers); got {text!r}") from None
    return lo, hi


def _setup_mix(args: argparse.Namespace) -> Any:
    from emfall.errors import ConfigError
    from emfall.sim.scenes.setups import SetupMix

    if args.setups == "config":
        return None
    try:
        periods = tuple(float(v) for v in args.frame_periods.split(",") if v.strip())
    except ValueError:
        raise ConfigError(
            "argument --frame-periods must be numbers separated by commas; "
            f"got {args.frame_periods!r}"
        ) from None
    return SetupMix(
        platforms=tuple(p.strip() for p in args.platforms.split(",") if p.strip()),
        robot_height_m=_span("--robot-height", args.robot_height),
        fixed_height_m=_span("--fixed-height", args.fixed_height),
        tilt_deg=_span("--tilt", args.tilt),
        frame_periods_s=periods,
        profiles=tuple(p.strip() for p in args.profiles.split(",") if p.strip()),
        modules=tuple(m.strip() for m in args.modules.split(",") if m.strip()),
    )


def run_stats(args: argparse.Namespace) -> int:
    from emfall.sim.scenes.dataset_stats import dataset_stats, format_stats

    stats = dataset_stats(args.dir)
    if args.json:
        print(json.dumps(stats, indent=2))
    else:
        print(format_stats(stats))
    return 0
