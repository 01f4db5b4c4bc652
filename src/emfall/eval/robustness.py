"""Robustness of the fall detector beyond one simulated radar: the outside evaluation's axes.

The evaluation that matters calls ``Pipeline.from_config`` / ``step(frame, None)`` /
``reset`` on fixed TI radars mounted 1.2–2.2 m high with 0–15° down-tilt, 55 ms and 100 ms
frames, dense and very sparse clouds (IWRL6432 / real 3D People Tracking: 1–5 points a frame,
about half the frames empty after a fall) and track-only logs (TLV 1010/1012, no points). This
module builds that on the simulator:

- :func:`sweep_specs`: per fixed mount (height, tilt, frame period) a set of falls and of hard
  negatives (sit on a chair, sit fast on a sofa, squat, bend, lie on a bed, lie on the floor,
  walk, walk with a pet about), each a seeded ``SequenceSpec`` with a ``fixed`` platform.
- the sparse-cloud variant of the same recording: ``emfall.eval.sparse.thin_frames`` (seeded,
  1–5 points a frame with extra empty frames).
- :func:`track_only_frames`: the same recording as a track-only log: every track our
  perception holds (confirmed or coasting) becomes a TI TLV 1010 row in the sensor frame with
  its TLV 1012 height, and the points are dropped (``perception.source = "radar"``).
- :func:`perceive`: tracks out of ``Pipeline`` exactly as the contract calls it
  (``robot_state=None``, the mount and frame period in the config).

``benchmarks/robustness.py`` runs the sweep and prints the table as JSON.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from emfall.config import EmfallConfig
from emfall.eval.tracks import FrameTracks
from emfall.geometry import RadarMount, invert_transform
from emfall.types import HEIGHT_DTYPE, TRACK_DTYPE, RadarFrame, readonly

__all__ = [
    "FALL_ACTIVITIES",
    "NEGATIVE_ACTIVITIES",
    "SweepCase",
    "perceive",
    "radar_config",
    "sweep_specs",
    "track_only_frames",
]

#: (activity, scene family) of the sweep's falls: open living room, dark bedroom.
FALL_ACTIVITIES: tuple[tuple[str, str], ...] = (
    ("forward", "S1"),
    ("backward", "S1"),
    ("sideways", "S2"),
    ("collapse", "S1"),
    ("from_sitting", "S1"),
    ("forward", "S2"),
)
#: (name, activity, scene family) of the hard negatives. ``walk_pet``: a walk in the dim
#: living room with a cat that jumps on and off the seats; ``lie_bed`` in the bedroom with a
#: dog.
NEGATIVE_ACTIVITIES: tuple[tuple[str, str, str], ...] = (
    ("sit_chair", "sit_chair", "S1"),
    ("sit_sofa_fast", "sit_sofa_fast", "S1"),
    ("squat", "squat", "S1"),
    ("bend", "bend", "S1"),
    ("lie_bed", "lie_bed", "S7"),
    ("lie_floor", "lie_floor", "S1"),
    ("walk", "walk", "S1"),
    ("walk_pet", "walk", "S8"),
)


@dataclass(frozen=True, slots=True)
class SweepCase:
    """One sequence of the sweep: its spec and what the scorer needs to know."""

    spec: Any  # emfall.sim.scenes.sequences.SequenceSpec
    name: str
    is_fall: bool


def radar_config(
    base: EmfallConfig, height_m: float, tilt_deg: float, frame_period_s: float
) -> EmfallConfig:
    """``base`` with ``[radar.mount]`` height / tilt and ``[radar] frame_period_s`` set."""
    mount = dataclasses.replace(base.radar.mount, height_m=height_m, elevation_tilt_deg=tilt_deg)
    radar = dataclasses.replace(base.radar, mount=mount, frame_period_s=frame_period_s)
    return dataclasses.replace(base, radar=radar)


def sweep_specs(
    height_m: float,
    tilt_deg: float,
    frame_period_s: float,
    *,
    falls: int,
    negatives: int,
    seed: int,
) -> list[SweepCase]:
    """``falls`` falls and ``negatives`` hard negatives with a fixed radar at this mount.

    Activities cycle through ``FALL_ACTIVITIES`` / ``NEGATIVE_ACTIVITIES``; subjects, rooms
    and outcomes are drawn from ``seed`` and the mount, so every cell is deterministic and
    different cells see different people.
    """
    from emfall.sim.people.subject import sample_subject
    from emfall.sim.scenes.sequences import SequenceSpec
    from emfall.sim.scenes.setups import RadarSetup

    key = [seed, round(height_m * 100), round(tilt_deg * 10), round(frame_period_s * 1000)]
    rng = np.random.default_rng(key)
    setup = RadarSetup("fixed", height_m, tilt_deg, frame_period_s, "3dpt")
    out: list[SweepCase] = []
    jobs: list[tuple[str, str, str, bool]] = []
    for i in range(falls):
        act, scene = FALL_ACTIVITIES[i % len(FALL_ACTIVITIES)]
        jobs.append((f"fall_{act}", act, scene, True))
    for i in range(negatives):
        name, act, scene = NEGATIVE_ACTIVITIES[i % len(NEGATIVE_ACTIVITIES)]
        jobs.append((name, act, scene, False))
    for k, (name, act, scene, is_fall) in enumerate(jobs):
        subject = sample_subject(rng, f"R{k:02d}")
        spec = SequenceSpec(
            seq_id=f"h{height_m:.1f}-t{tilt_deg:g}-p{frame_period_s:g}-{k:02d}-{name}",
            label="fall" if is_fall else "non_fall",
            activity=act,
            scene=scene,
            subject=subject,
            room_variant=int(rng.integers(4)),
            robot_motion="parked",
            seed=int(rng.integers(2**31)),
            fall_outcome="get_up" if is_fall and rng.random() < 0.3 else "long_lie",
            setup=setup,
        )
        out.append(SweepCase(spec, name, is_fall))
    return out


def track_only_frames(
    frames: Sequence[RadarFrame], tracks: Sequence[FrameTracks], mount: RadarMount
) -> list[RadarFrame]:
    """The recording as a track-only log of a fixed radar at ``mount``.

    Every track in ``tracks[i]`` (world frame of a fixed radar stepped with
    ``robot_state=None``) that is confirmed or coasting becomes one TLV 1010 row of frame
    ``i`` in the sensor frame (position, velocity; TI's ids are ours) and one TLV 1012 row
    (``max_z`` the track's top height, ``min_z`` the lowest of its points or 0); tentative
    and deleted tracks are not reported (TI allocates a target only once it is confirmed).
    The points are dropped.
    """
    T_SW = invert_transform(mount.T_RS)
    R = T_SW[:3, :3]
    out: list[RadarFrame] = []
    for frame, frame_tracks in zip(frames, tracks, strict=True):
        live = [tr for tr in frame_tracks if tr.status in ("confirmed", "coasting")]
        rows = np.zeros(len(live), dtype=TRACK_DTYPE)
        hts = np.zeros(len(live), dtype=HEIGHT_DTYPE)
        for j, tr in enumerate(live):
            p = R @ tr.state[:3] + T_SW[:3, 3]
            v = R @ tr.state[3:6]
            rows[j]["tid"] = tr.track_id
            rows[j]["x"], rows[j]["y"], rows[j]["z"] = p
            rows[j]["vx"], rows[j]["vy"], rows[j]["vz"] = v
            rows[j]["confidence"] = tr.confidence
            top = tr.height_m if tr.height_m == tr.height_m else float(tr.state[2])
            low = float(np.min(tr.points["z"])) if tr.points.shape[0] else 0.0
            hts[j] = (tr.track_id, top, max(0.0, low))
        out.append(
            dataclasses.replace(
                frame,
                points=readonly(frame.points[:0].copy()),
                tracks=readonly(rows),
                heights=readonly(hts),
                target_index=None,
            )
        )
    return out


def perceive(frames: Iterable[RadarFrame], config: EmfallConfig) -> list[FrameTracks]:
    """Tracks out of ``Pipeline`` (perception only) as the contract calls it: a fixed radar,
    ``step(frame, None)``, the mount and frame period taken from ``config``."""
    from emfall.pipeline import Pipeline

    cfg = dataclasses.replace(
        config, inference=dataclasses.replace(config.inference, enabled=False)
    )
    pipe = Pipeline.from_config(cfg)
    return [tuple(pipe.step(frame, None).tracks) for frame in frames]


def simulate_case(case: SweepCase, config: EmfallConfig) -> tuple[list[RadarFrame], float]:
    """The radar frames of one sweep case and its impact time (NaN for a non-fall)."""
    from emfall.sim.scenes.scene import SceneSimulator
    from emfall.sim.scenes.sequences import build_sequence

    scene, meta = build_sequence(case.spec, config)
    run = SceneSimulator(scene, seed=case.spec.seed).run()
    fall = meta.get("fall") or {}
    t_impact = float(fall.get("t_impact_s", np.nan)) if case.is_fall else float("nan")
    return [f.frame for f in run.frames], t_impact


def first_fall_times(events: Iterable[Any]) -> NDArray[np.float64]:
    """Confirmation times of the ``kind="fall"`` events among ``events``."""
    return np.array([e.t_confirmed_s for e in events if e.kind == "fall"], dtype=np.float64)
