"""emfall run's figures as JSON: alert latency to a real broker, CPU share at 18 fps, soak.

1. **Latency** (frame into the process → alert at the broker): ``emfall run``'s loop on the
   simulator at real time (18 fps) with a real mosquitto on 127.0.0.1; besides the
   pipeline's own decisions, one probe alert per second is raised by a wrapper around the
   real ``Pipeline`` (after its step), so p50/p99 rest on many alerts. Two end points: the
   broker's PUBACK (the outbox marks it delivered) and a subscriber's receipt.
2. **CPU share at 18 fps**: process CPU time / wall time over the same real-time run, and
   the simulator's own share measured separately (it runs in-process as the source), so the
   monitor's share is the difference.
3. **Soak**: the monitor (pipeline, outbox, sinks) as fast as possible for ``--soak-s`` wall
   seconds on simulated scenes of 120 s with one scripted fall each. The simulator costs
   about twice the monitor per frame, so ``--soak-scenes`` distinct scenes are simulated once and
   then cycled with their timestamps shifted (the pipeline is reset between scenes, as the
   runtime does): hours of source time fit in minutes. RSS is sampled every 2000 frames; the
   slope of a line fitted over the second half is the memory growth (MB per simulated hour).
   Falls: alerted once, missed, alerted more than once, false alerts (an alert more than
   3 s before or 10 s after a scripted impact).

    python benchmarks/runtime.py [--latency-s 60] [--soak-s 180] [--quick]

Needs mosquitto (``apt-get install -y mosquitto``); without it the latency part is skipped.
Times depend on the machine's load: the load average is reported beside them.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import socket
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np

from emfall.actions import AlertDispatcher, AlertOutbox
from emfall.actions.mqtt import MqttAlertSink
from emfall.config import EmfallConfig, config_to_dict, load_config_dict
from emfall.pipeline import Pipeline
from emfall.runtime.loop import Runtime
from emfall.runtime.sources import SimFrameSource
from emfall.runtime.state import RuntimeState
from emfall.types import Action, StepResult


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class Broker:
    def __init__(self, workdir: Path) -> None:
        exe = shutil.which("mosquitto") or "/usr/sbin/mosquitto"
        self.port = _free_port()
        conf = workdir / "mosquitto.conf"
        import getpass

        conf.write_text(
            f"user {getpass.getuser()}\nlistener {self.port} 127.0.0.1\nallow_anonymous true\n"
        )
        self.proc = subprocess.Popen([exe, "-c", str(conf)], stderr=subprocess.DEVNULL)
        for _ in range(200):
            try:
                with socket.create_connection(("127.0.0.1", self.port), timeout=0.1):
                    break
            except OSError:
                time.sleep(0.05)
        self.url = f"mqtt://127.0.0.1:{self.port}"

    def stop(self) -> None:
        self.proc.terminate()
        self.proc.wait(10)


class ProbePipeline:
    """The real pipeline; after each step, every ``every``-th frame adds one probe alert."""

    def __init__(self, inner: Pipeline, every: int) -> None:
        self.inner = inner
        self.decision = getattr(inner, "decision", None)
        self.every = every
        self.k = 0

    def reset(self) -> None:
        self.inner.reset()

    def step(self, frame: Any, robot_state: Any = None) -> StepResult:
        res = self.inner.step(frame, robot_state)
        self.k += 1
        if self.k % self.every:
            return res
        probe = Action("alert", frame.timestamp_s, "probe", alert_id=f"probe-{self.k}")
        return StepResult(res.tracks, res.events, (*res.decisions, probe), res.timing_s)


def _config(**runtime: Any) -> EmfallConfig:
    data = config_to_dict(EmfallConfig())
    data["runtime"].update(runtime)
    return load_config_dict(data)


def _cpu_s() -> float:
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def _rss_mb() -> float:
    with open("/proc/self/statm") as fh:
        pages = int(fh.read().split()[1])
    return pages * os.sysconf("SC_PAGE_SIZE") / 1e6


def sim_only_cpu_share(seconds: float, seed: int) -> float:
    """CPU seconds the simulator needs per second of 18 fps source time."""
    config = _config(sim_scene_s=120.0)
    src = SimFrameSource("S5", config, robot=False, seed=seed, speed=0.0, duration_s=seconds)
    c0 = _cpu_s()
    n = sum(1 for _ in src)
    return (_cpu_s() - c0) / (n * config.radar.frame_period_s)


def latency_run(url: str, seconds: float, tmp: Path) -> dict[str, Any]:
    import paho.mqtt.client as mqtt
    from paho.mqtt.enums import CallbackAPIVersion

    received: dict[str, float] = {}
    sub = mqtt.Client(CallbackAPIVersion.VERSION2, client_id="bench-sub")
    sub.on_message = lambda c, u, m: received.setdefault(
        json.loads(m.payload)["alert_id"], time.perf_counter()
    )
    sub.connect("127.0.0.1", int(url.rsplit(":", 1)[1]))
    sub.subscribe("emfall/+/+/alerts", qos=1)
    sub.loop_start()
    config = _config(sim_scene_s=120.0)
    period = config.radar.frame_period_s
    src = SimFrameSource("S5", config, robot=False, seed=3, speed=1.0, duration_s=seconds)
    box = AlertOutbox(tmp / "latency.sqlite")
    sink = MqttAlertSink(url, site="bench", device="lat")
    sink.wait_connected(10)
    d = AlertDispatcher(box, [sink])
    rt = Runtime(
        ProbePipeline(Pipeline.from_config(config), every=round(1.0 / period)),  # type: ignore[arg-type]
        src,
        d,
        RuntimeState(site="bench", device="lat"),
        session="B",
        max_queue_frames=36,
        paced=True,
    )
    t_in: dict[str, float] = {}
    orig = rt._alert

    def tracking_alert(action: Action, item: Any) -> None:
        t_in[f"bench:lat:B:{action.alert_id}"] = item.t_in
        orig(action, item)

    rt._alert = tracking_alert  # type: ignore[method-assign]
    c0, w0 = _cpu_s(), time.perf_counter()
    summary = rt.run()
    cpu = _cpu_s() - c0
    wall = time.perf_counter() - w0
    time.sleep(0.5)
    sub.loop_stop()
    sub.disconnect()
    box.close()
    puback = [v["mqtt"] * 1e3 for v in summary.alert_latency_s.values() if "mqtt" in v]
    at_sub = [(received[a] - t) * 1e3 for a, t in t_in.items() if a in received]
    p = lambda xs, q: round(float(np.percentile(xs, q)), 2) if xs else None  # noqa: E731
    return {
        "latency_alerts": len(puback),
        "latency_to_broker_puback_ms_p50": p(puback, 50),
        "latency_to_broker_puback_ms_p99": p(puback, 99),
        "latency_to_subscriber_ms_p50": p(at_sub, 50),
        "latency_to_subscriber_ms_p99": p(at_sub, 99),
        "latency_run_frames": summary.frames,
        "latency_run_dropped_frames": summary.dropped,
        "latency_run_source_s": round(summary.frames * period, 1),
        "cpu_share_at_18fps_total": round(cpu / wall, 4),
        "frame_latency_ms_p99": round(rt.state.latency_ms()[1], 2),
    }


class CycledScenes:
    """``n`` simulated scenes, simulated once, then repeated with shifted timestamps."""

    kind = "sim"

    def __init__(self, config: EmfallConfig, n: int, seed: int) -> None:
        import dataclasses

        self._dc = dataclasses
        sim = SimFrameSource(
            "S5",
            config,
            robot=False,
            seed=seed,
            speed=0.0,
            duration_s=n * config.runtime.sim_scene_s,
        )
        self.items = list(sim)
        self.base_scenes = sim.scenes
        self.period = config.radar.frame_period_s
        self.span_s = len(self.items) * self.period
        self.scenes: list[tuple[int, float, dict[str, Any]]] = []
        self._stop = threading.Event()

    def __iter__(self) -> Any:
        from emfall.runtime.sources import SourceItem

        k = 0
        while not self._stop.is_set():
            shift = k * self.span_s
            self.scenes += [(s, t0 + shift, m) for s, t0, m in self.base_scenes]
            for i, item in enumerate(self.items):
                if self._stop.is_set():
                    return
                f = item.frame
                frame = self._dc.replace(
                    f,
                    frame_number=f.frame_number + k * len(self.items),
                    timestamp_s=f.timestamp_s + shift,
                )
                yield SourceItem(
                    frame, None, new_scene=item.new_scene or i == 0, t_in=time.perf_counter()
                )
            k += 1

    def stop(self) -> None:
        self._stop.set()

    def close(self) -> None:
        self._stop.set()


def soak(seconds: float, n_scenes: int, tmp: Path) -> dict[str, Any]:
    config = _config(sim_scene_s=120.0, sim_fall_probability=1.0)
    t_sim = time.perf_counter()
    src = CycledScenes(config, n_scenes, seed=100)
    t_sim = time.perf_counter() - t_sim
    box = AlertOutbox(tmp / "soak.sqlite")
    from emfall.actions import ConsoleAlertSink

    sink = ConsoleAlertSink(open(os.devnull, "w"))  # noqa: SIM115
    d = AlertDispatcher(box, [sink])
    state = RuntimeState(site="bench", device="soak")
    rt = Runtime(Pipeline.from_config(config), src, d, state, session="S", paced=False)
    samples: list[tuple[int, float]] = []
    orig = rt._process

    def sampled(item: Any) -> None:
        orig(item)
        if state.frames % 2000 == 0:
            samples.append((state.frames, _rss_mb()))

    rt._process = sampled  # type: ignore[method-assign]
    threading.Timer(seconds, rt.stop).start()
    w0 = time.perf_counter()
    summary = rt.run()
    wall = time.perf_counter() - w0
    box.close()
    period = config.radar.frame_period_s
    sim_h = summary.frames * period / 3600.0
    half = samples[len(samples) // 2 :]
    slope = None
    if len(half) >= 3:
        f, r = np.array(half).T
        slope = float(np.polyfit(f * period / 3600.0, r, 1)[0])
    # Truth: one impact per completed scene; an alert within [-3, +10] s of it counts.
    impacts = []
    for entry in src.scenes:
        _seed, t0, meta = entry
        for e in meta.get("person_events", []):
            if e["fall_phase"] == "impact" and t0 + e["t0"] < summary.frames * period - 15:
                impacts.append(t0 + e["t0"])
    alerts = [a for a in summary.alerts if a["kind"] == "alert"]
    matched = [0] * len(impacts)
    false_alerts = 0
    for a in alerts:
        t = a["t_source_s"]
        hits = [i for i, ti in enumerate(impacts) if -3.0 <= t - ti <= 10.0]
        if hits:
            matched[hits[0]] += 1
        else:
            false_alerts += 1
    return {
        "soak_wall_s": round(wall, 1),
        "soak_distinct_scenes": n_scenes,
        "soak_presimulation_s": round(t_sim, 1),
        "soak_simulated_h": round(sim_h, 3),
        "soak_speedup": round(sim_h * 3600 / wall, 1),
        "soak_frames": summary.frames,
        "soak_rss_mb_first": samples[0][1] if samples else None,
        "soak_rss_mb_last": samples[-1][1] if samples else None,
        "soak_rss_slope_mb_per_simulated_h": None if slope is None else round(slope, 3),
        "soak_falls": len(impacts),
        "soak_falls_alerted_once": sum(1 for m in matched if m == 1),
        "soak_falls_alerted_more_than_once": sum(1 for m in matched if m > 1),
        "soak_falls_missed": sum(1 for m in matched if m == 0),
        "soak_false_alerts": false_alerts,
        "soak_escalations": sum(1 for a in summary.alerts if a["kind"] == "escalate"),
        "soak_undelivered": summary.undelivered,
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--latency-s", type=float, default=60.0)
    ap.add_argument("--soak-s", type=float, default=180.0)
    ap.add_argument("--soak-scenes", type=int, default=3)
    ap.add_argument("--quick", action="store_true", help="20 s latency run, 30 s soak")
    args = ap.parse_args()
    if args.quick:
        args.latency_s, args.soak_s, args.soak_scenes = 20.0, 30.0, 1
    import logging

    logging.getLogger("emfall").setLevel(logging.ERROR)
    out: dict[str, Any] = {
        "load_average_1min": round(os.getloadavg()[0], 2),
        "cpu_count": os.cpu_count(),
    }
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        if shutil.which("mosquitto") or Path("/usr/sbin/mosquitto").exists():
            broker = Broker(tmp)
            try:
                out.update(latency_run(broker.url, args.latency_s, tmp))
            finally:
                broker.stop()
            sim = sim_only_cpu_share(min(args.latency_s, 30.0), seed=3)
            out["cpu_share_at_18fps_simulator"] = round(sim, 4)
            out["cpu_share_at_18fps_monitor"] = round(out["cpu_share_at_18fps_total"] - sim, 4)
        else:
            out["latency_skipped"] = "mosquitto not installed"
        out.update(soak(args.soak_s, args.soak_scenes, tmp))
    out["load_average_1min_end"] = round(os.getloadavg()[0], 2)
    json.dump(out, sys.stdout, indent=2)
    print()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
