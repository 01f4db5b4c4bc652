"""The pose pair an actor needs per frame, computed once for its truth and its scatterers."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

__all__ = ["PosePairCache"]

F64 = NDArray[np.float64]


class PosePairCache:
    """Pose parameters and joint positions at ``(t − dt, t)`` for the last few times ``t``.

    A frame asks an actor for its truth and for its scatterers at the same time; velocities
    come from the difference of the two poses. Both calls share one evaluation.

    Parameters
    ----------
    params
        Pose parameters at times ``(T,)`` → ``(T, N_PARAMS)``.
    joints
        Forward kinematics of those parameters → ``(T, N_JOINTS, 3)``.
    dt_s
        The finite-difference step (s).
    size
        How many recent times to keep.
    """

    def __init__(
        self,
        params: Callable[[F64], F64],
        joints: Callable[[F64], F64],
        dt_s: float,
        size: int = 4,
    ) -> None:
        self._params = params
        self._joints = joints
        self.dt_s = dt_s
        self._size = size
        self._cache: dict[float, tuple[F64, F64]] = {}
        self._ahead: dict[float, tuple[F64, F64]] = {}

    def prefetch(self, times_s: F64) -> None:
        """Evaluate the pairs of many upcoming times ``(T,)`` in one vectorised pass.

        A frame needs two poses; evaluating them two at a time spends most of the time in
        numpy's per-call overhead. The results are the same numbers (every step is
        elementwise in time); the previous prefetch is dropped, so memory stays bounded by
        one batch.
        """
        ts = np.asarray(times_s, dtype=np.float64).reshape(-1)
        both = np.stack([ts - self.dt_s, ts], axis=1).reshape(-1)
        q = self._params(both)
        j = self._joints(q)
        self._ahead = {
            float(t): (q[2 * k : 2 * k + 2], j[2 * k : 2 * k + 2]) for k, t in enumerate(ts)
        }

    def pair(self, t_s: float) -> tuple[F64, F64]:
        """``(params, joints)`` at ``(t_s − dt_s, t_s)``: shapes ``(2, P)`` and ``(2, J, 3)``."""
        hit = self._ahead.get(t_s)
        if hit is None:
            hit = self._cache.get(t_s)
        if hit is None:
            q = self._params(np.array([t_s - self.dt_s, t_s]))
            hit = (q, self._joints(q))
            if len(self._cache) >= self._size:
                self._cache.pop(next(iter(self._cache)))
            self._cache[t_s] = hit
        return hit
