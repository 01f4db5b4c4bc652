"""Simulated people: subjects, scripted timelines of activities, truth and scatterers.

A :class:`Script` is built by chaining activities (each method returns the script); every
activity starts from the pose where the previous one ended, so positions are continuous.
:class:`Person` turns a script into ground truth (``ObjectTruth``) and radar scattering
centres (``Scatterers``) at any time. All randomness comes from the script's seed (the
activity details) and from the generator passed to ``scatterers`` (the sampling of
surface points), so the same seeds give the same output. ``Subject`` and
``sample_subject`` live in ``emfall.sim.people.subject``, ``Script`` in
``emfall.sim.people.script``.

Example
-------
>>> s = sample_subject(np.random.default_rng(1), "s01")
>>> script = (
...     Script((0.0, 3.0), 0.0, subject=s, seed=1)
...     .walk_to((2.0, 3.0)).stand(2.0).fall("forward").lie(10.0)
... )
>>> person = Person(1, s, script)
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from emfall.sim.people.body import Body
from emfall.sim.people.kinematics import forward_kinematics
from emfall.sim.people.pose_cache import PosePairCache
from emfall.sim.people.script import Script, ScriptEvents
from emfall.sim.people.skeleton import PoseParam
from emfall.sim.people.subject import Subject
from emfall.sim.radar.scatterers import Scatterers
from emfall.sim.scenes.truth import ObjectTruth

__all__ = ["Person"]

F64 = NDArray[np.float64]


class Person:
    """A simulated person following a script.

    Parameters
    ----------
    object_id
        Id carried by the truth and by every scatterer.
    subject
        The person (must be the subject the script was built for).
    script
        The timeline; before 0 and after ``duration_s`` the end poses are held.
    dt_s
        Finite-difference step for velocities (s).
    """

    def __init__(self, object_id: int, subject: Subject, script: Script, *, dt_s: float = 0.005):
        if script.subject != subject:
            raise ValueError(
                f"Person {object_id}: the script was built for subject "
                f"{script.subject.subject_id!r}, not {subject.subject_id!r}"
            )
        self.object_id = int(object_id)
        self.subject = subject
        self.script = script
        self.body = Body(subject.dims)
        self.dt_s = float(dt_s)
        self._poses = PosePairCache(
            script.params, lambda q: forward_kinematics(q, subject.dims), self.dt_s
        )

    @property
    def duration_s(self) -> float:
        """Length of the script (s)."""
        return self.script.duration_s

    def events(self) -> ScriptEvents:
        """The script's labelled intervals and falls."""
        return self.script.events()

    def joints(self, t_s: ArrayLike) -> F64:
        """``(T, N_JOINTS, 3)`` joint positions (m, world) at times ``t_s``."""
        t = np.atleast_1d(np.asarray(t_s, dtype=np.float64))
        return forward_kinematics(self.script.params(t), self.subject.dims)

    def truth(self, t_s: float) -> ObjectTruth:
        """Ground truth at time ``t_s`` (shares the pose cache with ``scatterers``)."""
        q, j = self._poses.pair(float(t_s))
        com = self.body.centre_of_mass(j)
        activity, phase = self.script.label(float(t_s))
        return ObjectTruth(
            object_id=self.object_id,
            kind="person",
            activity=activity,
            fall_phase=phase,
            centre=com[1],
            velocity=(com[1] - com[0]) / self.dt_s,
            top_z=float(self.body.top_z(j[1:])[0]),
            heading_rad=float(q[1, PoseParam.YAW]),
            subject_id=self.subject.subject_id,
        )

    def prefetch(self, t_s: ArrayLike) -> None:
        """Evaluate the poses of the upcoming frame times ``t_s`` ``(T,)`` in one pass (a
        speed-up only: ``truth`` and ``scatterers`` at those times return the same values)."""
        self._poses.prefetch(np.asarray(t_s, dtype=np.float64))

    def truths(self, t_s: ArrayLike) -> list[ObjectTruth]:
        """Ground truth at many times ``t_s`` ``(T,)``, evaluated in one vectorised pass."""
        t = np.atleast_1d(np.asarray(t_s, dtype=np.float64))
        both = np.concatenate([t - self.dt_s, t])
        q = self.script.params(both)
        j = forward_kinematics(q, self.subject.dims)
        com = self.body.centre_of_mass(j)
        n = t.shape[0]
        vel = (com[n:] - com[:n]) / self.dt_s
        top = self.body.top_z(j[n:])
        out = []
        for k in range(n):
            activity, phase = self.script.label(float(t[k]))
            out.append(
                ObjectTruth(
                    object_id=self.object_id,
                    kind="person",
                    activity=activity,
                    fall_phase=phase,
                    centre=com[n + k],
                    velocity=vel[k],
                    top_z=float(top[k]),
                    heading_rad=float(q[n + k, PoseParam.YAW]),
                    subject_id=self.subject.subject_id,
                )
            )
        return out

    def top_z(self, t_s: ArrayLike) -> F64:
        """``(T,)`` highest body point above the floor (m): the table-E comparison height."""
        top: F64 = self.body.top_z(self.joints(t_s))
        return top

    def scatterers(
        self, t_s: float, radar_position_w: ArrayLike, rng: np.random.Generator
    ) -> Scatterers:
        """Scattering candidates at ``t_s`` on the side facing ``radar_position_w`` ``(3,)``."""
        q, j = self._poses.pair(float(t_s))
        return self.body.scatterers(
            j[1],
            j[0],
            self.dt_s,
            float(q[1, PoseParam.YAW] - q[0, PoseParam.YAW]),
            float(q[1, PoseParam.BREATH]),
            float(q[0, PoseParam.BREATH]),
            np.asarray(radar_position_w, dtype=np.float64),
            rng,
            self.object_id,
        )
