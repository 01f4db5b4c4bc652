"""One simulated radar in one room: occlusion, ghosts, clutter, false alarms, detection.

``RadarSensorSim.frame`` is what a scene composer calls once per frame with the actors'
scatterers (people and pets, world frame); it returns a :class:`SensorFrame`: the frame's
points in the sensor frame {S}, their per-point ground-truth labels and whether a person or
pet was in view (the presence of TLV 1021). The sensor keeps no per-frame state.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from emfall.config import SimRadarConfig
from emfall.sim.home.clutter import ClutterField, FalseAlarmModel
from emfall.sim.home.multipath import MultipathModel
from emfall.sim.home.room import Room
from emfall.sim.radar.model import RadarModel, merge_detections
from emfall.sim.radar.scatterers import ObjectKind, Scatterers

__all__ = ["RadarSensorSim", "SensorFrame"]

F64 = NDArray[np.float64]


@dataclass(frozen=True, slots=True, eq=False)
class SensorFrame:
    """One simulated radar frame.

    Attributes
    ----------
    points
        ``(M,)`` ``POINT_DTYPE`` in the sensor frame, ``M <= max_points``.
    labels
        ``(M,)`` ``LABEL_DTYPE``: source object id, ``ObjectKind`` and ``BodyPart``.
    in_view
        Whether a person or pet lay inside the azimuth FOV and range (see
        ``RadarSensorSim.in_view``): the presence of TLV 1021, and what set this frame's
        false-alarm rate.
    """

    points: NDArray[np.void]
    labels: NDArray[np.void]
    in_view: bool


class RadarSensorSim:
    """A TI IWR6843ISK (3D People Tracking) in a furnished room.

    Parameters
    ----------
    room
        The room: furniture occludes, walls / floor / reflective furniture make ghosts, every
        surface is static clutter (sampled once, here).
    cfg
        Radar model settings.
    rng
        The one random source of this sensor (fluctuation, noise, residue, false alarms);
        public so that a composer can restart it (``SceneSimulator`` does at every run).
    multipath, clutter, false_alarms
        Switch the three effects off for tests or ablations.
    """

    def __init__(
        self,
        room: Room,
        cfg: SimRadarConfig,
        *,
        rng: np.random.Generator,
        multipath: bool = True,
        clutter: bool = True,
        false_alarms: bool = True,
    ) -> None:
        self.room = room
        self.cfg = cfg
        self.rng = rng
        self.model = RadarModel(cfg)
        self.multipath = MultipathModel(room, cfg) if multipath else None
        self.clutter = ClutterField(room, cfg) if clutter else None
        self.false_alarms = FalseAlarmModel(cfg) if false_alarms else None
        self._cos_az_fov = np.cos(np.deg2rad(cfg.azimuth_fov_deg))

    def in_view(self, T_WS: ArrayLike, actors: Scatterers) -> bool:
        """Whether any person or pet scatterer lies inside the azimuth FOV and range.

        This is the presence that sets the false-alarm rate (and a natural TLV 1021 value).
        """
        T_WS = np.asarray(T_WS, dtype=np.float64)
        live = (actors.kind == ObjectKind.PERSON) | (actors.kind == ObjectKind.PET)
        if not live.any():
            return False
        p_s = (actors.position_w[live] - T_WS[:3, 3]) @ T_WS[:3, :3]
        r_xy = np.hypot(p_s[:, 0], p_s[:, 1])
        r = np.sqrt(r_xy**2 + p_s[:, 2] ** 2)
        ok = (p_s[:, 1] >= self._cos_az_fov * r_xy) & (r <= self.cfg.max_range_m)
        return bool(ok.any())

    def frame(
        self,
        t_s: float,
        T_WS: ArrayLike,
        v_sensor_w: ArrayLike,
        actor_scatterers: Scatterers,
    ) -> SensorFrame:
        """Simulate one radar frame.

        Parameters
        ----------
        t_s
            Frame time (s); kept for composers and future time-dependent effects.
        T_WS
            ``(4, 4)`` sensor {S} → world {W} at this frame (e.g. ``Platform.T_WS()``).
        v_sensor_w
            ``(3,)`` antenna velocity in the world frame (m/s), including ego-motion.
        actor_scatterers
            People and pets, world frame.

        Returns
        -------
        SensorFrame
            Points, labels and presence of the frame.
        """
        del t_s  # the model is stationary in time; the argument keeps the call explicit
        T = np.asarray(T_WS, dtype=np.float64)
        v_s = np.asarray(v_sensor_w, dtype=np.float64).reshape(3)
        p_r = T[:3, 3]
        parts = [actor_scatterers]
        # One ray cast a frame: the actors' direct rays, the clutter's and the ghosts'
        # reflected legs (bit for bit what separate casts give; the multipath model draws
        # no random numbers, so the clutter's draws may come first).
        clutter = None
        if self.clutter is not None:
            clutter, _ = self.clutter.scatterers(p_r, self.rng, occlusion=False)
        paths = None
        if self.multipath is not None:
            paths = self.multipath.ghost_paths(p_r, v_s, actor_scatterers)
        targets = [actor_scatterers.position_w]
        if clutter is not None:
            targets.append(clutter.position_w)
        n_direct = sum(t.shape[0] for t in targets)
        origins = [np.broadcast_to(p_r, (n_direct, 3))]
        if paths is not None:
            leg_origins, leg_targets = paths.rays()
            origins.append(leg_origins)
            targets.append(leg_targets)
        cast = self.room.attenuation_db(np.concatenate(origins), np.concatenate(targets))
        n_actors = len(actor_scatterers)
        direct = cast[:n_actors]
        losses = [2.0 * direct]
        if paths is not None:
            assert self.multipath is not None
            ghosts = self.multipath.finish(
                paths,
                direct_loss_db=direct,
                boresight_w=T[:3, 1],
                legs_loss_db=cast[n_direct:],
            )
            parts.append(ghosts.scatterers)
            losses.append(ghosts.loss_db)
        if clutter is not None:
            parts.append(clutter)
            losses.append(2.0 * cast[n_actors:n_direct])
        everything = Scatterers.concat(parts)
        loss = np.concatenate(losses)
        points, labels = self.model.detect(everything, T, v_s, self.rng, extra_loss_db=loss)
        in_view = self.in_view(T, actor_scatterers)
        if self.false_alarms is not None:
            fa_points, fa_labels = self.false_alarms.sample(self.rng, active=in_view)
            points, labels = merge_detections(
                points, labels, fa_points, fa_labels, self.cfg.max_points
            )
        return SensorFrame(points, labels, in_view)
