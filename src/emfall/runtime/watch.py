"""``emfall alerts watch``: one subscriber for the alerts of every site and device.

Subscribes to ``emfall/<site>/<device>/alerts``, ``.../ack`` and ``.../status`` (``+``
wildcards by default), prints each alert id once (delivery is at-least-once), numbers them,
and acknowledges on ``ack N`` / ``ack ALERT_ID`` typed on stdin by publishing
``{"alert_id", "by"}`` to the alert's device's ``.../ack`` topic (the device records it in
its outbox and every watcher sees it).
"""

from __future__ import annotations

import json
import ssl
import sys
import threading
import time
from typing import Any, TextIO

import paho.mqtt.client as mqtt
from paho.mqtt.enums import CallbackAPIVersion
from paho.mqtt.properties import Properties
from paho.mqtt.reasoncodes import ReasonCode

from emfall.actions.mqtt import parse_mqtt_url, topic
from emfall.errors import DeliveryError

__all__ = ["AlertWatcher", "publish_ack"]


def _client(
    url: str, *, username: str, password: str, tls_ca: str, client_id: str = ""
) -> mqtt.Client:
    endpoint = parse_mqtt_url(url)
    client = mqtt.Client(
        CallbackAPIVersion.VERSION2,
        client_id=client_id,
        protocol=mqtt.MQTTv311,
        clean_session=not client_id,
    )
    if username:
        client.username_pw_set(username, password or None)
    if endpoint.tls:
        client.tls_set_context(ssl.create_default_context(cafile=tls_ca or None))
    return client


def _connect(client: mqtt.Client, url: str, timeout_s: float = 10.0) -> None:
    endpoint = parse_mqtt_url(url)
    try:
        client.connect(endpoint.host, endpoint.port, 30)
    except OSError as exc:
        raise DeliveryError(f"cannot reach MQTT broker {url}: {exc.strerror or exc}") from None


def _device_of(alert_id: str) -> tuple[str, str] | None:
    parts = alert_id.split(":")
    return (parts[0], parts[1]) if len(parts) >= 4 else None


def publish_ack(
    url: str, alert_id: str, *, by: str, username: str = "", password: str = "", tls_ca: str = ""
) -> None:
    """Acknowledge ``alert_id`` (``<site>:<device>:<session>:<event>``) on its device's topic."""
    where = _device_of(alert_id)
    if where is None:
        from emfall.errors import ConfigError

        raise ConfigError(
            f"alert id {alert_id!r}: expected SITE:DEVICE:SESSION:EVENT (as emfall alerts "
            "watch prints it)"
        )
    client = _client(url, username=username, password=password, tls_ca=tls_ca)
    _connect(client, url)
    client.loop_start()
    try:
        info = client.publish(
            topic(*where, "ack"), json.dumps({"alert_id": alert_id, "by": by}), qos=1
        )
        info.wait_for_publish(10.0)
        if not info.is_published():
            raise DeliveryError(f"MQTT broker {url} did not acknowledge the ack within 10 s")
    finally:
        client.disconnect()
        client.loop_stop()


class AlertWatcher:
    """Print alerts from ``url`` and acknowledge them (see the module docstring)."""

    def __init__(
        self,
        url: str,
        *,
        site: str = "+",
        device: str = "+",
        username: str = "",
        password: str = "",
        tls_ca: str = "",
        client_id: str = "",
        by: str = "watcher",
        json_lines: bool = False,
        out: TextIO | None = None,
        stdin: TextIO | None = None,
    ) -> None:
        self.url = url
        self.site = site
        self.device = device
        self.by = by
        self.json_lines = json_lines
        self.out = out or sys.stdout
        self.stdin = stdin if stdin is not None else sys.stdin
        self.alerts: dict[str, dict[str, Any]] = {}
        self.order: list[str] = []
        self.acked: set[str] = set()
        self.status: dict[str, str] = {}
        self._lock = threading.Lock()
        self._refused = ""
        self._subscribed = threading.Event()
        self._stop = threading.Event()
        self._client = _client(
            url, username=username, password=password, tls_ca=tls_ca, client_id=client_id
        )
        self._client.on_connect = self._on_connect
        self._client.on_subscribe = self._on_subscribe
        self._client.on_message = self._on_message

    def _print(self, text: str) -> None:
        with self._lock:
            print(text, file=self.out, flush=True)

    def _on_connect(
        self,
        client: mqtt.Client,
        userdata: Any,
        flags: mqtt.ConnectFlags,
        reason: ReasonCode,
        properties: Properties | None,
    ) -> None:
        if reason.is_failure:
            self._refused = str(reason)
            return
        base = f"emfall/{self.site}/{self.device}"
        client.subscribe([(f"{base}/alerts", 1), (f"{base}/ack", 1), (f"{base}/status", 1)])

    def _on_subscribe(
        self,
        client: mqtt.Client,
        userdata: Any,
        mid: int,
        reasons: list[ReasonCode],
        properties: Properties | None,
    ) -> None:
        self._subscribed.set()

    def _on_message(self, client: mqtt.Client, userdata: Any, msg: mqtt.MQTTMessage) -> None:
        try:
            data = json.loads(msg.payload)
        except ValueError:
            return
        if not isinstance(data, dict):
            return
        leaf = msg.topic.rsplit("/", 1)[-1]
        levels = msg.topic.split("/")
        where = "/".join(levels[1:3])
        if leaf == "alerts" and "alert_id" in data:
            aid = str(data["alert_id"])
            with self._lock:
                if aid in self.alerts:
                    return  # at-least-once: a repeat
                self.alerts[aid] = data
                self.order.append(aid)
                n = len(self.order)
            if self.json_lines:
                self._print(json.dumps({"n": n, **data}))
            elif data.get("annotates"):
                ref = str(data["annotates"])
                m = self.order.index(ref) + 1 if ref in self.order else 0
                self._print(f"    [{n}] note on [{m}]: {data.get('message', '')}  (id {aid})")
            else:
                self._print(
                    f"[{n}] {data.get('time', '')} {where} {str(data.get('kind')).upper()}: "
                    f"{data.get('message', '')}  (id {aid})"
                )
        elif leaf == "ack" and "alert_id" in data:
            aid = str(data["alert_id"])
            with self._lock:
                if aid in self.acked:
                    return
                self.acked.add(aid)
                n = self.order.index(aid) + 1 if aid in self.order else 0
            label = f"[{n}]" if n else aid
            by = data.get("by", "?")
            if self.json_lines:
                self._print(json.dumps({"ack": aid, "by": by}))
            else:
                self._print(f"    {label} acknowledged by {by}")
        elif leaf == "status":
            state = str(data.get("state", "?"))
            if self.status.get(where) != state:
                self.status[where] = state
                if not self.json_lines:
                    self._print(f"    {where} is {state}")

    def acknowledge(self, ref: str) -> str:
        """Acknowledge alert number ``ref`` (as printed) or the alert id ``ref``."""
        with self._lock:
            aid = (
                self.order[int(ref) - 1]
                if ref.isdigit() and 0 < int(ref) <= len(self.order)
                else ref
            )
            data = self.alerts.get(aid)
        where = (
            (str(data["site"]), str(data["device"])) if data and "site" in data else _device_of(aid)
        )
        if where is None:
            raise ValueError(f"unknown alert {ref!r}")
        self._client.publish(
            topic(*where, "ack"), json.dumps({"alert_id": aid, "by": self.by}), qos=1
        )
        return aid

    def _read_commands(self) -> None:
        for line in self.stdin:
            words = line.split()
            if len(words) == 2 and words[0] == "ack":
                try:
                    self.acknowledge(words[1])
                except ValueError as exc:
                    self._print(f"    {exc}")
            elif words:
                self._print("    commands: ack N | ack ALERT_ID")

    def stop(self) -> None:
        """End ``run`` soon (thread-safe)."""
        self._stop.set()

    def run(self, *, count: int = 0, timeout_s: float = 0.0) -> int:
        """Watch until ``count`` alerts were shown, ``timeout_s`` passed, or Ctrl-C."""
        _connect(self._client, self.url)
        self._client.loop_start()
        try:
            deadline = time.monotonic() + 10.0
            while not self._subscribed.wait(0.1):
                if self._refused or time.monotonic() > deadline:
                    raise DeliveryError(
                        f"MQTT broker {self.url} refused the watcher: {self._refused or 'timeout'}"
                    )
            if not self.json_lines:
                self._print(f"watching emfall/{self.site}/{self.device} on {self.url}")
            if self.stdin is not None and not self.stdin.closed:
                threading.Thread(target=self._read_commands, daemon=True).start()
            end = time.monotonic() + timeout_s if timeout_s > 0 else None
            while not self._stop.is_set():
                if count and len(self.order) >= count:
                    return 0
                if end is not None and time.monotonic() >= end:
                    return 0
                time.sleep(0.05)
            return 0
        finally:
            self._client.disconnect()
            self._client.loop_stop()
