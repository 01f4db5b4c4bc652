"""``emfall run`` end to end: simulated fall → outbox → real mosquitto → watcher and web page."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
import urllib.request
from pathlib import Path
from typing import Any

import pytest

from emfall.config import EmfallConfig, config_to_dict, load_config_dict
from emfall.runtime.app import build_app
from mosquitto_broker import MosquittoBroker, Subscriber, free_port

SRC = str(Path(__file__).resolve().parents[2] / "src")
EMFALL = [sys.executable, "-c", "import sys; from emfall.cli import main; sys.exit(main())"]


def _config(tmp_path: Path, **runtime: Any) -> EmfallConfig:
    data = config_to_dict(EmfallConfig())
    data["runtime"].update(
        {
            "source": "sim:S5",
            "seed": 0,
            "speed": 0.0,
            "duration_s": 40.0,
            "web_port": 0,
            "outbox": str(tmp_path / "outbox.sqlite"),
            **runtime,
        }
    )
    data["alerts"].update({"console": False, "retry_initial_s": 0.1, "retry_max_s": 0.5})
    return load_config_dict(data)


def _get(url: str) -> dict[str, Any]:
    with urllib.request.urlopen(url, timeout=5) as r:
        return json.loads(r.read())  # type: ignore[no-any-return]


def test_sim_fall_is_delivered_through_mosquitto_and_shown_on_the_page(
    tmp_path: Path, broker: MosquittoBroker, browser: Any
) -> None:
    sub = Subscriber(broker.url, "emfall/+/+/alerts", client_id="e2e")
    config = _config(tmp_path, mqtt=broker.url, web_port=free_port(), speed=4.0)
    app = build_app(config, session="T")
    result: dict[str, Any] = {}
    thread = threading.Thread(target=lambda: result.setdefault("s", app.run()))
    thread.start()
    try:
        msgs = sub.wait_for(1, timeout_s=40)
        assert msgs, "no alert reached the broker"
        topic, alert = msgs[0]
        assert topic == "emfall/home/robot1/alerts"
        assert alert["alert_id"].startswith("home:robot1:T:fall-")
        # The broker forwards the alert to the subscriber about when it sends our PUBACK;
        # the outbox marks it delivered once that PUBACK is in: allow it a moment.
        deadline = time.monotonic() + 10.0
        state = _get(f"{app.web.url}api/state")
        while not state["alerts"][0]["delivered"]["mqtt"] and time.monotonic() < deadline:
            time.sleep(0.1)
            state = _get(f"{app.web.url}api/state")
        assert [a["alert_id"] for a in state["alerts"]] == [alert["alert_id"]]
        assert state["person"] == "fallen"
        assert state["alerts"][0]["delivered"] == {"mqtt": True}
        tab = browser.new_page()
        tab.goto(app.web.url)
        tab.wait_for_selector("#person[data-status=fallen]", timeout=10_000)
        assert (
            "FALL" in tab.locator(f"tr[data-alert-id='{alert['alert_id']}']").inner_text().upper()
        )
        tab.close()
        # A caregiver acknowledges from another machine (emfall alerts ack): the device
        # records it and the page shows it.
        from emfall.runtime.watch import publish_ack

        publish_ack(broker.url, alert["alert_id"], by="nurse")
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline:
            state = _get(f"{app.web.url}api/state")
            if state["alerts"][0]["ack"]:
                break
            time.sleep(0.1)
        assert state["alerts"][0]["ack"]["by"] == "nurse"
        assert state["person"] == "acknowledged"
    finally:
        app.runtime.stop()
        thread.join(30)
        sub.close()
    summary = result["s"]
    assert summary.undelivered == 0
    assert summary.frames > 100


def _run_cli(args: list[str], **kw: Any) -> subprocess.Popen[str]:
    env = {**os.environ, "PYTHONPATH": SRC}
    return subprocess.Popen(
        EMFALL + args, env=env, text=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE, **kw
    )


def test_two_devices_on_one_broker_and_one_watcher(tmp_path: Path, broker: MosquittoBroker) -> None:
    watch = _run_cli(
        ["alerts", "watch", "--broker", broker.url, "--json", "--count", "2", "--timeout", "90"],
        stdin=subprocess.PIPE,
    )
    assert watch.stdout is not None
    time.sleep(1.0)  # subscribed (the watcher prints nothing in --json mode until an alert)
    runs = [
        _run_cli(
            [
                "run",
                "--source",
                "sim:S5",
                "--seed",
                "0",
                "--speed",
                "0",
                "--duration",
                "20",
                "--mqtt",
                broker.url,
                "--device",
                dev,
                "--web-port",
                "0",
                "--outbox",
                str(tmp_path / f"{dev}.sqlite"),
                "--quiet",
            ]
        )
        for dev in ("kitchen", "bedroom")
    ]
    for p in runs:
        out, err = p.communicate(timeout=120)
        assert p.returncode == 0, err
        assert "0 delivery(ies) still in the outbox" in out
    out, _err = watch.communicate(timeout=60)
    lines = [json.loads(line) for line in out.splitlines() if line.strip()]
    devices = sorted(m["device"] for m in lines if "alert_id" in m)
    assert devices == ["bedroom", "kitchen"]
    assert len({m["alert_id"] for m in lines if "alert_id" in m}) == 2


def test_sigterm_stops_cleanly_and_leaves_status_offline(
    tmp_path: Path, broker: MosquittoBroker
) -> None:
    p = _run_cli(
        [
            "run",
            "--source",
            "sim:S5",
            "--speed",
            "1",
            "--mqtt",
            broker.url,
            "--web-port",
            "0",
            "--outbox",
            str(tmp_path / "o.sqlite"),
        ]
    )
    assert p.stderr is not None
    deadline = time.monotonic() + 30
    for line in p.stderr:
        if "MQTT connected" in line or time.monotonic() > deadline:
            break
    time.sleep(0.5)
    p.send_signal(signal.SIGTERM)
    out, _err = p.communicate(timeout=20)
    assert p.returncode == 0
    assert "emfall run:" in out
    sub = Subscriber(broker.url, "emfall/home/robot1/status", client_id="status-late")
    (msg,) = sub.wait_for(1, timeout_s=5)[:1]
    assert msg[1]["state"] == "offline"  # retained
    sub.close()


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--source", "bogus"], "must start with serial:, sim: or replay:"),
        (["--source", "sim:S9"], "unknown scenario 'S9'"),
        (["--source", "replay:/nonexistent.mcap"], "nonexistent.mcap"),
        (["--site", "a/b"], "config key 'runtime.site' must be 1-64 letters"),
        (["--mqtt", "http://x"], "config key 'runtime.mqtt' must be mqtt://"),
        (["--web-host", "0.0.0.0"], "needs a token"),
        (["--robot", "sim", "--source", "replay:x.mcap"], "--robot sim needs a sim: source"),
        (
            ["--source", "serial:/dev/nonexistent0", "--web-port", "0"],
            "/dev/nonexistent0 not found",
        ),
    ],
)
def test_bad_input_is_one_line_and_exit_2(tmp_path: Path, args: list[str], message: str) -> None:
    from emfall.cli import main

    code, err = _main_capture(main, ["run", "--outbox", str(tmp_path / "o.sqlite"), *args])
    assert code == 2
    assert message in err
    assert err.count("\n") == 1


def _main_capture(main: Any, argv: list[str]) -> tuple[int, str]:
    import contextlib
    import io

    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        code = main(argv)
    return code, err.getvalue()
