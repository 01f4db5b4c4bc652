"""/emfall/* over DDS on loopback (multicast off): a ROS 2-typed reader sees every topic."""

from __future__ import annotations

import json
import os
import time
from pathlib import Path
from typing import Any

import pytest

from emfall.config import EmfallConfig, config_to_dict, load_config_dict

LOOPBACK_URI = """<CycloneDDS><Domain id="any"><General>
<Interfaces><NetworkInterface address="127.0.0.1"/></Interfaces>
<AllowMulticast>false</AllowMulticast></General>
<Discovery><ParticipantIndex>auto</ParticipantIndex><Peers><Peer address="127.0.0.1"/></Peers>
</Discovery></Domain></CycloneDDS>"""


def test_run_publishes_points_tracks_events_alerts(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    pytest.importorskip("cyclonedds")
    monkeypatch.setenv("CYCLONEDDS_URI", LOOPBACK_URI)
    domain = 150 + os.getpid() % 80
    from cyclonedds.core import Policy, Qos
    from cyclonedds.domain import DomainParticipant
    from cyclonedds.sub import DataReader
    from cyclonedds.topic import Topic
    from cyclonedds.util import duration

    from emfall.runtime.app import build_app
    from emfall.runtime.dds import PointCloud2, RadarTracks, String

    qos = Qos(
        Policy.Reliability.Reliable(duration(milliseconds=100)),
        Policy.History.KeepAll,
        Policy.Durability.Volatile,
    )
    dp = DomainParticipant(domain)
    readers: dict[str, Any] = {
        name: DataReader(dp, Topic(dp, f"rt/emfall/{name}", tp), qos=qos)
        for name, tp in (
            ("points", PointCloud2),
            ("tracks", RadarTracks),
            ("events", String),
            ("alerts", String),
        )
    }
    data = config_to_dict(EmfallConfig())
    data["runtime"].update(
        {
            "source": "sim:S5",
            "seed": 0,
            "speed": 0.0,
            "duration_s": 20.0,
            "web_port": 0,
            "dds": True,
            "dds_domain": domain,
            "outbox": str(tmp_path / "o.sqlite"),
        }
    )
    import io

    app = build_app(load_config_dict(data), console_stream=io.StringIO())  # console sink only
    pub = next(o for o in app.runtime.observers if type(o).__name__ == "DdsPublisher")
    deadline = time.monotonic() + 10
    while not readers["alerts"].get_matched_publications() and time.monotonic() < deadline:
        time.sleep(0.05)
    summary = app.run()
    time.sleep(0.5)
    got = {
        name: [m for m in r.take(N=100000) if not isinstance(m, type(None))]
        for name, r in readers.items()
    }
    assert summary.frames > 300
    assert pub.written["/emfall/points"] == summary.frames
    assert len(got["points"]) > 0
    assert any(len(m.tracks) > 0 for m in got["tracks"])
    assert got["tracks"][0].header.frame_id == "world"
    assert [json.loads(m.data)["alert_id"] for m in got["alerts"]] == [
        a["alert_id"] for a in summary.alerts
    ]
    assert len(summary.alerts) >= 1
    assert {json.loads(m.data)["type"] for m in got["events"]} >= {"fall"}
    cloud = next(m for m in got["points"] if m.width > 0)
    assert [f.name for f in cloud.fields][:5] == ["x", "y", "z", "intensity", "velocity"]
    assert len(cloud.data) == cloud.row_step
