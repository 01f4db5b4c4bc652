"""Order-preserving map over worker processes for the evaluation's independent jobs.

The protocol's splits (one model trained and tested per scenario type, split and method)
share nothing but their read-only inputs, so they can run in parallel. :func:`ordered_map`
hands the inputs to forked workers once (copy-on-write, through a module global set before
the pool starts) instead of pickling them per job, and returns the results in the jobs'
order, so a run with ``workers = 2`` gives exactly the results of ``workers = 1`` (every job
is seeded by its own split and method, never by what ran before it in the same process).

Where the platform has no ``fork`` (Windows, macOS' default), or with ``workers <= 1``, the
jobs run in this process.
"""

from __future__ import annotations

import multiprocessing
from collections.abc import Callable, Iterable, Iterator, Sequence
from typing import Any, TypeVar

__all__ = ["ordered_map", "shared"]

J = TypeVar("J")
R = TypeVar("R")

#: The read-only inputs of the running map (set in the parent before the workers fork).
_SHARED: dict[str, Any] = {}


def shared(key: str) -> Any:
    """The input ``key`` of the running :func:`ordered_map` (in a worker or this process)."""
    return _SHARED[key]


def _init_worker() -> None:
    # the evaluation's nets are tiny: one thread per worker (and no OpenMP pool to inherit)
    import torch

    torch.set_num_threads(1)


def ordered_map(
    fn: Callable[[J], R],
    jobs: Sequence[J],
    *,
    workers: int,
    inputs: dict[str, Any],
) -> Iterator[R]:
    """``fn(job)`` for every job, in the jobs' order, in up to ``workers`` processes.

    ``fn`` must be a module-level function that reads its inputs with :func:`shared`.
    """
    _SHARED.clear()
    _SHARED.update(inputs)
    try:
        if workers <= 1 or len(jobs) <= 1 or "fork" not in multiprocessing.get_all_start_methods():
            for job in jobs:
                yield fn(job)
            return
        from concurrent.futures import ProcessPoolExecutor

        ctx = multiprocessing.get_context("fork")
        with ProcessPoolExecutor(
            max_workers=min(workers, len(jobs)), mp_context=ctx, initializer=_init_worker
        ) as pool:
            results: Iterable[R] = pool.map(fn, jobs)
            yield from results
    finally:
        _SHARED.clear()
