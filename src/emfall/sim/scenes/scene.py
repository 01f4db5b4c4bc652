"""Scene composition: a room, actors and a radar platform, stepped frame by frame.

Per frame the composer asks the platform where the radar is (``T_WS``, with gait bob) and how
fast it moves, asks every actor (people, pets) for its scattering centres and truth, and hands
the scatterers to the room's ``RadarSensorSim`` (occlusion, ghosts, clutter, false alarms,
detection). Output is the same ``RadarFrame`` a real radar gives, plus ``FrameTruth`` and
per-point labels. A controller hook runs after each frame so a following controller can drive
the platform in closed loop through ``Platform.command_velocity``.
"""

from __future__ import annotations

import copy
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from emfall.config import SimRadarConfig
from emfall.sim.home.room import Room
from emfall.sim.radar.scatterers import Scatterers
from emfall.sim.radar.sensor import RadarSensorSim
from emfall.sim.robot.platform import Platform
from emfall.sim.scenes.truth import FrameTruth, ObjectTruth, SimFrame
from emfall.types import RadarFrame, RobotState

__all__ = ["Actor", "Controller", "Scene", "SceneRun", "SceneSimulator"]


class Actor(Protocol):
    """Anything that moves in a scene: a ``emfall.sim.people.person.Person`` or a
    ``emfall.sim.pets.pet.Pet``."""

    @property
    def object_id(self) -> int: ...

    def truth(self, t_s: float) -> ObjectTruth: ...

    def scatterers(
        self,
        t_s: float,
        radar_position_w: NDArray[np.float64],
        rng: np.random.Generator,
    ) -> Scatterers: ...


#: Called after every frame with the platform and the frame's truth (closed-loop control).
Controller = Callable[[Platform, SimFrame], None]


@dataclass(frozen=True, slots=True, eq=False)
class Scene:
    """Everything needed to simulate one recording.

    Attributes
    ----------
    name
        Free text, e.g. ``"S5"`` or a sequence id.
    room
        The furnished room (world frame {W}).
    actors
        People and pets; the first person is the "main subject" of datasets.
    platform
        The radar carrier (fixed stand or robot).
    duration_s
        Length of the recording (s).
    frame_period_s
        Radar frame period (s), 0.055 for the ISK people-tracking chirp.
    radar
        Radar model settings.
    camera_visible
        False in low-visibility scenes (radar physics is unchanged).
    meta
        Free-form description written next to results.
    """

    name: str
    room: Room
    actors: tuple[Actor, ...]
    platform: Platform
    duration_s: float
    frame_period_s: float = 0.055
    radar: SimRadarConfig = field(default_factory=SimRadarConfig)
    camera_visible: bool = True
    controller: Controller | None = None
    meta: dict[str, Any] = field(default_factory=dict)

    @property
    def num_frames(self) -> int:
        """Frames in the recording."""
        return int(np.floor(self.duration_s / self.frame_period_s + 1e-9))


@dataclass(slots=True)
class SceneRun:
    """Everything a simulated recording produced, frame by frame."""

    frames: list[SimFrame]
    odometry: list[RobotState]
    sensor_poses: list[NDArray[np.float64]]


#: Frames whose actor poses ``SceneSimulator`` evaluates in one batch (``prefetch``).
PREFETCH_FRAMES = 256


class SceneSimulator:
    """Steps a ``Scene``; deterministic for a given seed.

    Every run (``run``, ``steps``, iteration) starts from the seed and from a copy of the
    scene's platform, so running the same simulator twice gives the same frames.

    Parameters
    ----------
    scene
        What to simulate.
    seed
        Seed of every random draw (sensor noise and fluctuation, scatterer sampling).
    multipath, clutter, false_alarms
        Switch effects off for tests and ablations.
    """

    def __init__(
        self,
        scene: Scene,
        *,
        seed: int,
        multipath: bool = True,
        clutter: bool = True,
        false_alarms: bool = True,
    ) -> None:
        self.scene = scene
        self._sensor_seed, self._actor_seed = np.random.SeedSequence(seed).spawn(2)
        self.sensor = RadarSensorSim(
            scene.room,
            scene.radar,
            rng=np.random.default_rng(self._sensor_seed),
            multipath=multipath,
            clutter=clutter,
            false_alarms=false_alarms,
        )

    def __iter__(self) -> Iterator[SimFrame]:
        """Frames in order (``steps`` also yields the odometry and the true sensor pose)."""
        for frame, _odom, _pose in self.steps():
            yield frame

    def steps(self) -> Iterator[tuple[SimFrame, RobotState, NDArray[np.float64]]]:
        """Per frame: the simulated frame, the odometry reading and the true sensor pose.

        The platform integrates its motion as it goes, so each run drives a copy of the
        scene's platform (the one handed to the controller), and the sensor's and the actors'
        random generators restart from the seed: a scene can be simulated again.
        """
        scene = self.scene
        platform = copy.deepcopy(scene.platform)
        self.sensor.rng = np.random.default_rng(self._sensor_seed)
        actor_rng = np.random.default_rng(self._actor_seed)
        dt = scene.frame_period_s
        ahead = [a.prefetch for a in scene.actors if hasattr(a, "prefetch")]
        for k in range(scene.num_frames):
            t = k * dt
            if ahead and k % PREFETCH_FRAMES == 0:
                times = np.array(
                    [i * dt for i in range(k, min(k + PREFETCH_FRAMES, scene.num_frames))]
                )
                for prefetch in ahead:
                    prefetch(times)
            platform.advance_to(t)
            T_WS = platform.T_WS()
            v_sensor = platform.sensor_velocity_w()
            radar_pos = T_WS[:3, 3]
            scat = Scatterers.concat([a.scatterers(t, radar_pos, actor_rng) for a in scene.actors])
            seen = self.sensor.frame(t, T_WS, v_sensor, scat)
            frame = RadarFrame(
                frame_number=k,
                timestamp_s=t,
                points=seen.points,
                presence=int(seen.in_view),
                frame_period_s=dt,
            )
            truth = FrameTruth(
                timestamp_s=t,
                objects=tuple(a.truth(t) for a in scene.actors),
                robot=platform.state(),
                camera_visible=scene.camera_visible,
            )
            sim_frame = SimFrame(frame, truth, seen.labels)
            yield sim_frame, platform.odometry(), T_WS
            if scene.controller is not None:
                scene.controller(platform, sim_frame)
            platform.step(dt)

    def run(self) -> SceneRun:
        """Simulate the whole scene."""
        frames: list[SimFrame] = []
        odom: list[RobotState] = []
        poses: list[NDArray[np.float64]] = []
        for f, o, p in self.steps():
            frames.append(f)
            odom.append(o)
            poses.append(p)
        return SceneRun(frames, odom, poses)
