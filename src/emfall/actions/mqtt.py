"""MQTT sink (paho-mqtt): alerts at QoS 1, events, a retained status, acknowledgements in.

Topic layout (one broker serves many sites and devices)::

    emfall/<site>/<device>/alerts   alert payloads (QoS 1, not retained)
    emfall/<site>/<device>/events   fall / long-lie / ack events (QoS 1, best effort)
    emfall/<site>/<device>/status   {"state": "online"|"offline", ...} retained; the broker
                                    publishes "offline" itself if the device vanishes (LWT)
    emfall/<site>/<device>/ack      acknowledgements in: {"alert_id": ..., "by": ...}

``deliver`` returns only when the broker has answered the PUBLISH with PUBACK (QoS 1), so
"delivered" in the outbox means "the broker holds it". Not connected, or no PUBACK within
the timeout, raises :class:`~emfall.errors.DeliveryError` and the outbox keeps the alert. A
PUBLISH the broker took but whose PUBACK was lost is sent again later: receivers
de-duplicate on ``alert_id``.

The client reconnects by itself (paho's loop thread, 0.5 s → 5 s backoff). The password is
passed in, never logged.
"""

from __future__ import annotations

import contextlib
import json
import logging
import ssl
import threading
import urllib.parse
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import paho.mqtt.client as mqtt
from paho.mqtt.enums import CallbackAPIVersion
from paho.mqtt.properties import Properties
from paho.mqtt.reasoncodes import ReasonCode

from emfall.actions.payload import encode_payload
from emfall.errors import ConfigError, DeliveryError

__all__ = ["MqttAlertSink", "MqttEndpoint", "parse_mqtt_url", "topic"]

log = logging.getLogger(__name__)


@dataclass(frozen=True, slots=True)
class MqttEndpoint:
    """Where the broker is: host, port and whether to use TLS."""

    host: str
    port: int
    tls: bool


def parse_mqtt_url(url: str) -> MqttEndpoint:
    """``mqtt://HOST[:PORT]`` (1883) or ``mqtts://HOST[:PORT]`` (8883, TLS)."""
    parts = urllib.parse.urlsplit(url)
    if parts.scheme not in ("mqtt", "mqtts") or not parts.hostname:
        raise ConfigError(f"MQTT URL {url!r}: expected mqtt://HOST:PORT or mqtts://HOST:PORT")
    if parts.username or parts.password:
        raise ConfigError(
            f"MQTT URL {parts.scheme}://...@{parts.hostname}: put no credentials in the URL; "
            "use [alerts] mqtt_username and the password environment variable"
        )
    tls = parts.scheme == "mqtts"
    try:
        port = parts.port or (8883 if tls else 1883)
    except ValueError:
        raise ConfigError(f"MQTT URL {url!r}: the port is not a number in 1-65535") from None
    return MqttEndpoint(parts.hostname, port, tls)


def topic(site: str, device: str, leaf: str) -> str:
    """``emfall/<site>/<device>/<leaf>``."""
    return f"emfall/{site}/{device}/{leaf}"


AckCallback = Callable[[str, str], None]


class MqttAlertSink:
    """Deliver alerts to an MQTT broker (see the module docstring for the topics).

    Parameters
    ----------
    url
        ``mqtt://HOST:PORT`` or ``mqtts://HOST:PORT``.
    site, device
        Topic levels.
    username, password
        Broker credentials (``username=""``: anonymous).
    tls_ca
        CA certificate file for ``mqtts://`` (``""``: the system's CAs).
    qos
        QoS of alerts and events (1).
    timeout_s
        Longest wait for a PUBACK.
    keepalive_s
        MQTT keepalive.
    on_ack
        Called with ``(alert_id, by)`` when an acknowledgement arrives on ``.../ack``.
    name
        Sink name in the outbox (``"mqtt"``).
    """

    def __init__(
        self,
        url: str,
        *,
        site: str,
        device: str,
        username: str = "",
        password: str = "",
        tls_ca: str = "",
        qos: int = 1,
        timeout_s: float = 5.0,
        keepalive_s: float = 30.0,
        on_ack: AckCallback | None = None,
        name: str = "mqtt",
    ) -> None:
        self.endpoint = parse_mqtt_url(url)
        self.url = url
        self.name = name
        self.site = site
        self.device = device
        self._qos = qos
        self._timeout_s = timeout_s
        self._on_ack = on_ack
        self._connected = threading.Event()
        self._last_error = "not connected yet"
        self._closed = False
        client = mqtt.Client(
            CallbackAPIVersion.VERSION2,
            client_id=f"emfall-{site}-{device}",
            protocol=mqtt.MQTTv311,
            clean_session=True,
        )
        if username:
            client.username_pw_set(username, password or None)
        if self.endpoint.tls:
            context = ssl.create_default_context(cafile=tls_ca or None)
            client.tls_set_context(context)
        offline = json.dumps({"state": "offline", "site": site, "device": device})
        client.will_set(self.topic("status"), offline, qos=1, retain=True)
        client.reconnect_delay_set(min_delay=1, max_delay=5)
        client.on_connect = self._handle_connect
        client.on_disconnect = self._handle_disconnect
        client.on_message = self._handle_message
        self._client = client
        self._keepalive = int(keepalive_s)
        self._started = False
        #: Called (from paho's thread) after every (re)connection; the dispatcher sets it to
        #: its ``kick`` so queued alerts go out at once instead of at their next retry time.
        self.on_connected: Callable[[], None] | None = None

    def topic(self, leaf: str) -> str:
        """This device's topic ``leaf`` (``alerts``, ``events``, ``status``, ``ack``)."""
        return topic(self.site, self.device, leaf)

    @property
    def connected(self) -> bool:
        """True while the broker session is up."""
        return self._connected.is_set()

    def start(self) -> None:
        """Connect in the background (returns at once; paho keeps reconnecting)."""
        if self._started:
            return
        self._started = True
        self._client.connect_async(self.endpoint.host, self.endpoint.port, self._keepalive)
        self._client.loop_start()

    def wait_connected(self, timeout_s: float) -> bool:
        """Block until connected (True) or ``timeout_s`` passed (False)."""
        self.start()
        return self._connected.wait(timeout_s)

    # ------------------------------------------------------------------ sink interface

    def deliver(self, payload: dict[str, Any]) -> None:
        self.start()
        if not self._connected.is_set():
            raise DeliveryError(f"MQTT broker {self.url} not connected: {self._last_error}")
        self._publish(self.topic("alerts"), encode_payload(payload), retain=False, wait=True)

    def publish_event(self, event: dict[str, Any]) -> None:
        self._best_effort(self.topic("events"), event, retain=False)

    def publish_status(self, status: dict[str, Any]) -> None:
        self._best_effort(self.topic("status"), status, retain=True)

    def publish_ack(self, alert_id: str, by: str) -> None:
        """Tell every watcher that ``alert_id`` was acknowledged (best effort)."""
        self._best_effort(self.topic("ack"), {"alert_id": alert_id, "by": by}, retain=False)

    def close(self) -> None:
        """Publish "offline" (retained), disconnect, stop the network thread."""
        if self._closed:
            return
        self._closed = True
        if self._started:
            if self._connected.is_set():
                offline = {"state": "offline", "site": self.site, "device": self.device}
                # On failure the LWT says the same when the broker notices.
                with contextlib.suppress(DeliveryError):
                    self._publish(self.topic("status"), encode_payload(offline), True, wait=True)
            self._client.disconnect()
            self._client.loop_stop()

    # ------------------------------------------------------------------ internals

    def _publish(self, topic_name: str, body: bytes, retain: bool, *, wait: bool) -> None:
        try:
            info = self._client.publish(topic_name, body, qos=self._qos, retain=retain)
        except (ValueError, OSError) as exc:
            raise DeliveryError(f"MQTT publish to {topic_name} failed: {exc}") from None
        if info.rc != mqtt.MQTT_ERR_SUCCESS:
            raise DeliveryError(
                f"MQTT publish to {topic_name} failed: {mqtt.error_string(info.rc)}"
            )
        if not wait or self._qos == 0:
            return
        try:
            info.wait_for_publish(self._timeout_s)
        except (RuntimeError, ValueError) as exc:
            raise DeliveryError(f"MQTT publish to {topic_name} failed: {exc}") from None
        if not info.is_published():
            raise DeliveryError(
                f"MQTT broker {self.url} did not acknowledge {topic_name} within "
                f"{self._timeout_s:g} s"
            )

    def _best_effort(self, topic_name: str, message: dict[str, Any], *, retain: bool) -> None:
        if not self._connected.is_set():
            return
        try:
            self._publish(topic_name, encode_payload(message), retain, wait=False)
        except DeliveryError as exc:
            log.debug("best-effort MQTT message dropped: %s", exc)

    def _handle_connect(
        self,
        client: mqtt.Client,
        userdata: Any,
        flags: mqtt.ConnectFlags,
        reason: ReasonCode,
        properties: Properties | None,
    ) -> None:
        if reason.is_failure:
            self._last_error = f"broker refused the connection: {reason}"
            log.warning("MQTT %s: %s", self.url, self._last_error)
            return
        client.subscribe(self.topic("ack"), qos=1)
        online = {"state": "online", "site": self.site, "device": self.device}
        client.publish(self.topic("status"), encode_payload(online), qos=1, retain=True)
        self._connected.set()
        log.info("MQTT connected to %s", self.url)
        if self.on_connected is not None:
            self.on_connected()

    def _handle_disconnect(
        self,
        client: mqtt.Client,
        userdata: Any,
        flags: mqtt.DisconnectFlags,
        reason: ReasonCode,
        properties: Properties | None,
    ) -> None:
        was = self._connected.is_set()
        self._connected.clear()
        if was:  # keep a refusal's reason: it says what to fix
            self._last_error = f"disconnected ({reason})"
        if was and not self._closed:
            log.warning("MQTT %s lost: %s; reconnecting", self.url, reason)

    def _handle_message(self, client: mqtt.Client, userdata: Any, msg: mqtt.MQTTMessage) -> None:
        if self._on_ack is None:
            return
        try:
            data = json.loads(msg.payload)
            alert_id = str(data["alert_id"])
            by = str(data.get("by", "mqtt"))
        except (ValueError, KeyError, TypeError):
            log.warning("ignored a malformed acknowledgement on %s", msg.topic)
            return
        self._on_ack(alert_id, by)
