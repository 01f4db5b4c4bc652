"""Perception quality and speed (issue 9, sections 3, 6 and 7). Prints one JSON object.

Quality on simulated scenes (``emfall.sim``), per setting ``fixed`` (radar on a stand, the
pipeline gets NO odometry: the world is the floor under the mount) and ``walking`` (radar on
a robot following person 0 with the people-as-planner rule; the pipeline gets the drifting
odometry ``T_WR_odom``, never the truth):

- every scene family S1–S8 (its room and pet), 1–3 people wandering (sitting, squatting,
  bending, jumping, some falls), multipath ghosts, clutter and false alarms on;
- a person is *in view* in a frame when inside ±55° azimuth and 0.5–6.5 m of the antenna
  (the person can walk out of a fixed radar's field of view; those frames are not scored);
  the first 1.0 s of each stay in view is a grace period for track initiation;
- a track *matches* a person when it is ``confirmed``/``coasting``, ``is_human`` and within
  0.5 m horizontally of the person's centre, or, for a lying person, of the body's axis
  (the centre ± 0.7 m along the heading: a lying body is 1.7 m long and its points come
  from its ends);
- ``recall_<setting>``: share of in-view person-frames with a matching track;
  ``false_human_per_min_<setting>``: human tracks (ids) that match no person in at least
  half of their human frames, per minute of scene; ``mota_<setting>``, ``idf1_<setting>``
  (``motmetrics``, 0.5 m gate, human tracks as hypotheses, in-view people as objects);
  ``id_switches_per_person_min_<setting>`` (motmetrics switches per in-view person-minute);
- ``stillness_kept_share``: scenes in which a person walks, falls and lies motionless for
  65 s (fixed and walking radar, every family): the share of falls whose track (the one
  matched 1–2 s after the impact) keeps its id for 60 s without being deleted;
- per-family numbers under ``families``.

Real data: TI's gtrack vectors (``fHistScene4_3d``): our ``points`` tracker on TI's points
(per-frame target-count agreement with TI's expected targets, median / p90 position error
of matched targets) and the ``radar`` source on TI's targets (must reproduce them exactly).

Speed on one core (synthetic frames, perception only): ``frames_per_s_one_person`` (one
walker, ~5 points per frame, 23 % empty frames), ``frames_per_s_five_targets`` (5 walkers,
300 points per frame), and the same pipeline with scikit-learn's DBSCAN and filterpy's EKF
as the peer: ``speedup_vs_sklearn_filterpy_<case>``.

Table E re-measured on our tracks (calibration hall, 2 m mount, 15° tilt, 18 fps):
``table_e`` (track centre z and the robust height, drop and 10–90 % descent time).

Run: ``PYTHONPATH=src python benchmarks/perception.py [--quick] [--skip-quality]``.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from collections import defaultdict  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any  # noqa: E402

import numpy as np  # noqa: E402

from emfall.config import EmfallConfig, load_config_dict  # noqa: E402
from emfall.geometry import invert_transform, transform_points  # noqa: E402
from emfall.perception import ekf  # noqa: E402
from emfall.perception.clustering import SklearnDBSCAN  # noqa: E402
from emfall.perception.stage import PerceptionStage  # noqa: E402
from emfall.perception.tracker import MultiTargetTracker  # noqa: E402
from emfall.pipeline import Pipeline  # noqa: E402
from emfall.types import POINT_DTYPE, RadarFrame, Track  # noqa: E402

REAL = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "real"
if not REAL.is_dir():
    REAL = Path("/work/shared/data/real")

MATCH_M = 0.5
LIE_HALF_LENGTH_M = 0.7
GRACE_S = 1.0
IN_VIEW_AZ_DEG = 55.0
IN_VIEW_RANGE_M = (0.5, 6.5)


# --------------------------------------------------------------------------- scenes


def _walls(room: Any, T_room_to_world: np.ndarray | None = None) -> np.ndarray:
    """The room's four walls ``(4, 4)`` ``[ax, ay, bx, by]``, in the room frame or, given
    ``T_room_to_world``, in the pipeline's world frame (a fixed radar's world is the floor
    under its mount, not the room's corner: walls in the wrong frame put real people
    "behind a wall", and the mirror rule then takes them for ghosts)."""
    lx, ly, _ = room.size_m
    w = np.array([[0, 0, lx, 0], [lx, 0, lx, ly], [lx, ly, 0, ly], [0, ly, 0, 0]], float)
    if T_room_to_world is None:
        return w
    a = transform_points(T_room_to_world, np.column_stack([w[:, :2], np.zeros(4)]))
    b = transform_points(T_room_to_world, np.column_stack([w[:, 2:], np.zeros(4)]))
    return np.column_stack([a[:, :2], b[:, :2]])


def build_scene(family: str, setting: str, seed: int, duration_s: float, n_people: int) -> Any:
    """A free-running home scene of ``family``: people wandering, the family's pet."""
    from emfall.sim.home.standard_rooms import make_room
    from emfall.sim.people.person import Person
    from emfall.sim.pets.scripts import wandering_pet
    from emfall.sim.scenes.free_scene import wander_script
    from emfall.sim.scenes.scenarios import scene_family

    cfg = EmfallConfig()
    fam = scene_family(family)
    rng = np.random.default_rng(seed)
    room = make_room(fam.room, np.random.default_rng([seed, 7]))
    actors: list[Any] = []
    for i in range(n_people):
        script, _ = wander_script(
            room,
            duration_s,
            rng,
            subject_seed=seed * 10 + i,
            fall_probability=0.5 if i == 0 else 0.2,
            dark=fam.dark,
        )
        actors.append(Person(0 if i == 0 else 1 + i, script.subject, script))
    if fam.pet is not None:
        actors.append(wandering_pet(1, fam.pet, room, duration_s, rng))
    return _scene(room, actors, setting, seed, duration_s, cfg, fam)


def _scene(
    room: Any, actors: list[Any], setting: str, seed: int, duration_s: float, cfg: Any, fam: Any
) -> Any:
    from emfall.sim.robot.platform import Platform
    from emfall.sim.scenes.free_scene import TruthFollower
    from emfall.sim.scenes.scene import Scene

    start = actors[0].truth(0.0).centre[:2]
    x, y, _ = room.radar_pose_xy_yaw
    mount = cfg.radar.mount
    controller = None
    if setting == "fixed":
        lx, ly, _ = room.size_m
        yaw = float(np.arctan2(ly / 2 - y, lx / 2 - x))
        platform = Platform.fixed(mount, x, y, yaw)
    else:
        yaw = float(np.arctan2(start[1] - y, start[0] - x))
        platform = Platform(
            mount,
            x_m=x + 0.3 * np.cos(yaw),
            y_m=y + 0.3 * np.sin(yaw),
            yaw_rad=yaw,
            mode="command",
            rng=np.random.default_rng([seed, 3]),
        )
        controller = TruthFollower()
    return Scene(
        name=fam.name,
        room=room,
        actors=tuple(actors),
        platform=platform,
        duration_s=duration_s,
        frame_period_s=cfg.radar.frame_period_s,
        radar=cfg.sim.radar,
        camera_visible=not fam.dark,
        controller=controller,
    )


def stillness_scene(family: str, setting: str, seed: int) -> tuple[Any, float]:
    """A person walks, falls and lies motionless for 65 s; returns (scene, impact time)."""
    from emfall.sim.home.standard_rooms import make_room
    from emfall.sim.people.person import Person
    from emfall.sim.people.script import Script
    from emfall.sim.people.subject import sample_subject
    from emfall.sim.pets.scripts import wandering_pet
    from emfall.sim.scenes.scenarios import scene_family

    cfg = EmfallConfig()
    fam = scene_family(family)
    rng = np.random.default_rng(seed)
    room = make_room(fam.room, np.random.default_rng([seed, 7]))
    subject = sample_subject(rng, f"still-{seed}")
    x, y, _ = room.radar_pose_xy_yaw
    lx, ly, _ = room.size_m
    centre = np.array([lx / 2, ly / 2])
    radar = np.array([x, y])
    d = centre - radar
    d /= np.linalg.norm(d)
    # the fall happens in front of the (fixed) radar: along its boresight, 2-3.5 m away
    spot = None
    for r in rng.permutation(np.linspace(2.0, 3.5, 7)):
        for ang in (0.0, 0.25, -0.25, 0.5, -0.5):
            c, s_ = np.cos(ang), np.sin(ang)
            cand = radar + r * np.array([c * d[0] - s_ * d[1], s_ * d[0] + c * d[1]])
            if bool(np.all(room.is_free_xy(cand, 0.5))):
                spot = cand
                break
        if spot is not None:
            break
    for _ in range(400):  # else a free spot inside the view cone, 1.8-4 m out
        if spot is not None:
            break
        cand = room.random_free_xy(rng, 0.4)
        v = cand - radar
        cos = float(v @ d) / max(float(np.hypot(*v)), 1e-9)
        if 1.8 <= float(np.hypot(*v)) <= 4.0 and cos >= np.cos(np.radians(40.0)):
            spot = cand
    if spot is None:
        spot = room.random_free_xy(rng, 0.5)
    start = room.random_free_xy(rng, 0.5)
    for _ in range(50):  # a walk of at least 2 m, so the person is confirmed human first
        if np.hypot(*(start - spot)) >= 2.0:
            break
        start = room.random_free_xy(rng, 0.5)
    sc = Script(start, 0.0, subject=subject, seed=seed)
    sc.walk_to(spot).stand(1.5)
    kinds = ("forward", "backward", "sideways", "collapse")
    sc.fall(kinds[seed % 4])
    t_impact = sc.duration_s
    sc.lie(66.0, still=True)
    actors: list[Any] = [Person(0, subject, sc)]
    if fam.pet is not None:
        actors.append(wandering_pet(1, fam.pet, room, sc.duration_s, rng))
    return _scene(room, actors, setting, seed, sc.duration_s, cfg, fam), t_impact


# --------------------------------------------------------------------------- running


def _run(scene: Any, setting: str, seed: int, walls: np.ndarray | None) -> list[dict[str, Any]]:
    """Per frame: truth people in the pipeline's world frame, and the tracks."""
    from emfall.sim.scenes.scene import SceneSimulator

    cfg = EmfallConfig()
    # the fixed radar's world is the floor under its mount: room-frame walls go through the
    # platform's (constant) pose
    T_fix_inv = invert_transform(scene.platform.T_WR()) if setting == "fixed" else None
    if walls is not None and T_fix_inv is not None:
        walls = _walls(scene.room, T_fix_inv)
    pipe = Pipeline.from_config(cfg, walls=walls)
    out: list[dict[str, Any]] = []
    sim = SceneSimulator(scene, seed=seed)
    for sf, odom, T_WS in sim.steps():
        if setting == "fixed":
            assert T_fix_inv is not None
            res = pipe.step(sf.frame, None)
            to_world = T_fix_inv  # truth (room frame) -> pipeline world (floor under mount)
        else:
            res = pipe.step(sf.frame, odom)
            # truth in the room frame; the pipeline's world is the odometry frame: map truth
            # through odom ∘ truth⁻¹ so drift counts against us only within the scene
            to_world = np.asarray(odom.T_WR) @ invert_transform(sf.truth.robot.T_WR)
        S_inv = invert_transform(T_WS)
        people = []
        for o in sf.truth.objects:
            if o.kind != "person":
                continue
            c_s = transform_points(S_inv, o.centre)
            az = math.degrees(math.atan2(c_s[0], c_s[1]))
            rng_m = float(np.hypot(c_s[0], c_s[1]))
            in_view = (
                abs(az) <= IN_VIEW_AZ_DEG and IN_VIEW_RANGE_M[0] <= rng_m <= IN_VIEW_RANGE_M[1]
            )
            c_w = transform_points(to_world, o.centre)
            yaw_off = math.atan2(to_world[1, 0], to_world[0, 0])
            lying = (
                o.activity in ("lie", "lie_floor")
                or (o.fall_phase in ("impact", "post_fall") and o.top_z < 0.7)
                or o.top_z < 0.6
            )
            people.append(
                {
                    "id": o.object_id,
                    "xy": c_w[:2],
                    "heading": o.heading_rad + yaw_off,
                    "lying": lying,
                    "in_view": in_view,
                    "activity": o.activity,
                    "phase": o.fall_phase,
                }
            )
        hyps = [t for t in res.tracks if t.is_human and t.status in ("confirmed", "coasting")]
        out.append({"t": sf.truth.timestamp_s, "people": people, "tracks": hyps, "all": res.tracks})
    return out


def _dist(p: dict[str, Any], tr: Track) -> float:
    d = tr.state[:2] - p["xy"]
    if not p["lying"]:
        return float(np.hypot(*d))
    u = np.array([math.cos(p["heading"]), math.sin(p["heading"])])
    along = float(np.clip(d @ u, -LIE_HALF_LENGTH_M, LIE_HALF_LENGTH_M))
    return float(np.hypot(*(d - along * u)))


def score(frames: list[dict[str, Any]], frame_period_s: float) -> dict[str, float]:
    """Recall, false human tracks, MOTA / IDF1 / switches of one run."""
    import motmetrics as mm

    acc = mm.MOTAccumulator(auto_id=True)
    since_view: dict[int, float] = {}
    hits = total = 0
    person_s = 0.0
    track_frames: dict[int, int] = defaultdict(int)
    track_match: dict[int, int] = defaultdict(int)
    for fr in frames:
        scored = []
        for p in fr["people"]:
            if p["in_view"]:
                since_view.setdefault(p["id"], fr["t"])
                if fr["t"] - since_view[p["id"]] >= GRACE_S:
                    scored.append(p)
            else:
                since_view.pop(p["id"], None)
        tracks = fr["tracks"]
        for tr in tracks:
            track_frames[tr.track_id] += 1
            if any(_dist(p, tr) <= MATCH_M for p in fr["people"]):
                track_match[tr.track_id] += 1
        for p in scored:
            total += 1
            hits += any(_dist(p, tr) <= MATCH_M for tr in tracks)
        person_s += len(scored) * frame_period_s
        D = np.full((len(scored), len(tracks)), np.nan)
        for i, p in enumerate(scored):
            for j, tr in enumerate(tracks):
                d = _dist(p, tr)
                if d <= MATCH_M:
                    D[i, j] = d
        # a hypothesis near an unscored (grace-period or out-of-view) person is not a false
        # positive: drop such tracks from this frame's hypotheses
        keep = [
            j
            for j, tr in enumerate(tracks)
            if not np.isnan(D[:, j]).all()
            or not any(_dist(p, tr) <= 1.0 for p in fr["people"] if p not in scored)
        ]
        acc.update([p["id"] for p in scored], [tracks[j].track_id for j in keep], D[:, keep])
    mh = mm.metrics.create()
    summ = mh.compute(acc, metrics=["mota", "idf1", "num_switches"], name="a")
    duration_min = len(frames) * frame_period_s / 60.0
    false_ids = [tid for tid, n in track_frames.items() if track_match[tid] < 0.5 * n]
    return {
        "recall": hits / total if total else math.nan,
        "false_human_tracks": float(len(false_ids)),
        "minutes": duration_min,
        "person_minutes": person_s / 60.0,
        "mota": float(summ["mota"].iloc[0]) if total else math.nan,
        "idf1": float(summ["idf1"].iloc[0]) if total else math.nan,
        "switches": float(summ["num_switches"].iloc[0]),
        "person_frames": float(total),
    }


def quality(families: list[str], duration_s: float, seeds: int) -> dict[str, Any]:
    out: dict[str, Any] = {"families": {}}
    dt = EmfallConfig().radar.frame_period_s
    for setting in ("fixed", "walking"):
        agg: dict[str, float] = defaultdict(float)
        for fam in families:
            fam_agg: dict[str, float] = defaultdict(float)
            for s in range(seeds):
                seed = 100 + 17 * s + int(fam[1])
                n_people = 1 + (s + int(fam[1])) % 3
                scene = build_scene(fam, setting, seed, duration_s, n_people)
                frames = _run(
                    scene, setting, seed, _walls(scene.room) if setting == "fixed" else None
                )
                sc = score(frames, dt)
                for k in (
                    "false_human_tracks",
                    "minutes",
                    "person_minutes",
                    "switches",
                    "person_frames",
                ):
                    fam_agg[k] += sc[k]
                fam_agg["hits"] += sc["recall"] * sc["person_frames"] if sc["person_frames"] else 0
                fam_agg["mota_w"] += sc["mota"] * sc["person_frames"] if sc["person_frames"] else 0
                fam_agg["idf1_w"] += sc["idf1"] * sc["person_frames"] if sc["person_frames"] else 0
            for k, v in fam_agg.items():
                agg[k] += v
            out["families"].setdefault(fam, {})[setting] = _summary(fam_agg)
        summ = _summary(agg)
        for k, v in summ.items():
            out[f"{k}_{setting}"] = v
    return out


def _summary(a: dict[str, float]) -> dict[str, float]:
    pf = a["person_frames"]
    return {
        "recall": round(a["hits"] / pf, 4) if pf else math.nan,
        "false_human_per_min": round(a["false_human_tracks"] / a["minutes"], 3),
        "mota": round(a["mota_w"] / pf, 4) if pf else math.nan,
        "idf1": round(a["idf1_w"] / pf, 4) if pf else math.nan,
        "id_switches_per_person_min": round(a["switches"] / a["person_minutes"], 4)
        if a["person_minutes"]
        else math.nan,
        "person_minutes": round(a["person_minutes"], 2),
    }


def stillness(families: list[str]) -> dict[str, Any]:
    kept = []
    detail = {}
    for setting in ("fixed", "walking"):
        for fam in families:
            seed = 500 + int(fam[1])
            scene, t_imp = stillness_scene(fam, setting, seed)
            frames = _run(scene, setting, seed, None)
            # the track matched to the person 1-2 s after the impact
            cand: dict[int, int] = defaultdict(int)
            for fr in frames:
                if t_imp + 1.0 <= fr["t"] <= t_imp + 2.0:
                    p = next(p for p in fr["people"] if p["id"] == 0)
                    for tr in fr["tracks"]:
                        if _dist(p, tr) <= 1.0:
                            cand[tr.track_id] += 1
            ok = False
            if cand:
                tid = max(cand, key=lambda k: cand[k])
                ok = True
                for fr in frames:
                    if t_imp + 1.0 <= fr["t"] <= t_imp + 61.0:
                        mine = [t for t in fr["all"] if t.track_id == tid]
                        if not mine or mine[0].status == "deleted" or not mine[0].is_human:
                            ok = False
                            break
            kept.append(ok)
            detail[f"{fam}_{setting}"] = ok
    return {"stillness_kept_share": round(sum(kept) / len(kept), 4), "stillness_detail": detail}


# --------------------------------------------------------------------------- speed


def _synthetic(n_frames: int, n_targets: int, points_per_frame: int, seed: int) -> list[RadarFrame]:
    rng = np.random.default_rng(seed)
    frames = []
    centres = rng.uniform([-1.5, 2.0], [1.5, 5.0], (n_targets, 2))
    vel = rng.normal(0, 0.6, (n_targets, 2))
    for k in range(n_frames):
        t = k * 0.055
        if n_targets == 1 and rng.random() < 0.23:
            frames.append(RadarFrame(frame_number=k, timestamp_s=t))
            continue
        n = points_per_frame if n_targets > 1 else int(rng.integers(2, 9))
        who = rng.integers(0, n_targets, n)
        c = centres[who] + vel[who] * (t % 8.0)
        pts = np.zeros(n, dtype=POINT_DTYPE)
        pts["x"] = c[:, 0] + rng.normal(0, 0.15, n)
        pts["y"] = c[:, 1] + rng.normal(0, 0.15, n)
        pts["z"] = rng.uniform(-0.9, 0.5, n)
        pts["doppler"] = rng.normal(0.4, 0.3, n)
        pts["snr"] = rng.uniform(6, 14, n)
        pts["noise"] = np.nan
        pts["track_id"] = -1
        frames.append(RadarFrame(frame_number=k, timestamp_s=t, points=pts))
    return frames


class _FilterpyTracker(MultiTargetTracker):
    """The same tracker with filterpy's ``ExtendedKalmanFilter`` doing predict / update."""

    def __init__(self, params: Any) -> None:
        super().__init__(params)
        self._kf: dict[int, Any] = {}

    def _filter(self, tr: Any) -> Any:
        from filterpy.kalman import ExtendedKalmanFilter

        kf = self._kf.get(tr.track_id)
        if kf is None:
            kf = ExtendedKalmanFilter(6, 4)
            self._kf[tr.track_id] = kf
        kf.x = tr.x.reshape(6, 1).copy()
        kf.P = tr.P.copy()
        return kf

    def _predict(self, tr: Any, t_s: float, dt: float) -> None:
        if dt <= 0.0 or t_s - tr.last_update_s > self.params.coast_after_s:
            super()._predict(tr, t_s, dt)
            return
        kf = self._filter(tr)
        F = np.eye(6)
        F[0, 3] = F[1, 4] = F[2, 5] = dt
        kf.F = F
        kf.Q = ekf.process_noise(
            dt, self.params.accel_noise_horizontal_mps2, self.params.accel_noise_vertical_mps2
        )
        kf.predict()
        tr.x, tr.P = kf.x.ravel().copy(), kf.P.copy()

    def _update(self, tr: Any, cl: Any, t_s: float, sensor_w: np.ndarray) -> None:
        kf = self._filter(tr)
        z = np.array([*cl.centroid, cl.doppler]).reshape(4, 1)
        kf.R = np.diag([*cl.variance, self.params.doppler_noise_mps**2])

        def H_jac(x: np.ndarray) -> np.ndarray:
            H = np.zeros((4, 6))
            H[0, 0] = H[1, 1] = H[2, 2] = 1.0
            H[3] = ekf.doppler_jacobian(x.ravel(), sensor_w)
            return H

        def hx(x: np.ndarray) -> np.ndarray:
            xr = x.ravel()
            return np.array([xr[0], xr[1], xr[2], ekf.doppler_measurement(xr, sensor_w)]).reshape(
                4, 1
            )

        kf.update(z, H_jac, hx)
        x_new, P_new = kf.x.ravel().copy(), kf.P.copy()
        # keep the bookkeeping of the base class (stack, height, votes), not its maths
        saved = ekf.update
        try:
            ekf.update = lambda x, P, *a, **k: (x_new, P_new, 0.0)  # type: ignore[assignment]
            super()._update(tr, cl, t_s, sensor_w)
        finally:
            ekf.update = saved  # type: ignore[assignment]


def _time_stage(stage: PerceptionStage, frames: list[RadarFrame], repeats: int) -> float:
    best = math.inf
    for _ in range(repeats):
        stage.reset()
        t0 = time.perf_counter()
        for f in frames:
            stage.step(f)
        best = min(best, time.perf_counter() - t0)
    return len(frames) / best


def speed(quick: bool) -> dict[str, Any]:
    cfg = EmfallConfig()
    out: dict[str, Any] = {}
    cases = {
        "one_person": _synthetic(2000 if quick else 6000, 1, 5, 1),
        "five_targets": _synthetic(300 if quick else 1000, 5, 300, 2),
    }
    for case, frames in cases.items():
        ours = _time_stage(PerceptionStage(cfg), frames, 3)
        peer_stage = PerceptionStage(cfg)
        peer_stage.clusterer = SklearnDBSCAN(cfg.perception.eps_m, cfg.perception.min_samples)
        peer_stage.tracker = _FilterpyTracker(peer_stage.params)
        peer_frames = frames[: max(200, len(frames) // 5)]
        peer_t0 = time.perf_counter()
        for f in peer_frames:
            peer_stage.step(f)
        peer = len(peer_frames) / (time.perf_counter() - peer_t0)
        key = "frames_per_s_one_person" if case == "one_person" else "frames_per_s_five_targets"
        out[key] = round(ours, 1)
        out[f"peer_sklearn_filterpy_frames_per_s_{case}"] = round(peer, 1)
        out[f"speedup_vs_sklearn_filterpy_{case}"] = round(ours / peer, 2)
    out["speed_targets"] = {"frames_per_s_one_person": 8000, "frames_per_s_five_targets": 1000}
    # the machine may be shared: a load average above the core count slows every figure
    out["load_average_1min"] = round(os.getloadavg()[0], 2)
    out["cpu_count"] = os.cpu_count()
    return out


# --------------------------------------------------------------------------- real data


def gtrack(path: Path) -> dict[str, Any]:
    from emfall.io.replay import open_source

    out: dict[str, Any] = {}
    for source in ("points", "radar"):
        cfg = load_config_dict(
            {
                "radar": {"frame_period_s": 0.05, "mount": {"height_m": 0.0, "x_m": 0.0}},
                "perception": {"source": source},
            }
        )
        pipe = Pipeline.from_config(cfg)
        mount_T = pipe.perception.mount.T_RS
        agree = frames = 0
        errs: list[float] = []
        exact = True
        if True:
            for frame in open_source(path):
                res = pipe.step(frame)
                if source == "points":
                    # TI reports its targets while they coast too: live = confirmed/coasting
                    mine = [t for t in res.tracks if t.status in ("confirmed", "coasting")]
                else:
                    mine = [t for t in res.tracks if t.status != "deleted"]
                exp = frame.tracks
                exp_w = (
                    transform_points(
                        mount_T, np.stack([exp["x"], exp["y"], exp["z"]], -1).astype(float)
                    )
                    if exp.shape[0]
                    else np.zeros((0, 3))
                )
                frames += 1
                agree += len(mine) == exp.shape[0]
                if mine and exp.shape[0]:
                    from scipy.optimize import linear_sum_assignment

                    P = np.array([t.state[:2] for t in mine])
                    D = np.linalg.norm(P[:, None, :] - exp_w[None, :, :2], axis=2)
                    r, c = linear_sum_assignment(D)
                    errs.extend(D[r, c].tolist())
                    if source == "radar" and (len(mine) != exp.shape[0] or D[r, c].max() > 1e-4):
                        exact = False
                elif source == "radar" and len(mine) != exp.shape[0]:
                    exact = False
        out[f"gtrack_{source}_count_agreement"] = round(agree / frames, 4)
        out[f"gtrack_{source}_median_error_m"] = round(float(np.median(errs)), 3) if errs else None
        out[f"gtrack_{source}_p90_error_m"] = (
            round(float(np.percentile(errs, 90)), 3) if errs else None
        )
        if source == "radar":
            out["gtrack_radar_reproduces_ti_exactly"] = exact
    return out


# --------------------------------------------------------------------------- table E


def table_e(n_clips: int) -> dict[str, Any]:
    from emfall.sim.calibration.scenes import CAL_MOUNT, calibration_hall, simulate
    from emfall.sim.people.descent import measure_descent
    from emfall.sim.people.person import Person
    from emfall.sim.people.script import Script
    from emfall.sim.people.subject import sample_subject

    base = EmfallConfig()
    cfg = load_config_dict(
        {
            "radar": {
                "mount": {
                    "height_m": CAL_MOUNT.height_m,
                    "elevation_tilt_deg": CAL_MOUNT.elevation_tilt_deg,
                    "x_m": 0.0,
                    "y_m": 0.0,
                }
            }
        }
    )
    hall = calibration_hall()
    chair = hall.seat("chair")
    rng = np.random.default_rng(11)
    out: dict[str, Any] = {}
    kinds = ("forward", "backward", "sideways", "collapse")
    for name in ("fall", "sit down", "squat", "bend"):
        rows: dict[str, list[float]] = defaultdict(list)
        for i in range(n_clips):
            subject = sample_subject(rng, f"e{i}")
            sc = Script((6.0, 2.5 + 0.2 * i), np.pi, subject=subject, seed=40 + i)
            if name == "sit down":
                seat_xy = chair.usable_centre_xy_m
                front = seat_xy - np.array([0.85 * subject.dims.thigh_m, 0.0])
                sc.walk_to(front).turn_to(np.pi).stand(4.0)
                t_act = sc.duration_s
                sc.sit_down(seat_xy, 0.45, np.pi).sit(6.0)
            else:
                sc.walk_to((3.2 + 0.3 * i, 2.5)).stand(4.0)
                t_act = sc.duration_s
                if name == "fall":
                    sc.fall(kinds[i % 4]).lie(6.0, still=False)
                elif name == "squat":
                    sc.squat(hold_s=6.0)
                else:
                    sc.bend(hold_s=6.0)
            run = simulate(base, hall, [Person(0, subject, sc)], sc.duration_s, 40 + i)
            pipe = Pipeline.from_config(cfg)
            T_inv = None
            t_l, z_l, h_l, ids = [], [], [], set()
            for sf in run.frames:
                res = pipe.step(sf.frame, None)
                if T_inv is None:
                    T_inv = invert_transform(sf.truth.robot.T_WR)
                c = transform_points(T_inv, sf.truth.objects[0].centre)
                best = None
                for tr in res.tracks:
                    if tr.status in ("confirmed", "coasting"):
                        d = float(np.hypot(*(tr.state[:2] - c[:2])))
                        if d < 1.2 and (best is None or d < best[0]):
                            best = (d, tr)
                if best is not None and t_act - 2.0 <= sf.truth.timestamp_s <= t_act + 4.5:
                    t_l.append(sf.truth.timestamp_s)
                    z_l.append(best[1].state[2])
                    h_l.append(best[1].height_m)
                    ids.add(best[1].track_id)
            if len(t_l) < 20:
                rows["clips_without_track"].append(1.0)
                continue
            t_a = np.array(t_l)
            for label, series in (("centre_z", np.array(z_l)), ("height", np.array(h_l))):
                ok = np.isfinite(series)
                ds = measure_descent(t_a[ok], series[ok], baseline_s=1.0)
                rows[f"{label}_before_m"].append(ds.before_m)
                rows[f"{label}_after_m"].append(ds.after_m)
                rows[f"{label}_drop_m"].append(ds.drop_m)
                if math.isfinite(ds.descent_s):
                    rows[f"{label}_descent_s"].append(ds.descent_s)
            rows["one_id_share"].append(float(len(ids) == 1))
        out[name] = {
            k: round(float(np.median(v)), 3) if k != "clips_without_track" else len(v)
            for k, v in rows.items()
        }
        out[name]["clips"] = n_clips
    return out


# --------------------------------------------------------------------------- sparse sweep

SWEEP_HEIGHTS_M = (1.2, 1.7, 2.2)
SWEEP_TILTS_DEG = (0.0, 8.0, 15.0)
SWEEP_PERIODS_S = (0.055, 0.1)
SWEEP_LIE_S = 62.0


def sweep_scene(height_m: float, tilt_deg: float, period_s: float, seed: int) -> tuple[Any, Any]:
    """The sweep's recording: a fixed radar in the living room, a person who walks, sits on
    the sofa, gets up, walks, falls and lies still for ``SWEEP_LIE_S``; a cat and a medium
    dog wander the whole time; multipath ghosts, clutter and false alarms on.

    Returns ``(scene, marks)`` with the times ``fall_start``, ``impact``, ``sit`` (s).
    """
    from emfall.sim.home.standard_rooms import make_room
    from emfall.sim.people.person import Person
    from emfall.sim.people.script import Script
    from emfall.sim.people.subject import sample_subject
    from emfall.sim.pets.scripts import wandering_pet
    from emfall.sim.robot.platform import Platform
    from emfall.sim.scenes.scene import Scene

    cfg = sweep_config(height_m, tilt_deg, period_s)
    rng = np.random.default_rng(seed)
    room = make_room("living_room", np.random.default_rng([seed, 7]))
    subject = sample_subject(rng, f"sweep-{seed}")
    sofa = room.seat("sofa")
    seat_xy = sofa.usable_centre_xy_m
    sc = Script((1.0, 1.2), 0.0, subject=subject, seed=seed)
    sc.walk_to((3.8, 1.3)).walk_to((2.0, 3.3))
    t_sit = sc.duration_s
    sc.sit_down(seat_xy, 0.45, -np.pi / 2, kind="sofa").sit(8.0).stand_up()
    spot = np.array([2.6 + 0.3 * (seed % 3), 1.6 + 0.2 * (seed % 2)])
    sc.walk_to(spot).stand(1.5)
    t_fall = sc.duration_s
    sc.fall(("forward", "backward", "sideways", "collapse")[seed % 4])
    t_impact = sc.duration_s
    sc.lie(SWEEP_LIE_S, still=True)
    actors: list[Any] = [
        Person(0, subject, sc),
        wandering_pet(1, "cat", room, sc.duration_s, rng),
        wandering_pet(2, "medium_dog", room, sc.duration_s, rng),
    ]
    x, y, _ = room.radar_pose_xy_yaw
    lx, ly, _ = room.size_m
    yaw = float(np.arctan2(ly / 2 - y, lx / 2 - x))
    scene = Scene(
        name=f"sweep-{height_m}-{tilt_deg}-{period_s}",
        room=room,
        actors=tuple(actors),
        platform=Platform.fixed(cfg.radar.mount, x, y, yaw),
        duration_s=sc.duration_s,
        frame_period_s=period_s,
        radar=cfg.sim.radar,
    )
    return scene, {"sit": t_sit, "fall_start": t_fall, "impact": t_impact}


def sweep_config(height_m: float, tilt_deg: float, period_s: float) -> EmfallConfig:
    """The default configuration with the sweep cell's radar (fall inference off)."""
    return load_config_dict(
        {
            "radar": {
                "frame_period_s": period_s,
                "mount": {"height_m": height_m, "elevation_tilt_deg": tilt_deg},
            },
            "inference": {"enabled": False},
        }
    )


def _simulate_truth(scene: Any, seed: int) -> list[tuple[RadarFrame, float, list[dict[str, Any]]]]:
    """Frames with the people's truth in the pipeline's world (floor under the mount)."""
    from emfall.sim.scenes.scene import SceneSimulator

    out = []
    T_inv = None
    for sf, _odom, T_WS in SceneSimulator(scene, seed=seed).steps():
        if T_inv is None:
            T_inv = invert_transform(sf.truth.robot.T_WR)
        S_inv = invert_transform(T_WS)
        people = []
        for o in sf.truth.objects:
            if o.kind != "person":
                continue
            c_s = transform_points(S_inv, o.centre)
            az = math.degrees(math.atan2(c_s[0], c_s[1]))
            rng_m = float(np.hypot(c_s[0], c_s[1]))
            in_view = (
                abs(az) <= IN_VIEW_AZ_DEG and IN_VIEW_RANGE_M[0] <= rng_m <= IN_VIEW_RANGE_M[1]
            )
            c_w = transform_points(T_inv, o.centre)
            lying = (
                o.activity in ("lie", "lie_floor")
                or (o.fall_phase in ("impact", "post_fall") and o.top_z < 0.7)
                or o.top_z < 0.6
            )
            people.append(
                {
                    "id": o.object_id,
                    "xy": c_w[:2],
                    "heading": o.heading_rad + math.atan2(T_inv[1, 0], T_inv[0, 0]),
                    "lying": lying,
                    "in_view": in_view,
                    "activity": o.activity,
                }
            )
        out.append((sf.frame, sf.truth.timestamp_s, people))
    return out


def _posture(p: dict[str, Any]) -> str:
    if p["lying"]:
        return "lying"
    if p["activity"] in ("sit", "sit_down", "stand_up"):
        return "seated"
    return "upright"


def sweep_cell(
    cfg: EmfallConfig,
    recording: list[tuple[RadarFrame, float, list[dict[str, Any]]]],
    marks: dict[str, float],
    level: str,
    seed: int,
) -> dict[str, Any]:
    """Run perception over one (thinned) recording and score it (see ``sweep``)."""
    from emfall.eval.sparse import SPARSE_LEVELS, thin_frame

    spec = SPARSE_LEVELS.get(level)
    rng = np.random.default_rng([seed, 91])
    pipe = Pipeline.from_config(cfg)
    period = cfg.radar.frame_period_s
    first_view: float | None = None
    first_human: float | None = None
    cover: dict[str, list[int]] = defaultdict(lambda: [0, 0])
    track_frames: dict[int, int] = defaultdict(int)
    track_match: dict[int, int] = defaultdict(int)
    pre_fall_ids: dict[int, int] = defaultdict(int)
    lie_ids: dict[int, int] = defaultdict(int)
    life: list[tuple[float, dict[int, Track]]] = []
    points = 0
    empty = 0
    for frame, t, people in recording:
        if spec is not None:
            frame, _ = thin_frame(frame, rng, spec)
        n = int(frame.points.shape[0])
        points += n
        empty += n == 0
        res = pipe.step(frame)
        hum = [tr for tr in res.tracks if tr.is_human and tr.status in ("confirmed", "coasting")]
        p = people[0]
        match = [tr for tr in hum if _dist(p, tr) <= MATCH_M]
        for tr in hum:
            track_frames[tr.track_id] += 1
            if any(_dist(q, tr) <= MATCH_M for q in people):
                track_match[tr.track_id] += 1
        if p["in_view"]:
            if first_view is None:
                first_view = t
            if match and first_human is None:
                first_human = t
            if t - first_view >= GRACE_S:
                c = cover[_posture(p)]
                c[0] += bool(match)
                c[1] += 1
        if marks["fall_start"] - 1.0 <= t < marks["fall_start"]:
            for tr in match:
                pre_fall_ids[tr.track_id] += 1
        if marks["impact"] + 1.0 <= t <= marks["impact"] + 2.0:
            for tr in hum:
                if _dist(p, tr) <= 1.0:
                    lie_ids[tr.track_id] += 1
        if marks["impact"] + 1.0 <= t <= marks["impact"] + 61.0:
            life.append((t, {tr.track_id: tr for tr in res.tracks}))
    kept = False
    same_id = False
    if lie_ids:
        tid = max(lie_ids, key=lambda k: lie_ids[k])
        kept = all(
            tid in trs and trs[tid].status != "deleted" and trs[tid].is_human for _, trs in life
        )
        same_id = bool(pre_fall_ids) and max(pre_fall_ids, key=lambda k: pre_fall_ids[k]) == tid
    minutes = len(recording) * period / 60.0
    false_ids = [tid for tid, k in track_frames.items() if track_match[tid] < 0.5 * k]
    tot_hit = sum(c[0] for c in cover.values())
    tot = sum(c[1] for c in cover.values())
    return {
        "points_per_frame": round(points / max(1, len(recording)), 2),
        "empty_share": round(empty / max(1, len(recording)), 3),
        "time_to_first_human_s": None
        if first_human is None or first_view is None
        else round(first_human - first_view, 2),
        "human_cover_share": round(tot_hit / tot, 4) if tot else None,
        **{
            f"human_cover_{k}": round(v[0] / v[1], 4) if v[1] else None
            for k, v in sorted(cover.items())
        },
        "fall_lie_kept": kept,
        "fall_same_id": same_id and kept,
        "false_human_tracks": len(false_ids),
        "false_human_per_min": round(len(false_ids) / minutes, 3),
    }


def sweep(quick: bool, seed: int = 3) -> dict[str, Any]:
    """The sparse-cloud and mount sweep (issue 9 round 3, item 1).

    Cells: fixed radar height × down-tilt × frame period; per cell one recording
    (``sweep_scene``) run as simulated and thinned (``emfall.eval.sparse.SPARSE_LEVELS``).
    Per cell and level: ``time_to_first_human_s`` (person first in view → first confirmed
    human track within 0.5 m), ``human_cover_share`` (share of in-view person frames after
    a 1 s grace with such a track, also per posture), ``fall_lie_kept`` (the human track
    matched within 1 m 1–2 s after the impact stays, human, for 60 s), ``fall_same_id``
    (and it is the track the person had before the fall), ``false_human_per_min`` (human
    tracks matching no person in at least half of their human frames: pets, ghosts, clutter).
    """
    if quick:
        cells = [(1.2, 0.0, 0.1), (2.2, 15.0, 0.055), (1.7, 8.0, 0.1), (2.2, 0.0, 0.1)]
    else:
        cells = [
            (h, a, p) for h in SWEEP_HEIGHTS_M for a in SWEEP_TILTS_DEG for p in SWEEP_PERIODS_S
        ]
    levels = ("sim", "1-5", "1-2")
    rows = []
    for i, (h, a, p) in enumerate(cells):
        scene, marks = sweep_scene(h, a, p, seed + i)
        recording = _simulate_truth(scene, seed + i)
        cfg = sweep_config(h, a, p)
        for level in levels:
            row = {"height_m": h, "tilt_deg": a, "frame_period_s": p, "level": level}
            row.update(sweep_cell(cfg, recording, marks, level, seed + i))
            rows.append(row)
    summary: dict[str, Any] = {}
    for level in levels:
        sel = [r for r in rows if r["level"] == level]
        ttf = [r["time_to_first_human_s"] for r in sel]
        found = [v for v in ttf if v is not None]
        summary[level] = {
            "cells": len(sel),
            "never_human_cells": sum(v is None for v in ttf),
            "time_to_first_human_s_p50": round(float(np.median(found)), 2) if found else None,
            "time_to_first_human_s_max": round(max(found), 2) if found else None,
            "human_cover_share_mean": round(
                float(np.mean([r["human_cover_share"] or 0.0 for r in sel])), 4
            ),
            "human_cover_lying_mean": round(
                float(np.mean([r.get("human_cover_lying") or 0.0 for r in sel])), 4
            ),
            "fall_lie_kept_share": round(float(np.mean([r["fall_lie_kept"] for r in sel])), 3),
            "fall_same_id_share": round(float(np.mean([r["fall_same_id"] for r in sel])), 3),
            "false_human_per_min_mean": round(
                float(np.mean([r["false_human_per_min"] for r in sel])), 3
            ),
            "points_per_frame_mean": round(float(np.mean([r["points_per_frame"] for r in sel])), 2),
        }
    return {"sweep_summary": summary, "sweep_cells": rows}


# --------------------------------------------------------------------------- main


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="fewer scenes and frames")
    ap.add_argument("--skip-quality", action="store_true")
    ap.add_argument("--skip-speed", action="store_true")
    ap.add_argument("--skip-table-e", action="store_true")
    ap.add_argument("--skip-sweep", action="store_true")
    ap.add_argument(
        "--sweep-only", action="store_true", help="only the sparse-cloud and mount sweep"
    )
    ap.add_argument("--families", default="S1,S2,S3,S4,S5,S6,S7,S8")
    ap.add_argument("--duration", type=float, default=40.0, help="seconds per quality scene")
    ap.add_argument("--seeds", type=int, default=1, help="scenes per family and setting")
    args = ap.parse_args(argv)
    fams = args.families.split(",")
    out: dict[str, Any] = {}
    if args.sweep_only:
        out.update(sweep(args.quick))
        json.dump(out, sys.stdout, indent=1, default=float)
        print()
        return 0
    if not args.skip_speed:
        out.update(speed(args.quick))
    gpath = REAL / "ti_tb470" / "fHistScene4_3d_0001.bin"
    if gpath.is_file():
        out.update(gtrack(gpath))
    if not args.skip_quality:
        out.update(quality(fams[:2] if args.quick else fams, args.duration, args.seeds))
        out.update(stillness(fams[:2] if args.quick else fams))
    if not args.skip_sweep:
        out.update(sweep(args.quick))
    if not args.skip_table_e:
        out["table_e"] = table_e(2 if args.quick else 6)
    json.dump(out, sys.stdout, indent=1, default=float)
    print()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
