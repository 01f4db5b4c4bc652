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


def test_action_rejects_unknown_kind_and_freezes_position() -> None:
    import numpy as np
    import pytest

    from emfall.types import ACTION_KINDS, Action

    assert ACTION_KINDS == ("alert", "escalate", "follow", "idle")
    with pytest.raises(ValueError, match=r"Action\.kind"):
        Action(kind="panic", timestamp_s=0.0)  # type: ignore[arg-type]
    action = Action(kind="alert", timestamp_s=1.0, alert_id="a1", position=np.zeros(3))
    assert action.position is not None
    with pytest.raises(ValueError, match="read-only"):
        action.position[0] = 1.0
