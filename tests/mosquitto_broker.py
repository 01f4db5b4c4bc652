"""A real mosquitto broker on 127.0.0.1 for the alert-delivery tests (Debian ``mosquitto``).

``MosquittoBroker(tmp_path).start()`` runs ``mosquitto -c <conf>`` on a free loopback port
with persistence in ``tmp_path`` (so a subscriber's QoS 1 session survives ``stop()`` /
``start()`` on the same port). ``users={"name": "password"}`` writes a password file and
turns anonymous access off. Tests skip when mosquitto is not installed.
"""

from __future__ import annotations

import getpass
import shutil
import socket
import subprocess
import time
from pathlib import Path

import pytest


def free_port() -> int:
    """A TCP port on 127.0.0.1 nobody listens on right now."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def require_mosquitto() -> str:
    exe = shutil.which("mosquitto") or (
        "/usr/sbin/mosquitto" if Path("/usr/sbin/mosquitto").exists() else None
    )
    if exe is None:
        pytest.skip("mosquitto is not installed (apt-get install -y mosquitto)")
    return exe


class MosquittoBroker:
    """One mosquitto process; ``url`` is ``mqtt://127.0.0.1:<port>``."""

    def __init__(self, workdir: Path, users: dict[str, str] | None = None) -> None:
        self.exe = require_mosquitto()
        self.workdir = workdir
        self.port = free_port()
        self.url = f"mqtt://127.0.0.1:{self.port}"
        self.proc: subprocess.Popen[bytes] | None = None
        # Run as whoever runs the tests (as root mosquitto would switch to user "mosquitto",
        # which cannot read the test's private temporary folder).
        lines = [
            f"user {getpass.getuser()}",
            f"listener {self.port} 127.0.0.1",
            "persistence true",
            f"persistence_location {workdir}/",
            "autosave_interval 1",
            f"log_dest file {workdir}/mosquitto.log",
        ]
        if users:
            passwd = workdir / "passwd"
            passwd.touch()
            tool = shutil.which("mosquitto_passwd") or "/usr/bin/mosquitto_passwd"
            for name, password in users.items():
                subprocess.run([tool, "-b", str(passwd), name, password], check=True)
            lines += ["allow_anonymous false", f"password_file {passwd}"]
        else:
            lines.append("allow_anonymous true")
        self.conf = workdir / "mosquitto.conf"
        self.conf.write_text("\n".join(lines) + "\n")

    def start(self) -> MosquittoBroker:
        self.proc = subprocess.Popen(
            [self.exe, "-c", str(self.conf)], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE
        )
        deadline = time.monotonic() + 10.0
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                err = self.proc.stderr.read().decode() if self.proc.stderr else ""
                raise RuntimeError(f"mosquitto exited: {err}")
            try:
                with socket.create_connection(("127.0.0.1", self.port), timeout=0.2):
                    return self
            except OSError:
                time.sleep(0.05)
        raise RuntimeError("mosquitto did not start listening within 10 s")

    def stop(self) -> None:
        if self.proc is not None and self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        if self.proc is not None and self.proc.stderr is not None:
            self.proc.stderr.close()
        self.proc = None


class Subscriber:
    """A QoS 1 subscriber with a persistent session, collecting ``(topic, payload)``."""

    def __init__(
        self,
        url: str,
        topic: str,
        *,
        client_id: str = "test-sub",
        auth: tuple[str, str] | None = None,
    ) -> None:
        import json
        import threading

        import paho.mqtt.client as mqtt
        from paho.mqtt.enums import CallbackAPIVersion

        host, port = url.removeprefix("mqtt://").split(":")
        self.messages: list[tuple[str, dict[str, object]]] = []
        self._lock = threading.Lock()
        self.subscribed = threading.Event()
        c = mqtt.Client(
            CallbackAPIVersion.VERSION2,
            client_id=client_id,
            clean_session=False,
            protocol=mqtt.MQTTv311,
        )
        if auth:
            c.username_pw_set(*auth)

        def on_connect(client, userdata, flags, reason, props):  # type: ignore[no-untyped-def]
            client.subscribe(topic, qos=1)

        def on_subscribe(client, userdata, mid, reasons, props):  # type: ignore[no-untyped-def]
            self.subscribed.set()

        def on_message(client, userdata, msg):  # type: ignore[no-untyped-def]
            with self._lock:
                self.messages.append((msg.topic, json.loads(msg.payload)))

        c.on_connect = on_connect
        c.on_subscribe = on_subscribe
        c.on_message = on_message
        c.reconnect_delay_set(min_delay=1, max_delay=1)
        c.connect_async(host, int(port), 30)
        c.loop_start()
        self.client = c
        if not self.subscribed.wait(10):
            raise RuntimeError("test subscriber did not subscribe within 10 s")

    def wait_for(self, n: int, timeout_s: float = 15.0) -> list[tuple[str, dict[str, object]]]:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            with self._lock:
                if len(self.messages) >= n:
                    return list(self.messages)
            time.sleep(0.05)
        with self._lock:
            return list(self.messages)

    def close(self) -> None:
        self.client.disconnect()
        self.client.loop_stop()
