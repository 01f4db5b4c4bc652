"""``Pipeline.step`` under hostile frames (issue 15 §1): per case the frames fed, fall events
(a walking person: every event is a phantom), exceptions caught inside ``step``
(``errors``), the degradation counter and the CPU time per frame; prints JSON.

Cases: NaN / inf / huge (1e30) coordinates, NaN Doppler, 750-point frames, timestamps that
jump back 30 s, duplicated frames, NaN timestamps, frames minutes apart, odometry that jumps
50 m, stops for 5.5 s or turns NaN. Same scenes as ``tests/test_pipeline_hostile.py``.

Run: ``PYTHONPATH=src python benchmarks/hostile_frames.py``.
"""

from __future__ import annotations

import json
import logging
import time
from collections.abc import Callable, Iterator
from typing import Any

import numpy as np

from emfall.config import EmfallConfig
from emfall.geometry import se2_transform
from emfall.pipeline import Pipeline
from emfall.types import POINT_DTYPE, RadarFrame, RobotState

DT = 0.055
Frames = Iterator[tuple[RadarFrame, RobotState | None]]


def _points(rng: np.random.Generator, t: float, n: int = 6) -> np.ndarray:
    pts = np.zeros(n, POINT_DTYPE)
    pts["x"] = -1.0 + 0.3 * t + rng.normal(0.0, 0.1, n)
    pts["y"] = 3.0 + rng.normal(0.0, 0.1, n)
    pts["z"] = rng.uniform(-0.8, 0.5, n)
    pts["doppler"] = 0.4 + rng.normal(0, 0.1, n)
    pts["snr"] = 12.0
    pts["noise"] = np.nan
    pts["track_id"] = -1
    return pts


def _walk(n: int, t0: float = 0.0, k0: int = 0, seed: int = 0) -> Frames:
    rng = np.random.default_rng(seed)
    for k in range(n):
        yield RadarFrame(k0 + k, t0 + k * DT, _points(rng, k * DT)), None


def _with(frame: RadarFrame, **columns: float) -> RadarFrame:
    pts = frame.points.copy()
    for name, value in columns.items():
        pts[name][: max(1, len(pts) // 2)] = value
    return frame.with_points(pts)


def _hostile(edit: Callable[[int, RadarFrame], RadarFrame | list[RadarFrame]]) -> Frames:
    for frame, state in _walk(360):
        out = edit(frame.frame_number, frame) if frame.frame_number >= 60 else frame
        for f in out if isinstance(out, list) else [out]:
            yield f, state


def _crowd() -> Frames:
    rng = np.random.default_rng(3)
    for k in range(60):
        pts = np.zeros(750, POINT_DTYPE)
        pts["x"] = rng.uniform(-4, 4, 750)
        pts["y"] = rng.uniform(0.5, 8, 750)
        pts["z"] = rng.uniform(-1, 1.5, 750)
        pts["doppler"] = rng.uniform(-2, 2, 750)
        pts["snr"] = rng.uniform(5, 30, 750)
        pts["track_id"] = -1
        yield RadarFrame(k, k * DT, pts), None


def _gaps() -> Frames:
    yield from _walk(100)
    yield from _walk(100, t0=300.0, k0=100, seed=1)
    yield from _walk(100, t0=1200.0, k0=200, seed=2)
    for j in range(5):
        yield from _walk(1, t0=1500.0 + 120.0 * j, k0=300 + j, seed=3 + j)


def _odometry() -> Frames:
    rng = np.random.default_rng(4)
    for k in range(400):
        t = k * DT
        x = 0.2 * t + (50.0 if 100 <= k < 110 else 0.0)
        state: RobotState | None = RobotState(t, se2_transform(x, 0.0, 0.0), vx=0.2)
        if 200 <= k < 300:
            state = None
        if k == 350:
            state = RobotState(t, se2_transform(np.nan, 0.0, 0.0), vx=np.inf)
        yield RadarFrame(k, t, _points(rng, t)), state


CASES: dict[str, tuple[Callable[[], Frames], tuple[str, ...]]] = {
    "nan_coordinates": (
        lambda: _hostile(lambda k, f: _with(f, x=np.nan) if k % 3 == 0 else f),
        ("bad_points",),
    ),
    "inf_coordinates": (
        lambda: _hostile(lambda k, f: _with(f, z=np.inf, y=-np.inf) if k % 3 else f),
        ("bad_points",),
    ),
    "huge_coordinates_1e30": (
        lambda: _hostile(lambda k, f: _with(f, x=1e30, y=3e38) if k % 2 else f),
        ("bad_points",),
    ),
    "nan_doppler": (
        lambda: _hostile(lambda k, f: _with(f, doppler=np.nan) if k % 4 == 0 else f),
        ("bad_points",),
    ),
    "timestamps_jump_back_30s": (
        lambda: _hostile(
            lambda k, f: RadarFrame(k, f.timestamp_s - 30.0, f.points) if k % 50 == 0 else f
        ),
        ("time_went_back",),
    ),
    "duplicated_frames": (
        lambda: _hostile(lambda k, f: [f, f] if k % 5 == 0 else f),
        ("repeated_timestamps",),
    ),
    "nan_timestamps": (
        lambda: _hostile(lambda k, f: RadarFrame(k, np.nan, f.points) if k % 40 == 0 else f),
        ("bad_timestamps",),
    ),
    "750_point_frames": (_crowd, ()),
    "frames_minutes_apart": (_gaps, ("time_went_back",)),
    "odometry_jumps_stops_nan": (
        _odometry,
        ("odometry_missing", "odometry_extrapolated", "odometry_rejected"),
    ),
}


def run_case(frames: Frames, counters: tuple[str, ...]) -> dict[str, Any]:
    pipe = Pipeline.from_config(EmfallConfig())
    events = n = 0
    cpu: list[float] = []
    for frame, state in frames:
        t0 = time.process_time()
        result = pipe.step(frame, state)
        cpu.append(time.process_time() - t0)
        events += len(result.events)
        n += 1
    health = pipe.health
    return {
        "frames": n,
        "fall_events": events,
        "errors": int(health["errors"]),
        **{c: int(health[c]) for c in counters},
        "cpu_ms_per_frame_p50": round(1e3 * float(np.median(cpu)), 2),
        "cpu_ms_per_frame_max": round(1e3 * max(cpu), 2),
    }


def main() -> None:
    logging.disable(logging.WARNING)  # the degradations are counted here, not printed
    print(json.dumps({name: run_case(fn(), c) for name, (fn, c) in CASES.items()}, indent=2))


if __name__ == "__main__":
    main()
