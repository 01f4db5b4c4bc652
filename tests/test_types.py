from __future__ import annotations

import numpy as np
import pytest

from emfall.types import POINT_DTYPE, RadarFrame, RobotState


def test_frame_arrays_are_read_only_and_input_untouched() -> None:
    pts = np.zeros(3, dtype=POINT_DTYPE)
    frame = RadarFrame(frame_number=1, timestamp_s=0.0, points=pts)
    with pytest.raises(ValueError, match="read-only"):
        frame.points["x"][0] = 1.0
    pts["x"][0] = 2.0  # the caller's own array stays writable
    assert frame.num_points == 3


def test_frame_rejects_wrong_dtype() -> None:
    with pytest.raises(TypeError, match=r"RadarFrame\.points must have dtype"):
        RadarFrame(frame_number=1, timestamp_s=0.0, points=np.zeros(3))


def test_robot_state_shape_checked() -> None:
    with pytest.raises(ValueError, match=r"T_WR must have shape \(4, 4\); got \(3, 3\)"):
        RobotState(timestamp_s=0.0, T_WR=np.eye(3))
