"""Where ``emfall run`` gets its frames: a live radar, the simulator, or a recording.

``open_source("sim:S5" | "serial:/dev/ttyUSB0[,/dev/ttyUSB1]" | "replay:FILE", ...)`` gives a
:class:`FrameSource`: iterate it for :class:`SourceItem` s (frame, odometry if any, whether a
new scene started), call ``stop()`` from any thread to end the iteration, ``close()`` to
release the device (``sensorStop`` on a radar).

Sources are paced at ``speed`` × real time (``speed=0``: as fast as possible) by an absolute
schedule; a live radar paces itself. The simulator chains scenes of ``sim_scene_s`` seconds
(seeds ``seed``, ``seed+1``, ...) with continuous timestamps, so ``--duration`` can run for a
simulated day.
"""

from __future__ import annotations

import dataclasses
import logging
import re
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

from emfall.config import EmfallConfig
from emfall.errors import ConfigError
from emfall.types import RadarFrame, RobotState

__all__ = [
    "FrameSource",
    "ReplayFrameSource",
    "SerialFrameSource",
    "SimFrameSource",
    "SourceItem",
    "open_source",
]

log = logging.getLogger(__name__)


@dataclass(frozen=True, slots=True, eq=False)
class SourceItem:
    """One frame as it left the source."""

    frame: RadarFrame
    #: Odometry at the frame (simulated robot), ``None`` for a fixed radar.
    robot_state: RobotState | None = None
    #: True on the first frame of a new scene or recording (the pipeline is reset).
    new_scene: bool = False
    #: ``time.perf_counter()`` when the frame was handed over (latency reference).
    t_in: float = 0.0


class FrameSource(Protocol):
    """What the runtime loop reads."""

    #: ``"sim"``, ``"serial"`` or ``"replay"``.
    kind: str

    def __iter__(self) -> Iterator[SourceItem]: ...

    def stop(self) -> None:
        """End the iteration soon (thread-safe)."""
        ...

    def close(self) -> None:
        """Release the device or file."""
        ...


class _Pacer:
    """Releases source time ``t`` at ``start + t / speed`` on the monotonic clock."""

    def __init__(self, speed: float, stop: threading.Event) -> None:
        self.speed = speed
        self.stop = stop
        self.start: float | None = None

    def wait(self, t_s: float) -> None:
        if self.speed <= 0:
            return
        now = time.monotonic()
        if self.start is None:
            self.start = now - t_s / self.speed
        delay = self.start + t_s / self.speed - now
        if delay > 0:
            self.stop.wait(delay)


class SimFrameSource:
    """The simulator: chained scenes of family ``scenario``.

    Parameters
    ----------
    scenario
        ``"S1"`` … ``"S8"``.
    config
        The whole config (radar, simulator, ``[runtime]`` scene length and fall chance).
    robot
        ``True``: the radar rides on a robot that follows the person (odometry given);
        ``False``: a fixed radar.
    seed, speed, duration_s
        First scene's seed; pacing; total source seconds (0 = endless).
    """

    kind = "sim"

    def __init__(
        self,
        scenario: str,
        config: EmfallConfig,
        *,
        robot: bool,
        seed: int,
        speed: float,
        duration_s: float = 0.0,
    ) -> None:
        from emfall.sim.scenes.scenarios import scene_family

        scene_family(scenario)  # raises on an unknown family
        self.scenario = scenario
        self.config = config
        self.robot = robot
        self.seed = seed
        self.duration_s = duration_s
        self._stop = threading.Event()
        self._pacer = _Pacer(speed, self._stop)
        #: Seed, start time (s) and ``Scene.meta`` (the person's scripted activities, e.g.
        #: the fall's impact time) of each scene simulated so far.
        self.scenes: list[tuple[int, float, dict[str, Any]]] = []

    def __iter__(self) -> Iterator[SourceItem]:
        from emfall.sim.scenes.free_scene import build_free_scene
        from emfall.sim.scenes.scene import SceneSimulator

        rt = self.config.runtime
        k = 0
        frame_number = 0
        t_offset = 0.0
        while not self._stop.is_set():
            scene_s = rt.sim_scene_s
            if self.duration_s > 0:
                scene_s = min(scene_s, self.duration_s - t_offset)
                if scene_s < 1.0:
                    return
            seed = self.seed + k
            scene = build_free_scene(
                self.scenario,
                duration_s=scene_s,
                seed=seed,
                config=self.config,
                fixed_radar=not self.robot,
                fall_probability=rt.sim_fall_probability,
            )
            self.scenes.append((seed, t_offset, scene.meta))
            log.info(
                "simulated scene %s seed %d starts at t = %.1f s", self.scenario, seed, t_offset
            )
            first = True
            last_t = t_offset
            for sim_frame, odom, _pose in SceneSimulator(scene, seed=seed).steps():
                if self._stop.is_set():
                    return
                t = t_offset + sim_frame.frame.timestamp_s
                frame = dataclasses.replace(
                    sim_frame.frame, frame_number=frame_number, timestamp_s=t
                )
                state = (
                    dataclasses.replace(odom, timestamp_s=t_offset + odom.timestamp_s)
                    if self.robot
                    else None
                )
                self._pacer.wait(t)
                yield SourceItem(frame, state, new_scene=first, t_in=time.perf_counter())
                first = False
                frame_number += 1
                last_t = t
            t_offset = last_t + scene.frame_period_s
            k += 1

    def stop(self) -> None:
        self._stop.set()

    def close(self) -> None:
        self._stop.set()


class ReplayFrameSource:
    """A recording (MCAP, raw TI UART capture, gtrack CSV) replayed at ``speed``."""

    kind = "replay"

    def __init__(
        self,
        path: Path,
        *,
        speed: float,
        duration_s: float = 0.0,
        default_period_s: float | None = None,
    ) -> None:
        from emfall.io.replay import ReplaySource

        self.path = path
        # FileFormatError on a bad file, before any work; raw 3D People Tracking captures are
        # timed with the config's frame period
        self._replay = ReplaySource(path, default_period_s=default_period_s)
        self.duration_s = duration_s
        self._stop = threading.Event()
        self._pacer = _Pacer(speed, self._stop)

    def __iter__(self) -> Iterator[SourceItem]:
        first = True
        t0: float | None = None
        for frame in self._replay:
            if self._stop.is_set():
                return
            t0 = frame.timestamp_s if t0 is None else t0
            if self.duration_s > 0 and frame.timestamp_s - t0 > self.duration_s:
                return
            self._pacer.wait(frame.timestamp_s - t0)
            yield SourceItem(frame, None, new_scene=first, t_in=time.perf_counter())
            first = False

    def stop(self) -> None:
        self._stop.set()

    def close(self) -> None:
        self._stop.set()


def _next_port(path: str) -> str:
    """``/dev/ttyUSB0`` → ``/dev/ttyUSB1`` (the TI EVM's data port follows its CLI port)."""
    m = re.fullmatch(r"(.*?)(\d+)", path)
    if m is None:
        raise ConfigError(
            f"source serial:{path}: cannot guess the data port; give both as "
            "serial:CLI_PORT,DATA_PORT"
        )
    return f"{m.group(1)}{int(m.group(2)) + 1}"


class SerialFrameSource:
    """A live TI radar: ``serial:CLI_PORT[,DATA_PORT]`` (configured with ``cfg`` if given).

    ``close()`` sends ``sensorStop`` and closes both ports.
    """

    kind = "serial"

    def __init__(
        self, spec: str, config: EmfallConfig, *, cfg: str | None = None, duration_s: float = 0.0
    ) -> None:
        from emfall.io.serial import SerialRadar
        from emfall.io.ticfg import load_ti_cfg

        ports = [p for p in spec.split(",") if p]
        if not ports or len(ports) > 2:
            raise ConfigError(f"source serial:{spec}: expected serial:CLI_PORT[,DATA_PORT]")
        cli = ports[0]
        data = ports[1] if len(ports) == 2 else (config.serial.data_port or _next_port(cli))
        ti_cfg = load_ti_cfg(cfg) if cfg else None
        self.radar = SerialRadar(cli, data, cfg=ti_cfg, serial_config=config.serial)
        self.duration_s = duration_s
        self._timer: threading.Timer | None = None

    def __iter__(self) -> Iterator[SourceItem]:
        self.radar.connect()
        if self.duration_s > 0:
            self._timer = threading.Timer(self.duration_s, self.radar.stop)
            self._timer.daemon = True
            self._timer.start()
        first = True
        for frame in self.radar.frames():  # ends after stop(), with the held frame
            yield SourceItem(frame, None, new_scene=first, t_in=time.perf_counter())
            first = False

    def stop(self) -> None:
        self.radar.stop()

    def close(self) -> None:
        if self._timer is not None:
            self._timer.cancel()
        self.radar.close()  # sensorStop, then both ports closed


def open_source(
    spec: str,
    config: EmfallConfig,
    *,
    robot: str = "none",
    seed: int = 0,
    speed: float = 1.0,
    duration_s: float = 0.0,
    ti_cfg: str | None = None,
) -> FrameSource:
    """The source named by ``spec`` (see the module docstring).

    Raises
    ------
    ConfigError
        Unknown source kind or scene family, ``--robot sim`` with a non-simulated source.
    FileFormatError
        A replay file that is missing or not a recording.
    """
    kind, _, rest = spec.partition(":")
    if robot == "sim" and kind != "sim":
        raise ConfigError(f"--robot sim needs a sim: source; got {spec!r}")
    if kind == "sim":
        if not rest:
            raise ConfigError("source sim: needs a scene family, e.g. sim:S5")
        return SimFrameSource(
            rest.upper(),
            config,
            robot=robot == "sim",
            seed=seed,
            speed=speed,
            duration_s=duration_s,
        )
    if kind == "replay":
        if not rest:
            raise ConfigError("source replay: needs a file, e.g. replay:run.mcap")
        return ReplayFrameSource(
            Path(rest),
            speed=speed,
            duration_s=duration_s,
            default_period_s=config.radar.frame_period_s,
        )
    if kind == "serial":
        return SerialFrameSource(rest, config, cfg=ti_cfg, duration_s=duration_s)
    raise ConfigError(f"source {spec!r}: expected serial:/dev/ttyUSB0, sim:S5 or replay:FILE")
