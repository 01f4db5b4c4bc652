"""Table H's largest 1-s drop measured on the falls of ``emfall dataset make``.

``emfall sim calibrate`` measures table H on a calibration stand; a detector learns from the
dataset, whose radars sit elsewhere (robot 0.8–1.3 m, fixed 1.4–2.2 m, tilted 0–15°, two
modules, two firmware profiles). :func:`dataset_drop_study` simulates the fall sequences of
``sequence_specs`` (without writing them) and reads, per fall, the largest 1-s drop of the
0.5-s smoothed mean height of the person's points (``largest_one_second_drop``), the mean
height before the fall (3–1.2 s before the impact) and after it (0.3–2.5 s after), and the
radar set-up, so the statistic can be split by platform, module and mount height.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from emfall.config import EmfallConfig
from emfall.sim.calibration.fall_view import largest_one_second_drop
from emfall.sim.calibration.scenes import frame_series
from emfall.sim.scenes.generate import sequence_specs
from emfall.sim.scenes.scene import SceneSimulator
from emfall.sim.scenes.sequences import build_sequence
from emfall.sim.scenes.setups import SetupMix

__all__ = ["dataset_drop_study", "fall_count", "summarise_drops"]


def _mean(values: Any) -> float | None:
    a = np.asarray(values, dtype=np.float64)
    a = a[np.isfinite(a)]
    return round(float(a.mean()), 3) if a.size else None


def dataset_drop_study(
    config: EmfallConfig,
    *,
    seed: int,
    per_class: int,
    setups: SetupMix | None,
    progress: Callable[[int], None] | None = None,
) -> list[dict[str, Any]]:
    """One row per simulated fall of the dataset ``(seed, per_class, setups)``.

    ``progress(1)`` is called after each fall (``fall_count`` of them), for a progress bar.
    """
    rows: list[dict[str, Any]] = []
    for spec in sequence_specs(seed, per_class, setups=setups):
        if spec.label != "fall":
            continue
        scene, meta = build_sequence(spec, config)
        s = frame_series(SceneSimulator(scene, seed=spec.seed).run())
        t_i = float(meta["fall"]["t_impact_s"])
        mz = s.mean_z()
        pre = (s.t > t_i - 3.0) & (s.t < t_i - 1.2) & np.isfinite(mz)
        post = (s.t > t_i + 0.3) & (s.t < t_i + 2.5) & np.isfinite(mz)
        rows.append(
            {
                "seq_id": spec.seq_id,
                "kind": spec.activity,
                "style": spec.fall_style,
                "range_m": meta["range_to_event_m"],
                "occluder": meta["occluder"],
                **meta["setup"],
                "drop_m": largest_one_second_drop(s.t, mz, t_i),
                "height_before_m": float(mz[pre].mean()) if pre.any() else float("nan"),
                "height_after_m": float(mz[post].mean()) if post.any() else float("nan"),
            }
        )
        if progress is not None:
            progress(1)
    return rows


def fall_count(seed: int, per_class: int, setups: SetupMix | None) -> int:
    """How many falls ``dataset_drop_study`` simulates for these arguments."""
    return sum(spec.label == "fall" for spec in sequence_specs(seed, per_class, setups=setups))


def summarise_drops(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """p10/p50/p90 of the drop for all falls, those seen at 2–5 m, and by platform, module,
    profile and fall style (2–5 m), with the mean heights before and after."""

    def stats(sel: list[dict[str, Any]]) -> dict[str, Any]:
        d = np.array([r["drop_m"] for r in sel], dtype=np.float64)
        d = d[np.isfinite(d)]
        return {
            "n": int(d.size),
            "drop_p10_p50_p90_m": (
                [round(float(v), 3) for v in np.percentile(d, [10, 50, 90])] if d.size else None
            ),
            "height_before_m": _mean([r["height_before_m"] for r in sel]),
            "height_after_m": _mean([r["height_after_m"] for r in sel]),
        }

    near = [r for r in rows if 2.0 <= r["range_m"] <= 5.0]
    out: dict[str, Any] = {"all": stats(rows), "2-5 m": stats(near)}
    for key in ("platform", "module", "profile", "style"):
        for value in sorted({str(r[key]) for r in near}):
            out[f"2-5 m, {key} {value}"] = stats([r for r in near if str(r[key]) == value])
    return out
