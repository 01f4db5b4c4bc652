"""``emfall inspect FILE``: what a recording holds (frames, timing, TLVs, points, corruption)."""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

from emfall.cli.replay import positive_float
from emfall.io.inspect import inspect_file

__all__ = ["register", "run"]

EXAMPLE = """\
examples:
  emfall inspect out/run.mcap
  emfall inspect xwr68xx_processed_stream.dat --json
  emfall inspect capture.bin --frame-period 0.055   # raw 3D People Tracking capture

Formats (detected from the content): MCAP recordings, raw TI UART captures (.dat/.bin from
TI's visualizer) and TI gtrack regression vectors. Reports frames, duration, frame rate,
platform and firmware version, TLV types with counts, points and radar tracks per frame
(p10/p50/p90), empty frames, corrupt frames and dropped bytes.
"""


def register(subparsers: Any) -> argparse.ArgumentParser:
    """Add the ``inspect`` sub-command."""
    parser: argparse.ArgumentParser = subparsers.add_parser(
        "inspect",
        help="summarise a recording (MCAP, raw TI capture, gtrack vectors)",
        description="Summarise a radar recording.",
        epilog=EXAMPLE,
    )
    parser.add_argument("file", help="the recording")
    parser.add_argument("--json", action="store_true", help="print the report as JSON")
    parser.add_argument(
        "--frame-period",
        type=positive_float,
        default=None,
        metavar="S",
        help="raw TI captures: frame period in seconds for timestamps "
        "(default: from timeCpuCycles, else 0.055)",
    )
    parser.set_defaults(func=run)
    return parser


def run(args: argparse.Namespace) -> int:
    """Print the report; 0 on success (errors reach ``emfall.cli.main`` as EmfallError)."""
    report = inspect_file(args.file, frame_period_s=args.frame_period)
    if args.json:
        print(json.dumps(report.to_json(), indent=2))
    elif sys.stdout.isatty():
        from rich.console import Console

        Console().print(report.to_rich())
    else:
        print(report.to_text())
    return 0
