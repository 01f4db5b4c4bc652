"""Each dataset sequence is perceived with the radar it was simulated with (its manifest
``setup``), not the dataset's or the caller's default radar."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from emfall.config import EmfallConfig
from emfall.eval.tracks import sequence_config, sequence_tracks


@dataclass
class _Info:
    meta: dict[str, Any]
    is_fall: bool = False


@dataclass
class _Seq:
    info: _Info
    timestamp_s: Any = field(default_factory=lambda: np.zeros(0))
    drop: Any = field(default_factory=lambda: np.zeros(0, dtype=bool))
    arrays: dict[str, Any] = field(default_factory=dict)

    def __len__(self) -> int:
        return 0


def _objects() -> Any:
    dt = np.dtype(
        [("frame", "i4"), ("object_id", "i4"), ("kind", "i4"), ("cx", "f8"), ("cy", "f8")]
    )
    return np.zeros(0, dtype=dt)


def test_setup_of_the_manifest_entry_sets_mount_and_frame_period() -> None:
    base = EmfallConfig()
    setup = {"platform": "fixed", "height_m": 2.2, "tilt_deg": 15.0, "frame_period_s": 0.1}
    cfg = sequence_config(_Info({"setup": setup}), base)
    assert cfg.radar.mount.height_m == 2.2
    assert cfg.radar.mount.elevation_tilt_deg == 15.0
    assert cfg.radar.frame_period_s == 0.1
    # the rest of the mount and of the config is the caller's
    assert cfg.radar.mount.x_m == base.radar.mount.x_m
    assert cfg.inference == base.inference


def test_no_setup_keeps_the_callers_radar() -> None:
    base = EmfallConfig()
    assert sequence_config(_Info({}), base) is base


def test_sequence_tracks_hands_the_source_the_sequence_radar() -> None:
    seen: list[EmfallConfig] = []

    def source(seq: Any, config: EmfallConfig) -> list[Any]:
        seen.append(config)
        return []

    for h, period in ((1.2, 0.055), (2.2, 0.1)):
        seq = _Seq(
            _Info({"setup": {"height_m": h, "tilt_deg": 8.0, "frame_period_s": period}}),
            arrays={"objects": _objects()},
        )
        sequence_tracks(seq, EmfallConfig(), source)
    assert [(c.radar.mount.height_m, c.radar.frame_period_s) for c in seen] == [
        (1.2, 0.055),
        (2.2, 0.1),
    ]
    assert all(c.radar.mount.elevation_tilt_deg == 8.0 for c in seen)
