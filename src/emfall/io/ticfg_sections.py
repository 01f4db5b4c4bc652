"""TI ``.cfg`` values: one frozen dataclass per interpreted command, and :class:`CfgLine`.

These are the parts :class:`emfall.io.ticfg.TiRadarConfig` is assembled from; the command
field orders and the chirp arithmetic behind :class:`ChirpProfile`'s properties (TI SWRA553
§2) are in the :mod:`emfall.io.ticfg` docstring. Import them from :mod:`emfall.io.ticfg`.
"""

from __future__ import annotations

from dataclasses import dataclass

from emfall.geometry import RadarMount

__all__ = [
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
    "TrackingConfig",
]

SPEED_OF_LIGHT_MPS = 299_792_458.0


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
        """``c / (2 B) = c · fs / (2 S N)`` (m); see :mod:`emfall.io.ticfg`."""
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
