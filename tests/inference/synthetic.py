"""Hand-made tracks for the inference tests: a person whose mean point height follows a
given profile, sparse points, optional silence after a fall."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np

from emfall.config import InferenceConfig
from emfall.inference.detector import FallDetector
from emfall.inference.features import TRACK_COLUMNS
from emfall.inference.mlp import DropMLP
from emfall.types import POINT_DTYPE, FallEvent, Track, empty_points


def make_points(rng: np.random.Generator, n: int, cx: float, cy: float, h: float, lying: bool):
    pts = np.zeros(n, dtype=POINT_DTYPE)
    if n == 0:
        return empty_points()
    spread = 0.8 if lying else 0.15
    pts["x"] = cx + rng.uniform(-spread, spread, n)
    pts["y"] = cy + rng.normal(0.0, 0.1, n)
    pts["z"] = h + rng.normal(0.0, 0.05, n)
    return pts


def person_tracks(
    height: Callable[[float], float],
    duration_s: float,
    *,
    period_s: float = 0.055,
    seed: int = 0,
    points_per_frame: int = 3,
    silent: Callable[[float], bool] = lambda t: False,
    track_id: int = 1,
    is_human: bool = True,
    source: str = "points",
    lost_after_s: float | None = None,
    lying_below_m: float = 0.5,
) -> list[tuple[float, tuple[Track, ...]]]:
    """``(t, tracks)`` per frame for one target whose mean point height is ``height(t)``."""
    rng = np.random.default_rng(seed)
    out: list[tuple[float, tuple[Track, ...]]] = []
    last_update = 0.0
    n_frames = round(duration_s / period_s)
    for i in range(n_frames):
        t = i * period_s
        if lost_after_s is not None and t >= lost_after_s:
            out.append((t, ()))
            continue
        h = height(t)
        quiet = silent(t)
        n = 0 if quiet else int(rng.integers(1, points_per_frame + 1))
        pts = (
            empty_points()
            if source == "radar"
            else make_points(rng, n, 2.0, 1.0, h, h < lying_below_m)
        )
        if n or source == "radar":
            last_update = t
        state = np.array([2.0, 1.0, 0.9 * h, 0.0, 0.0, 0.0])
        out.append(
            (
                t,
                (
                    Track(
                        track_id=track_id,
                        state=state,
                        covariance=np.eye(6),
                        points=pts,
                        is_human=is_human,
                        confidence=1.0,
                        age_s=t,
                        status="confirmed" if n or source == "radar" else "coasting",
                        timestamp_s=t,
                        time_since_update_s=t - last_update,
                        source=source,  # type: ignore[arg-type]
                    ),
                ),
            )
        )
    return out


def fall_profile(t_fall: float, drop_s: float = 0.6, top: float = 1.1, floor: float = 0.2):
    def h(t: float) -> float:
        if t < t_fall:
            return top
        if t < t_fall + drop_s:
            return top + (floor - top) * (t - t_fall) / drop_s
        return floor

    return h


def rule_model(columns: tuple[int, ...] = (0, 1, 2, 3, 4, 5)) -> DropMLP:
    """A hand-set 2-layer model firing during a descent, as a trained one does: P(drop) high
    while Δh < -0.3 m (column 1) and h_avg is still above 0.55 m (column 0)."""
    m = DropMLP(depth=2, hidden=2, columns=columns)
    w0 = np.zeros((2, len(columns)), dtype=np.float32)
    w0[0, columns.index(1)] = -10.0  # relu(-10 Δh - 3) > 0 when Δh < -0.3
    w0[1, columns.index(0)] = -10.0  # relu(5.5 - 10 h) > 0 when h < 0.55
    m.layers_ = [
        (w0, np.array([-3.0, 5.5], dtype=np.float32)),
        (np.array([[5.0, -20.0]], dtype=np.float32), np.array([-2.5], dtype=np.float32)),
    ]
    m.mean_ = np.zeros(len(columns))
    m.scale_ = np.ones(len(columns))
    m._prepare()
    return m


def rule_detector(**rule: float) -> FallDetector:
    """A detector whose D is the rule model (points and track modes), with ``[inference.rule]``
    overrides."""
    cfg = InferenceConfig()
    if rule:
        cfg = dataclasses.replace(cfg, rule=dataclasses.replace(cfg.rule, **rule))
    return FallDetector(cfg, {"points": rule_model(), "track": rule_model(TRACK_COLUMNS)})


def fall_events(det: FallDetector, frames) -> list[FallEvent]:
    """The ``fall`` events ``det`` raises over ``frames`` (``(t, tracks)`` pairs)."""
    out: list[FallEvent] = []
    for t, tracks in frames:
        out.extend(e for e in det.update(tracks, t) if e.kind == "fall")
    return out
