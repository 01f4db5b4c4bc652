"""DBSCAN clustering of stacked radar points (paper §III-B, "clustering–EKF tracking").

Both clusterers take a ``(N, D)`` float64 feature matrix (here world ``x, y``, ``z_scale · z``
and ``doppler_scale · doppler``) and return ``(N,)`` int labels, ``-1`` for noise, with
scikit-learn's DBSCAN semantics: a point is *core* when at least ``min_samples`` points (itself
included) lie within ``eps`` (Euclidean, ``<=``); clusters are the connected components of core
points under the ``eps`` neighbourhood; a non-core point within ``eps`` of a core point is a
border point of that cluster. scikit-learn numbers clusters in the order of their
lowest-index core point and gives an ambiguous border point to the first cluster that reaches
it; :class:`KDTreeDBSCAN` follows the same rules, so the two give the same labels.

scikit-learn's ``DBSCAN.fit`` costs 0.3–1.5 ms per call. :class:`KDTreeDBSCAN` uses a dense
pairwise distance matrix for small inputs (the radar's usual 5–60 stacked points) and scipy's
``cKDTree`` neighbour pairs plus sparse connected components for large ones.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np
from numpy.typing import NDArray
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

__all__ = ["Clusterer", "KDTreeDBSCAN", "SklearnDBSCAN", "make_clusterer"]

F64 = NDArray[np.float64]
I64 = NDArray[np.int64]

#: Above this many points the dense N x N distance matrix costs more than a k-d tree.
_DENSE_MAX = 160


class Clusterer(Protocol):
    """One small interface for every clusterer."""

    eps: float
    min_samples: int

    def fit_predict(self, features: F64) -> I64:
        """Labels ``(N,)`` for features ``(N, D)``: cluster index from 0, ``-1`` = noise."""
        ...


def _check(eps: float, min_samples: int) -> None:
    if not eps > 0:
        raise ValueError(f"The 'eps' parameter must be > 0. Got {eps} instead.")
    if min_samples < 1:
        raise ValueError(f"The 'min_samples' parameter must be >= 1. Got {min_samples} instead.")


class KDTreeDBSCAN:
    """Vectorised DBSCAN (same partition and labels as scikit-learn's ``DBSCAN``).

    Parameters
    ----------
    eps
        Neighbourhood radius in feature units (m).
    min_samples
        Neighbours (the point itself included) that make a point core.
    """

    def __init__(self, eps: float = 0.5, min_samples: int = 3) -> None:
        _check(eps, min_samples)
        self.eps = float(eps)
        self.min_samples = int(min_samples)

    def fit_predict(self, features: F64) -> I64:
        """Labels ``(N,)``: cluster index from 0 in order of lowest core index, ``-1`` noise."""
        X = np.asarray(features, dtype=np.float64)
        n = int(X.shape[0])
        if n == 0:
            return np.zeros(0, dtype=np.int64)
        if n <= _DENSE_MAX:
            return self._dense(X)
        return self._sparse(X)

    def _dense(self, X: F64) -> I64:
        n = X.shape[0]
        diff = X[:, None, :] - X[None, :, :]
        adj = np.einsum("ijk,ijk->ij", diff, diff) <= self.eps * self.eps
        # (the radar's 5-60 points: numpy's per-call cost dominates, so the cheapest
        # spellings — count_nonzero, take, ufunc reduce, byte compares — are used)
        core = np.count_nonzero(adj, axis=1) >= self.min_samples
        labels = np.full(n, -1, dtype=np.int64)
        core_idx = np.flatnonzero(core)
        if not core_idx.shape[0]:
            return labels
        cadj = adj.take(core_idx, axis=0).take(core_idx, axis=1)
        # label propagation: every core takes the smallest index among its core neighbours
        # until nothing changes; converges to the minimum index of each component
        comp = np.arange(core_idx.shape[0])
        big = core_idx.shape[0]
        minimum = np.minimum.reduce
        while True:
            new = minimum(np.where(cadj, comp[None, :], big), axis=1)
            new = new[new]  # pointer jumping halves the remaining path length
            if new.tobytes() == comp.tobytes():
                break
            comp = new
        return _finish(labels, adj, core, core_idx, comp)

    def _sparse(self, X: F64) -> I64:
        n = X.shape[0]
        tree = cKDTree(X)
        pairs = tree.query_pairs(self.eps, output_type="ndarray")
        counts = 1 + np.bincount(pairs.ravel(), minlength=n)
        core = counts >= self.min_samples
        labels = np.full(n, -1, dtype=np.int64)
        if not core.any():
            return labels
        core_idx = np.flatnonzero(core)
        pos = np.full(n, -1, dtype=np.int64)
        pos[core_idx] = np.arange(core_idx.shape[0])
        both = core[pairs[:, 0]] & core[pairs[:, 1]] if pairs.shape[0] else np.zeros(0, bool)
        cp = pairs[both]
        m = core_idx.shape[0]
        graph = csr_matrix(
            (np.ones(cp.shape[0], dtype=np.int8), (pos[cp[:, 0]], pos[cp[:, 1]])), shape=(m, m)
        )
        _, raw = connected_components(graph, directed=False)
        # component representative = its lowest core position (so ordering matches dense)
        first = np.full(int(raw.max()) + 1, m, dtype=np.int64)
        np.minimum.at(first, raw, np.arange(m))
        comp = first[raw]
        # border points: non-core points with a core neighbour
        cluster_of_core = np.full(n, -1, dtype=np.int64)
        order = np.empty(m, dtype=np.int64)
        uniq = np.unique(comp)
        order[uniq] = np.arange(uniq.shape[0])
        cluster_of_core[core_idx] = order[comp]
        labels[core_idx] = order[comp]
        if pairs.shape[0]:
            a, b = pairs[:, 0], pairs[:, 1]
            s1 = core[a] & ~core[b]
            s2 = core[b] & ~core[a]
            tgt = np.concatenate([b[s1], a[s2]])
            if tgt.shape[0]:
                cand = np.concatenate([cluster_of_core[a[s1]], cluster_of_core[b[s2]]])
                # a border point takes the lowest-numbered cluster among its core neighbours
                order_ = np.lexsort((cand, tgt))
                tgt, cand = tgt[order_], cand[order_]
                first_ = np.ones(tgt.shape[0], dtype=bool)
                first_[1:] = tgt[1:] != tgt[:-1]
                labels[tgt[first_]] = cand[first_]
        return labels


def _finish(
    labels: I64,
    adj: NDArray[np.bool_],
    core: NDArray[np.bool_],
    core_idx: I64,
    comp: I64,
) -> I64:
    """Number components by their lowest core index; attach border points."""
    # representatives are the lowest core positions: each is its own representative, and
    # their running count numbers the clusters in that order (as np.unique would)
    position = np.arange(core_idx.shape[0])
    order = np.add.accumulate(comp == position) - 1
    core_cluster = order[comp]
    labels[core_idx] = core_cluster
    border = np.flatnonzero(~core)
    if border.shape[0]:
        nb = adj.take(border, axis=0).take(core_idx, axis=1)
        has = np.logical_or.reduce(nb, axis=1)
        if np.count_nonzero(has):
            big = np.iinfo(np.int64).max
            cand = np.minimum.reduce(np.where(nb[has], core_cluster[None, :], big), axis=1)
            labels[border[has]] = cand
    return labels


class SklearnDBSCAN:
    """scikit-learn's ``DBSCAN`` behind the same interface (the peer; needs scikit-learn)."""

    def __init__(self, eps: float = 0.5, min_samples: int = 3) -> None:
        _check(eps, min_samples)
        self.eps = float(eps)
        self.min_samples = int(min_samples)
        from sklearn.cluster import DBSCAN  # type: ignore[import-untyped]  # optional, on use

        self._model = DBSCAN(eps=self.eps, min_samples=self.min_samples)

    def fit_predict(self, features: F64) -> I64:
        """Labels ``(N,)`` as scikit-learn gives them."""
        X = np.asarray(features, dtype=np.float64)
        if X.shape[0] == 0:
            return np.zeros(0, dtype=np.int64)
        out: I64 = np.asarray(self._model.fit_predict(X), dtype=np.int64)
        return out


def make_clusterer(kind: str, eps: float, min_samples: int) -> Clusterer:
    """The clusterer named by ``perception.clusterer`` (``"kdtree"`` or ``"sklearn"``)."""
    if kind == "kdtree":
        return KDTreeDBSCAN(eps, min_samples)
    if kind == "sklearn":
        return SklearnDBSCAN(eps, min_samples)
    raise ValueError(f"The 'clusterer' parameter must be 'kdtree' or 'sklearn'. Got {kind!r}.")
