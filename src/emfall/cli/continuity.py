"""``emfall continuity``: the mobile-vs-fixed continuity experiment (issue 12 §4)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from emfall.cli._common import add_config_argument

EXAMPLE = """example:
  emfall continuity --duration 1800 --seed 0 --falls 3 --out results/continuity
"""


def register(sub: Any) -> argparse.ArgumentParser:
    p: argparse.ArgumentParser = sub.add_parser(
        "continuity",
        help="mobile vs fixed radar: time tracked and falls detected over a simulated day",
        description=(
            "Run one simulated day in a four-room apartment with (a) one fixed radar in the "
            "living room, (b) one fixed radar per room and (c) the robot following with "
            "emfall.control (and (c') without active verification); write continuity.json, "
            "continuity.md (the table) and coverage.png. Floor-plan view model, see "
            "emfall.eval.continuity."
        ),
        epilog=EXAMPLE,
    )
    p.add_argument("--duration", type=float, default=1800.0, help="seconds of the day (1800)")
    p.add_argument("--seed", type=int, default=0, help="random seed (0)")
    p.add_argument("--falls", type=int, default=3, help="falls during the day (3)")
    p.add_argument("--out", type=Path, required=True, help="output folder")
    add_config_argument(p)
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    import math

    from emfall.cli._common import counted, load_cli_config, positive
    from emfall.errors import ConfigError
    from emfall.eval.continuity import run_continuity, write_report

    positive("--duration", args.duration)
    if args.falls < 0:
        raise ConfigError(f"argument --falls must be >= 0; got {args.falls}")
    if args.out.exists() and not args.out.is_dir():
        raise ConfigError(f"--out {args.out} exists and is not a folder")
    config = load_cli_config(args.config)
    # two robot settings (with and without verification), one unit per control step
    total = 2 * math.ceil(args.duration / config.control.observation_period_s)
    with counted("robot settings", total) as advance:
        result = run_continuity(
            duration_s=args.duration,
            seed=args.seed,
            n_falls=args.falls,
            config=config,
            progress=advance,
        )
    paths = write_report(result, args.out)
    print(paths["md"].read_text(encoding="utf-8"), end="")
    print(f"wrote {paths['json']}, {paths['md']}, {paths['png']}")
    return 0
