"""``emfall evaluate continuity`` (alias ``emfall continuity``): the mobile-vs-fixed
continuity experiment (issue 12 §4)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from emfall.cli._common import add_config_argument

EXAMPLE = """example:
  emfall evaluate continuity --duration 1800 --seed 0 --falls 3 --out results/continuity
  emfall evaluate continuity --model radar --duration 240 --falls 2 --out results/cont-radar
  emfall continuity ...   (the same command, kept as an alias)
"""


DESCRIPTION = (
    "Run one simulated day in a four-room apartment with (a) one fixed radar in the "
    "living room, (b) one fixed radar per room and (c) the robot following with "
    "emfall.control (and (c') without active verification); write continuity.json, "
    "continuity.md (the table) and coverage.png. --model floor-plan (default): the view "
    "model of emfall.eval.continuity, a perfect detector whenever in view; --model radar: "
    "the radar simulator's apartment through the real Pipeline (emfall.eval.continuity_radar)."
)
HELP = "mobile vs fixed radar: time tracked and falls detected over a simulated day"


def _add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--duration", type=float, default=1800.0, help="seconds of the day (1800)")
    p.add_argument("--seed", type=int, default=0, help="random seed (0)")
    p.add_argument("--falls", type=int, default=3, help="falls during the day (3)")
    p.add_argument("--out", type=Path, required=True, help="output folder")
    p.add_argument(
        "--model",
        choices=("floor-plan", "radar"),
        default="floor-plan",
        help="floor-plan: the view model with a perfect detector in view (default, fast); "
        "radar: the radar simulator's apartment with every frame through the Pipeline, "
        "falls detected by the real detector (slow: about 0.1 s CPU per simulated second "
        "and setting; use days of minutes)",
    )
    add_config_argument(p)
    p.set_defaults(func=run)


def register(sub: Any) -> argparse.ArgumentParser:
    """``emfall continuity`` (kept as an alias of ``emfall evaluate continuity``)."""
    p: argparse.ArgumentParser = sub.add_parser(
        "continuity",
        help=HELP + " (alias of 'emfall evaluate continuity')",
        description=DESCRIPTION,
        epilog=EXAMPLE,
    )
    _add_arguments(p)
    return p


def add_evaluate_subcommand(evaluate_parser: argparse.ArgumentParser) -> None:
    """Add ``continuity`` under ``emfall evaluate`` (beside ``decision``).

    ``evaluate_parser`` already holds its sub-command action (``emfall evaluate decision``);
    argparse allows one per parser, so the new command joins that one.
    """
    found = [a for a in evaluate_parser._actions if isinstance(a, argparse._SubParsersAction)]
    if not found:  # pragma: no cover - the evaluate parser always has one
        raise RuntimeError("emfall evaluate has no sub-commands to join")
    action = found[0]
    action.metavar = "[decision|continuity]"
    p = action.add_parser(
        "continuity",
        help=HELP,
        description=DESCRIPTION,
        epilog=EXAMPLE.splitlines()[0] + "\n" + EXAMPLE.splitlines()[1] + "\n",
    )
    _add_arguments(p)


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
    if args.model == "radar":
        from emfall.eval.continuity_radar import run_continuity_radar

        with counted("simulations", 6) as advance:
            result = run_continuity_radar(
                duration_s=args.duration,
                seed=args.seed,
                n_falls=args.falls,
                config=config,
                progress=advance,
            )
    else:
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
