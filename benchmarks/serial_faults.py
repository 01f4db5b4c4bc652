"""Serial faults on pseudo-terminals, each with a recovery figure (issue 15 §2, serial part).

A fake TI radar (``tests/io/fake_radar.py``: two ``os.openpty`` ports behind stable symlinks,
real pyserial on real ttys) streams an out-of-box frame every 50 ms once it has been sent
``sensorStart``. ``SerialRadar`` runs with the default ``[serial]`` config. Three faults:

- ``unplug``: both ports vanish for ``--outage`` seconds, then come back unconfigured (as a
  replugged EVM). Figures: seconds from the replug to the first frame again
  (``unplug_s_to_frames_after_replug``, target <= 2), frames the radar wrote and we never
  got (``unplug_frames_lost``: only those still in the UART buffer at the cut may be lost),
  and the gap as reported.
- ``cfg_error``: the replugged radar answers ``Error -1`` to ``profileCfg`` twice, then
  accepts. Figures: failures counted, status seen while refused, seconds from the radar
  accepting again to frames.
- ``silent``: the radar stops streaming with its ports up (a firmware stall) and streams
  again only after a new ``sensorStart``. Figures: seconds from the stall to frames again
  (``silence_timeout_s`` + reopening + cfg), frames lost.

Run: ``PYTHONPATH=src python benchmarks/serial_faults.py [--outage 3]``; prints JSON.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests" / "io"))
from fake_radar import FakeRadar, frame_bytes

from emfall.config import SerialConfig
from emfall.io.serial import SerialRadar
from emfall.io.ticfg import parse_ti_cfg

PERIOD_S = 0.05
CFG = parse_ti_cfg(
    "sensorStop\nflushCfg\n"
    "profileCfg 0 60.75 30.00 25.00 59.10 0 0 54.71 1 96 2950.00 2 1 36\n"
    "frameCfg 0 2 96 0 50.00 1 0\nsensorStart\n"
)


class Streamer(threading.Thread):
    """The radar's firmware: a frame every ``PERIOD_S`` while plugged, started and not
    stalled; a stall ends at the next ``sensorStart``."""

    def __init__(self, fake: FakeRadar) -> None:
        super().__init__(daemon=True)
        self.fake = fake
        self.sent: dict[int, float] = {}
        self.halt = threading.Event()
        self.stalled_at_starts: int | None = None
        #: sensorStart commands the radar must have received to stream (a replugged EVM
        #: has lost its configuration and waits for a new one)
        self.needed_starts = 1
        self._number = 0

    def replugged(self) -> None:
        self.needed_starts = self.fake.commands().count("sensorStart") + 1

    def run(self) -> None:
        while not self.halt.is_set():
            starts = self.fake.commands().count("sensorStart") if self.fake.plugged else 0
            stalled = self.stalled_at_starts is not None and starts <= self.stalled_at_starts
            if self.fake.plugged and starts >= self.needed_starts and not stalled:
                try:
                    self.fake.send(frame_bytes(self._number))
                    self.sent[self._number] = time.monotonic()
                    self._number += 1
                except (OSError, RuntimeError):
                    pass  # unplugged under our feet
            time.sleep(PERIOD_S)


def _consume(radar: SerialRadar, got: dict[int, float]) -> threading.Thread:
    def loop() -> None:
        for frame in radar.frames():
            got[frame.frame_number] = time.monotonic()

    thread = threading.Thread(target=loop, daemon=True)
    thread.start()
    return thread


def _first_after(got: dict[int, float], t: float) -> float | None:
    after = [v for v in got.values() if v > t]
    return min(after) - t if after else None


def _scenario(kind: str, outage_s: float) -> dict[str, Any]:
    with tempfile.TemporaryDirectory() as tmp:
        fake = FakeRadar(Path(tmp))
        streamer = Streamer(fake)
        statuses: list[str] = []
        radar = SerialRadar(fake.cli_path, fake.data_path, cfg=CFG, serial_config=SerialConfig())
        got: dict[int, float] = {}
        out: dict[str, Any] = {}
        with radar:
            streamer.start()
            consumer = _consume(radar, got)
            time.sleep(1.0)
            if kind == "silent":
                t_fault = time.monotonic()
                streamer.stalled_at_starts = fake.commands().count("sensorStart")
                deadline = t_fault + 15.0
                while time.monotonic() < deadline and _first_after(got, t_fault) is None:
                    time.sleep(0.01)
                out["s_to_frames_after_stall"] = _first_after(got, t_fault)
            else:
                fake.unplug()
                t_cut = time.monotonic()
                time.sleep(outage_s)
                if kind == "cfg_error":
                    fake.replies["profileCfg"] = "Error -1"
                streamer.replugged()
                fake.replug()
                t_back = time.monotonic()
                t_accept = t_back
                if kind == "cfg_error":
                    while radar.config_failures < 2 and time.monotonic() < t_back + 20:
                        statuses.append(radar.status)
                        time.sleep(0.01)
                    fake.replies.pop("profileCfg")
                    t_accept = time.monotonic()
                deadline = t_accept + 15.0
                while time.monotonic() < deadline and _first_after(got, t_accept) is None:
                    time.sleep(0.01)
                out["s_to_frames_after_replug"] = _first_after(got, t_back)
                if kind == "cfg_error":
                    out["s_to_frames_after_cfg_accepted"] = _first_after(got, t_accept)
                    out["config_failures"] = radar.config_failures
                    out["status_while_refused"] = sorted(set(statuses))
                out["outage_s"] = outage_s
                out["frames_sent_before_cut"] = sum(1 for t in streamer.sent.values() if t < t_cut)
            time.sleep(0.5)
            t_stop = time.monotonic()
            radar.stop()
            consumer.join(timeout=5)
        streamer.halt.set()
        streamer.join(timeout=2)
        fake.close()
        # a frame still in flight when we stop reading is not lost to the fault
        sent = {n for n, t in streamer.sent.items() if t < t_stop - 0.2}
        lost = sorted(sent - set(got))
        out["frames_sent"] = len(sent)
        out["frames_received"] = len(got)
        out["frames_lost"] = len(lost)
        out["frames_lost_numbers"] = lost[:20]
        out["gaps"] = [
            {"duration_s": round(g.duration_s, 3), "attempts": g.attempts, "reason": g.reason}
            for g in radar.gaps
        ]
        return {f"{kind}_{k}": (round(v, 3) if isinstance(v, float) else v) for k, v in out.items()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--outage", type=float, default=3.0, help="unplugged seconds")
    args = parser.parse_args()
    sc = SerialConfig()
    result: dict[str, Any] = {
        "reconnect_initial_s": sc.reconnect_initial_s,
        "reconnect_max_s": sc.reconnect_max_s,
        "silence_timeout_s": sc.silence_timeout_s,
        "frame_period_s": PERIOD_S,
        "target_s_to_frames_after_replug": 2.0,
    }
    for kind in ("unplug", "cfg_error", "silent"):
        result.update(_scenario(kind, args.outage))
    print(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
