"""``emfall detect FILE``: the whole pipeline over a recording; one line per event."""

from __future__ import annotations

import argparse
import json
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from emfall.cli._common import add_config_argument, progress

EXAMPLE = """examples:
  emfall detect out/demo/demo.mcap
  emfall detect capture.dat --config my_mount.toml --json
  emfall detect data/emfall-home-sim/sequences/normal-F003-S1-forward.npz

FILE is anything 'emfall replay' reads (our MCAP, raw TI .bin/.dat UART captures, gtrack
vectors) or a sequence file of an EM-Fall-Home-sim directory (perceived with the radar the
dataset records). Put your radar's mount in the config ([radar.mount] height_m,
elevation_tilt_deg): heights are measured above the floor.
A recording without odometry is treated as a fixed radar.
"""


def register(sub: Any) -> argparse.ArgumentParser:
    p: argparse.ArgumentParser = sub.add_parser(
        "detect",
        help="detect falls in a recording (prints each event)",
        description=(
            "Run perception and fall inference over a recording and print every fall and "
            "long-lie event: time, kind, track, position and the evidence of the "
            "three-stage rule."
        ),
        epilog=EXAMPLE,
    )
    p.add_argument("file", type=Path, help="recording or dataset sequence file")
    p.add_argument("--json", action="store_true", help="one JSON object per event and line")
    add_config_argument(p)
    p.set_defaults(func=run)
    return p


def frames_of(path: Path, default_period_s: float | None = None) -> Iterator[tuple[Any, Any]]:
    """``(RadarFrame, RobotState | None)`` pairs of any supported file.

    ``default_period_s`` times raw TI frames that carry no CPU-cycle time (3D People
    Tracking): the config's ``radar.frame_period_s``.
    """
    if path.suffix == ".npz" and (path.parent.parent / "manifest.json").is_file():
        from emfall.errors import DatasetError
        from emfall.eval.data import load_dataset

        ds = load_dataset(path.parent.parent)
        for i, info in enumerate(ds.sequences):
            if Path(info.file).name == path.name:
                seq = ds[i]
                yield from zip(seq.radar_frames(), seq.robot_states(), strict=True)
                return
        raise DatasetError(f"{path} is not listed in {path.parent.parent / 'manifest.json'}")
    from emfall.io.replay import open_source
    from emfall.io.replay_formats import MCAP_MAGIC

    states: list[Any] = []
    try:
        with path.open("rb") as fh:
            is_mcap = fh.read(len(MCAP_MAGIC)) == MCAP_MAGIC
    except OSError:
        is_mcap = False
    if is_mcap:
        from emfall.io.replay_mcap import read_odometry

        states = sorted(read_odometry(path), key=lambda s: s.timestamp_s)
    j = 0
    for frame in open_source(path, default_period_s=default_period_s):
        state = None
        if states:
            while j + 1 < len(states) and states[j + 1].timestamp_s <= frame.timestamp_s:
                j += 1
            state = states[j]
        yield frame, state


def format_event(ev: Any) -> str:
    """One readable line for a ``FallEvent``."""
    x, y, z = (float(v) for v in ev.position[:3])
    ev_txt = ", ".join(f"{k} {v:.2f}" for k, v in ev.evidence.items())
    return (
        f"t = {ev.t_confirmed_s:8.2f} s  {ev.kind:8s} track {ev.track_id}  "
        f"at ({x:.2f}, {y:.2f}, {z:.2f}) m  drop at {ev.t_drop_s:.2f} s  "
        f"score {ev.score:.2f}  [{ev_txt}]"
    )


def run(args: argparse.Namespace) -> int:
    from emfall.cli._common import load_cli_config
    from emfall.pipeline import Pipeline

    config = load_cli_config(args.config)
    manifest = args.file.parent.parent / "manifest.json"
    if args.file.suffix == ".npz" and manifest.is_file():
        from emfall.eval.data import dataset_radar, load_dataset
        from emfall.eval.tracks import sequence_config

        # a dataset sequence: perceive it with the radar it was simulated with (the
        # sequence's own set-up when the manifest records one)
        ds = load_dataset(args.file.parent.parent)
        config = dataset_radar(ds, config)
        root = args.file.parent.parent.resolve()
        for info in getattr(ds, "sequences", ()):
            if (root / info.file).resolve() == args.file.resolve():
                config = sequence_config(info, config)
                break
    pipe = Pipeline.from_config(config)
    n_frames = n_events = 0
    frames = frames_of(args.file, config.radar.frame_period_s)
    for frame, state in progress(frames, label="frames"):
        result = pipe.step(frame, state)
        n_frames += 1
        for ev in result.events:
            n_events += 1
            if args.json:
                print(
                    json.dumps(
                        {
                            "kind": ev.kind,
                            "track_id": ev.track_id,
                            "t_drop_s": ev.t_drop_s,
                            "t_confirmed_s": ev.t_confirmed_s,
                            "position": [float(v) for v in ev.position],
                            "score": ev.score,
                            "evidence": ev.evidence,
                        }
                    ),
                    flush=True,
                )
            else:
                print(format_event(ev), flush=True)
    if not args.json:
        print(f"{n_frames} frames, {n_events} events")
    return 0
