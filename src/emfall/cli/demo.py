"""``emfall demo``: a simulated home scene through the whole product, no radar needed."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from emfall.cli._common import add_config_argument, progress

EXAMPLE = """example:
  emfall demo --out out/demo
  emfall demo --out /tmp/demo --lie 20 --config my.toml
  emfall demo --fixed --out out/demo-fixed      (the robot parked: a fixed radar)
"""


def register(sub: Any) -> argparse.ArgumentParser:
    p: argparse.ArgumentParser = sub.add_parser(
        "demo",
        help="a simulated fall seen by the following robot: timeline, MCAP, PNG",
        description=(
            "Simulate a living room and a robot carrying the radar: a person walks, sits on "
            "the sofa, gets up, walks on, falls and lies still; a cat wanders about and "
            "jumps on and off the furniture. The frames go through Pipeline.step "
            "(perception, fall inference) as a real radar's would, and the robot follows "
            "the person's track in closed loop (emfall.control), going to a viewpoint on "
            "the floor after the fall. Prints the timeline (tracks confirmed, pet rejected, "
            "ghosts discarded, the robot's verification, fall, long lie), writes demo.mcap "
            "(open it in Foxglove) and demo.png (height over time with the marks, and the "
            "robot-person distance). --fixed parks the robot (a fixed radar)."
        ),
        epilog=EXAMPLE,
    )
    p.add_argument("--out", type=Path, default=Path("out/demo"), help="output folder")
    p.add_argument(
        "--lie",
        type=float,
        default=75.0,
        help="seconds the person lies after the fall (75; the long-lie alarm needs 60)",
    )
    p.add_argument("--seed", type=int, default=1, help="random seed (1)")
    p.add_argument(
        "--fixed",
        action="store_true",
        help="park the robot where it starts (the radar does not move; no following)",
    )
    add_config_argument(p)
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    from emfall.cli._common import load_cli_config, positive
    from emfall.errors import RecordingError
    from emfall.eval.demo import run_demo

    positive("--lie", args.lie)
    config = load_cli_config(args.config)
    try:
        args.out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise RecordingError(
            f"cannot create output folder {args.out}: {exc.strerror or exc}"
        ) from exc
    res = run_demo(
        config,
        args.out,
        seed=args.seed,
        lie_s=args.lie,
        robot=not args.fixed,
        progress=lambda it, n: progress(it, total=n, label="simulating + pipeline"),
    )
    where = "the radar on the following robot" if res.robot else "the robot parked"
    print(
        f"emfall demo ({where}): {res.frames} frames ({res.t[-1]:.0f} s of scene) "
        f"in {res.elapsed_s:.1f} s"
    )
    if res.t_impact_s == res.t_impact_s:
        print(f"  (truth: the person hits the floor at t = {res.t_impact_s:.1f} s)")
    for t, text in res.timeline:
        print(f"  t = {t:6.1f} s  {text}")
    falls = [e for e in res.events if e.kind == "fall"]
    print(
        f"{len(falls)} fall event(s), "
        f"{sum(e.kind == 'long_lie' for e in res.events)} long-lie event(s)"
    )
    if res.robot and res.robot_person_m:
        print(
            f"robot: travelled {res.robot_travelled_m:.1f} m, robot–person distance "
            f"min {min(res.robot_person_m):.2f} m (rho = {config.control.capture_distance_m} m)"
        )
    print(f"picture: {res.png}")
    from emfall.io.replay_mcap import mcap_topic_counts

    topics = ", ".join(sorted(mcap_topic_counts(res.mcap))) if res.mcap else ""
    print(f"open {res.mcap} in Foxglove or read it with rosbags (topics {topics})")
    if res.topics_missing:
        print("  (/emfall/tracks and /emfall/events are not recorded: the recorder lacks them)")
    return 0
