"""TI ``.cfg`` line parsing: split text into :class:`CfgLine` and read typed fields.

:func:`split_cfg_lines` strips comments and blank lines; :data:`COMMANDS` maps each
interpreted command to its field names (as the mmWave SDK user's guide names them), its
minimum field count and a builder for its value in :mod:`emfall.io.ticfg_sections`.
:func:`parse_sensor_position` handles ``sensorPosition``, whose two forms differ in field count.
:func:`emfall.io.ticfg.parse_ti_cfg` puts these together.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Sequence

from emfall.errors import RadarConfigError
from emfall.io.ticfg_sections import (
    AllocationParams,
    BoundaryBox,
    CfgLine,
    ChannelConfig,
    ChirpConfig,
    ChirpProfile,
    FieldOfView,
    FrameConfig,
    GatingParams,
    SensorPosition,
    StateParams,
    TrackingConfig,
)

__all__ = ["COMMANDS", "Fields", "parse_sensor_position", "split_cfg_lines"]

_INT_RE = re.compile(r"[+-]?\d+")
_FLOAT_RE = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?")


class Fields:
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


def _profile(f: Fields) -> ChirpProfile:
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


def _chirp(f: Fields) -> ChirpConfig:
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


def _frame(f: Fields) -> FrameConfig:
    return FrameConfig(
        chirp_start_idx=f.int(0),
        chirp_end_idx=f.int(1),
        num_loops=f.int(2),
        num_frames=f.int(3),
        frame_period_ms=f.num(4),
        trigger_select=f.int(5),
        trigger_delay_ms=f.num(6),
    )


def _box(f: Fields) -> BoundaryBox:
    return BoundaryBox(*(f.num(i) for i in range(6)))


def _tracking(f: Fields) -> TrackingConfig:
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
_Builder = Callable[[Fields], tuple[str, object]]
COMMANDS: dict[str, tuple[Sequence[str], int, _Builder]] = {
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


def parse_sensor_position(f: Fields) -> SensorPosition:
    """``sensorPosition`` in its three-field or five-field form.

    Raises
    ------
    RadarConfigError
        The line has neither 3 nor 5 fields, or a field is not a number.
    """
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


def split_cfg_lines(text: str) -> list[CfgLine]:
    """The command lines of ``text``: ``%`` comments and blank lines dropped, numbers kept."""
    out: list[CfgLine] = []
    for number, raw in enumerate(text.splitlines(), start=1):
        content = raw.split("%", 1)[0].strip()
        if not content:
            continue
        command, *args = content.split()
        out.append(CfgLine(number, command, tuple(args)))
    return out
