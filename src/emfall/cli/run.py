"""``emfall run``: the online monitor on a live radar, the simulator or a replay."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from emfall.cli._common import add_config_argument

EXAMPLE = """examples:
  emfall run --source sim:S5 --mqtt mqtt://127.0.0.1:1883     # simulated home, real broker
  emfall run --source serial:/dev/ttyUSB0 --cfg isk_wall --site anna --device livingroom
  emfall run --source replay:run.mcap --speed 0 --duration 60 --web-port 0
  emfall run --source sim:S3 --robot sim --webhook https://example.org/hook
  emfall run --source sim:S5 --foxglove-port 8766 --dds   # live view, ROS 2 topics

Alerts go to the SQLite outbox first (--outbox), then to the console, MQTT
(emfall/<site>/<device>/alerts, QoS 1) and the webhook; undelivered ones are retried with
backoff, also after a restart. The caregivers' page is at http://127.0.0.1:8765/. Ctrl-C or
SIGTERM stops cleanly (outbox flushed, radar sent sensorStop). See docs/runtime.md.
"""

#: Flag name → [runtime] key (the same names; the flags override the config file).
OVERRIDES: dict[str, str] = {
    "source": "source",
    "robot": "robot",
    "seed": "seed",
    "duration": "duration_s",
    "speed": "speed",
    "mqtt": "mqtt",
    "webhook": "webhook",
    "site": "site",
    "device": "device",
    "outbox": "outbox",
    "web_host": "web_host",
    "web_port": "web_port",
    "foxglove_port": "foxglove_port",
    "dds": "dds",
    "dds_domain": "dds_domain",
}


def register(sub: Any) -> argparse.ArgumentParser:
    p: argparse.ArgumentParser = sub.add_parser(
        "run",
        help="the online monitor: radar/simulator/replay -> pipeline -> alerts (MQTT, webhook)",
        description=(
            "Run the monitor: frames from a live TI radar (serial:CLI_PORT[,DATA_PORT]), the "
            "simulator (sim:S1..S8) or a recording (replay:FILE) go through the pipeline; "
            "alerts are stored in a durable outbox and delivered at least once to the "
            "console, an MQTT broker and a webhook. A status line shows frames/s, tracks and "
            "the last event; dropped frames are counted. Every flag also has a [runtime] "
            "config key of the same name."
        ),
        epilog=EXAMPLE,
    )
    p.add_argument("--source", help="serial:PORT[,DATA_PORT] | sim:S5 | replay:FILE")
    p.add_argument("--robot", choices=("none", "sim", "dds"), help="robot adapter (none)")
    p.add_argument("--cfg", help="TI .cfg file or built-in name to send to a serial radar")
    p.add_argument("--seed", type=int, help="simulator seed")
    p.add_argument("--duration", type=float, metavar="S", help="stop after S source seconds")
    p.add_argument("--speed", type=float, metavar="X", help="sim/replay speed (0 = unpaced)")
    p.add_argument("--mqtt", metavar="URL", help="broker mqtt://HOST:PORT or mqtts://HOST:PORT")
    p.add_argument("--webhook", metavar="URL", help="POST each alert here (HMAC-signed)")
    p.add_argument("--site", help="site id (MQTT topic level)")
    p.add_argument("--device", help="device id (MQTT topic level)")
    p.add_argument("--outbox", type=Path, metavar="FILE", help="SQLite alert outbox")
    p.add_argument("--web-host", help="address of the caregivers' page (127.0.0.1)")
    p.add_argument("--web-port", type=int, help="port of the caregivers' page (0 = off)")
    p.add_argument("--foxglove-port", type=int, help="Foxglove WebSocket port (0 = off)")
    p.add_argument(
        "--dds", action="store_true", default=None, help="publish /emfall/* ROS 2 topics (DDS)"
    )
    p.add_argument("--dds-domain", type=int, help="DDS domain id (ROS_DOMAIN_ID)")
    p.add_argument("--log-json", action="store_true", help="structured logs as JSON lines")
    p.add_argument("--quiet", action="store_true", help="warnings and errors only")
    add_config_argument(p)
    p.set_defaults(func=run)
    return p


def resolve_config(args: argparse.Namespace) -> Any:
    """The config file with the flags applied to ``[runtime]`` (validated like the file)."""
    from emfall.cli._common import load_cli_config
    from emfall.config import config_to_dict, load_config_dict

    config = load_cli_config(args.config)
    data = config_to_dict(config)
    for flag, key in OVERRIDES.items():
        value = getattr(args, flag, None)
        if value is not None:
            data["runtime"][key] = str(value) if isinstance(value, Path) else value
    return load_config_dict(data)


def run(args: argparse.Namespace) -> int:
    import logging

    from emfall.errors import EmfallError
    from emfall.runtime.app import run_from_config
    from emfall.runtime.logs import setup_logging

    config = resolve_config(args)
    setup_logging(json_lines=args.log_json, level=logging.WARNING if args.quiet else logging.INFO)
    summary = run_from_config(config, ti_cfg=args.cfg)
    err = summary.source_error
    print(
        f"\nemfall run: {summary.frames} frames, {summary.dropped} dropped, "
        f"{len(summary.alerts)} alert(s) raised, {summary.undelivered} delivery(ies) still "
        f"in the outbox ({config.runtime.outbox})"
    )
    if err is not None:
        if isinstance(err, EmfallError):
            raise err
        raise RuntimeError("the frame source failed") from err
    return 0
