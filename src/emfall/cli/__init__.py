"""The ``emfall`` console script.

Each command lives in its own module of this package with two functions:
``register(subparsers) -> argparse.ArgumentParser`` (adds the sub-command, sets
``func=run`` as default) and ``run(args) -> int``. Add a module name to ``COMMANDS`` to
expose it. Expected failures (``EmfallError``, bad arguments) print one line on stderr and
exit with code 2; bugs keep their traceback.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
from collections.abc import Sequence

from emfall import __version__
from emfall.cli._common import OneLineParser, fail
from emfall.errors import EmfallError

__all__ = ["COMMANDS", "build_parser", "main"]

#: Sub-command modules, in the order ``--help`` lists them.
COMMANDS: tuple[str, ...] = (
    "demo",
    "simulate",
    "dataset",
    "sim",
    "record",
    "replay",
    "inspect",
    "train",
    "detect",
    "evaluate",
    "continuity",
    "run",
    "alerts",
)


def build_parser() -> argparse.ArgumentParser:
    """The top-level parser with every registered sub-command."""
    parser = OneLineParser(
        prog="emfall",
        description=(
            "Embodied mmWave fall detection for home robots (TI IWR6843). "
            "Every command works without a radar: the simulator is the default source."
        ),
        epilog="Run 'emfall <command> --help' for a command's options and an example.",
    )
    parser.add_argument("--version", action="version", version=f"emfall {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="<command>", parser_class=OneLineParser)
    sub.required = True
    for name in COMMANDS:
        module = importlib.import_module(f"emfall.cli.{name}")
        module.register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``emfall`` script; returns the process exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        code: int = args.func(args)
    except EmfallError as exc:
        return fail(str(exc))
    except KeyboardInterrupt:
        print("emfall: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # The reader went away (``emfall replay --json | head``): stop quietly, as Unix tools
        # do, and keep Python from complaining about the flush at exit.
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
        return 141  # 128 + SIGPIPE, what a shell reports for a tool killed by the pipe
    return code


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
