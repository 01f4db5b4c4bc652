"""Values that cross stage boundaries (the data contract of ARCHITECTURE.md).

This module imports no stage. Every array held by these values is made read-only on
construction; stages build new values instead of mutating the ones they receive.

Coordinate frames (see ``emfall.geometry``):

- {S} sensor frame, TI convention: x right of boresight, y along boresight, z up (before tilt).
- {R} robot frame, REP-103: x forward, y left, z up, origin on the floor under the base.
- {W} world frame: fixed, z up, floor at z = 0.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "ACTION_KINDS",
    "HEIGHT_DTYPE",
    "POINT_DTYPE",
    "TRACK_DTYPE",
    "Action",
    "FallEvent",
    "RadarFrame",
    "RobotState",
    "StepResult",
    "Track",
    "empty_heights",
    "empty_points",
    "empty_tracks",
    "readonly",
]

#: One row per detected point, sensor frame {S}. ``doppler`` is radial, positive = moving
#: away (TI convention). ``noise`` is NaN where the source has none (TLV 1020 carries none).
#: ``track_id`` is -1 for unassigned points.
POINT_DTYPE = np.dtype(
    [
        ("x", "<f4"),
        ("y", "<f4"),
        ("z", "<f4"),
        ("doppler", "<f4"),
        ("snr", "<f4"),
        ("noise", "<f4"),
        ("track_id", "<i2"),
    ]
)

#: The radar's own tracker output (TI TLV 1010), sensor frame {S}.
TRACK_DTYPE = np.dtype(
    [
        ("tid", "<u4"),
        ("x", "<f4"),
        ("y", "<f4"),
        ("z", "<f4"),
        ("vx", "<f4"),
        ("vy", "<f4"),
        ("vz", "<f4"),
        ("ax", "<f4"),
        ("ay", "<f4"),
        ("az", "<f4"),
        ("confidence", "<f4"),
    ]
)

#: TI TLV 1012 rows: target id, maximum and minimum height (m).
HEIGHT_DTYPE = np.dtype([("tid", "<u4"), ("max_z", "<f4"), ("min_z", "<f4")])


def readonly(array: NDArray[Any]) -> NDArray[Any]:
    """Return ``array`` (or a view of it) with the write flag cleared."""
    view = array.view()
    view.flags.writeable = False
    return view


def empty_points() -> NDArray[np.void]:
    """A read-only zero-length ``POINT_DTYPE`` array."""
    return readonly(np.zeros(0, dtype=POINT_DTYPE))


def empty_tracks() -> NDArray[np.void]:
    """A read-only zero-length ``TRACK_DTYPE`` array."""
    return readonly(np.zeros(0, dtype=TRACK_DTYPE))


def empty_heights() -> NDArray[np.void]:
    """A read-only zero-length ``HEIGHT_DTYPE`` array."""
    return readonly(np.zeros(0, dtype=HEIGHT_DTYPE))


def _check_dtype(name: str, array: NDArray[Any], dtype: np.dtype[Any]) -> None:
    if array.dtype != dtype:
        raise TypeError(f"RadarFrame.{name} must have dtype {dtype.descr}; got {array.dtype.descr}")
    if array.ndim != 1:
        raise TypeError(f"RadarFrame.{name} must be 1-D; got shape {array.shape}")


@dataclass(frozen=True, slots=True, eq=False)
class RadarFrame:
    """One radar frame as decoded from the wire, read from a file or simulated.

    Parameters
    ----------
    frame_number
        The radar's frame counter.
    timestamp_s
        Seconds on the source's monotonic clock.
    points
        ``(N,)`` ``POINT_DTYPE``, sensor frame {S}.
    tracks
        ``(M,)`` ``TRACK_DTYPE``: the radar's own tracker output (empty when absent).
    heights
        ``(K,)`` ``HEIGHT_DTYPE``: TI TLV 1012 rows (empty when absent).
    presence
        TI TLV 1021 (1 = someone inside the presence box), ``None`` when absent.
    frame_period_s
        Nominal frame period when known.
    target_index
        Raw TI TLV 1011 bytes as received in this frame (they label the PREVIOUS frame's
        points; ``FrameStream`` copies them into the previous frame's ``track_id``).
        ``None`` when absent.
    platform, version
        Header fields of the TI frame (0 when unknown, e.g. simulated frames).
    tlv_types
        TLV types present in the wire frame, in wire order (empty for non-TI sources).
    range_profile, noise_profile
        TI out-of-box TLVs 2 and 3: ``(numRangeBins,)`` uint16, Q9 sum of log2 magnitudes
        (dB ≈ v / 512 × 6.02, see ``emfall.io.ti.profile_db``). ``None`` when absent.
    stats
        TI TLV 6: ``(1,)`` structured array ``emfall.io.ti.wire.STATS_DTYPE``, or ``None``.
    temperature
        TI TLV 9: ``(1,)`` structured array ``emfall.io.ti.wire.TEMPERATURE_WIRE_DTYPE``
        (valid flag, report time, 10 sensor temperatures in °C), or ``None``.
    time_cpu_cycles, subframe_number
        Further TI header fields (0 when unknown).
    unknown_tlvs
        Number of TLVs in the wire frame that the decoder skipped (unknown or undecoded types).
    """

    frame_number: int
    timestamp_s: float
    points: NDArray[np.void] = field(default_factory=empty_points)
    tracks: NDArray[np.void] = field(default_factory=empty_tracks)
    heights: NDArray[np.void] = field(default_factory=empty_heights)
    presence: int | None = None
    frame_period_s: float | None = None
    target_index: NDArray[np.uint8] | None = None
    platform: int = 0
    version: int = 0
    tlv_types: tuple[int, ...] = ()
    range_profile: NDArray[np.uint16] | None = None
    noise_profile: NDArray[np.uint16] | None = None
    stats: NDArray[np.void] | None = None
    temperature: NDArray[np.void] | None = None
    time_cpu_cycles: int = 0
    subframe_number: int = 0
    unknown_tlvs: int = 0

    def __post_init__(self) -> None:
        _check_dtype("points", self.points, POINT_DTYPE)
        _check_dtype("tracks", self.tracks, TRACK_DTYPE)
        _check_dtype("heights", self.heights, HEIGHT_DTYPE)
        object.__setattr__(self, "points", readonly(self.points))
        object.__setattr__(self, "tracks", readonly(self.tracks))
        object.__setattr__(self, "heights", readonly(self.heights))
        if self.target_index is not None:
            object.__setattr__(
                self, "target_index", readonly(np.asarray(self.target_index, dtype=np.uint8))
            )
        for name in ("range_profile", "noise_profile", "stats", "temperature"):
            value = getattr(self, name)
            if value is not None:
                object.__setattr__(self, name, readonly(value))

    @property
    def num_points(self) -> int:
        """Number of detected points."""
        return int(self.points.shape[0])

    def with_points(self, points: NDArray[np.void]) -> RadarFrame:
        """A copy of this frame with ``points`` replaced."""
        return replace(self, points=points)


class _RadarFrameSlots:
    """The slot layout of ``RadarFrame`` without its frozen ``__setattr__``.

    :func:`_trusted_radar_frame` fills one with plain attribute stores (which CPython
    specialises; the frozen class's slot descriptors cost about 3x as much) and then turns
    it into a ``RadarFrame`` by ``__class__`` assignment, which Python allows between classes
    of identical slot layout.
    """

    __slots__ = RadarFrame.__slots__


def _trusted_radar_frame(
    frame_number: int,
    timestamp_s: float,
    points: NDArray[np.void],
    tracks: NDArray[np.void],
    heights: NDArray[np.void],
    presence: int | None,
    frame_period_s: float | None,
    target_index: NDArray[np.uint8] | None,
    platform: int,
    version: int,
    tlv_types: tuple[int, ...],
    range_profile: NDArray[np.uint16] | None,
    noise_profile: NDArray[np.uint16] | None,
    stats: NDArray[np.void] | None,
    temperature: NDArray[np.void] | None,
    time_cpu_cycles: int,
    subframe_number: int,
    unknown_tlvs: int,
    /,
) -> RadarFrame:
    """A ``RadarFrame`` without ``__post_init__``: the TI decoder's fast path only.

    The caller guarantees what ``__post_init__`` would establish: 1-D ``points`` / ``tracks``
    / ``heights`` of exactly ``POINT_DTYPE`` / ``TRACK_DTYPE`` / ``HEIGHT_DTYPE``, a uint8
    ``target_index``, and every array already read-only. Arguments are positional, in field
    order.
    """
    frame: Any = _RadarFrameSlots()
    frame.frame_number = frame_number
    frame.timestamp_s = timestamp_s
    frame.points = points
    frame.tracks = tracks
    frame.heights = heights
    frame.presence = presence
    frame.frame_period_s = frame_period_s
    frame.target_index = target_index
    frame.platform = platform
    frame.version = version
    frame.tlv_types = tlv_types
    frame.range_profile = range_profile
    frame.noise_profile = noise_profile
    frame.stats = stats
    frame.temperature = temperature
    frame.time_cpu_cycles = time_cpu_cycles
    frame.subframe_number = subframe_number
    frame.unknown_tlvs = unknown_tlvs
    frame.__class__ = RadarFrame
    result: RadarFrame = frame
    return result


if len(RadarFrame.__slots__) != 18:  # a new RadarFrame field must be set above as well
    raise TypeError(f"_trusted_radar_frame sets 18 RadarFrame fields; got {RadarFrame.__slots__}")


@dataclass(frozen=True, slots=True, eq=False)
class RobotState:
    """The robot's pose and planar twist at ``timestamp_s``.

    Parameters
    ----------
    timestamp_s
        Seconds on the odometry clock.
    T_WR
        ``(4, 4)`` homogeneous transform robot {R} → world {W}.
    vx, vy
        Planar linear velocity in the robot frame {R} (m/s).
    wz
        Yaw rate (rad/s).
    """

    timestamp_s: float
    T_WR: NDArray[np.float64]
    vx: float = 0.0
    vy: float = 0.0
    wz: float = 0.0

    def __post_init__(self) -> None:
        T = np.asarray(self.T_WR, dtype=np.float64)
        if T.shape != (4, 4):
            raise ValueError(f"RobotState.T_WR must have shape (4, 4); got {T.shape}")
        object.__setattr__(self, "T_WR", readonly(T))


TrackStatus = Literal["tentative", "confirmed", "coasting", "deleted"]


@dataclass(frozen=True, slots=True, eq=False)
class Track:
    """A perception output: one tracked target in the world frame {W}.

    Parameters
    ----------
    track_id
        Stable id for the target's life; never reused within one ``Pipeline`` run.
    state
        ``[x, y, z, vx, vy, vz]`` (m, m/s) in {W}; ``z`` is the centre's height above the floor.
    covariance
        ``(6, 6)`` covariance of ``state``.
    points
        The points associated with the track in THIS frame (``POINT_DTYPE``; ``x, y, z`` in
        {W}, ``doppler`` with the sensor's own motion removed). Empty while coasting.
    is_human
        The non-human filter's verdict (pets and other moving objects are ``False``).
    confidence
        Ghost filter confidence in ``[0, 1]`` (paper eq. 5: ``c / (s1 + s2)``).
    age_s
        Seconds since the track was born.
    status
        Life cycle: ``tentative`` → ``confirmed`` → ``coasting`` (no points) → ``deleted``.
    timestamp_s
        Time of the frame this state refers to (the frame's clock).
    height_m
        Robust top-of-body height above the floor (m): a high percentile of the stacked points'
        world ``z`` (or TI TLV 1012 ``max_z`` for radar tracks); carried unchanged while no
        points arrive; NaN until first measured.
    stacked_points
        The track's points over the perception stacking window (``perception`` config, in
        seconds), world frame as ``points``; oldest first.
    time_since_update_s
        Seconds since the last frame that brought the track a measurement (0 when this one did).
    source
        ``"points"`` (emfall's clustering and EKF) or ``"radar"`` (TI's on-chip tracker).
    """

    track_id: int
    state: NDArray[np.float64]
    covariance: NDArray[np.float64]
    points: NDArray[np.void]
    is_human: bool
    confidence: float
    age_s: float
    status: TrackStatus
    timestamp_s: float = 0.0
    height_m: float = float("nan")
    stacked_points: NDArray[np.void] = field(default_factory=empty_points)
    time_since_update_s: float = 0.0
    source: Literal["points", "radar"] = "points"

    def __post_init__(self) -> None:
        object.__setattr__(self, "state", readonly(np.asarray(self.state, dtype=np.float64)))
        object.__setattr__(
            self, "covariance", readonly(np.asarray(self.covariance, dtype=np.float64))
        )
        object.__setattr__(self, "points", readonly(self.points))
        object.__setattr__(self, "stacked_points", readonly(self.stacked_points))


FallKind = Literal["fall", "long_lie"]


@dataclass(frozen=True, slots=True, eq=False)
class FallEvent:
    """One fall, reported once.

    ``evidence`` holds the stage values of the paper's three-stage rule (eqs. 9-11):
    ``H_avg``, ``W_max``, ``R_h`` and the drop probability.
    """

    track_id: int
    t_drop_s: float
    t_confirmed_s: float
    position: NDArray[np.float64]
    score: float
    evidence: dict[str, float]
    kind: FallKind = "fall"

    def __post_init__(self) -> None:
        object.__setattr__(self, "position", readonly(np.asarray(self.position, dtype=np.float64)))


ActionKind = Literal["alert", "escalate", "follow", "idle"]
#: The decisions a policy may take: ``alert`` (a fall), ``escalate`` (a long lie or an alert
#: nobody acknowledged), ``follow`` (keep the person in view with the planner's command),
#: ``idle`` (nothing to do).
ACTION_KINDS: tuple[ActionKind, ...] = ("alert", "escalate", "follow", "idle")


@dataclass(frozen=True, slots=True, eq=False)
class Action:
    """One decision of the decision stage, for the action sinks (alerts, robot commands).

    ``alert_id`` is set on ``alert`` and ``escalate``: unique and stable for the event it
    answers (sinks de-duplicate on it; delivery is at-least-once). ``cmd_vel`` is the planar
    robot command ``(vx, vy, wz)`` in {R} (m/s, rad/s) for ``follow``; ``position`` the
    person's position in {W}. ``policy`` names who decided (``"rule"``, ``"llm"``);
    ``fallback`` is true when the LLM's answer was rejected and the rule's decision stands.
    ``annotates`` is set on an LLM annotation (``policy = "llm"``) emitted by ``Pipeline.step``
    after the rule's own action: the ``alert_id`` of the rule action it enriches (its own
    ``alert_id`` is that id plus ``":llm"``). It never replaces or cancels that action.
    """

    kind: ActionKind
    timestamp_s: float
    message: str = ""
    track_id: int | None = None
    alert_id: str | None = None
    position: NDArray[np.float64] | None = None
    cmd_vel: tuple[float, float, float] | None = None
    evidence: dict[str, float] = field(default_factory=dict)
    policy: str = "rule"
    fallback: bool = False
    annotates: str | None = None

    def __post_init__(self) -> None:
        if self.kind not in ACTION_KINDS:
            raise ValueError(f"Action.kind {self.kind!r}: expected one of {ACTION_KINDS}")
        if self.position is not None:
            object.__setattr__(
                self, "position", readonly(np.asarray(self.position, dtype=np.float64))
            )


@dataclass(frozen=True, slots=True, eq=False)
class StepResult:
    """What ``Pipeline.step`` returns for one frame."""

    tracks: tuple[Track, ...] = ()
    events: tuple[FallEvent, ...] = ()
    decisions: tuple[Action, ...] = ()
    timing_s: dict[str, float] = field(default_factory=dict)
