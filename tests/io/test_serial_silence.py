"""A radar that stops streaming with its ports up (issue 15 §2): after ``silence_timeout_s``
the data port is treated as lost, reopened, and the cfg resent (which restarts the radar);
the gap is reported like an unplug. Recovery times: ``benchmarks/serial_faults.py``."""

from __future__ import annotations

import dataclasses
import logging
import threading
from collections.abc import Iterator
from pathlib import Path

import pytest
from fake_radar import FakeRadar, frame_bytes

from emfall.config import SerialConfig
from emfall.errors import ConfigError
from emfall.io.serial import SerialRadar
from emfall.io.ticfg import parse_ti_cfg

FAST = SerialConfig(
    cli_timeout_s=3.0,
    read_timeout_s=0.02,
    reconnect_initial_s=0.02,
    reconnect_max_s=0.1,
    silence_timeout_s=0.3,
)
CFG = parse_ti_cfg("sensorStop\nflushCfg\nframeCfg 0 2 96 0 55.00 1 0\nsensorStart\n")


@pytest.fixture
def fake(tmp_path: Path) -> Iterator[FakeRadar]:
    radar = FakeRadar(tmp_path)
    yield radar
    radar.close()


def test_a_silent_radar_is_reopened_and_reconfigured(
    fake: FakeRadar, caplog: pytest.LogCaptureFixture
) -> None:
    caplog.set_level(logging.WARNING, logger="emfall.io.serial_stream")
    radar = SerialRadar(
        fake.cli_path,
        fake.data_path,
        cfg=CFG,
        serial_config=FAST,
        on_gap=lambda gap: fake.send(frame_bytes(2)),  # the restarted radar streams again
    )
    got: list[int] = []
    watchdog = threading.Timer(8.0, radar.stop)
    with radar:
        watchdog.start()
        fake.send(frame_bytes(1))  # then nothing: the firmware stalls
        for frame in radar.frames():
            got.append(frame.frame_number)
            if frame.frame_number == 2:
                break
        watchdog.cancel()
    assert got == [1, 2]
    (gap,) = radar.gaps
    assert "no data for 0.3 s" in gap.reason
    assert fake.commands().count("sensorStart") == 2  # at connect, and the restart
    assert any("no data" in r.message for r in caplog.records)


def test_silence_timeout_zero_waits_forever(fake: FakeRadar) -> None:
    quiet = dataclasses.replace(FAST, silence_timeout_s=0.0)
    radar = SerialRadar(fake.cli_path, fake.data_path, cfg=CFG, serial_config=quiet)
    threading.Timer(0.8, radar.stop).start()
    with radar:
        assert list(radar.frames()) == []
    assert radar.gaps == []
    assert fake.commands().count("sensorStart") == 1


def test_negative_silence_timeout_is_a_config_error() -> None:
    with pytest.raises(ConfigError, match="silence_timeout_s"):
        SerialConfig(silence_timeout_s=-1.0)
