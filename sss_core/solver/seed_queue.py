"""How the bucket solvers take in their seeds: in order of value, each when its bucket comes up (numba, inline).

Every bucket solver (:mod:`sss_core.solver.serial`, :mod:`sss_core.solver.buckets`,
:mod:`sss_core.solver.channels`) keeps its seeds sorted by value and lets
each join when the bucket its value falls in is settled; when nothing is
queued it jumps straight to the next seed's bucket.
"""

from __future__ import annotations

import numba
import numpy as np
from numpy.typing import NDArray


@numba.njit(cache=True, nogil=True, inline="always")
def seed_bucket(seed_depth: NDArray[np.float64], order: NDArray[np.int64], next_seed: int, inv_delta: float) -> np.int64:
    """The bucket of the next seed in value order."""
    return np.int64(seed_depth[order[next_seed]] * inv_delta)


@numba.njit(cache=True, nogil=True, inline="always")
def first_bucket(seed_depth: NDArray[np.float64], order: NDArray[np.int64], inv_delta: float) -> np.int64:
    """The bucket a solve starts at: the lowest seed's (0 with no seeds)."""
    return seed_bucket(seed_depth, order, 0, inv_delta) if order.shape[0] > 0 else np.int64(0)


@numba.njit(cache=True, nogil=True, inline="always")
def next_bucket(current: np.int64, live: int, seed_depth: NDArray[np.float64], order: NDArray[np.int64],
                next_seed: int, inv_delta: float) -> np.int64:
    """The bucket to settle now: ``current``, or the next seed's when nothing is queued."""
    if live == 0:
        b = seed_bucket(seed_depth, order, next_seed, inv_delta)
        if b > current:
            return b
    return current


@numba.njit(cache=True, nogil=True, inline="always")
def due_seeds(seed_index: NDArray[np.int64], seed_depth: NDArray[np.float64], order: NDArray[np.int64],
              next_seed: int, current: np.int64, inv_delta: float, dist: NDArray[np.float64],
              due: NDArray[np.int64]) -> tuple[int, int]:
    """The seeds whose bucket has come: from ``next_seed`` in value order, those in a bucket up to ``current``.

    Writes the voxels of those whose value still stands in ``dist`` (not
    beaten by a neighbour's light, nor a duplicate voxel's smaller value) to
    ``due`` (room for every seed), and returns the next seed in order and how
    many were written. Each solver then queues them in its own structure,
    skipping what its state says is queued or settled already.
    """
    n_due = 0
    while next_seed < order.shape[0] and seed_bucket(seed_depth, order, next_seed, inv_delta) <= current:
        i = order[next_seed]
        next_seed += 1
        s = seed_index[i]
        if dist[s] == seed_depth[i]:
            due[n_due] = s
            n_due += 1
    return next_seed, n_due
