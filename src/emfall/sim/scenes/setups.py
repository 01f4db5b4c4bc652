"""Radar set-ups of a training set: where the radar is, how it is tilted, which firmware.

A fall detector learns what its training set shows it. Real deployments differ in mount
height (a robot's chest or head, a shelf, a wall), down-tilt, frame period and firmware, so
EM-Fall-Home-sim draws one :class:`RadarSetup` per sequence from a :class:`SetupMix` and
records it in the manifest (``"setup"``).

The default mix (``DEFAULT_MIX``):

- platform: robot-carried 60 % (parked or walking toward the person, as before), fixed
  40 % (a radar on a shelf or wall);
- mount height: robot 0.8–1.3 m, fixed 1.4–2.2 m (together 0.8–2.2 m), uniform;
- down-tilt: 0–15°, uniform over the tilts at which the radar sees both a standing head 2 m
  away and the floor from 3 m on (``viewing_tilt_span``; ``aimed = False``: over all of it);
- firmware profile: 3D People Tracking 75 %, minor-motion (pose-and-fall style) 25 %;
- frame period: minor-motion at 100 ms (TI's pose-and-fall firmware runs at 10 fps);
  3D People Tracking at 55 ms (the ISK chirp, 70 %) or 100 ms (30 %);
- radar module: IWR6843ISK 50 %, IWR6843AOP-style wide-elevation module 50 %
  (``RADAR_MODULES``).

Why the module matters: the ISK has two elevation rows (≈ 57° elevation resolution) and
3D People Tracking searches elevation only within ``fovCfg``'s ±20°, so the height of a
person lying near a high, tilted radar is reported at the lower edge of that field of view
(a person lying 2.1 m in front of a radar 2.2 m up and 9° down reads ≈ 0.9 m). The AOP's
antenna-on-package array has the same aperture in elevation as in azimuth, and its
people-tracking configurations search elevation over a wider field of view. Every real
height statistic of calibration.md (tables D, E and H) comes from such wide-elevation
radars (IWR6843AOP, IWRL6432); a training set made only of ISK clouds would teach a
detector that a fallen person ends 0.4–0.9 m above the floor.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from emfall.config import SimRadarConfig
from emfall.errors import ConfigError

__all__ = [
    "DEFAULT_MIX",
    "MODULES",
    "MODULE_ELEVATION_FOV_DEG",
    "PLATFORMS",
    "PROFILES",
    "RADAR_MODULES",
    "RadarSetup",
    "SetupMix",
    "viewing_tilt_span",
    "with_module",
]

PlatformKind = Literal["robot", "fixed"]
PLATFORMS: tuple[PlatformKind, ...] = ("robot", "fixed")
PROFILES: tuple[str, ...] = ("3dpt", "minor_motion")
MODULES: tuple[str, ...] = ("isk", "aop")

#: ``sim.radar`` keys each radar module sets. ``"isk"``: the config's own values (the
#: IWR6843ISK, two elevation rows, ±20° elevation search). ``"aop"``: an IWR6843AOP-style
#: module whose elevation aperture equals its azimuth one: elevation noise and merging cell
#: like the azimuth's (the config's 3° / 14° azimuth values, +1° of noise for the coarser
#: vertical phase centres) and a ±40° elevation search (estimates from the antenna layout;
#: TI's AOP people-tracking configurations open the elevation field of view well beyond the
#: ISK's ±20°).
#: Half elevation field of view (deg) each module searches (the ISK's ``fovCfg`` ±20°,
#: the AOP's ``RADAR_MODULES`` value), used to choose a sensible tilt (``viewing_tilt_span``).
MODULE_ELEVATION_FOV_DEG: dict[str, float] = {"isk": 20.0, "aop": 40.0}
#: A mount is tilted so that it sees the head of a person standing this far away ...
VIEW_HEAD_AT_M = (1.8, 2.0)
#: ... and the floor from this range on (m): mount study, docs/mount_study.md.
VIEW_FLOOR_FROM_M = 3.0

RADAR_MODULES: dict[str, dict[str, Any]] = {
    "isk": {},
    "aop": {"elevation_fov_deg": 40.0, "elevation_noise_deg": 4.0, "elevation_cell_deg": 14.0},
}


def with_module(radar: SimRadarConfig, module: str) -> SimRadarConfig:
    """``radar`` with the keys of radar ``module`` (``RADAR_MODULES``) replaced."""
    if module not in RADAR_MODULES:
        raise ConfigError(f"unknown radar module {module!r}; allowed: {', '.join(MODULES)}")
    return dataclasses.replace(radar, **RADAR_MODULES[module]) if RADAR_MODULES[module] else radar


def viewing_tilt_span(
    height_m: float, module: str, span_deg: tuple[float, float]
) -> tuple[float, float]:
    """The down-tilts (deg) within ``span_deg`` at which a radar ``height_m`` up keeps both a
    standing head (``VIEW_HEAD_AT_M``: 1.8 m high, 2 m away) below the top of its elevation
    search and the floor from ``VIEW_FLOOR_FROM_M`` (3 m) on above its bottom.

    Whoever mounts a radar points it at the room: a wall radar 2.2 m up with the ISK's ±20°
    search and no tilt would not see the floor before 5.7 m, a robot radar 0.8 m up tilted
    15° down would cut every standing person's head off within 4 m. Where the two limits
    conflict (a low ISK) the head wins: the upper limit is kept.
    """
    fov = MODULE_ELEVATION_FOV_DEG[module]
    lo, hi = span_deg
    head_z, head_d = VIEW_HEAD_AT_M
    cap = fov - float(np.degrees(np.arctan2(head_z - height_m, head_d)))
    need = float(np.degrees(np.arctan2(height_m, VIEW_FLOOR_FROM_M))) - fov
    t_hi = min(hi, max(lo, cap))
    t_lo = min(t_hi, max(lo, need))
    return t_lo, t_hi


@dataclass(frozen=True, slots=True)
class RadarSetup:
    """The radar of one sequence."""

    platform: PlatformKind
    height_m: float
    tilt_deg: float
    frame_period_s: float
    profile: str
    module: str = "isk"

    def to_json(self) -> dict[str, Any]:
        """Manifest entry (``"setup"``)."""
        return {
            "platform": self.platform,
            "height_m": round(self.height_m, 3),
            "tilt_deg": round(self.tilt_deg, 2),
            "frame_period_s": self.frame_period_s,
            "profile": self.profile,
            "module": self.module,
        }


def _span(name: str, span: tuple[float, float], lo: float, hi: float) -> None:
    a, b = span
    if not (lo <= a <= b <= hi):
        raise ConfigError(f"set-up mix {name} must be a range inside [{lo}, {hi}]; got {a}:{b}")


@dataclass(frozen=True, slots=True)
class SetupMix:
    """How set-ups are drawn (see the module docstring for the default)."""

    platforms: tuple[PlatformKind, ...] = PLATFORMS
    #: Share of robot-carried sequences when both platforms are allowed.
    robot_share: float = 0.6
    robot_height_m: tuple[float, float] = (0.8, 1.3)
    fixed_height_m: tuple[float, float] = (1.4, 2.2)
    tilt_deg: tuple[float, float] = (0.0, 15.0)
    frame_periods_s: tuple[float, ...] = (0.055, 0.1)
    profiles: tuple[str, ...] = PROFILES
    #: Share of minor-motion sequences when both profiles are allowed.
    minor_motion_share: float = 0.25
    #: Share of 3DPT sequences at the first frame period when there are several.
    first_period_share: float = 0.7
    modules: tuple[str, ...] = MODULES
    #: Share of AOP-style sequences when both modules are allowed.
    aop_share: float = 0.5
    #: Draw each tilt inside ``tilt_deg`` where the radar still sees a standing head and the
    #: floor (``viewing_tilt_span``); False: uniform over ``tilt_deg`` whatever the mount.
    aimed: bool = True

    def __post_init__(self) -> None:
        if not self.platforms or any(p not in PLATFORMS for p in self.platforms):
            raise ConfigError(
                f"set-up mix platforms must be some of {', '.join(PLATFORMS)}; "
                f"got {', '.join(self.platforms) or 'none'}"
            )
        if not self.profiles or any(p not in PROFILES for p in self.profiles):
            raise ConfigError(
                f"set-up mix profiles must be some of {', '.join(PROFILES)}; "
                f"got {', '.join(self.profiles) or 'none'}"
            )
        if not self.modules or any(m not in MODULES for m in self.modules):
            raise ConfigError(
                f"set-up mix modules must be some of {', '.join(MODULES)}; "
                f"got {', '.join(self.modules) or 'none'}"
            )
        if not self.frame_periods_s or any(not 0.02 <= p <= 1.0 for p in self.frame_periods_s):
            raise ConfigError(
                "set-up mix frame periods must be in [0.02, 1.0] s; "
                f"got {', '.join(str(p) for p in self.frame_periods_s) or 'none'}"
            )
        _span("robot height (m)", self.robot_height_m, 0.1, 4.0)
        _span("fixed height (m)", self.fixed_height_m, 0.1, 4.0)
        _span("tilt (deg)", self.tilt_deg, -30.0, 60.0)
        for name in ("robot_share", "minor_motion_share", "first_period_share", "aop_share"):
            v = getattr(self, name)
            if not 0.0 <= v <= 1.0:
                raise ConfigError(f"set-up mix {name} must be in [0, 1]; got {v}")

    def draw(self, rng: np.random.Generator) -> RadarSetup:
        """One set-up (every draw consumes the same number of random numbers)."""
        u = rng.random(6)
        if len(self.platforms) == 1:
            platform = self.platforms[0]
        else:
            platform = "robot" if u[0] < self.robot_share else "fixed"
        lo, hi = self.robot_height_m if platform == "robot" else self.fixed_height_m
        height = lo + (hi - lo) * u[1]
        if len(self.profiles) == 1:
            profile = self.profiles[0]
        else:
            profile = "minor_motion" if u[3] < self.minor_motion_share else "3dpt"
        periods = self.frame_periods_s
        if profile == "minor_motion" and 0.1 in periods:
            period = 0.1
        elif len(periods) == 1 or u[4] < self.first_period_share:
            period = periods[0]
        else:
            rest = periods[1:]
            period = rest[
                min(
                    int(
                        (u[4] - self.first_period_share)
                        / (1.0 - self.first_period_share)
                        * len(rest)
                    ),
                    len(rest) - 1,
                )
            ]
        if len(self.modules) == 1:
            module = self.modules[0]
        else:
            module = "aop" if u[5] < self.aop_share else "isk"
        t_lo, t_hi = (
            viewing_tilt_span(height, module, self.tilt_deg) if self.aimed else self.tilt_deg
        )
        tilt = t_lo + (t_hi - t_lo) * u[2]
        return RadarSetup(platform, float(height), float(tilt), float(period), profile, module)

    def to_json(self) -> dict[str, Any]:
        """The mix as written into the manifest's generator block."""
        return {
            "platforms": list(self.platforms),
            "robot_share": self.robot_share,
            "robot_height_m": list(self.robot_height_m),
            "fixed_height_m": list(self.fixed_height_m),
            "tilt_deg": list(self.tilt_deg),
            "frame_periods_s": list(self.frame_periods_s),
            "profiles": list(self.profiles),
            "minor_motion_share": self.minor_motion_share,
            "first_period_share": self.first_period_share,
            "modules": list(self.modules),
            "aop_share": self.aop_share,
            "aimed": self.aimed,
        }


DEFAULT_MIX = SetupMix()
