"""Simulator speed: frames per second on one core, and ``dataset make`` wall time.

Prints one JSON object (one figure a key, units in the key names):

- ``sim_frames_per_s_person_pet_room_moving_robot``: a person walking laps, a small dog
  wandering, the furnished kitchen (occlusion, wall / floor / fridge ghosts, static clutter,
  false alarms) and the radar on a robot following the person (closed loop through the
  velocity-command hook), moving most of the time, so static clutter passes the zero-Doppler
  filter. Only ``SceneSimulator`` stepping is
  timed (scripts, room and sensor set-up are not). Best of ``--repeats`` runs (the machine
  may be shared; the median is reported too). Target: 360 frames/s, 20x real time at 18 fps
  (issue 2, section 6); issue 8 asks for 500.
- ``sim_cpu_frames_per_s_*``: the same runs in CPU time of this (single-threaded) process.
  On a shared machine the wall clock also counts the time other processes held the core
  (at load 7 on 2 cores, wall figures came out ~40 % below CPU figures); on a quiet machine
  the two agree.
- ``sim_frames_per_s_person_pet_room_fixed_radar``: the same scene, radar on a fixed stand.
- ``dataset_make_180_s``: ``make_dataset(per_class=30)`` (180 sequences, npz) wall time with
  ``workers=0`` (all cores). Target: 60 s. ``--skip-dataset`` leaves it out.

Run: ``.venv/bin/python benchmarks/sim.py [--frames 1100] [--repeats 3] [--skip-dataset]``.
"""

from __future__ import annotations

import os

# One core: keep any BLAS / OpenMP pool at one thread (set before numpy loads).
for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import platform  # noqa: E402
import statistics  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from emfall.config import EmfallConfig  # noqa: E402
from emfall.sim.home.standard_rooms import make_room  # noqa: E402
from emfall.sim.people.person import Person  # noqa: E402
from emfall.sim.people.script import Script  # noqa: E402
from emfall.sim.people.subject import sample_subject  # noqa: E402
from emfall.sim.pets.scripts import wandering_pet  # noqa: E402
from emfall.sim.radar.scatterers import ObjectKind  # noqa: E402
from emfall.sim.robot.platform import Platform  # noqa: E402
from emfall.sim.scenes.free_scene import TruthFollower  # noqa: E402
from emfall.sim.scenes.generate import make_dataset  # noqa: E402
from emfall.sim.scenes.scene import Scene, SceneSimulator  # noqa: E402

SIM_TARGET_FPS = 360.0
DATASET_TARGET_S = 60.0


def build_scene(n_frames: int, *, moving: bool, seed: int = 0) -> Scene:
    """Kitchen, a person walking laps, a small dog, and the radar on a robot (or a stand)."""
    cfg = EmfallConfig()
    dt = cfg.radar.frame_period_s
    duration = n_frames * dt + 1e-6
    rng = np.random.default_rng(seed)
    room = make_room("kitchen", rng)
    subject = sample_subject(rng, "bench")
    laps = [(3.2, 0.6), (3.0, 2.3), (0.9, 2.3), (0.8, 0.5)]
    script = Script(laps[-1], 0.0, subject=subject, seed=seed)
    k = 0
    while script.duration_s < duration + 1.0:
        script.walk_to(laps[k % len(laps)])
        k += 1
    person = Person(0, subject, script)
    dog = wandering_pet(1, "small_dog", room, duration, rng)
    x, y, yaw = room.radar_pose_xy_yaw
    controller = None
    if moving:
        # The product's situation: the robot follows the walking person (closed loop through
        # the velocity-command hook), so it keeps moving and keeps the person in view.
        platform = Platform(
            cfg.radar.mount, x_m=x + 0.3, y_m=y, yaw_rad=yaw, rng=np.random.default_rng(seed + 1)
        )
        controller = TruthFollower()
    else:
        platform = Platform.fixed(cfg.radar.mount, x, y, yaw)
    return Scene(
        "bench",
        room,
        (person, dog),
        platform,
        duration_s=duration,
        frame_period_s=dt,
        radar=cfg.sim.radar,
        controller=controller,
    )


def time_scene(scene: Scene, seed: int) -> tuple[float, float, int, dict[str, float]]:
    """Wall and CPU seconds spent stepping the whole scene, frames, and per-frame means
    (points by kind, robot speed)."""
    sim = SceneSimulator(scene, seed=seed)
    kinds = np.zeros(len(ObjectKind), dtype=np.int64)
    speed = 0.0
    n = 0
    started = time.perf_counter()
    cpu_started = time.process_time()
    for frame in sim:
        kinds += np.bincount(frame.labels["kind"], minlength=len(ObjectKind))
        speed += abs(frame.truth.robot.vx)
        n += 1
    cpu = time.process_time() - cpu_started
    elapsed = time.perf_counter() - started
    means = {f"{k.name.lower()}_points": round(float(kinds[k]) / max(n, 1), 2) for k in ObjectKind}
    means["robot_speed_mps"] = round(speed / max(n, 1), 3)
    return elapsed, cpu, n, means


def bench_sim(n_frames: int, repeats: int, *, moving: bool) -> dict[str, object]:
    scene = build_scene(n_frames, moving=moving)
    rates: list[float] = []
    cpu_rates: list[float] = []
    frames = 0
    per_frame: dict[str, float] = {}
    for r in range(repeats):
        elapsed, cpu, frames, per_frame = time_scene(scene, seed=r)
        rates.append(frames / elapsed)
        cpu_rates.append(frames / cpu)
    return {
        "best": round(max(rates), 1),
        "median": round(statistics.median(rates), 1),
        "cpu_best": round(max(cpu_rates), 1),
        "cpu_median": round(statistics.median(cpu_rates), 1),
        "frames": frames,
        "points_per_frame": per_frame,
    }


def bench_dataset(per_class: int) -> tuple[float, int, int]:
    with tempfile.TemporaryDirectory(prefix="emfall-bench-") as tmp:
        result = make_dataset(Path(tmp) / "ds", seed=0, per_class=per_class, workers=0)
    return result.elapsed_s, result.num_sequences, result.num_frames


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--frames", type=int, default=1100, help="frames per timed run (1100)")
    parser.add_argument("--repeats", type=int, default=3, help="timed runs per scene (3)")
    parser.add_argument(
        "--skip-dataset", action="store_true", help="leave out the 180-sequence dataset make"
    )
    args = parser.parse_args()
    if args.frames < 1000:
        parser.error(f"--frames must be >= 1000; got {args.frames}")

    moving = bench_sim(args.frames, args.repeats, moving=True)
    fixed = bench_sim(args.frames, args.repeats, moving=False)
    best = float(moving["best"])  # type: ignore[arg-type]
    result: dict[str, object] = {
        "sim_frames_per_s_person_pet_room_moving_robot": best,
        "sim_frames_per_s_person_pet_room_moving_robot_median": moving["median"],
        "sim_frames_per_s_person_pet_room_fixed_radar": fixed["best"],
        "sim_frames_per_s_person_pet_room_fixed_radar_median": fixed["median"],
        "sim_cpu_frames_per_s_person_pet_room_moving_robot": moving["cpu_best"],
        "sim_cpu_frames_per_s_person_pet_room_moving_robot_median": moving["cpu_median"],
        "sim_cpu_frames_per_s_person_pet_room_fixed_radar": fixed["cpu_best"],
        "sim_cpu_frames_per_s_person_pet_room_fixed_radar_median": fixed["cpu_median"],
        "sim_frames_per_run": moving["frames"],
        "sim_runs": args.repeats,
        "sim_per_frame_means_moving_robot": moving["points_per_frame"],
        "sim_per_frame_means_fixed_radar": fixed["points_per_frame"],
        "sim_target_frames_per_s": SIM_TARGET_FPS,
        "sim_real_time_factor_at_18_fps": round(best / 18.18, 1),
        "sim_meets_target": best >= SIM_TARGET_FPS,
    }
    meets = best >= SIM_TARGET_FPS
    if not args.skip_dataset:
        elapsed, n_seq, n_frames = bench_dataset(per_class=30)
        result.update(
            {
                "dataset_make_180_s": round(elapsed, 2),
                "dataset_sequences": n_seq,
                "dataset_frames": n_frames,
                "dataset_workers": min(os.cpu_count() or 1, 8),
                "dataset_target_s": DATASET_TARGET_S,
                "dataset_meets_target": elapsed <= DATASET_TARGET_S,
            }
        )
        meets = meets and elapsed <= DATASET_TARGET_S
    result["meets_target"] = meets
    result["cpu_count"] = os.cpu_count()
    result["python"] = platform.python_version()
    result["numpy"] = np.__version__
    print(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
