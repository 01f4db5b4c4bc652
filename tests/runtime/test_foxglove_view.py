"""The Foxglove live view: loopback only; a WebSocket client (Chromium) sees the channels
advertised and receives messages."""

from __future__ import annotations

import threading
import time
from typing import Any

import numpy as np
import pytest

from emfall.config import EmfallConfig
from emfall.errors import ConfigError
from emfall.runtime.sources import SourceItem
from emfall.types import POINT_DTYPE, RadarFrame, StepResult

JS = """async (url) => await new Promise((resolve) => {
  const ws = new WebSocket(url, ["foxglove.sdk.v1", "foxglove.websocket.v1"]);
  ws.binaryType = "arraybuffer";
  const out = {topics: [], schemas: [], binary: 0};
  ws.onmessage = (ev) => {
    if (typeof ev.data === "string") {
      const m = JSON.parse(ev.data);
      if (m.op === "advertise") {
        for (const c of m.channels) { out.topics.push(c.topic); out.schemas.push(c.schemaName); }
        ws.send(JSON.stringify({op: "subscribe",
          subscriptions: m.channels.map((c, i) => ({id: i + 1, channelId: c.id}))}));
      }
    } else if (++out.binary >= 20) { ws.close(); resolve(out); }
  };
  setTimeout(() => resolve(out), 8000);
})"""


def test_refuses_non_loopback() -> None:
    pytest.importorskip("foxglove")
    from emfall.runtime.foxglove import FoxgloveView

    with pytest.raises(ConfigError, match="no authentication"):
        FoxgloveView(EmfallConfig(), host="0.0.0.0", port=0)


def test_client_sees_channels_and_messages(browser: Any) -> None:
    pytest.importorskip("foxglove")
    from emfall.runtime.foxglove import FoxgloveView
    from mosquitto_broker import free_port

    view = FoxgloveView(EmfallConfig(), port=free_port())
    stop = threading.Event()
    pts = np.zeros(5, POINT_DTYPE)
    pts["y"] = np.linspace(1, 3, 5)

    def feed() -> None:
        k = 0
        while not stop.is_set():
            frame = RadarFrame(frame_number=k, timestamp_s=k * 0.055, points=pts)
            view.on_step(SourceItem(frame, None, t_in=time.perf_counter()), StepResult())
            k += 1
            time.sleep(0.02)

    t = threading.Thread(target=feed, daemon=True)
    t.start()
    try:
        tab = browser.new_page()
        out = tab.evaluate(JS, view.url)
        tab.close()
    finally:
        stop.set()
        t.join(5)
        view.close()
    assert set(out["topics"]) == {"/emfall/points", "/emfall/tracks", "/tf", "/emfall/events"}
    assert "foxglove.PointCloud" in out["schemas"]
    assert out["binary"] >= 20
