"""``Pipeline.step`` under hostile frames (issue 15 §1): no exception (not even one caught
inside ``step``: ``health["errors"]`` stays 0), a counted and logged degradation, and no
phantom fall event from a person who only walks."""

from __future__ import annotations

import logging
from collections.abc import Callable, Iterator

import numpy as np
import pytest

from emfall.config import EmfallConfig
from emfall.geometry import se2_transform
from emfall.pipeline import Pipeline
from emfall.types import POINT_DTYPE, RadarFrame, RobotState

DT = 0.055
Frames = Iterator[tuple[RadarFrame, RobotState | None]]


def _points(rng: np.random.Generator, t: float, n: int = 6) -> np.ndarray:
    """A person walking slowly across the boresight 3 m away (sensor frame, y forward)."""
    pts = np.zeros(n, POINT_DTYPE)
    pts["x"] = -1.0 + 0.3 * t + rng.normal(0.0, 0.1, n)
    pts["y"] = 3.0 + rng.normal(0.0, 0.1, n)
    pts["z"] = rng.uniform(-0.8, 0.5, n)
    pts["doppler"] = 0.4 + rng.normal(0, 0.1, n)
    pts["snr"] = 12.0
    pts["noise"] = np.nan
    pts["track_id"] = -1
    return pts


def _walk(n: int, *, robot: bool = False, t0: float = 0.0, k0: int = 0, seed: int = 0) -> Frames:
    rng = np.random.default_rng(seed)
    for k in range(n):
        t = t0 + k * DT
        state = RobotState(t, se2_transform(0.0, 0.0, 0.0)) if robot else None
        yield RadarFrame(frame_number=k0 + k, timestamp_s=t, points=_points(rng, k * DT)), state


def _run(frames: Frames, pipe: Pipeline | None = None) -> tuple[Pipeline, int]:
    pipe = pipe or Pipeline.from_config(EmfallConfig())
    events = 0
    for frame, state in frames:
        result = pipe.step(frame, state)
        events += len(result.events)
    return pipe, events


def _hostile(edit: Callable[[int, RadarFrame], RadarFrame | list[RadarFrame]]) -> Frames:
    """A 20 s walk with ``edit`` applied to every frame from the 60th on."""
    for frame, state in _walk(360):
        k = frame.frame_number
        out = edit(k, frame) if k >= 60 else frame
        for f in out if isinstance(out, list) else [out]:
            yield f, state


def _with(frame: RadarFrame, **columns: float) -> RadarFrame:
    pts = frame.points.copy()
    for name, value in columns.items():
        pts[name][: max(1, len(pts) // 2)] = value
    return frame.with_points(pts)


CASES: dict[str, tuple[Callable[[int, RadarFrame], RadarFrame | list[RadarFrame]], str]] = {
    "nan_coordinates": (lambda k, f: _with(f, x=np.nan) if k % 3 == 0 else f, "bad_points"),
    "inf_coordinates": (lambda k, f: _with(f, z=np.inf, y=-np.inf) if k % 3 else f, "bad_points"),
    "huge_coordinates": (lambda k, f: _with(f, x=1e30, y=3e38) if k % 2 else f, "bad_points"),
    "nan_doppler": (lambda k, f: _with(f, doppler=np.nan) if k % 4 == 0 else f, "bad_points"),
    "timestamps_jump_back": (
        lambda k, f: RadarFrame(k, f.timestamp_s - 30.0, f.points) if k % 50 == 0 else f,
        "time_went_back",
    ),
    "duplicated_frames": (lambda k, f: [f, f] if k % 5 == 0 else f, "repeated_timestamps"),
    "non_finite_timestamps": (
        lambda k, f: RadarFrame(k, np.nan, f.points) if k % 40 == 0 else f,
        "bad_timestamps",
    ),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_hostile_frames_degrade_counted_and_logged_without_phantom_falls(
    case: str, caplog: pytest.LogCaptureFixture
) -> None:
    edit, counter = CASES[case]
    with caplog.at_level(logging.WARNING):
        pipe, events = _run(_hostile(edit))
    health = pipe.health
    assert health["errors"] == 0, caplog.text  # nothing raised inside step
    assert health[counter] > 0
    assert caplog.records, "the degradation is logged"
    assert events == 0  # the person never falls


def test_750_point_frames_run_and_stay_without_events() -> None:
    rng = np.random.default_rng(3)

    def crowd() -> Frames:
        for k in range(30):
            pts = np.zeros(750, POINT_DTYPE)
            pts["x"] = rng.uniform(-4, 4, 750)
            pts["y"] = rng.uniform(0.5, 8, 750)
            pts["z"] = rng.uniform(-1, 1.5, 750)
            pts["doppler"] = rng.uniform(-2, 2, 750)
            pts["snr"] = rng.uniform(5, 30, 750)
            pts["track_id"] = -1
            yield RadarFrame(k, k * DT, pts), None

    pipe, events = _run(crowd())
    assert pipe.health["errors"] == 0
    assert pipe.health["frames"] == 30
    assert events == 0  # 750 clutter points a frame are no fall


def test_frames_minutes_apart_restart_cleanly_without_a_phantom_fall(
    caplog: pytest.LogCaptureFixture,
) -> None:
    def gaps() -> Frames:
        yield from _walk(100)
        yield from _walk(100, t0=300.0, k0=100, seed=1)  # five minutes later
        yield from _walk(100, t0=1200.0, k0=200, seed=2)  # fifteen more
        # a single frame every two minutes
        for j in range(5):
            yield from _walk(1, t0=1500.0 + 120.0 * j, k0=300 + j, seed=3 + j)

    with caplog.at_level(logging.WARNING):
        pipe, events = _run(gaps())
    assert pipe.health["errors"] == 0
    assert events == 0


def test_odometry_that_jumps_or_stops_is_counted_not_raised(
    caplog: pytest.LogCaptureFixture,
) -> None:
    rng = np.random.default_rng(4)

    def moving() -> Frames:
        for k in range(400):
            t = k * DT
            x = 0.2 * t
            if 100 <= k < 110:
                x += 50.0  # a 50 m jump for ten frames
            state: RobotState | None = RobotState(t, se2_transform(x, 0.0, 0.0), vx=0.2)
            if 200 <= k < 300:
                state = None  # odometry stops for 5.5 s
            if k == 350:
                state = RobotState(t, se2_transform(np.nan, 0.0, 0.0), vx=np.inf)
            yield RadarFrame(k, t, _points(rng, t)), state

    with caplog.at_level(logging.WARNING):
        pipe, events = _run(moving())
    health = pipe.health
    assert health["errors"] == 0, caplog.text
    assert health["odometry_missing"] + health["odometry_extrapolated"] > 0
    assert health["odometry_rejected"] > 0  # the NaN pose (and the jump) are refused
    assert caplog.records
    assert events == 0


def test_750_point_clutter_for_10_s_gives_no_fall() -> None:
    # finding F2 of docs/reliability.md: once a phantom fall at 3 s (p_drop 0.95); fixed by
    # the inference gate that opens a drop episode only on a track human for min_human_s
    rng = np.random.default_rng(3)

    def crowd() -> Frames:
        for k in range(180):
            pts = np.zeros(750, POINT_DTYPE)
            pts["x"] = rng.uniform(-4, 4, 750)
            pts["y"] = rng.uniform(0.5, 8, 750)
            pts["z"] = rng.uniform(-1, 1.5, 750)
            pts["doppler"] = rng.uniform(-2, 2, 750)
            pts["snr"] = rng.uniform(5, 30, 750)
            pts["track_id"] = -1
            yield RadarFrame(k, k * DT, pts), None

    _, events = _run(crowd())
    assert events == 0
