"""``emfall alerts``: watch the alerts of every device on a broker; acknowledge them."""

from __future__ import annotations

import argparse
from typing import Any

EXAMPLE = """examples:
  emfall alerts watch --broker mqtt://127.0.0.1:1883          # every site and device
  emfall alerts watch --broker mqtt://broker:1883 --site anna --client-id nurse-desk
  emfall alerts ack --broker mqtt://127.0.0.1:1883 home:robot1:20261217T031200Z-ab12:fall-3-62450

While watching, type 'ack N' (the number shown) or 'ack ALERT_ID' and Enter to acknowledge.
Alerts are delivered at least once: the watcher shows each alert id once. With --client-id the
broker keeps a session, so alerts raised while the watcher was away arrive when it returns.
The broker password is read from $EMFALL_MQTT_PASSWORD.
"""


def register(sub: Any) -> argparse.ArgumentParser:
    p: argparse.ArgumentParser = sub.add_parser(
        "alerts",
        help="watch alerts from all devices on an MQTT broker; acknowledge them",
        description="Subscribe to emfall/<site>/<device>/alerts|status|ack and acknowledge.",
        epilog=EXAMPLE,
    )
    p.add_argument("action", choices=("watch", "ack"), help="watch, or ack one alert id")
    p.add_argument("alert_id", nargs="?", help="(ack) the alert id to acknowledge")
    p.add_argument("--broker", required=True, metavar="URL", help="mqtt://HOST:PORT")
    p.add_argument("--site", default="+", help="only this site (all)")
    p.add_argument("--device", default="+", help="only this device (all)")
    p.add_argument("--username", default="", help="broker user name")
    p.add_argument("--tls-ca", default="", help="CA file for mqtts://")
    p.add_argument("--client-id", default="", help="persistent session id (watch)")
    p.add_argument("--by", default="watcher", help="who acknowledges (watcher)")
    p.add_argument("--count", type=int, default=0, help="(watch) exit after N alerts")
    p.add_argument("--timeout", type=float, default=0.0, help="(watch) exit after S seconds")
    p.add_argument("--json", action="store_true", help="(watch) print JSON lines")
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    import os

    from emfall.errors import ConfigError
    from emfall.runtime.watch import AlertWatcher, publish_ack

    password = os.environ.get("EMFALL_MQTT_PASSWORD", "")
    if args.action == "ack":
        if not args.alert_id:
            raise ConfigError("emfall alerts ack needs the alert id")
        publish_ack(
            args.broker,
            args.alert_id,
            by=args.by,
            username=args.username,
            password=password,
            tls_ca=args.tls_ca,
        )
        print(f"acknowledged {args.alert_id}")
        return 0
    watcher = AlertWatcher(
        args.broker,
        site=args.site,
        device=args.device,
        username=args.username,
        password=password,
        tls_ca=args.tls_ca,
        client_id=args.client_id,
        by=args.by,
        json_lines=args.json,
    )
    return watcher.run(count=args.count, timeout_s=args.timeout)
