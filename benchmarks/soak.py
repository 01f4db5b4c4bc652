"""A simulated week of scripted days through ``emfall run``'s loop at speed 0, as JSON.

The simulator costs about 4 ms of CPU per frame, the monitor about 0.5 ms: a real 24-hour
day (1.56 million frames at 18 fps) would take about 2 CPU-hours to simulate and 13 minutes
to monitor. So a day here is *compressed* and built from a library of pre-simulated
120-second segments (each simulated once, fixed radar):

- ``activity``: one person going about a room (S1, S2 dark bedroom with a bed, S3 behind a
  sofa, S6 bathroom, S7 bedroom with a dog, S4 kitchen with a dog), no fall;
- ``visitor``: the same with a second person (S1, S8 with a cat), no fall;
- ``pet alone``: the pet with nobody home (S4 dog, S5 cat);
- ``empty``: an empty living room;
- ``fall``: one person who falls once (a different segment on each day, S1…S8 in turn).

Each day is ``--day-segments`` segments in a seeded order (about 45 % activity, 15 %
visitors, 25 % pet alone, 15 % empty), one fall segment at a seeded place, all run back to
back through one ``Runtime`` (pipeline, outbox, console sink to /dev/null) that is never
reset, as on a robot that runs for a week. A segment that repeats is not the same input
twice: each repeat has its points jittered (σ = 2 cm, seeded) and 10 % of them dropped.

Figures: per day false alarms (an alert more than 3 s before or 20 s after every scripted
impact), missed falls, escalations; fall → alert delay (source s); frame in → alert delivered
to the console sink (wall ms); RSS and the outbox's size every simulated minute with the
slope of a line fitted over the second half. ``--plot PNG`` draws them.

    python benchmarks/soak.py [--days 7] [--day-segments 24] [--plot docs/soak.png]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import logging
import os
import resource
import sys
import tempfile
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from emfall.actions import AlertDispatcher, AlertOutbox, ConsoleAlertSink
from emfall.config import EmfallConfig
from emfall.pipeline import Pipeline
from emfall.runtime.loop import Runtime
from emfall.runtime.sources import SourceItem
from emfall.runtime.state import RuntimeState
from emfall.types import RadarFrame

SEG_S = 120.0
#: (kind, family, fall) of the library's non-fall segments.
LIBRARY: tuple[tuple[str, str], ...] = (
    ("activity", "S1"),
    ("activity", "S2"),
    ("activity", "S3"),
    ("activity", "S6"),
    ("activity", "S7"),
    ("activity", "S4"),
    ("visitor", "S1"),
    ("visitor", "S8"),
    ("pet alone", "S4"),
    ("pet alone", "S5"),
    ("empty", "S1"),
)
WEIGHTS = {"activity": 0.45, "visitor": 0.15, "pet alone": 0.25, "empty": 0.15}
FALL_FAMILIES = ("S1", "S2", "S3", "S4", "S6", "S7", "S8", "S5")


@dataclasses.dataclass(slots=True)
class Segment:
    kind: str
    family: str
    frames: list[RadarFrame]
    impacts_s: list[float]  # relative to the segment's start


def _cpu_s() -> float:
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def _rss_mb() -> float:
    with open("/proc/self/statm") as fh:
        return int(fh.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 1e6


def simulate(kind: str, family: str, seed: int, config: EmfallConfig) -> Segment:
    from emfall.sim.scenes.free_scene import build_free_scene, wander_script
    from emfall.sim.scenes.scene import SceneSimulator

    scene = build_free_scene(
        family,
        duration_s=SEG_S,
        seed=seed,
        config=config,
        fixed_radar=True,
        fall_probability=1.0 if kind == "fall" else 0.0,
    )
    impacts = [
        float(e["t0"])
        for e in scene.meta.get("person_events", [])
        if e.get("fall_phase") == "impact"
    ]
    actors = scene.actors
    if kind == "visitor":
        from emfall.sim.people.person import Person

        _script, guest = wander_script(
            scene.room,
            SEG_S,
            np.random.default_rng([seed, 11]),
            subject_seed=seed + 1000,
            fall_probability=0.0,
            dark=False,
        )
        actors = (*actors, Person(2, guest.subject, guest.script))
    elif kind == "pet alone":
        actors = actors[1:]
        impacts = []
    elif kind == "empty":
        actors = ()
        impacts = []
    scene = dataclasses.replace(scene, actors=actors)
    frames = [f.frame for f, _o, _p in SceneSimulator(scene, seed=seed).steps()]
    return Segment(kind, family, frames, impacts)


class WeekSource:
    """The days' segments back to back with continuous timestamps (the loop's source)."""

    kind = "sim"

    def __init__(self, plan: list[list[Segment]], period_s: float, seed: int) -> None:
        self.plan = plan
        self.period = period_s
        self.rng = np.random.default_rng(seed)
        self._stop = threading.Event()
        #: Per day: (t_start, t_end) and the absolute impact times.
        self.days: list[tuple[float, float, list[float]]] = []
        self.uses: dict[int, int] = {}
        #: Every segment as run: (kind, family, t_start, t_end).
        self.segments: list[tuple[str, str, float, float]] = []

    def __iter__(self) -> Iterator[SourceItem]:
        n = 0
        t = 0.0
        first = True
        for day in self.plan:
            t_day = t
            impacts: list[float] = []
            self.days.append((t_day, t_day, impacts))
            for seg in day:
                impacts += [t + x for x in seg.impacts_s]
                self.segments.append((seg.kind, seg.family, t, t + len(seg.frames) * self.period))
                rep = self.uses.get(id(seg), 0)
                self.uses[id(seg)] = rep + 1
                for f in seg.frames:
                    if self._stop.is_set():
                        return
                    if rep and len(f.points):
                        pts = f.points[self.rng.random(len(f.points)) >= 0.1].copy()
                        for axis in ("x", "y", "z"):
                            pts[axis] += self.rng.normal(0.0, 0.02, len(pts)).astype("f4")
                        frame = dataclasses.replace(f, frame_number=n, timestamp_s=t, points=pts)
                    else:
                        frame = dataclasses.replace(f, frame_number=n, timestamp_s=t)
                    yield SourceItem(frame, None, new_scene=first, t_in=time.perf_counter())
                    first = False
                    n += 1
                    t += self.period
            self.days[-1] = (t_day, t, impacts)

    def stop(self) -> None:
        self._stop.set()

    def close(self) -> None:
        self._stop.set()


def build_plan(
    days: int, per_day: int, seed: int, config: EmfallConfig
) -> tuple[list[list[Segment]], float]:
    rng = np.random.default_rng(seed)
    c0 = _cpu_s()
    library = LIBRARY if per_day > 4 else LIBRARY[:3]  # --quick: a small library
    lib = [simulate(k, fam, seed + 17 * i, config) for i, (k, fam) in enumerate(library)]
    falls = [
        simulate("fall", FALL_FAMILIES[d % len(FALL_FAMILIES)], seed + 500 + d, config)
        for d in range(days)
    ]
    sim_cpu = _cpu_s() - c0
    kinds = list(WEIGHTS)
    p = np.array([WEIGHTS[k] for k in kinds])
    plan = []
    for d in range(days):
        segs = []
        for _ in range(per_day - 1):
            kind = kinds[int(rng.choice(len(kinds), p=p / p.sum()))]
            choices = [s for s in lib if s.kind == kind] or lib
            segs.append(choices[int(rng.integers(len(choices)))])
        segs.insert(int(rng.integers(1, per_day)), falls[d])
        plan.append(segs)
    return plan, sim_cpu


def run(args: argparse.Namespace, tmp: Path) -> dict[str, Any]:
    config = EmfallConfig()
    period = config.radar.frame_period_s
    plan, sim_cpu = build_plan(args.days, args.day_segments, args.seed, config)
    src = WeekSource(plan, period, args.seed)
    box_path = tmp / "soak.sqlite"
    box = AlertOutbox(box_path)
    sink = ConsoleAlertSink(open(os.devnull, "w"))  # noqa: SIM115
    d = AlertDispatcher(box, [sink])
    state = RuntimeState(site="bench", device="soak")
    # Queue of one frame: "frame in -> alert delivered" is then the frame's own processing
    # (plus at most one frame ahead of it), not a 36-frame back-pressure queue at speed 0.
    rt = Runtime(
        Pipeline.from_config(config),
        src,
        d,
        state,
        session="W",
        paced=False,
        max_queue_frames=1,
    )
    every = round(60.0 / period)  # a simulated minute
    samples: list[tuple[float, float, float]] = []
    orig = rt._process

    def outbox_bytes() -> float:
        return sum(p.stat().st_size for p in tmp.iterdir() if p.name.startswith("soak.sqlite"))

    def sampled(item: SourceItem) -> None:
        orig(item)
        if state.frames % every == 0:
            samples.append((item.frame.timestamp_s / 3600.0, _rss_mb(), outbox_bytes() / 1e3))

    rt._process = sampled  # type: ignore[method-assign]
    c0, w0 = _cpu_s(), time.perf_counter()
    summary = rt.run()
    cpu = _cpu_s() - c0
    wall = time.perf_counter() - w0
    box.close()
    alerts = [a for a in summary.alerts if a["kind"] == "alert" and a.get("annotates") is None]
    escal = [a for a in summary.alerts if a["kind"] == "escalate"]
    per_day = []
    delays = []
    for t0, t1, impacts in src.days:
        mine = [a for a in alerts if t0 <= a["t_source_s"] < t1]
        hit = [0] * len(impacts)
        false = 0
        for a in mine:
            t = a["t_source_s"]
            near = [i for i, ti in enumerate(impacts) if -3.0 <= t - ti <= 20.0]
            if near:
                if hit[near[0]] == 0:
                    delays.append(t - impacts[near[0]])
                hit[near[0]] += 1
            else:
                false += 1
        per_day.append(
            {
                "source_h": round((t1 - t0) / 3600.0, 2),
                "falls": len(impacts),
                "detected": sum(1 for h in hit if h),
                "missed": sum(1 for h in hit if not h),
                "false_alarms": false,
                "escalations": len([a for a in escal if t0 <= a["t_source_s"] < t1]),
            }
        )
    # False alarms and escalations by the kind of segment they fell in.
    all_impacts = [ti for _t0, _t1, imp in src.days for ti in imp]
    by_kind: dict[str, dict[str, float]] = {}
    for kind, _fam, t0, t1 in src.segments:
        row = by_kind.setdefault(
            kind, {"hours": 0.0, "false_alarms": 0, "escalations_without_a_fall": 0}
        )
        row["hours"] += (t1 - t0) / 3600.0
        for a in alerts:
            t = a["t_source_s"]
            if t0 <= t < t1 and not any(-3.0 <= t - ti <= 20.0 for ti in all_impacts):
                row["false_alarms"] += 1
        for a in escal:
            t = a["t_source_s"]
            if t0 <= t < t1 and not any(-3.0 <= t - ti <= 600.0 for ti in all_impacts):
                row["escalations_without_a_fall"] += 1
    for row in by_kind.values():
        row["false_alarms_per_h"] = round(row["false_alarms"] / max(row["hours"], 1e-9), 1)
        row["hours"] = round(row["hours"], 2)
    lat = [v["console"] * 1e3 for v in summary.alert_latency_s.values() if "console" in v]
    half = samples[len(samples) // 2 :]
    slope = outbox_slope = None
    if len(half) >= 3:
        h, r, o = np.array(half).T
        slope = float(np.polyfit(h, r, 1)[0])
        outbox_slope = float(np.polyfit(h, o, 1)[0])
    hours = summary.frames * period / 3600.0
    pct = lambda xs, q: round(float(np.percentile(xs, q)), 2) if xs else None  # noqa: E731
    out = {
        "days": args.days,
        "segments_per_day": args.day_segments,
        "distinct_segments": (len(LIBRARY) if args.day_segments > 4 else 3) + args.days,
        "simulated_h": round(hours, 2),
        "frames": summary.frames,
        "monitor_cpu_s": round(cpu, 1),
        "monitor_cpu_ms_per_frame": round(cpu / max(1, summary.frames) * 1e3, 3),
        "simulator_cpu_s": round(sim_cpu, 1),
        "wall_s": round(wall, 1),
        "per_day": per_day,
        "by_segment_kind": by_kind,
        "falls": sum(p["falls"] for p in per_day),
        "falls_detected": sum(p["detected"] for p in per_day),
        "false_alarms": sum(p["false_alarms"] for p in per_day),
        "false_alarms_per_simulated_h": round(sum(p["false_alarms"] for p in per_day) / hours, 2),
        "fall_to_alert_s_p50": pct(delays, 50),
        "fall_to_alert_s_max": round(max(delays), 2) if delays else None,
        "frame_to_alert_ms_p50": pct(lat, 50),
        "frame_to_alert_ms_p99": pct(lat, 99),
        "alerts_raised": len(summary.alerts),
        "undelivered": summary.undelivered,
        "rss_mb_first": round(samples[0][1], 1) if samples else None,
        "rss_mb_last": round(samples[-1][1], 1) if samples else None,
        "rss_mb_max": round(max(s[1] for s in samples), 1) if samples else None,
        "rss_slope_mb_per_simulated_h": None if slope is None else round(slope, 3),
        "outbox_kb_last": round(samples[-1][2], 1) if samples else None,
        "outbox_slope_kb_per_simulated_h": None if outbox_slope is None else round(outbox_slope, 1),
        "load_average_1min": round(os.getloadavg()[0], 2),
    }
    if args.plot:
        _plot(Path(args.plot), samples, per_day, src.days)
    return out


def _plot(
    path: Path,
    samples: list[tuple[float, float, float]],
    per_day: list[dict[str, Any]],
    days: list[tuple[float, float, list[float]]],
) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax1, ax3) = plt.subplots(1, 2, figsize=(10, 3.6))
    h, r, o = np.array(samples).T if samples else (np.zeros(0),) * 3
    ax1.plot(h, r, color="C0")
    ax1.set_xlabel("simulated hours (compressed days; day boundaries dotted)")
    ax1.set_ylabel("RSS (MB)", color="C0")
    for t0, _t1, _i in days[1:]:
        ax1.axvline(t0 / 3600.0, color="grey", ls=":", lw=0.8)
    ax2 = ax1.twinx()
    ax2.plot(h, o, color="C1")
    ax2.set_ylabel("outbox on disk (kB)", color="C1")
    ax1.set_title("Memory and outbox over the week", fontsize=10)
    x = np.arange(1, len(per_day) + 1)
    ax3.bar(x - 0.2, [p["false_alarms"] for p in per_day], 0.4, label="false alarms")
    ax3.bar(x + 0.2, [p["missed"] for p in per_day], 0.4, label="missed falls (of 1)")
    ax3.set_xlabel("day")
    ax3.set_ylabel("count")
    ax3.set_xticks(x)
    ax3.legend(fontsize=8)
    ax3.set_title("Per simulated day", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--days", type=int, default=7)
    ap.add_argument("--day-segments", type=int, default=24, help="120 s segments per day")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--plot", default="")
    ap.add_argument("--quick", action="store_true", help="2 days of 4 segments, 3 library segments")
    args = ap.parse_args()
    if args.quick:
        args.days, args.day_segments = 2, 4
    logging.getLogger("emfall").setLevel(logging.ERROR)
    with tempfile.TemporaryDirectory() as d:
        out = run(args, Path(d))
    json.dump(out, sys.stdout, indent=2)
    print()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
