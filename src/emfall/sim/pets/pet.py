"""Simulated pets: a quadruped (cat, small dog, medium dog) that walks, trots, sits, lies
and jumps off furniture.

Sizes and speeds are from radar-facts.md §3: cat 0.20–0.30 m at the shoulder and
0.40–0.50 m long, small dog 0.25–0.40 m, medium dog 0.45–0.60 m high and 0.7–0.9 m long;
walk 0.3–1.0 m/s, trot 1–2.5 m/s. A jump off a seat is ballistic: from 0.45 m the body
lands at about 3 m/s, a fall-like burst but small and low (the body stays below 0.6 m).

The body is 7 capsules (trunk, head, tail, four legs) whose scattering candidates are
sampled like the person's (``emfall.sim.people.body.sample_capsules``). RCS is area-based with the
person's RCS per projected area times ``FUR_FACTOR`` (calibrated for detectability, see
below), so a cat returns roughly a tenth of a person's RCS and a medium dog about 40 %.

Species sizes and the kinematics live in ``emfall.sim.pets.body``, ``PetScript`` in
``emfall.sim.pets.timeline``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from emfall.sim.people.body import Body, sample_capsules
from emfall.sim.people.pose_cache import PosePairCache
from emfall.sim.people.skeleton import BodyDims
from emfall.sim.pets.body import (
    PET_SEGMENT_CANDIDATES,
    PET_SEGMENT_DISTAL,
    PET_SEGMENT_PARTS,
    PET_SEGMENT_PROXIMAL,
    PetParam,
    Species,
    pet_forward_kinematics,
)
from emfall.sim.pets.timeline import PetScript
from emfall.sim.radar.scatterers import ObjectKind, Scatterers
from emfall.sim.scenes.truth import ObjectTruth

__all__ = ["Pet"]

F64 = NDArray[np.float64]

#: RCS per projected area of a pet relative to a clothed person. Set so that, with the
#: calibrated radar, a walking / trotting pet at 2-6 m gives points in about 25 % (cat),
#: 35 % (small dog) and 60 % (medium dog) of frames: small animals are detected, but
#: unreliably (radar-facts.md section 3: 46 % sensitivity in one study). An engineering
#: calibration, not a measured RCS.
FUR_FACTOR = 2.0


# RCS per m² of projected area of a clothed person (emfall.sim.people.body).
_PER_AREA_HUMAN = Body(BodyDims(1.75)).rcs_per_area


class Pet:
    """A simulated pet following a ``PetScript``.

    Parameters
    ----------
    object_id
        Id carried by the truth and by every scatterer.
    species
        Must match the script's species.
    script
        The timeline.
    dt_s
        Finite-difference step for velocities (s).
    """

    def __init__(
        self,
        object_id: int,
        species: Species,
        script: PetScript,
        *,
        dt_s: float = 0.005,
    ):
        if script.species != species:
            raise ValueError(
                f"Pet {object_id}: the script is for a {script.species!r}, not {species!r}"
            )
        self.object_id = int(object_id)
        self.species = species
        self.script = script
        self.dt_s = float(dt_s)
        size = script.size
        self._radii = np.array(
            [size.body_radius_m, 0.55 * size.body_radius_m, 0.12 * size.body_radius_m]
            + [0.22 * size.body_radius_m] * 4
        )
        self._segment = np.repeat(np.arange(7), PET_SEGMENT_CANDIDATES)
        self._part = np.repeat(PET_SEGMENT_PARTS, PET_SEGMENT_CANDIDATES)
        per_area = _PER_AREA_HUMAN * FUR_FACTOR
        self._rcs_per_area_cand = per_area / PET_SEGMENT_CANDIDATES.astype(np.float64)
        self._breathes = self._segment == 0
        self._poses = PosePairCache(
            script.params, lambda q: pet_forward_kinematics(q, size), self.dt_s
        )

    @property
    def duration_s(self) -> float:
        """Length of the script (s)."""
        return self.script.duration_s

    def joints(self, t_s: ArrayLike) -> F64:
        """``(T, 12, 3)`` pet joints (m, world)."""
        return pet_forward_kinematics(self.script.params(t_s), self.script.size)

    def prefetch(self, t_s: ArrayLike) -> None:
        """Evaluate the poses of the upcoming frame times ``t_s`` ``(T,)`` in one pass (a
        speed-up only: ``truth`` and ``scatterers`` at those times return the same values)."""
        self._poses.prefetch(np.asarray(t_s, dtype=np.float64))

    def truths(self, t_s: ArrayLike) -> list[ObjectTruth]:
        """Ground truth at many times."""
        t = np.atleast_1d(np.asarray(t_s, dtype=np.float64))
        n = t.shape[0]
        q = self.script.params(np.concatenate([t - self.dt_s, t]))
        j = pet_forward_kinematics(q, self.script.size)
        centre = 0.5 * (j[:, 0] + j[:, 1])
        vel = (centre[n:] - centre[:n]) / self.dt_s
        za, zb = j[n:, PET_SEGMENT_PROXIMAL, 2], j[n:, PET_SEGMENT_DISTAL, 2]
        top = (np.maximum(za, zb) + self._radii).max(axis=1)
        return [
            ObjectTruth(
                object_id=self.object_id,
                kind="pet",
                activity=self.script.activity(float(t[k])),
                fall_phase="none",
                centre=centre[n + k],
                velocity=vel[k],
                top_z=float(top[k]),
                heading_rad=float(q[n + k, PetParam.YAW]),
                subject_id=self.species,
            )
            for k in range(n)
        ]

    def truth(self, t_s: float) -> ObjectTruth:
        """Ground truth at ``t_s`` (shares the pose cache with ``scatterers``)."""
        q, j = self._poses.pair(float(t_s))
        centre = 0.5 * (j[:, 0] + j[:, 1])
        top = (
            np.maximum(j[1, PET_SEGMENT_PROXIMAL, 2], j[1, PET_SEGMENT_DISTAL, 2]) + self._radii
        ).max()
        return ObjectTruth(
            object_id=self.object_id,
            kind="pet",
            activity=self.script.activity(float(t_s)),
            fall_phase="none",
            centre=centre[1],
            velocity=(centre[1] - centre[0]) / self.dt_s,
            top_z=float(top),
            heading_rad=float(q[1, PetParam.YAW]),
            subject_id=self.species,
        )

    def scatterers(
        self, t_s: float, radar_position_w: ArrayLike, rng: np.random.Generator
    ) -> Scatterers:
        """Scattering candidates at ``t_s`` on the side facing ``radar_position_w``."""
        q, j = self._poses.pair(float(t_s))
        pos, vel, rcs = sample_capsules(
            j[1, PET_SEGMENT_PROXIMAL],
            j[1, PET_SEGMENT_DISTAL],
            j[0, PET_SEGMENT_PROXIMAL],
            j[0, PET_SEGMENT_DISTAL],
            self._radii,
            self._segment,
            self._rcs_per_area_cand,
            np.where(self._breathes, q[1, PetParam.BREATH], 0.0),
            np.where(self._breathes, q[0, PetParam.BREATH], 0.0),
            self.dt_s,
            float(q[1, PetParam.YAW] - q[0, PetParam.YAW]),
            np.asarray(radar_position_w, dtype=np.float64),
            rng,
            1.2,
        )
        n = pos.shape[0]
        return Scatterers(
            position_w=pos,
            velocity_w=vel,
            rcs_m2=rcs,
            object_id=np.full(n, self.object_id, dtype=np.int32),
            kind=np.full(n, ObjectKind.PET, dtype=np.uint8),
            part=self._part.copy(),
        )
