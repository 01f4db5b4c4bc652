"""``emfall replay FILE``: play a recording back frame by frame, at recorded speed or faster."""

from __future__ import annotations

import argparse
import json
from typing import Any

from emfall.cli._common import progress
from emfall.io.replay import ReplaySource, paced
from emfall.types import RadarFrame

__all__ = ["positive_float", "register", "run"]

EXAMPLE = """\
examples:
  emfall replay out/run.mcap                 # at recorded speed, one line per frame
  emfall replay out/run.mcap --speed 4       # four times faster
  emfall replay capture.dat --fast --json    # as fast as possible, JSON lines
  emfall replay fHistScene4_3d_0001.bin --fast --summary

Formats (detected from the content): MCAP recordings (/radar/raw through the TI decoder, or
/radar/points), raw TI UART captures and TI gtrack regression vectors.
"""


def positive_float(text: str) -> float:
    """``argparse`` type: a finite number > 0 (bad values give a one-line usage error)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number > 0; got {text!r}") from None
    if not (value > 0 and value != float("inf")):
        raise argparse.ArgumentTypeError(f"expected a number > 0; got {text!r}")
    return value


def register(subparsers: Any) -> argparse.ArgumentParser:
    """Add the ``replay`` sub-command."""
    parser: argparse.ArgumentParser = subparsers.add_parser(
        "replay",
        help="play a recording back as radar frames",
        description="Replay a radar recording, printing one line per frame and a summary.",
        epilog=EXAMPLE,
    )
    parser.add_argument("file", help="the recording")
    pace = parser.add_mutually_exclusive_group()
    pace.add_argument(
        "--speed",
        type=positive_float,
        default=1.0,
        help="replay speed factor (1 = recorded speed; default 1)",
    )
    pace.add_argument("--fast", action="store_true", help="as fast as possible")
    out = parser.add_mutually_exclusive_group()
    out.add_argument("--json", action="store_true", help="one JSON object per frame")
    out.add_argument("--summary", action="store_true", help="print only the summary")
    parser.add_argument(
        "--frame-period",
        type=positive_float,
        default=None,
        metavar="S",
        help="raw TI captures: frame period in seconds for timestamps",
    )
    parser.set_defaults(func=run)
    return parser


def _line(frame: RadarFrame) -> str:
    tlvs = ",".join(str(t) for t in frame.tlv_types) or "-"
    presence = "" if frame.presence is None else f"  presence {frame.presence}"
    return (
        f"frame {frame.frame_number:>8}  t {frame.timestamp_s:12.3f} s  "
        f"points {frame.num_points:>4}  tracks {frame.tracks.shape[0]:>3}  tlvs {tlvs}{presence}"
    )


def _json(frame: RadarFrame) -> str:
    return json.dumps(
        {
            "frame_number": frame.frame_number,
            "timestamp_s": frame.timestamp_s,
            "points": frame.num_points,
            "tracks": int(frame.tracks.shape[0]),
            "track_ids": [int(t) for t in frame.tracks["tid"]],
            "presence": frame.presence,
            "tlv_types": list(frame.tlv_types),
        }
    )


def run(args: argparse.Namespace) -> int:
    """Replay; 0 on success (errors reach ``emfall.cli.main`` as EmfallError)."""
    source = ReplaySource(args.file, frame_period_s=args.frame_period)
    frames = source if args.fast else paced(source, args.speed)
    if args.summary:  # nothing else shows that the replay is running
        frames = progress(frames, label="replaying")
    n = points = 0
    first = last = None
    for frame in frames:
        n += 1
        points += frame.num_points
        first = frame.timestamp_s if first is None else first
        last = frame.timestamp_s
        if args.json:
            print(_json(frame), flush=True)
        elif not args.summary:
            print(_line(frame), flush=True)
    span = 0.0 if first is None or last is None else last - first
    summary = (
        f"{n} frames, {points} points, {span:.3f} s ({source.format}); "
        f"corrupt frames {source.frames_bad}, dropped bytes {source.bytes_dropped}, "
        f"missing frames {source.missing_frames}, frame-number jumps {source.frame_number_jumps}"
        + ("; file truncated" if source.truncated else "")
    )
    if args.json:
        print(
            json.dumps(
                {
                    "summary": {
                        "frames": n,
                        "points": points,
                        "duration_s": span,
                        "format": source.format,
                        "frames_bad": source.frames_bad,
                        "bytes_dropped": source.bytes_dropped,
                        "truncated": source.truncated,
                        "missing_frames": source.missing_frames,
                        "frame_number_jumps": source.frame_number_jumps,
                    }
                }
            )
        )
    else:
        print(summary)
    return 0
