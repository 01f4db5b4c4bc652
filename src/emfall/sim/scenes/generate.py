"""``emfall dataset make``: simulate and write EM-Fall-Home-sim (format in ``sim.dataset``).

The paper's design (Sec. IV-A): three scenario types, 30 fall and 30 non-fall trials each,
180 sequences. Here every sequence is simulated from a ``SequenceSpec`` drawn from one seed,
so the same seed gives the same dataset. Subjects come from a pool of twelve simulated people
and rooms from four variants per scene family, so splits can keep both apart.
"""

from __future__ import annotations

import json
import multiprocessing
import os
import shutil
import time
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np

from emfall import __version__
from emfall.config import EmfallConfig, config_to_dict
from emfall.errors import DatasetError
from emfall.geometry import RadarMount
from emfall.sim.people.falls import FALL_KINDS
from emfall.sim.people.subject import Subject, sample_subject
from emfall.sim.scenes import dataset as ds
from emfall.sim.scenes.scenarios import SCENARIO_TYPES, scene_family, scenes_of_type
from emfall.sim.scenes.scene import SceneSimulator
from emfall.sim.scenes.sequences import SequenceSpec, build_sequence
from emfall.sim.scenes.setups import DEFAULT_MIX, SetupMix
from emfall.sim.scenes.truth import FALL_PHASES

__all__ = ["MakeResult", "make_dataset", "sequence_specs"]

N_SUBJECTS = 12
N_ROOM_VARIANTS = 4
#: Non-fall mix per cycle of 12: the paper's five classes, with more of the look-alikes
#: (every hard negative of calibration.md E: sitting on a chair or a sofa, squatting,
#: bending, lying down on a bed, a sofa or the floor).
_NON_FALL_CYCLE = (
    "walk",
    "jump",
    "lie_bed",
    "squat",
    "sit_chair",
    "lie_floor",
    "sit_sofa_fast",
    "squat",
    "bend",
    "jump",
    "sit_sofa",
    "lie_sofa",
)
_ROOMS_WITHOUT_SEATS = {"corridor"}


@dataclass(frozen=True, slots=True)
class MakeResult:
    """What ``make_dataset`` wrote."""

    root: Path
    num_sequences: int
    num_frames: int
    elapsed_s: float


#: Shares of fall styles: slow controlled falls (1.5–2 s descent) and falls that end against
#: furniture (forward, backward and collapse falls only); the rest are normal falls.
CONTROLLED_FALL_SHARE = 0.2
AGAINST_FURNITURE_SHARE = 0.2
_AGAINST_KINDS = ("forward", "backward", "collapse")


def sequence_specs(
    seed: int, per_class: int, *, setups: SetupMix | None = DEFAULT_MIX
) -> list[SequenceSpec]:
    """The dataset's sequence specs, deterministic in ``seed``.

    ``setups``: the mix each sequence's radar set-up is drawn from (None: every sequence
    uses the config's radar). Set-ups and fall styles draw from their own random streams,
    so the rest of each spec is the same whatever the mix.
    """
    rng = np.random.default_rng(seed)
    setup_rng = np.random.default_rng([seed, 0x5E7])
    style_rng = np.random.default_rng([seed, 0x57E])
    subjects: list[Subject] = [sample_subject(rng, f"P{i + 1:02d}") for i in range(N_SUBJECTS)]
    seeds = iter(np.random.SeedSequence(seed).generate_state(6 * per_class * 3 + 8))
    specs: list[SequenceSpec] = []
    for scenario in SCENARIO_TYPES:
        families = scenes_of_type(scenario)
        for label in ("fall", "non_fall"):
            for i in range(per_class):
                family = families[i % len(families)]
                activity: str
                if label == "fall":
                    activity = FALL_KINDS[i % len(FALL_KINDS)]
                    if activity == "from_sitting" and family.room in _ROOMS_WITHOUT_SEATS:
                        activity = "collapse"
                else:
                    activity = _NON_FALL_CYCLE[i % len(_NON_FALL_CYCLE)]
                tag = "F" if label == "fall" else "N"
                setup = setups.draw(setup_rng) if setups is not None else None
                u_style = float(style_rng.random())
                style: Literal["normal", "controlled", "against_furniture"] = "normal"
                if label == "fall" and u_style < CONTROLLED_FALL_SHARE:
                    style = "controlled"
                elif (
                    label == "fall"
                    and u_style < CONTROLLED_FALL_SHARE + AGAINST_FURNITURE_SHARE
                    and activity in _AGAINST_KINDS
                ):
                    style = "against_furniture"
                motion_draw = rng.random()
                specs.append(
                    SequenceSpec(
                        seq_id=f"{scenario}-{tag}{i:03d}-{family.name}-{activity}",
                        label=label,
                        activity=activity,
                        scene=family.name,
                        subject=subjects[int(rng.integers(N_SUBJECTS))],
                        room_variant=int(rng.integers(N_ROOM_VARIANTS)),
                        robot_motion=(
                            "parked"
                            if motion_draw < 0.5
                            or (setup is not None and setup.platform == "fixed")
                            else "approach"
                        ),
                        seed=int(next(seeds)),
                        fall_outcome="get_up" if rng.random() < 0.35 else "long_lie",
                        setup=setup,
                        fall_style=style,
                    )
                )
    return specs


def _simulate_one(job: tuple[SequenceSpec, EmfallConfig, str, tuple[str, ...]]) -> dict[str, Any]:
    spec, config, root, formats = job
    scene, meta = build_sequence(spec, config)
    run = SceneSimulator(scene, seed=spec.seed).run()
    vocab: list[str] = []
    arrays = ds.frames_to_arrays(
        run.frames, vocab, odom=run.odometry, sensor_poses=run.sensor_poses
    )
    file = f"sequences/{spec.seq_id}.npz"
    ds.write_sequence(Path(root) / file, arrays)
    if "mcap" in formats:
        _write_mcap(Path(root) / "mcap" / f"{spec.seq_id}.mcap", run, spec, scene.platform.mount)
    family = scene_family(spec.scene)
    return {
        "seq_id": spec.seq_id,
        "file": file,
        "label": spec.label,
        "activity": spec.activity,
        "scenario_type": family.scenario_type,
        "scene": family.name,
        "subject_id": spec.subject.subject_id,
        "room_id": f"{family.name}-r{spec.room_variant}",
        "n_frames": len(run.frames),
        "frame_period_s": scene.frame_period_s,
        "event_window_s": meta.pop("event_window_s"),
        "seed": spec.seed,
        "robot_motion": spec.robot_motion,
        "subject": {
            "stature_m": round(spec.subject.stature_m, 3),
            "walk_speed_mps": round(spec.subject.walk_speed_mps, 3),
        },
        "activity_vocab_local": vocab,
        **meta,
    }


def _write_mcap(path: Path, run: Any, spec: SequenceSpec, mount: RadarMount) -> None:
    from emfall.io.recording import McapRecorder
    from emfall.io.recording_schema import SIM_EPOCH_NS
    from emfall.sim.scenes.export import truth_message, write_mount_tf, write_odometry_with_tf

    with McapRecorder(path, clock_offset_ns=SIM_EPOCH_NS) as rec:
        rec.write_metadata("emfall.sequence", {"seq_id": spec.seq_id, "label": spec.label})
        for k, (frame, odom) in enumerate(zip(run.frames, run.odometry, strict=True)):
            if k == 0:
                write_mount_tf(rec, frame.frame.timestamp_s, mount)
            rec.write_frame(frame.frame)
            write_odometry_with_tf(rec, odom)
            rec.write_truth(frame.frame.timestamp_s, truth_message(frame))


def _identity(items: Iterable[Any], total: int) -> Iterator[Any]:
    yield from items


def make_dataset(
    out: str | Path,
    *,
    seed: int = 0,
    per_class: int = 30,
    formats: tuple[str, ...] = ("npz",),
    workers: int = 0,
    config: EmfallConfig | None = None,
    progress: Callable[[Iterable[Any], int], Iterator[Any]] | None = None,
    setups: SetupMix | None = DEFAULT_MIX,
) -> MakeResult:
    """Simulate EM-Fall-Home-sim into ``out`` (created; an existing dataset is replaced).

    ``setups`` is the mix of radar set-ups (mount height and tilt, frame period, firmware
    profile, robot or fixed; ``emfall.sim.scenes.setups``) the sequences are drawn from,
    each recorded in its manifest entry (``"setup"``); None gives every sequence the
    config's radar.

    Raises
    ------
    DatasetError
        When ``out`` exists and is not an EM-Fall-Home-sim directory (nothing is deleted).
    """
    root = Path(out)
    config = config or EmfallConfig()
    if root.exists() and any(root.iterdir()) and not (root / "manifest.json").exists():
        raise DatasetError(
            f"output directory {root} exists and is not an EM-Fall-Home-sim dataset; "
            "choose an empty or new directory"
        )
    started = time.perf_counter()
    for sub in ("sequences", "mcap"):
        if (root / sub).exists():
            shutil.rmtree(root / sub)
    (root / "sequences").mkdir(parents=True, exist_ok=True)
    if "mcap" in formats:
        (root / "mcap").mkdir(parents=True, exist_ok=True)
    specs = sequence_specs(seed, per_class, setups=setups)
    jobs = [(s, config, str(root), formats) for s in specs]
    n_workers = workers if workers > 0 else min(os.cpu_count() or 1, 8)
    wrap = progress or _identity
    entries: list[dict[str, Any]] = []
    if n_workers == 1:
        entries = [e for e in wrap(map(_simulate_one, jobs), len(jobs))]
    else:
        ctx = multiprocessing.get_context("spawn" if os.name == "nt" else "fork")
        with ctx.Pool(n_workers) as pool:
            entries = list(wrap(pool.imap_unordered(_simulate_one, jobs, chunksize=2), len(jobs)))
    vocab = sorted({a for e in entries for a in e.pop("activity_vocab_local")})
    entries.sort(key=lambda e: e["seq_id"])
    manifest = {
        "format": ds.DATASET_FORMAT,
        "name": "EM-Fall-Home-sim",
        "generator": {
            "emfall_version": __version__,
            "seed": seed,
            "per_class": per_class,
            "formats": list(formats),
            "setup_mix": setups.to_json() if setups is not None else None,
            "fall_styles": {
                "controlled": CONTROLLED_FALL_SHARE,
                "against_furniture": AGAINST_FURNITURE_SHARE,
            },
            "config": config_to_dict(config),
        },
        "vocab": {
            "activity": vocab,
            "fall_phase": list(FALL_PHASES),
            "object_kind": ["person", "pet"],
        },
        "sequences": entries,
    }
    (root / "manifest.json").write_text(json.dumps(manifest, indent=1) + "\n")
    (root / "DATASET.md").write_text(_readme(manifest))
    return MakeResult(
        root, len(entries), sum(e["n_frames"] for e in entries), time.perf_counter() - started
    )


def _readme(manifest: dict[str, Any]) -> str:
    seqs = manifest["sequences"]
    lines = [
        "# EM-Fall-Home-sim",
        "",
        "Simulated by emfall (`emfall dataset make`); seed "
        f"{manifest['generator']['seed']}, {len(seqs)} sequences.",
        "",
        "```",
        (ds.__doc__ or "").strip(),
        "```",
        "",
    ]
    return "\n".join(lines) + "\n"
