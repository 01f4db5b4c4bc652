"""The demo scene end to end: simulator → ``Pipeline`` (perception + fall inference), with
the robot following the person in closed loop (``emfall.closed_loop``).

A living room, a person who walks, sits on the sofa, gets up, walks on, falls and lies still,
and a cat wandering about (jumping on and off the furniture). The radar (the
``[radar.mount]`` of the config) rides on the robot, which follows what perception tracks
(``FollowController``: subgoal behind the person, speed cap, planner on the room's map) and,
after the fall, goes to a viewpoint that sees the floor there (active verification).
``robot=False`` parks the robot where it starts (the fixed-radar demo of earlier sessions).
``run_demo`` prints a timeline of what the pipeline and the robot concluded (tracks
confirmed, non-human tracks rejected, tentative tracks discarded, the robot's verification,
the fall, the long lie), writes an MCAP and a PNG of the person's height over time with the
marks (and, on the robot, the robot–person distance).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from emfall.config import EmfallConfig
from emfall.sim.scenes.export import write_mount_tf, write_odometry_with_tf
from emfall.types import FallEvent, Track

__all__ = ["DemoResult", "build_demo_scene", "run_demo"]

ProgressFn = Callable[[Iterable[Any], int], Iterable[Any]]


def build_demo_scene(
    config: EmfallConfig, *, seed: int, lie_s: float = 75.0, robot: bool = False
) -> Any:
    """The demo's ``Scene`` (``emfall.sim``).

    ``robot=False``: the radar on a parked robot (a fixed platform). ``robot=True``: a
    platform in command mode at the same start pose, for a controller to drive (the scene
    has no controller yet; ``run_demo`` adds the closed loop).
    """
    from emfall.sim.home.standard_rooms import make_room
    from emfall.sim.people.person import Person
    from emfall.sim.people.script import Script
    from emfall.sim.people.subject import sample_subject
    from emfall.sim.pets.scripts import wandering_pet
    from emfall.sim.robot.platform import Platform
    from emfall.sim.scenes.scene import Scene
    from emfall.sim.scenes.sequences import facing_into_room

    rng = np.random.default_rng(seed)
    room = make_room("living_room", np.random.default_rng([seed, 7]))
    subject = sample_subject(np.random.default_rng(seed), "demo")
    script = Script(np.array([1.6, 1.0]), 0.5, subject=subject, seed=int(rng.integers(2**31)))
    sofa = next(b for b in room.furniture if b.kind == "sofa")
    script.walk_to(sofa.usable_centre_xy_m - np.array([0.0, 0.7]))
    script.sit_down(
        sofa.usable_centre_xy_m, float(sofa.surface_z_m or 0.45), facing_into_room(room, sofa)
    )
    script.sit(4.0).stand_up()
    script.walk_to(np.array([3.9, 1.7])).stand(1.5)
    script.fall("forward").lie(lie_s, still=True)
    person = Person(0, subject, script)
    cat = wandering_pet(1, "cat", room, script.duration_s, rng)
    x, y, yaw = room.radar_pose_xy_yaw
    if robot:
        platform = Platform(
            config.radar.mount,
            x_m=x,
            y_m=y,
            yaw_rad=yaw,
            mode="command",
            rng=np.random.default_rng([seed, 3]),
        )
    else:
        platform = Platform.fixed(config.radar.mount, x, y, yaw)
    return Scene(
        name="demo",
        room=room,
        actors=(person, cat),
        platform=platform,
        duration_s=script.duration_s - 0.1,
        frame_period_s=config.radar.frame_period_s,
        radar=config.sim.radar,
        camera_visible=True,
        meta={"scene": "demo", "room": room.name, "robot": robot},
    )


@dataclass(slots=True)
class DemoResult:
    """What the demo saw, for the printout, the picture and tests."""

    timeline: list[tuple[float, str]] = field(default_factory=list)
    events: list[FallEvent] = field(default_factory=list)
    t: list[float] = field(default_factory=list)
    truth_height: list[float] = field(default_factory=list)
    person_point_t: list[float] = field(default_factory=list)
    person_point_z: list[float] = field(default_factory=list)
    t_impact_s: float = float("nan")
    frames: int = 0
    elapsed_s: float = 0.0
    mcap: Path | None = None
    png: Path | None = None
    topics_missing: list[str] = field(default_factory=list)
    #: Whether the robot followed (``False``: parked, the fixed-radar demo).
    robot: bool = False
    #: Per frame: true robot–person distance (m) and the controller's mode (robot only).
    robot_person_m: list[float] = field(default_factory=list)
    modes: list[str] = field(default_factory=list)
    robot_travelled_m: float = 0.0


def _nearest_truth(tr: Track, objects: Any) -> str:
    best, kind = 1e9, "nothing"
    for o in objects:
        d = float(np.hypot(*(np.asarray(o.centre[:2]) - tr.state[:2])))
        if d < best:
            best, kind = d, o.kind
    return kind if best < 1.0 else "clutter or a ghost"


class _Observer:
    """Turns each frame's pipeline result into the demo's timeline, series and recording."""

    def __init__(self, res: DemoResult, recorder: Any, mount: Any) -> None:
        self.res = res
        self.recorder = recorder
        self.mount = mount
        self.seen: dict[int, str] = {}
        self.tentative: dict[int, float] = {}
        self.mode = ""
        self.followed = False
        self.last_xy: Any = None

    def __call__(self, sim_frame: Any, odom: Any, result: Any, control: Any = None) -> None:
        res = self.res
        frame = sim_frame.frame
        t = float(frame.timestamp_s)
        res.frames += 1
        person = next(o for o in sim_frame.truth.objects if o.object_id == 0)
        res.t.append(t)
        res.truth_height.append(float(person.top_z))
        if person.fall_phase == "impact" and res.t_impact_s != res.t_impact_s:
            res.t_impact_s = t
        if res.robot:
            xy = np.asarray(sim_frame.truth.robot.T_WR[:2, 3], dtype=np.float64)
            res.robot_person_m.append(float(np.hypot(*(np.asarray(person.centre[:2]) - xy))))
            if self.last_xy is not None:
                res.robot_travelled_m += float(np.hypot(*(xy - self.last_xy)))
            self.last_xy = xy
            if control is not None:
                self._robot_timeline(t, control)
            res.modes.append(self.mode)
        self._tracks(t, result, sim_frame, person)
        self._events(t, result)
        rec = self.recorder
        if rec is not None:
            if res.frames == 1:
                write_mount_tf(rec, t, self.mount)
            rec.write_frame(frame)
            write_odometry_with_tf(rec, odom if odom.timestamp_s == t else _at(odom, t))
            if not res.topics_missing:
                rec.write_emfall_tracks(t, result.tracks)
                rec.write_fall_events(t, result.events)

    def _robot_timeline(self, t: float, out: Any) -> None:
        mode, before = str(out.mode), self.mode
        self.mode = mode
        text = None
        if mode == "follow" and not self.followed:
            self.followed = True
            text = f"robot follows track {out.leader_id} (d behind it, never closer than rho)"
        elif mode == "verify" and before != "verify":
            gx, gy = (0.0, 0.0) if out.goal_xy is None else (float(v) for v in out.goal_xy)
            text = f"robot verifies: to the viewpoint ({gx:.1f}, {gy:.1f}) m, facing the floor"
        elif before == "verify" and mode != "verify":
            text = f"robot ends verification (now: {mode})"
        if text is not None:
            self.res.timeline.append((t, text))

    def _tracks(self, t: float, result: Any, sim_frame: Any, person: Any) -> None:
        res = self.res
        ids_now = set()
        for tr in result.tracks:
            ids_now.add(tr.track_id)
            if tr.status == "tentative":
                self.tentative.setdefault(tr.track_id, t)
            elif tr.status == "confirmed":
                verdict = "human" if tr.is_human else "not human: rejected"
                if self.seen.get(tr.track_id) != verdict:
                    what = _nearest_truth(tr, sim_frame.truth.objects)
                    how = "confirmed" if tr.track_id not in self.seen else "now"
                    res.timeline.append((t, f"track {tr.track_id} {how} {verdict} (truth: {what})"))
                    self.seen[tr.track_id] = verdict
            if tr.is_human and tr.points.shape[0]:
                d = float(np.hypot(*(np.asarray(person.centre[:2]) - tr.state[:2])))
                if d < 1.0:
                    res.person_point_t += [t] * int(tr.points.shape[0])
                    res.person_point_z += [float(z) for z in tr.points["z"]]
        for tid in [k for k in self.tentative if k not in ids_now]:
            if tid not in self.seen:
                res.timeline.append(
                    (t, f"tentative track {tid} discarded (ghost / clutter filter)")
                )
            del self.tentative[tid]

    def _events(self, t: float, result: Any) -> None:
        res = self.res
        for ev in result.events:
            res.events.append(ev)
            x, y = float(ev.position[0]), float(ev.position[1])
            if ev.kind == "fall":
                res.timeline.append(
                    (
                        t,
                        f"FALL of track {ev.track_id} at ({x:.1f}, {y:.1f}) m: drop at "
                        f"t = {ev.t_drop_s:.1f} s, confirmed t = {ev.t_confirmed_s:.1f} s "
                        f"(H_avg {ev.evidence['H_avg']:.2f} m, "
                        f"W_max {ev.evidence['W_max']:.2f} m, R_h {ev.evidence['R_h']:.2f}, "
                        f"p_drop {ev.evidence['p_drop']:.2f})",
                    )
                )
            else:
                res.timeline.append(
                    (
                        t,
                        f"LONG LIE of track {ev.track_id}: down "
                        f"{ev.evidence['down_s']:.0f} s (track "
                        f"{'still tracked' if ev.evidence['tracked'] else 'lost; alarm kept'})",
                    )
                )


def run_demo(
    config: EmfallConfig,
    out_dir: Path | None,
    *,
    seed: int = 1,
    lie_s: float = 75.0,
    robot: bool = True,
    progress: ProgressFn | None = None,
) -> DemoResult:
    """Simulate the demo scene, run the pipeline (and, with ``robot``, the follower in closed
    loop), write ``demo.mcap`` and ``demo.png`` into ``out_dir`` (``None``: nothing written)."""
    import dataclasses

    from emfall.closed_loop import TrackFollowingHook
    from emfall.pipeline import Pipeline
    from emfall.sim.scenes.scene import SceneSimulator

    scene = build_demo_scene(config, seed=seed, lie_s=lie_s, robot=robot)
    pipe = Pipeline.from_config(config)
    res = DemoResult(robot=robot)
    recorder: Any = None
    if out_dir is not None:
        from emfall.io.recording import McapRecorder

        res.mcap = out_dir / "demo.mcap"
        recorder = McapRecorder(res.mcap)
        recorder.open()
        for name in ("write_emfall_tracks", "write_fall_events"):
            if not hasattr(recorder, name):
                res.topics_missing.append(name)
    observe = _Observer(res, recorder, scene.platform.mount)
    if robot:
        hook = TrackFollowingHook(config, scene.room, pipeline=pipe, observer=observe)
        scene = dataclasses.replace(scene, controller=hook)
    sim = SceneSimulator(scene, seed=seed)
    started = time.perf_counter()
    steps: Iterable[Any] = sim.steps()
    if progress is not None:
        steps = progress(steps, scene.num_frames)
    try:
        for sim_frame, odom, _pose in steps:
            if not robot:  # on the robot the closed-loop hook steps the pipeline
                observe(sim_frame, odom, pipe.step(sim_frame.frame, odom))
    finally:
        if recorder is not None:
            recorder.close()
    res.elapsed_s = time.perf_counter() - started
    res.timeline.sort(key=lambda e: e[0])
    if out_dir is not None:
        res.png = plot_demo(res, out_dir / "demo.png")
    return res


def _at(state: Any, t: float) -> Any:
    from emfall.types import RobotState

    return RobotState(t, state.T_WR, state.vx, state.vy, state.wz)


def plot_demo(res: DemoResult, path: Path) -> Path:
    """The person's height over time with the drop, confirmation and long-lie marks."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if res.robot and res.robot_person_m:
        fig, (ax, ax2) = plt.subplots(
            2, 1, figsize=(10, 5.5), dpi=110, sharex=True, height_ratios=(3, 1.3)
        )
        ax2.plot(res.t, res.robot_person_m, color="tab:green", lw=1.2)
        ax2.set_ylabel("robot–person (m)")
        ax2.set_xlabel("time (s)")
        verify = np.array([m == "verify" for m in res.modes])
        if verify.any():
            ax2.fill_between(
                res.t, 0, 1, where=verify, transform=ax2.get_xaxis_transform(), color="tab:red",
                alpha=0.12, label="robot verifying",
            )  # fmt: skip
            ax2.legend(loc="upper right", fontsize=7)
    else:
        fig, ax = plt.subplots(figsize=(10, 4), dpi=110)
    ax.plot(res.t, res.truth_height, color="0.6", lw=1.5, label="truth: top of head (m)")
    ax.scatter(
        res.person_point_t,
        res.person_point_z,
        s=4,
        color="tab:blue",
        label="radar points of the person's track (m)",
    )
    if res.t_impact_s == res.t_impact_s:
        ax.axvline(res.t_impact_s, color="k", ls=":", label="truth: impact")
    for ev in res.events:
        if ev.kind == "fall":
            ax.axvline(ev.t_drop_s, color="tab:orange", ls="--", label="drop (t_f)")
            ax.axvline(ev.t_confirmed_s, color="tab:red", lw=2, label="fall confirmed")
        else:
            ax.axvline(ev.t_confirmed_s, color="tab:purple", lw=2, label="long lie")
    if not (res.robot and res.robot_person_m):
        ax.set_xlabel("time (s)")
    ax.set_ylabel("height above the floor (m)")
    ax.set_ylim(-0.1, 2.4)
    where = "radar on the following robot" if res.robot else "radar on a parked robot"
    ax.set_title(f"emfall demo: simulator → perception → fall inference ({where})")
    ax.legend(loc="upper right", fontsize=7)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path
