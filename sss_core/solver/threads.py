"""The process's worker threads for the numba kernels (which release the GIL): shared pools, one per size.

The solver's channels and slabs run on a pool of as many threads as the
cores this process may use (at most numba's thread count), and the soft
model's channels (:mod:`sss_core.solver.soft`) on one of a thread per
channel. Each size is made once and kept, so callers of different sizes do
not replace each other's pool, and none runs on more threads than it asked for.
"""

from __future__ import annotations

import os
import threading
from concurrent.futures import ThreadPoolExecutor

import numba

_POOLS: dict[int, ThreadPoolExecutor] = {}
_POOL_LOCK = threading.Lock()


def worker_pool(n_workers: int) -> ThreadPoolExecutor:
    """The shared pool of ``n_workers`` solver threads (the kernels release the GIL), made on first use."""
    with _POOL_LOCK:
        pool = _POOLS.get(n_workers)
        if pool is None:
            pool = _POOLS[n_workers] = ThreadPoolExecutor(max_workers=n_workers,
                                                          thread_name_prefix=f"sss-solver-{n_workers}")
        return pool


def default_workers() -> int:
    """Solver threads: numba's thread count, at most the cores this process may use."""
    try:
        cores = len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        cores = os.cpu_count() or 1
    return max(1, min(cores, numba.get_num_threads()))
