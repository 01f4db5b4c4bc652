"""TI mmWave ``.cfg`` files: parse them into a frozen :class:`TiRadarConfig`.

A ``.cfg`` file is the list of CLI commands sent to the radar's CLI UART, one a line
(radar-facts §1). ``%`` starts a comment; blank lines are ignored. Every other line is kept,
in order, as a :class:`CfgLine` (also the lines this module does not interpret, e.g.
``cfarCfg``), so :meth:`TiRadarConfig.lines` gives back exactly what to send.

Interpreted commands, with the field order of the mmWave SDK user's guide (§3.4, "CLI
commands") and the Radar Toolbox 3D People Tracking CLI:

- ``profileCfg id startFreq_GHz idleTime_us adcStartTime_us rampEndTime_us txOutPower
  txPhaseShifter freqSlopeConst_MHz_per_us txStartTime_us numAdcSamples
  digOutSampleRate_ksps hpfCornerFreq1 hpfCornerFreq2 rxGain_dB``
- ``channelCfg rxChannelEn txChannelEn cascading`` (bit masks)
- ``adcCfg numADCBits adcOutputFmt`` (0 = real, 1 = complex 1x, 2 = complex 2x)
- ``chirpCfg startIdx endIdx profileId startFreqVar freqSlopeVar idleTimeVar
  adcStartTimeVar txEnable``
- ``frameCfg chirpStartIdx chirpEndIdx numLoops numFrames framePeriodicity_ms
  triggerSelect frameTriggerDelay_ms``
- ``sensorPosition height_m azimuthTilt_deg elevationTilt_deg`` (3D People Tracking) or the
  newer five-field form ``sensorPosition x_m y_m z_m azimuthTilt_deg elevationTilt_deg``
- ``boundaryBox``, ``staticBoundaryBox``, ``presenceBoundaryBox``:
  ``xmin xmax ymin ymax zmin zmax`` (m, floor-referenced world frame)
- ``fovCfg subFrameIdx azimuthFov_deg elevationFov_deg`` (half angles) and the SDK form
  ``aoaFovCfg subFrameIdx minAzimuth maxAzimuth minElevation maxElevation`` (deg)
- tracker (gtrack, radar-facts §1.5): ``gatingParam gain width depth height vel``,
  ``stateParam det2act det2free act2free static2free exit2free sleep2free``,
  ``allocationParam snrThre snrThreObscured velocityThre pointsThre maxDistanceThre
  maxVelThre``, ``maxAcceleration x y z`` (m/s²), ``trackingCfg enable paramSet maxPoints
  maxTracks maxRadialVelocity(0.1 m/s) radialVelocityResolution(0.001 m/s)
  framePeriod_ms [azimuthTilt]`` (TI E2E thread 923381; TIDUE71 table 5).

Commands with fewer fields than these raise :class:`~emfall.errors.RadarConfigError`; extra
trailing fields are kept on the :class:`CfgLine` and otherwise ignored (firmware versions
add fields). A command given twice takes its last value, as the firmware's CLI does.

Chirp arithmetic (TI SWRA553, "Programming Chirp Parameters in TI Radar Devices", §2;
``S`` slope, ``fs`` ADC sample rate, ``N`` ADC samples, ``Tc`` the time between two chirps of
the same transmitter, ``L`` chirp loops per frame, ``c`` the speed of light)::

    B          = S · N / fs                 sampled sweep bandwidth (Hz)
    range_res  = c / (2 B) = c · fs / (2 S N)
    max_range  = fs · c / (2 S)             IF-bandwidth limit, complex baseband
                                            (fs / 2 for real sampling, adcCfg format 0)
    λ          = c / f_c, f_c the carrier at the middle of the ADC window
    max_vel    = λ / (4 Tc)                 unambiguous radial speed
    vel_res    = λ / (2 L Tc)

For the ISK 6 m people-tracking chirp these give 0.084 m, 8.1 m, ±4.45 m/s and 0.093 m/s
(radar-facts §2).
"""

from __future__ import annotations

import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

from emfall.errors import RadarConfigError
from emfall.geometry import RadarMount

__all__ = [
    "BUILTIN_CFGS",
    "SPEED_OF_LIGHT_MPS",
    "AllocationParams",
    "BoundaryBox",
    "CfgLine",
    "ChannelConfig",
    "ChirpConfig",
    "ChirpProfile",
    "FieldOfView",
    "FrameConfig",
    "GatingParams",
    "SensorPosition",
    "StateParams",
    "TiRadarConfig",
    "TrackingConfig",
    "builtin_cfg_path",
    "load_ti_cfg",
    "parse_ti_cfg",
]

SPEED_OF_LIGHT_MPS = 299_792_458.0

#: Config files shipped with emfall (``src/emfall/data``), written for this project from
#: radar-facts §1.4 and §2: name → file name.
BUILTIN_CFGS: dict[str, str] = {
    "isk_wall": "ti_3dpt_isk_wall.cfg",
    "isk_robot": "ti_3dpt_isk_robot.cfg",
}

_INT_RE = re.compile(r"[+-]?\d+")
_FLOAT_RE = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?")


# --------------------------------------------------------------------------- lines


@dataclass(frozen=True, slots=True)
class CfgLine:
    """One command line of a ``.cfg`` file (comments stripped).

    Parameters
    ----------
    line_number
        1-based line number in the source text.
    command
        The CLI command, e.g. ``"profileCfg"``.
    args
        The whitespace-separated fields after the command, as written.
    """

    line_number: int
    command: str
    args: tuple[str, ...] = ()

    @property
    def text(self) -> str:
        """The line as sent to the radar: command and fields separated by one space."""
        return " ".join((self.command, *self.args))


# --------------------------------------------------------------------------- sections


@dataclass(frozen=True, slots=True)
class ChirpProfile:
    """``profileCfg``: one chirp profile (units in the field names)."""

    profile_id: int
    start_freq_ghz: float
    idle_time_us: float
    adc_start_time_us: float
    ramp_end_time_us: float
    tx_out_power: int
    tx_phase_shifter: int
    freq_slope_mhz_per_us: float
    tx_start_time_us: float
    num_adc_samples: int
    sample_rate_ksps: float
    hpf_corner_freq1: int
    hpf_corner_freq2: int
    rx_gain_db: float

    @property
    def bandwidth_hz(self) -> float:
        """Sweep bandwidth during the ADC window, ``B = S · N / fs`` (Hz)."""
        return (
            self.freq_slope_mhz_per_us * 1e12 * self.num_adc_samples / (self.sample_rate_ksps * 1e3)
        )

    @property
    def range_resolution_m(self) -> float:
        """``c / (2 B) = c · fs / (2 S N)`` (m); see the module docstring."""
        return SPEED_OF_LIGHT_MPS / (2.0 * self.bandwidth_hz)

    def max_range_m(self, *, complex_sampling: bool = True) -> float:
        """IF-bandwidth-limited range ``fs · c / (2 S)`` (m); half for real sampling."""
        fs_hz = self.sample_rate_ksps * 1e3
        if not complex_sampling:
            fs_hz /= 2.0
        return fs_hz * SPEED_OF_LIGHT_MPS / (2.0 * self.freq_slope_mhz_per_us * 1e12)

    @property
    def center_freq_hz(self) -> float:
        """Carrier at the middle of the ADC window (Hz): the frequency Doppler sees."""
        t_mid_us = self.adc_start_time_us + 0.5 * self.num_adc_samples / (
            self.sample_rate_ksps * 1e-3
        )
        return self.start_freq_ghz * 1e9 + self.freq_slope_mhz_per_us * 1e6 * t_mid_us

    @property
    def wavelength_m(self) -> float:
        """``λ = c / f_c`` (m)."""
        return SPEED_OF_LIGHT_MPS / self.center_freq_hz

    @property
    def chirp_cycle_s(self) -> float:
        """One chirp, idle time plus ramp (s)."""
        return (self.idle_time_us + self.ramp_end_time_us) * 1e-6


@dataclass(frozen=True, slots=True)
class ChannelConfig:
    """``channelCfg``: receive and transmit antenna bit masks."""

    rx_mask: int
    tx_mask: int
    cascading: int = 0

    @property
    def num_rx(self) -> int:
        """Number of enabled receivers."""
        return bin(self.rx_mask).count("1")

    @property
    def num_tx(self) -> int:
        """Number of enabled transmitters."""
        return bin(self.tx_mask).count("1")


@dataclass(frozen=True, slots=True)
class ChirpConfig:
    """``chirpCfg``: chirps ``start_idx..end_idx`` use ``profile_id`` and TX mask ``tx_mask``."""

    start_idx: int
    end_idx: int
    profile_id: int
    start_freq_var_mhz: float
    freq_slope_var_khz_per_us: float
    idle_time_var_us: float
    adc_start_time_var_us: float
    tx_mask: int


@dataclass(frozen=True, slots=True)
class FrameConfig:
    """``frameCfg``: chirps ``chirp_start_idx..chirp_end_idx`` repeated ``num_loops`` times."""

    chirp_start_idx: int
    chirp_end_idx: int
    num_loops: int
    num_frames: int
    frame_period_ms: float
    trigger_select: int = 1
    trigger_delay_ms: float = 0.0

    @property
    def chirps_per_loop(self) -> int:
        """Chirps in one loop (one per TX in TDM-MIMO)."""
        return self.chirp_end_idx - self.chirp_start_idx + 1

    @property
    def frame_period_s(self) -> float:
        """Frame period (s)."""
        return self.frame_period_ms * 1e-3


@dataclass(frozen=True, slots=True)
class SensorPosition:
    """``sensorPosition``: the mount as TI writes it.

    Parameters
    ----------
    height_m
        Antenna height above the floor (m).
    azimuth_tilt_deg
        TI sign: + = boresight turned to the right (clockwise seen from above); see
        :meth:`emfall.geometry.RadarMount.from_ti_sensor_position`.
    elevation_tilt_deg
        + = boresight pointing down.
    x_m, y_m
        Lateral (TI x, right) and boresight-direction (TI y) offsets of the five-field form;
        0 in the three-field form.
    """

    height_m: float
    azimuth_tilt_deg: float
    elevation_tilt_deg: float
    x_m: float = 0.0
    y_m: float = 0.0

    @property
    def mount(self) -> RadarMount:
        """The equivalent :class:`~emfall.geometry.RadarMount` (robot x = TI y, y = −TI x)."""
        base = RadarMount.from_ti_sensor_position(
            self.height_m, self.azimuth_tilt_deg, self.elevation_tilt_deg
        )
        return RadarMount(
            height_m=base.height_m,
            azimuth_tilt_deg=base.azimuth_tilt_deg,
            elevation_tilt_deg=base.elevation_tilt_deg,
            x_m=self.y_m,
            y_m=0.0 - self.x_m,
        )


@dataclass(frozen=True, slots=True)
class BoundaryBox:
    """An axis-aligned box in TI's floor-referenced world frame (m)."""

    x_min_m: float
    x_max_m: float
    y_min_m: float
    y_max_m: float
    z_min_m: float
    z_max_m: float


@dataclass(frozen=True, slots=True)
class FieldOfView:
    """Angular field of view (deg), sensor frame, from ``fovCfg`` or ``aoaFovCfg``."""

    azimuth_min_deg: float
    azimuth_max_deg: float
    elevation_min_deg: float
    elevation_max_deg: float


@dataclass(frozen=True, slots=True)
class GatingParams:
    """``gatingParam``: gating gain and gate limits (m, m/s; 0 = no limit)."""

    gain: float
    width_m: float
    depth_m: float
    height_m: float
    velocity_mps: float


@dataclass(frozen=True, slots=True)
class StateParams:
    """``stateParam``: gtrack state-machine thresholds, in frames (radar-facts §1.5)."""

    det2act: int
    det2free: int
    act2free: int
    static2free: int
    exit2free: int
    sleep2free: int


@dataclass(frozen=True, slots=True)
class AllocationParams:
    """``allocationParam``: conditions for allocating a new track (radar-facts §1.5)."""

    snr_threshold: float
    snr_threshold_obscured: float
    velocity_threshold_mps: float
    points_threshold: int
    max_distance_m: float
    max_velocity_mps: float


@dataclass(frozen=True, slots=True)
class TrackingConfig:
    """``trackingCfg``: tracker on/off and its sensor limits."""

    enabled: bool
    param_set: int
    max_points: int
    max_tracks: int
    #: TI writes the maximum radial velocity in units of 0.1 m/s.
    max_radial_velocity_mps: float
    #: TI writes the radial velocity resolution in units of 0.001 m/s.
    radial_velocity_resolution_mps: float
    frame_period_ms: float
    azimuth_tilt_deg: float | None = None


# --------------------------------------------------------------------------- the config


@dataclass(frozen=True, slots=True, eq=False)
class TiRadarConfig:
    """A parsed TI ``.cfg`` file.

    ``commands`` holds every command line in file order (interpreted or not); the other
    fields are the interpreted commands, ``None`` (or empty) when absent from the file.
    Build one with :func:`parse_ti_cfg` or :func:`load_ti_cfg`.
    """

    commands: tuple[CfgLine, ...] = ()
    source: str = "<text>"
    profile: ChirpProfile | None = None
    channel: ChannelConfig | None = None
    adc_output_format: int | None = None
    chirps: tuple[ChirpConfig, ...] = ()
    frame: FrameConfig | None = None
    sensor_position: SensorPosition | None = None
    boundary_box: BoundaryBox | None = None
    static_boundary_box: BoundaryBox | None = None
    presence_boundary_box: BoundaryBox | None = None
    fov: FieldOfView | None = None
    gating: GatingParams | None = None
    state: StateParams | None = None
    allocation: AllocationParams | None = None
    max_acceleration_mps2: tuple[float, float, float] | None = None
    tracking: TrackingConfig | None = None
    uninterpreted: tuple[CfgLine, ...] = field(default=())

    def lines(self) -> list[str]:
        """The command lines to send to the radar's CLI port, in file order."""
        return [c.text for c in self.commands]

    # ---------------------------------------------------------------- derived values

    def _need_profile(self, what: str) -> ChirpProfile:
        if self.profile is None:
            raise RadarConfigError(f"{self.source}: {what} needs a profileCfg line; found none")
        return self.profile

    def _need_frame(self, what: str) -> FrameConfig:
        if self.frame is None:
            raise RadarConfigError(f"{self.source}: {what} needs a frameCfg line; found none")
        return self.frame

    @property
    def range_resolution_m(self) -> float:
        """Range resolution ``c / (2 B)`` (m)."""
        return self._need_profile("range_resolution_m").range_resolution_m

    @property
    def max_range_m(self) -> float:
        """IF-bandwidth-limited maximum range ``fs · c / (2 S)`` (m); halved for real ADC."""
        profile = self._need_profile("max_range_m")
        return profile.max_range_m(complex_sampling=self.adc_output_format != 0)

    @property
    def num_tx(self) -> int:
        """Transmitters per loop: the chirps of one frame loop (TDM-MIMO, one TX each).

        Falls back to the ``channelCfg`` TX mask when there is no ``frameCfg``.
        """
        if self.frame is not None:
            return self.frame.chirps_per_loop
        if self.channel is not None:
            return self.channel.num_tx
        raise RadarConfigError(f"{self.source}: num_tx needs frameCfg or channelCfg; found none")

    @property
    def chirp_repetition_s(self) -> float:
        """``Tc``: time between two chirps of the same transmitter (s)."""
        return self._need_profile("chirp_repetition_s").chirp_cycle_s * self.num_tx

    @property
    def max_velocity_mps(self) -> float:
        """Unambiguous radial speed ``λ / (4 Tc)`` (m/s); faster targets wrap."""
        profile = self._need_profile("max_velocity_mps")
        return profile.wavelength_m / (4.0 * self.chirp_repetition_s)

    @property
    def velocity_resolution_mps(self) -> float:
        """Radial velocity resolution ``λ / (2 L Tc)`` (m/s), ``L`` loops per frame."""
        profile = self._need_profile("velocity_resolution_mps")
        loops = self._need_frame("velocity_resolution_mps").num_loops
        return profile.wavelength_m / (2.0 * loops * self.chirp_repetition_s)

    @property
    def frame_period_s(self) -> float:
        """Frame period from ``frameCfg`` (s)."""
        return self._need_frame("frame_period_s").frame_period_s

    @property
    def mount(self) -> RadarMount | None:
        """The mount from ``sensorPosition`` in emfall's convention, ``None`` when absent."""
        return None if self.sensor_position is None else self.sensor_position.mount


# --------------------------------------------------------------------------- parsing


class _Fields:
    """Typed access to one line's fields, with errors naming line, command and field."""

    def __init__(self, where: str, line: CfgLine, names: Sequence[str]) -> None:
        self.where = where
        self.line = line
        self.names = names

    def _fail(self, index: int, expected: str) -> RadarConfigError:
        name = self.names[index] if index < len(self.names) else f"#{index + 1}"
        return RadarConfigError(
            f"{self.where}line {self.line.line_number}: {self.line.command} field {index + 1} "
            f"({name}) must be {expected}; got {self.line.args[index]!r}"
        )

    def num(self, index: int) -> float:
        text = self.line.args[index]
        if not _FLOAT_RE.fullmatch(text):
            raise self._fail(index, "a number")
        return float(text)

    def int(self, index: int) -> int:
        text = self.line.args[index]
        if _INT_RE.fullmatch(text):
            return int(text)
        # TI's CLI reads integers with atoi; accept "96.0" but not "96.5".
        if _FLOAT_RE.fullmatch(text) and float(text).is_integer():
            return int(float(text))
        raise self._fail(index, "an integer")


_PROFILE_FIELDS = (
    "profileId",
    "startFreq",
    "idleTime",
    "adcStartTime",
    "rampEndTime",
    "txOutPower",
    "txPhaseShifter",
    "freqSlopeConst",
    "txStartTime",
    "numAdcSamples",
    "digOutSampleRate",
    "hpfCornerFreq1",
    "hpfCornerFreq2",
    "rxGain",
)
_CHIRP_FIELDS = (
    "startIdx",
    "endIdx",
    "profileId",
    "startFreqVar",
    "freqSlopeVar",
    "idleTimeVar",
    "adcStartTimeVar",
    "txEnable",
)
_FRAME_FIELDS = (
    "chirpStartIdx",
    "chirpEndIdx",
    "numLoops",
    "numFrames",
    "framePeriodicity",
    "triggerSelect",
    "frameTriggerDelay",
)
_BOX_FIELDS = ("xMin", "xMax", "yMin", "yMax", "zMin", "zMax")
_TRACKING_FIELDS = (
    "enable",
    "paramSet",
    "maxNumPoints",
    "maxNumTracks",
    "maxRadialVelocity",
    "radialVelocityResolution",
    "framePeriod",
    "azimuthTilt",
)


def _profile(f: _Fields) -> ChirpProfile:
    return ChirpProfile(
        profile_id=f.int(0),
        start_freq_ghz=f.num(1),
        idle_time_us=f.num(2),
        adc_start_time_us=f.num(3),
        ramp_end_time_us=f.num(4),
        tx_out_power=f.int(5),
        tx_phase_shifter=f.int(6),
        freq_slope_mhz_per_us=f.num(7),
        tx_start_time_us=f.num(8),
        num_adc_samples=f.int(9),
        sample_rate_ksps=f.num(10),
        hpf_corner_freq1=f.int(11),
        hpf_corner_freq2=f.int(12),
        rx_gain_db=f.num(13),
    )


def _chirp(f: _Fields) -> ChirpConfig:
    return ChirpConfig(
        start_idx=f.int(0),
        end_idx=f.int(1),
        profile_id=f.int(2),
        start_freq_var_mhz=f.num(3),
        freq_slope_var_khz_per_us=f.num(4),
        idle_time_var_us=f.num(5),
        adc_start_time_var_us=f.num(6),
        tx_mask=f.int(7),
    )


def _frame(f: _Fields) -> FrameConfig:
    return FrameConfig(
        chirp_start_idx=f.int(0),
        chirp_end_idx=f.int(1),
        num_loops=f.int(2),
        num_frames=f.int(3),
        frame_period_ms=f.num(4),
        trigger_select=f.int(5),
        trigger_delay_ms=f.num(6),
    )


def _box(f: _Fields) -> BoundaryBox:
    return BoundaryBox(*(f.num(i) for i in range(6)))


def _tracking(f: _Fields) -> TrackingConfig:
    return TrackingConfig(
        enabled=f.int(0) != 0,
        param_set=f.int(1),
        max_points=f.int(2),
        max_tracks=f.int(3),
        max_radial_velocity_mps=f.num(4) * 0.1,
        radial_velocity_resolution_mps=f.num(5) * 1e-3,
        frame_period_ms=f.num(6),
        azimuth_tilt_deg=f.num(7) if len(f.line.args) > 7 else None,
    )


# command -> (field names, minimum field count, builder returning (attribute, value))
_Builder = Callable[[_Fields], tuple[str, object]]
_COMMANDS: dict[str, tuple[Sequence[str], int, _Builder]] = {
    "profileCfg": (_PROFILE_FIELDS, 14, lambda f: ("profile", _profile(f))),
    "channelCfg": (
        ("rxChannelEn", "txChannelEn", "cascading"),
        3,
        lambda f: ("channel", ChannelConfig(f.int(0), f.int(1), f.int(2))),
    ),
    "adcCfg": (("numADCBits", "adcOutputFmt"), 2, lambda f: ("adc_output_format", f.int(1))),
    "chirpCfg": (_CHIRP_FIELDS, 8, lambda f: ("chirps", _chirp(f))),
    "frameCfg": (_FRAME_FIELDS, 7, lambda f: ("frame", _frame(f))),
    "boundaryBox": (_BOX_FIELDS, 6, lambda f: ("boundary_box", _box(f))),
    "staticBoundaryBox": (_BOX_FIELDS, 6, lambda f: ("static_boundary_box", _box(f))),
    "presenceBoundaryBox": (_BOX_FIELDS, 6, lambda f: ("presence_boundary_box", _box(f))),
    "fovCfg": (
        ("subFrameIdx", "azimuthFov", "elevationFov"),
        3,
        lambda f: ("fov", FieldOfView(-f.num(1), f.num(1), -f.num(2), f.num(2))),
    ),
    "aoaFovCfg": (
        ("subFrameIdx", "minAzimuthDeg", "maxAzimuthDeg", "minElevationDeg", "maxElevationDeg"),
        5,
        lambda f: ("fov", FieldOfView(f.num(1), f.num(2), f.num(3), f.num(4))),
    ),
    "gatingParam": (
        ("gain", "width", "depth", "height", "vel"),
        5,
        lambda f: ("gating", GatingParams(*(f.num(i) for i in range(5)))),
    ),
    "stateParam": (
        ("det2act", "det2free", "act2free", "static2free", "exit2free", "sleep2free"),
        6,
        lambda f: ("state", StateParams(*(f.int(i) for i in range(6)))),
    ),
    "allocationParam": (
        (
            "snrThre",
            "snrThreObscured",
            "velocityThre",
            "pointsThre",
            "maxDistanceThre",
            "maxVelThre",
        ),
        6,
        lambda f: (
            "allocation",
            AllocationParams(f.num(0), f.num(1), f.num(2), f.int(3), f.num(4), f.num(5)),
        ),
    ),
    "maxAcceleration": (
        ("maxAccelerationX", "maxAccelerationY", "maxAccelerationZ"),
        3,
        lambda f: ("max_acceleration_mps2", (f.num(0), f.num(1), f.num(2))),
    ),
    "trackingCfg": (_TRACKING_FIELDS, 7, lambda f: ("tracking", _tracking(f))),
}


def _sensor_position(f: _Fields) -> SensorPosition:
    n = len(f.line.args)
    if n == 3:
        return SensorPosition(
            height_m=f.num(0), azimuth_tilt_deg=f.num(1), elevation_tilt_deg=f.num(2)
        )
    if n == 5:
        return SensorPosition(
            height_m=f.num(2),
            azimuth_tilt_deg=f.num(3),
            elevation_tilt_deg=f.num(4),
            x_m=f.num(0),
            y_m=f.num(1),
        )
    raise RadarConfigError(
        f"{f.where}line {f.line.line_number}: sensorPosition needs 3 fields "
        f"(height azimuthTilt elevationTilt) or 5 (x y z azimuthTilt elevationTilt); got {n}"
    )


def _split(text: str) -> list[CfgLine]:
    out: list[CfgLine] = []
    for number, raw in enumerate(text.splitlines(), start=1):
        content = raw.split("%", 1)[0].strip()
        if not content:
            continue
        command, *args = content.split()
        out.append(CfgLine(number, command, tuple(args)))
    return out


def parse_ti_cfg(text: str, *, source: str = "<text>") -> TiRadarConfig:
    """Parse the text of a TI ``.cfg`` file.

    Parameters
    ----------
    text
        The file's content.
    source
        Name used in error messages (e.g. the path).

    Raises
    ------
    RadarConfigError
        A known command has too few fields or a field that is not a number, e.g.
        ``"line 12: profileCfg field 8 (freqSlopeConst) must be a number; got 'abc'"``.
    """
    where = "" if source == "<text>" else f"{source} "
    commands = _split(text)
    values: dict[str, object] = {}
    chirps: list[ChirpConfig] = []
    uninterpreted: list[CfgLine] = []
    for line in commands:
        if line.command == "sensorPosition":
            values["sensor_position"] = _sensor_position(_Fields(where, line, ()))
            continue
        spec = _COMMANDS.get(line.command)
        if spec is None:
            uninterpreted.append(line)
            continue
        names, minimum, build = spec
        if len(line.args) < minimum:
            raise RadarConfigError(
                f"{where}line {line.line_number}: {line.command} needs {minimum} fields "
                f"({' '.join(names[:minimum])}); got {len(line.args)}"
            )
        attribute, value = build(_Fields(where, line, names))
        if attribute == "chirps":
            chirps.append(value)  # type: ignore[arg-type]
        else:
            values[attribute] = value
    return TiRadarConfig(
        commands=tuple(commands),
        source=source,
        chirps=tuple(chirps),
        uninterpreted=tuple(uninterpreted),
        **values,  # type: ignore[arg-type]
    )


def load_ti_cfg(path_or_text: str | Path) -> TiRadarConfig:
    """Parse a TI ``.cfg`` from a path, a built-in name (:data:`BUILTIN_CFGS`) or text.

    A ``str`` containing a newline is taken as the file's text; otherwise as a path or a
    built-in name.

    Raises
    ------
    RadarConfigError
        The file is missing or unreadable, or its content is malformed.
    """
    if isinstance(path_or_text, str) and "\n" in path_or_text:
        return parse_ti_cfg(path_or_text)
    if isinstance(path_or_text, str) and path_or_text in BUILTIN_CFGS:
        path = builtin_cfg_path(path_or_text)
    else:
        path = Path(path_or_text)
    try:
        text = path.read_text(encoding="utf-8", errors="replace")
    except FileNotFoundError:
        raise RadarConfigError(f"radar config file {path} not found") from None
    except OSError as exc:
        raise RadarConfigError(f"radar config file {path} cannot be read: {exc.strerror}") from None
    return parse_ti_cfg(text, source=str(path))


def builtin_cfg_path(name: str) -> Path:
    """Path of a shipped ``.cfg`` by name (``"isk_wall"`` or ``"isk_robot"``).

    Raises
    ------
    RadarConfigError
        ``name`` is not one of :data:`BUILTIN_CFGS`.
    """
    if name not in BUILTIN_CFGS:
        raise RadarConfigError(
            f"unknown built-in radar config {name!r}; choose one of {', '.join(BUILTIN_CFGS)}"
        )
    return Path(str(resources.files("emfall").joinpath("data", BUILTIN_CFGS[name])))
