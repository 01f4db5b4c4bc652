"""``RadarSensorSim.frame`` casts the actors' direct rays, the clutter's and the ghosts'
reflected legs in ONE ``Room.attenuation_db`` call (a speed-up): its frames must be bit for
bit what the three separate casts (``ghosts()``, ``ClutterField.scatterers`` with its own
cast) give, for a fixed and a moving radar, over furniture that occludes."""

from __future__ import annotations

import numpy as np
from radar_fixtures import walker

from emfall.config import SimRadarConfig
from emfall.geometry import RadarMount, se2_transform
from emfall.sim.home.standard_rooms import make_room
from emfall.sim.people.body import _cross
from emfall.sim.radar.model import merge_detections
from emfall.sim.radar.scatterers import Scatterers
from emfall.sim.radar.sensor import RadarSensorSim, SensorFrame

MOUNT = RadarMount(height_m=1.1)


def _separate_casts(
    sim: RadarSensorSim, T_WS: np.ndarray, v_s: np.ndarray, actors: Scatterers
) -> SensorFrame:
    """The frame as composed before the single cast (three ray casts)."""
    p_r = T_WS[:3, 3]
    parts = [actors]
    direct = sim.room.attenuation_db(p_r, actors.position_w)
    losses = [2.0 * direct]
    assert sim.multipath is not None
    assert sim.clutter is not None
    ghosts = sim.multipath.ghosts(p_r, v_s, actors, direct_loss_db=direct, boresight_w=T_WS[:3, 1])
    parts.append(ghosts.scatterers)
    losses.append(ghosts.loss_db)
    clutter, clutter_loss = sim.clutter.scatterers(p_r, sim.rng)
    assert clutter_loss is not None
    parts.append(clutter)
    losses.append(clutter_loss)
    points, labels = sim.model.detect(
        Scatterers.concat(parts), T_WS, v_s, sim.rng, extra_loss_db=np.concatenate(losses)
    )
    in_view = sim.in_view(T_WS, actors)
    assert sim.false_alarms is not None
    fa_points, fa_labels = sim.false_alarms.sample(sim.rng, active=in_view)
    points, labels = merge_detections(points, labels, fa_points, fa_labels, sim.cfg.max_points)
    return SensorFrame(points, labels, in_view)


def test_one_cast_gives_the_frames_of_three_casts_bit_for_bit() -> None:
    room = make_room("kitchen", np.random.default_rng(3))
    cfg = SimRadarConfig()
    x, y, yaw = room.radar_pose_xy_yaw
    one = RadarSensorSim(room, cfg, rng=np.random.default_rng(11))
    three = RadarSensorSim(room, cfg, rng=np.random.default_rng(11))
    walk_rng = np.random.default_rng(5)
    n_points = 0
    for i in range(120):
        moving = i >= 60  # a fixed radar, then one driving sideways and turning
        dx = 0.02 * (i - 60) if moving else 0.0
        T_WS = se2_transform(x + dx, y + 0.5 * dx, yaw + 0.3 * dx) @ MOUNT.T_RS
        v_s = np.array([0.36, 0.18, 0.0]) if moving else np.zeros(3)
        actors = walker((i * 0.055) % 2.0, (1.5, 0.8), 0.7, 1.0, walk_rng)
        a = one.frame(i * 0.055, T_WS, v_s, actors)
        b = _separate_casts(three, T_WS, v_s, actors)
        assert a.points.tobytes() == b.points.tobytes(), i
        assert a.labels.tobytes() == b.labels.tobytes(), i
        assert a.in_view == b.in_view
        n_points += a.points.size
    assert n_points > 200  # the frames are not empty


def test_cross_is_numpys_bit_for_bit() -> None:
    rng = np.random.default_rng(2)
    a = rng.normal(size=(500, 3)) * 10.0 ** rng.uniform(-6, 6, (500, 1))
    b = rng.normal(size=(500, 3))
    a[::7] = 0.0
    b[::5] *= -0.0
    assert _cross(a, b).tobytes() == np.cross(a, b).tobytes()
