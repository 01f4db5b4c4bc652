"""False alarms per hour and missed falls on long free-running simulated days (issue 11 §3).

A *day* is a chain of free-running segments (``emfall.sim.scenes.free_scene``): one person
going about a room of family S1–S8 (walking, sitting down and up, standing about, squatting,
bending, jumping, lying down on the bed in the dark families), the family's pet where it has
one (cat, small or medium dog, jumping on and off the furniture), the radar on a robot that
follows the person (people-as-planner on the simulator's truth), and with probability
``fall_probability`` one fall per segment (a long lie or getting up). Perception runs once
per segment (``Pipeline``, fall inference off); then every method is run over the same
tracks:

- EM-Fall: the online ``FallDetector`` frame by frame (one ``fall`` event per fall);
- each baseline (``emfall.baselines``): on sliding windows of the main person
  (``window_s`` long, every ``stride_s``), an alarm when its probability is ≥ 0.5;
  consecutive alarms less than ``merge_s`` apart are one alarm (a caregiver is paged once).

Scoring: an alarm from ``match_before_s`` before a fall's impact to ``match_after_s`` after
it detects that fall (several alarms on one fall count once, none as false); every other
alarm is a false alarm. Reported per method: simulated hours, falls, falls detected, missed
falls, false alarms, false alarms per hour and per 8 hours (with a one-sided 95 % Poisson
upper bound), what the person (and pet) were doing at each false alarm, and the hard
negative "a pet jumping off furniture": how many jumps off the furniture the pets made and
how many of them a false alarm followed within 5 s.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from emfall.config import EmfallConfig, InferenceConfig
from emfall.types import Track

__all__ = [
    "DaySegment",
    "FreeRunResult",
    "baseline_alarms",
    "emfall_alarms",
    "score_alarms",
    "simulate_day",
    "simulate_segment",
]

ProgressFn = Callable[[Iterable[Any], int], Iterable[Any]]
FrameTracks = tuple[Track, ...]

#: Scene families a day walks through (all eight: four have a pet).
FAMILIES: tuple[str, ...] = ("S1", "S2", "S3", "S4", "S5", "S6", "S7", "S8")


@dataclass(frozen=True, slots=True, eq=False)
class DaySegment:
    """One free-running segment as perception saw it, with its truth.

    ``t`` is on the day's clock (segment offset added); ``falls_s`` are the impact times of
    its falls on that clock; ``activity`` the person's activity per frame; ``pet_activity``
    the pet's (empty strings without a pet).
    """

    family: str
    seed: int
    t: NDArray[np.float64]
    frames: list[FrameTracks]
    falls_s: tuple[float, ...]
    activity: tuple[str, ...]
    pet_activity: tuple[str, ...]
    pet: str | None

    @property
    def duration_s(self) -> float:
        if self.t.size < 2:
            return 0.0
        return float(self.t[-1] - self.t[0] + (self.t[1] - self.t[0]))


def simulate_segment(
    config: EmfallConfig,
    family: str,
    *,
    seed: int,
    duration_s: float,
    fall_probability: float,
    t_offset_s: float = 0.0,
) -> DaySegment:
    """Simulate one free-running segment and run perception over it."""
    from emfall.pipeline import Pipeline
    from emfall.sim.scenes.free_scene import build_free_scene
    from emfall.sim.scenes.scenarios import scene_family
    from emfall.sim.scenes.scene import SceneSimulator

    scene = build_free_scene(
        family, duration_s=duration_s, seed=seed, config=config, fall_probability=fall_probability
    )
    cfg = dataclasses.replace(
        config, inference=dataclasses.replace(config.inference, enabled=False)
    )
    pipe = Pipeline.from_config(cfg)
    person = scene.actors[0]
    falls = tuple(float(f.t_impact_s) + t_offset_s for f in person.events().falls)  # type: ignore[attr-defined]
    t: list[float] = []
    frames: list[FrameTracks] = []
    act: list[str] = []
    pet_act: list[str] = []
    for sim_frame, odom, _pose in SceneSimulator(scene, seed=seed).steps():
        result = pipe.step(sim_frame.frame, odom)
        t.append(sim_frame.frame.timestamp_s + t_offset_s)
        frames.append(tuple(result.tracks))
        objs = sim_frame.truth.objects
        act.append(next((o.activity for o in objs if o.kind == "person"), ""))
        pet_act.append(next((o.activity for o in objs if o.kind != "person"), ""))
    return DaySegment(
        family=family,
        seed=seed,
        t=np.asarray(t, dtype=np.float64),
        frames=frames,
        falls_s=falls,
        activity=tuple(act),
        pet_activity=tuple(pet_act),
        pet=scene_family(family).pet,
    )


def simulate_day(
    config: EmfallConfig,
    *,
    minutes: float,
    segment_s: float = 120.0,
    seed: int = 0,
    fall_probability: float = 0.3,
    progress: ProgressFn | None = None,
) -> list[DaySegment]:
    """``minutes`` of free-running life in ``segment_s`` segments, the families in a seeded
    shuffled cycle (every family before any repeats)."""
    if minutes <= 0 or segment_s < 20.0:
        raise ValueError(f"a day needs minutes > 0 and segment_s >= 20; got {minutes}, {segment_s}")
    n = max(1, round(minutes * 60.0 / segment_s))
    rng = np.random.default_rng([seed, 11])
    order: list[str] = []
    while len(order) < n:
        order += [FAMILIES[i] for i in rng.permutation(len(FAMILIES))]
    jobs: Iterable[int] = range(n)
    if progress is not None:
        jobs = progress(jobs, n)
    out: list[DaySegment] = []
    for k in jobs:
        out.append(
            simulate_segment(
                config,
                order[k],
                seed=seed * 10_000 + k,
                duration_s=segment_s,
                fall_probability=fall_probability,
                t_offset_s=k * segment_s,
            )
        )
    return out


# --------------------------------------------------------------------------- methods


def emfall_alarms(segments: Sequence[DaySegment], detector: Any) -> list[float]:
    """Times (day clock) of EM-Fall's ``fall`` events; the detector is reset per segment."""
    out: list[float] = []
    for seg in segments:
        detector.reset()
        for ti, frame in zip(seg.t, seg.frames, strict=True):
            for ev in detector.update(frame, float(ti)):
                if ev.kind == "fall":
                    out.append(float(ev.t_confirmed_s))
    return out


def baseline_alarms(
    segments: Sequence[DaySegment],
    model: Any,
    *,
    window_s: float = 3.0,
    stride_s: float = 1.0,
    merge_s: float = 10.0,
    threshold: float = 0.5,
) -> list[float]:
    """Times (day clock, window ends) of a baseline's alarms on sliding windows, merged."""
    from emfall.eval.person import person_sequence

    out: list[float] = []
    for seg in segments:
        if seg.t.size == 0:
            continue
        ends = np.arange(seg.t[0] + window_s, seg.t[-1] + 1e-9, stride_s)
        if ends.size == 0:
            continue
        lo = np.searchsorted(seg.t, ends - window_s - 1e-9)
        hi = np.searchsorted(seg.t, ends + 1e-9, side="right")
        seqs = [
            person_sequence(seg.t[a:b], seg.frames[a:b], (e - window_s, e))
            for a, b, e in zip(lo, hi, ends, strict=True)
        ]
        probs = np.asarray(model.predict_proba(seqs), dtype=np.float64)
        last = -np.inf
        for e, p in zip(ends, probs, strict=True):
            if p >= threshold:
                if e - last > merge_s:
                    out.append(float(e))
                last = float(e)
    return out


@dataclass(slots=True)
class FreeRunResult:
    """One method's record over the days."""

    method: str
    hours: float
    falls: int
    detected: int
    false_alarms: int
    false_alarm_times_s: list[float] = field(default_factory=list)
    false_alarm_context: dict[str, int] = field(default_factory=dict)
    latency_s: list[float] = field(default_factory=list)
    run_s: float = 0.0
    pet_jumps_off: int = 0
    pet_jump_alarms: int = 0

    @property
    def missed(self) -> int:
        return self.falls - self.detected

    @property
    def per_hour(self) -> float:
        return self.false_alarms / self.hours if self.hours > 0 else float("nan")

    def as_json(self) -> dict[str, Any]:
        return {
            "method": self.method,
            "hours": self.hours,
            "falls": self.falls,
            "detected": self.detected,
            "missed": self.missed,
            "false_alarms": self.false_alarms,
            "false_alarms_per_hour": self.per_hour,
            "false_alarms_per_8h": 8.0 * self.per_hour,
            "false_alarm_upper95_per_8h": 8.0 * poisson_upper95(self.false_alarms) / self.hours
            if self.hours > 0
            else float("nan"),
            "false_alarm_context": dict(self.false_alarm_context),
            "latency_s_median": float(np.median(self.latency_s)) if self.latency_s else None,
            "pet_jumps_off": self.pet_jumps_off,
            "pet_jump_alarms": self.pet_jump_alarms,
            "run_s": self.run_s,
        }


def poisson_upper95(k: int) -> float:
    """One-sided 95 % upper bound of a Poisson mean after observing ``k`` events."""
    from scipy.stats import chi2

    return float(chi2.ppf(0.95, 2 * (k + 1)) / 2.0)


def _context(seg: DaySegment, t: float) -> str:
    i = int(np.clip(np.searchsorted(seg.t, t), 0, seg.t.size - 1))
    # what happened in the 3 s before the alarm: the activities, person then pet
    lo = int(np.searchsorted(seg.t, t - 3.0))
    acts = sorted({a for a in seg.activity[lo : i + 1] if a})
    pets = sorted({a for a in seg.pet_activity[lo : i + 1] if a})
    text = "person " + "/".join(acts or ["absent"])
    if seg.pet is not None:
        text += f"; {seg.pet} " + "/".join(pets or ["absent"])
    return text


def score_alarms(
    method: str,
    segments: Sequence[DaySegment],
    alarms: Sequence[float],
    *,
    match_before_s: float = 2.0,
    match_after_s: float = 15.0,
) -> FreeRunResult:
    """Match ``alarms`` to the falls of ``segments`` (module docstring)."""
    falls = [f for s in segments for f in s.falls_s]
    hours = sum(s.duration_s for s in segments) / 3600.0
    detected: set[int] = set()
    latency: dict[int, float] = {}
    res = FreeRunResult(method=method, hours=hours, falls=len(falls), detected=0, false_alarms=0)
    for a in sorted(alarms):
        hit = next(
            (j for j, f in enumerate(falls) if f - match_before_s <= a <= f + match_after_s), None
        )
        if hit is not None:
            if hit not in detected:
                detected.add(hit)
                latency[hit] = a - falls[hit]
            continue
        res.false_alarms += 1
        res.false_alarm_times_s.append(float(a))
        seg = next((s for s in segments if s.t.size and s.t[0] <= a <= s.t[-1] + 1.0), None)
        if seg is not None:
            key = _context(seg, a)
            res.false_alarm_context[key] = res.false_alarm_context.get(key, 0) + 1
    res.detected = len(detected)
    res.latency_s = [latency[j] for j in sorted(latency)]
    # the pet jumping off furniture: each jump, and whether a false alarm followed within 5 s
    for seg in segments:
        acts = seg.pet_activity
        starts = [
            float(seg.t[i])
            for i in range(len(acts))
            if acts[i] == "jump_off" and (i == 0 or acts[i - 1] != "jump_off")
        ]
        res.pet_jumps_off += len(starts)
        res.pet_jump_alarms += sum(
            any(t0 <= a <= t0 + 5.0 for a in res.false_alarm_times_s) for t0 in starts
        )
    return res


def run_free_days(
    segments: Sequence[DaySegment],
    inference: InferenceConfig,
    emfall_models: Mapping[str, Any],
    baselines: Mapping[str, Any],
    *,
    extra_detectors: Mapping[str, Any] | None = None,
) -> dict[str, FreeRunResult]:
    """Every method over the same segments: EM-Fall with ``emfall_models`` (key ``emfall``),
    each fitted baseline, and any further ``FallDetector`` in ``extra_detectors``."""
    from emfall.inference.detector import FallDetector

    out: dict[str, FreeRunResult] = {}
    detectors: dict[str, Any] = {"emfall": FallDetector(inference, emfall_models)}
    detectors.update(extra_detectors or {})
    for name, det in detectors.items():
        t0 = time.perf_counter()
        res = score_alarms(name, segments, emfall_alarms(segments, det))
        res.run_s = time.perf_counter() - t0
        out[name] = res
    for name, model in baselines.items():
        t0 = time.perf_counter()
        res = score_alarms(name, segments, baseline_alarms(segments, model))
        res.run_s = time.perf_counter() - t0
        out[name] = res
    return out


def _name(method: str) -> str:
    from emfall.eval.comparison import METHOD_NAMES

    if method == "emfall_shipped":
        return "EM-Fall (shipped model)"
    return METHOD_NAMES.get(method, method)


def free_running_markdown(
    results: Mapping[str, FreeRunResult], segments: Sequence[DaySegment], simulate_s: float
) -> str:
    """The report section: one row per method, the target, the false alarms' contexts."""
    hours = sum(s.duration_s for s in segments) / 3600.0
    fams = sorted({s.family for s in segments})
    pets = sorted({s.pet for s in segments if s.pet})
    lines = [
        "",
        "# Free-running days: false alarms per hour and missed falls",
        "",
        f"{hours * 60:.0f} simulated minutes of free-running life in {len(segments)} segments "
        f"(families {', '.join(fams)}; pets: {', '.join(pets) or 'none'}): a person walking, "
        "sitting, standing about, squatting, bending, jumping, lying down on the bed in the "
        "dark rooms, now and then falling; the radar on a robot that follows them. "
        "Perception ran once; every method judged the same tracks (baselines on 3-s sliding "
        "windows every 1 s, alarms less than 10 s apart merged). An alarm from 2 s before to "
        "15 s after an impact detects that fall; any other alarm is a false alarm. Models "
        "trained on the whole dataset above. Target for ours: ≤ 1 false alarm per 8 h with "
        f"every fall detected. Simulation and perception took {simulate_s:.0f} s.",
        "",
        "| Method | hours | falls | detected | missed | false alarms | per 8 h "
        "[95 % upper] | pet jumps off furniture → alarm |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for m, r in results.items():
        j = r.as_json()
        lines.append(
            f"| {_name(m)} | {r.hours:.2f} | {r.falls} | {r.detected} | {r.missed} | "
            f"{r.false_alarms} | {j['false_alarms_per_8h']:.1f} "
            f"[{j['false_alarm_upper95_per_8h']:.1f}] | {r.pet_jump_alarms} / {r.pet_jumps_off} |"
        )
    ours = results.get("emfall")
    if ours is not None:
        met = ours.missed == 0 and 8.0 * ours.per_hour <= 1.0 and ours.falls > 0
        lines += [
            "",
            f"Ours: {8.0 * ours.per_hour:.1f} false alarms per 8 h, {ours.missed} of "
            f"{ours.falls} falls missed: the target is {'met' if met else 'not met'} on this "
            f"sample ({hours:.2f} h; with so few hours the 95 % upper bound is what a "
            "caregiver can rely on).",
        ]
    ctx: dict[str, int] = {}
    for r in results.values():
        for k, v in r.false_alarm_context.items():
            ctx[k] = ctx.get(k, 0) + v
    if ctx:
        lines += ["", "What was going on at the false alarms (all methods, 3 s before):", ""]
        for k, v in sorted(ctx.items(), key=lambda kv: -kv[1])[:10]:
            lines.append(f"- {k}: {v}")
    return "\n".join(lines) + "\n"


def write_free_running_figure(results: Mapping[str, FreeRunResult], path: Any) -> Any:
    """Bar chart: false alarms per 8 h (with the 95 % upper bound) and missed falls."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = [_name(m) for m in results]
    js = [r.as_json() for r in results.values()]
    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4))
    x = np.arange(len(names))
    per8 = np.array([j["false_alarms_per_8h"] for j in js], dtype=float)
    up = np.array([j["false_alarm_upper95_per_8h"] for j in js], dtype=float)
    a.bar(x, per8, color="tab:red", alpha=0.8)
    a.errorbar(x, per8, yerr=[np.zeros_like(per8), np.maximum(up - per8, 0)], fmt="none",
               ecolor="k", capsize=4)  # fmt: skip
    a.axhline(1.0, color="k", ls="--", lw=1, label="target: 1 per 8 h")
    a.set_xticks(x, names, rotation=30, ha="right")
    a.set_ylabel("false alarms per 8 h (bar: observed, whisker: 95 % upper)")
    a.legend()
    falls = np.array([r.falls for r in results.values()])
    missed = np.array([r.missed for r in results.values()])
    b.bar(x, falls - missed, color="tab:green", label="detected")
    b.bar(x, missed, bottom=falls - missed, color="tab:gray", label="missed")
    b.set_xticks(x, names, rotation=30, ha="right")
    b.set_ylabel("falls")
    b.legend()
    fig.suptitle("Free-running simulated days")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
