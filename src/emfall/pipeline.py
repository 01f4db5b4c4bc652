"""The composed product: ``Pipeline.step(frame, robot_state) -> StepResult`` (contract).

Stages run in order; each is timed into ``StepResult.timing_s`` under its name, plus
``"total"``:

1. ``perception`` — :class:`emfall.perception.PerceptionStage`: ego-motion (eq. 1), Doppler
   compensation, clustering, EKF tracks, ghost (eq. 5) and non-human filters → ``tracks``.
2. ``inference`` — the fall stage: consumes the tracks, produces ``events``. The place to
   add it is marked ``FALL STAGE`` below (one call, one timing entry).
3. ``decision`` — :class:`emfall.decision.DecisionStage` (paper §III-D): the structured state
   of the tracks, the events and the latest planner outputs (:meth:`Pipeline.set_plan`) →
   ``decisions``. Every ``FallEvent`` yields exactly one ``alert`` (``long_lie``:
   ``escalate``) with the event's stable ``alert_id``, decided by the deterministic rule
   policy; an optional LLM never delays it (docs/decision.md). Marked ``DECISION STAGE``.

``robot_state=None`` on every call means a fixed radar: the world frame is the floor under
the mount (``[radar.mount]``), z up. Once a robot state has been given, a later ``None`` is a
missing odometry sample (the pose is extrapolated and the frame counted as degraded).

``step`` never raises on bad input (NaN points, empty frames, timestamps going back,
missing odometry): the degradation is counted in :attr:`Pipeline.health` and logged once.
"""

from __future__ import annotations

import logging
import time

import numpy as np
from numpy.typing import NDArray

from emfall.config import EmfallConfig
from emfall.decision import DecisionStage, PlanState, emergency_actions
from emfall.inference import FallDetector
from emfall.perception import PerceptionStage
from emfall.perception.stage import mount_of
from emfall.types import (
    POINT_DTYPE,
    Action,
    FallEvent,
    RadarFrame,
    RobotState,
    StepResult,
    Track,
)

__all__ = ["Pipeline"]

log = logging.getLogger(__name__)

#: Input guard: a point farther than this from the sensor along any axis, or with a larger
#: |Doppler|, is corruption (the IWR6843's longest configurable range is far below it, and
#: TLV 1020 cannot even encode more than 16 m); it is dropped and counted in ``bad_points``
#: before perception sees it (a 1e30 coordinate would otherwise reach the clustering grid).
MAX_ABS_COORDINATE_M = 100.0
MAX_ABS_DOPPLER_MPS = 100.0
#: The guard's limits for x, y, z, doppler (the first four fields of ``POINT_DTYPE``).
_GUARD_LIMITS = np.array([MAX_ABS_COORDINATE_M] * 3 + [MAX_ABS_DOPPLER_MPS])


class Pipeline:
    """Frames in, tracks and fall events out (see the module docstring).

    Parameters
    ----------
    config
        The whole configuration.
    walls
        Optional room map for the mirror-image ghost rule: ``(K, 4)`` wall segments
        ``[ax, ay, bx, by]`` in the world frame (m).
    """

    def __init__(self, config: EmfallConfig, walls: NDArray[np.float64] | None = None) -> None:
        self.config = config
        self.perception = PerceptionStage(config, walls=walls)
        # FALL STAGE (construction): off with [inference] enabled = false.
        self.fall: FallDetector | None = (
            FallDetector.from_config(config.inference) if config.inference.enabled else None
        )
        if self.fall is not None:
            # a fixed radar until a robot state arrives: where it cannot see the floor
            mount = mount_of(config)
            x, y, z = (float(v) for v in mount.T_RS[:3, 3])
            self.fall.set_fixed_radar(
                (x, y, z), mount.elevation_tilt_deg, config.perception.elevation_fov_deg
            )
        # DECISION STAGE (construction): off with [decision] enabled = false.
        self.decision: DecisionStage | None = (
            DecisionStage(config.decision) if config.decision.enabled else None
        )

    @classmethod
    def from_config(
        cls, config: EmfallConfig, walls: NDArray[np.float64] | None = None
    ) -> Pipeline:
        """A pipeline for ``config`` (contract)."""
        return cls(config, walls=walls)

    def reset(self) -> None:
        """Start a new recording: forget tracks, stacks, odometry and counters (contract).

        Track ids keep counting up, so an id is never reused within one ``Pipeline``.
        """
        self.perception.reset()
        # FALL STAGE (reset)
        if self.fall is not None:
            self.fall.reset()
        # DECISION STAGE (reset)
        if self.decision is not None:
            self.decision.reset()

    def add_odometry(self, state: RobotState) -> None:
        """Feed odometry at its own rate (interpolated to each frame's timestamp)."""
        self._moving()
        self.perception.add_odometry(state)

    def _moving(self) -> None:
        """A robot state came: the radar moves, the detector's fixed-radar floor is off."""
        if self.fall is not None and self.fall.fixed_radar is not None:
            self.fall.set_fixed_radar(None)

    def set_plan(self, plan: PlanState | None) -> None:
        """The latest planner outputs for the decision stage (``None``: no planner runs)."""
        if self.decision is not None:
            self.decision.set_plan(plan)

    @property
    def health(self) -> dict[str, float]:
        """Counters of degraded input (see ``emfall.perception.stage.PerceptionHealth``)."""
        return self.perception.health.as_dict()

    def _guard(self, frame: RadarFrame) -> RadarFrame:
        """``frame`` without points whose coordinates or Doppler are impossibly large
        (counted in ``health["bad_points"]``, logged once). NaN / inf are perception's."""
        pts = frame.points
        n = pts.shape[0]
        if not n:
            return frame
        with np.errstate(invalid="ignore"):  # NaN compares False: left to perception
            if pts.flags.c_contiguous and pts.dtype == POINT_DTYPE:
                # x, y, z, doppler are the first four float32 of each record: one (n, 4)
                # view and one compare instead of four fields, four abs, four compares
                xyzd = np.ndarray((n, 4), "<f4", pts, 0, (POINT_DTYPE.itemsize, 4))
                huge = np.logical_or.reduce(np.abs(xyzd) > _GUARD_LIMITS, axis=1)
            else:
                huge = (
                    (np.abs(pts["x"]) > MAX_ABS_COORDINATE_M)
                    | (np.abs(pts["y"]) > MAX_ABS_COORDINATE_M)
                    | (np.abs(pts["z"]) > MAX_ABS_COORDINATE_M)
                    | (np.abs(pts["doppler"]) > MAX_ABS_DOPPLER_MPS)
                )
        if not np.count_nonzero(huge):
            return frame
        health = self.perception.health
        health.bad_points += int(huge.sum())
        health.note(
            "huge_points",
            f"points beyond {MAX_ABS_COORDINATE_M:g} m or {MAX_ABS_DOPPLER_MPS:g} m/s were dropped",
        )
        return frame.with_points(pts[~huge])

    def step(self, frame: RadarFrame, robot_state: RobotState | None = None) -> StepResult:
        """Process one frame (contract); never raises on bad input."""
        t0 = time.perf_counter()
        tracks: tuple[Track, ...]
        if robot_state is not None:
            self._moving()
        try:
            frame = self._guard(frame)
            tracks = self.perception.step(frame, robot_state)
        except Exception:  # a bug must not stop the monitor; it is logged with its traceback
            self.perception.health.errors += 1
            log.exception("perception failed on frame %s", getattr(frame, "frame_number", "?"))
            tracks = ()
        t1 = time.perf_counter()
        events: tuple[FallEvent, ...] = ()
        # FALL STAGE (per frame)
        if self.fall is not None:
            try:
                events = self.fall.update(tracks, float(frame.timestamp_s))
            except Exception:  # as above: logged, counted, the loop goes on
                self.perception.health.errors += 1
                log.exception("inference failed on frame %s", getattr(frame, "frame_number", "?"))
        t2 = time.perf_counter()
        decisions: tuple[Action, ...] = ()
        # DECISION STAGE (per frame): the rule path never waits on anything
        if self.decision is not None:
            t_frame = float(frame.timestamp_s)
            try:
                decisions = self.decision.step(t_frame, tracks, events, robot_state)
            except Exception:  # the second path: a fall is never lost to a decision bug
                self.perception.health.errors += 1
                log.exception("decision failed on frame %s", getattr(frame, "frame_number", "?"))
                decisions = emergency_actions(events, t_frame, self.config.decision.alert_id_prefix)
        t3 = time.perf_counter()
        timing = {
            "perception": t1 - t0,
            "inference": t2 - t1,
            "decision": t3 - t2,
            "total": t3 - t0,
        }
        return StepResult(tracks=tracks, events=events, decisions=decisions, timing_s=timing)
