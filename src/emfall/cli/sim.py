"""``emfall sim calibrate``: the simulator's statistics next to the real-recording targets."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from emfall.cli._common import add_config_argument

EXAMPLE = """examples:
  emfall sim calibrate
  emfall sim calibrate --json > calibration.json
  emfall sim calibrate --quick --seed 3 --plot calibration.png
  emfall sim mount-study --plot docs/mount_study.png --out docs/mount_study.json
  emfall sim drop-study --per-class 10 --setups mix

Exit status (calibrate): 0 when every check is within its tolerance, 1 when any misses (the
table marks them XX; docs/calibration.md lists the ones known to miss today), 2 on bad
arguments.
"""


def register(sub: Any) -> argparse.ArgumentParser:
    p: argparse.ArgumentParser = sub.add_parser(
        "sim",
        help="simulator tools (calibrate, mount-study, drop-study)",
        description="Simulator tools.",
        epilog=EXAMPLE,
    )
    actions = p.add_subparsers(dest="action", metavar="<action>")
    actions.required = True
    cal = actions.add_parser(
        "calibrate",
        help="compare simulated statistics with calibration.md targets",
        description=(
            "Simulate the calibration scenes (walking by range, sitting, falls, still person, "
            "empty room, postures, descents) and print every statistic next to its target "
            "from real TI recordings, marking any outside its tolerance."
        ),
        epilog=EXAMPLE,
    )
    cal.add_argument("--seed", type=int, default=0, help="random seed (0)")
    cal.add_argument("--quick", action="store_true", help="shorter scenes (noisier numbers)")
    cal.add_argument("--json", action="store_true", help="print JSON only")
    cal.add_argument("--out", type=Path, help="also write the JSON report here")
    cal.add_argument("--plot", type=Path, help="also draw the report as a PNG here")
    add_config_argument(cal)
    cal.set_defaults(func=run_calibrate)
    ms = actions.add_parser(
        "mount-study",
        help="share of a fallen person's frames with points by mount height, tilt and range",
        description=(
            "Simulate a person lying just after a fall, seen from radar mounts 0.8-1.3 m high "
            "with 0-20 deg down-tilt at 1-4 m, and print (or plot) the share of frames with "
            "points and where a standing person's head enters the field of view."
        ),
        epilog=EXAMPLE,
    )
    ms.add_argument("--seed", type=int, default=500, help="random seed (500)")
    ms.add_argument("--people", type=int, default=4, help="fallen people per cell (4)")
    ms.add_argument("--out", type=Path, help="also write the JSON result here")
    ms.add_argument("--plot", type=Path, help="also draw the plot as a PNG here")
    add_config_argument(ms)
    ms.set_defaults(func=run_mount_study)
    ds = actions.add_parser(
        "drop-study",
        help="table H's largest 1-s drop on the falls of emfall dataset make",
        description=(
            "Simulate the fall sequences of `emfall dataset make` (nothing is written) and "
            "print the largest 1-s drop of the 0.5-s smoothed mean point height (table H) "
            "for all falls, those seen at 2-5 m, and by platform, radar module and firmware "
            "profile, with the mean heights before and after the fall."
        ),
        epilog=EXAMPLE,
    )
    ds.add_argument("--seed", type=int, default=7, help="dataset seed (7)")
    ds.add_argument("--per-class", type=int, default=10, help="sequences per class (10)")
    ds.add_argument(
        "--setups",
        choices=("mix", "config", "fixed", "robot"),
        default="mix",
        help="mix (dataset default), config (the config's radar), fixed (fixed radars "
        "1.2-2.2 m), robot (robot-carried only)",
    )
    ds.add_argument("--rows", action="store_true", help="also print one row per fall")
    add_config_argument(ds)
    ds.set_defaults(func=run_drop_study)
    return p


def run_drop_study(args: argparse.Namespace) -> int:
    from emfall.cli._common import counted, fail, load_cli_config
    from emfall.sim.calibration.dataset_drop import (
        dataset_drop_study,
        fall_count,
        summarise_drops,
    )
    from emfall.sim.scenes.setups import DEFAULT_MIX, SetupMix

    if args.per_class < 1:
        return fail(f"sim drop-study --per-class must be >= 1; got {args.per_class}")
    config = load_cli_config(args.config)
    mixes = {
        "mix": DEFAULT_MIX,
        "config": None,
        "fixed": SetupMix(platforms=("fixed",), fixed_height_m=(1.2, 2.2)),
        "robot": SetupMix(platforms=("robot",)),
    }
    setups = mixes[args.setups]
    with counted("falls", fall_count(args.seed, args.per_class, setups)) as advance:
        rows = dataset_drop_study(
            config, seed=args.seed, per_class=args.per_class, setups=setups, progress=advance
        )
    data: dict[str, Any] = {"setups": args.setups, "seed": args.seed, **summarise_drops(rows)}
    if args.rows:
        data["rows"] = rows
    print(json.dumps(data, indent=1, default=lambda v: None))
    return 0


#: Scene groups ``run_calibration`` reports through ``log`` (walking ... table H): the
#: progress bar's length (a different count only makes the bar grow or end early).
CALIBRATION_STEPS = 8


def run_mount_study(args: argparse.Namespace) -> int:
    from emfall.cli._common import fail, load_cli_config, steps
    from emfall.sim.calibration.mount_study import (
        HEIGHTS_M,
        TILTS_DEG,
        mount_study,
        plot_mount_study,
    )

    if args.people < 1:
        return fail(f"sim mount-study --people must be >= 1; got {args.people}")
    config = load_cli_config(args.config)
    with steps("mount study", len(HEIGHTS_M) * len(TILTS_DEG)) as step:
        study = mount_study(config.sim.radar, n_people=args.people, seed=args.seed, log=step)
    data = study.to_json()
    mount = config.radar.mount
    data["default_mount"] = {"height_m": mount.height_m, "tilt_deg": mount.elevation_tilt_deg}
    if args.out is not None:
        args.out.write_text(json.dumps(data, indent=1) + "\n")
    if args.plot is not None:
        plot_mount_study(study, args.plot, chosen=(mount.height_m, mount.elevation_tilt_deg))
    print(json.dumps(data, indent=1))
    return 0


def run_calibrate(args: argparse.Namespace) -> int:
    from emfall.cli._common import check_output_file, load_cli_config, steps
    from emfall.sim.calibration.calibrate import run_calibration
    from emfall.sim.calibration.report import format_report

    config = load_cli_config(args.config)
    for out in (args.out, args.plot):
        if out is not None:  # before the work, not after it (issue 7 item 11)
            check_output_file(out)
    with steps("calibration scenes", CALIBRATION_STEPS) as step:
        report = run_calibration(config, seed=args.seed, quick=args.quick, log=step)
    data = report.to_json()
    if args.out is not None:
        args.out.write_text(json.dumps(data, indent=2) + "\n")
    if args.plot is not None:
        from emfall.sim.calibration.plot import plot_calibration

        plot_calibration(report, args.plot)
    if args.json:
        print(json.dumps(data, indent=2))
    else:
        print(format_report(report))
    return 0 if not data["failed"] else 1
