"""The process's worker threads for the numba kernels (which release the GIL): one shared pool.

The solver's channels and slabs run on it;
its size is the cores this process may use, at most numba's thread count.
"""

from __future__ import annotations

import os
import threading
from concurrent.futures import ThreadPoolExecutor

import numba

_POOL: ThreadPoolExecutor | None = None
_POOL_SIZE = 0
_POOL_LOCK = threading.Lock()


def worker_pool(n_workers: int) -> ThreadPoolExecutor:
    """One shared pool of solver threads (the kernels release the GIL)."""
    global _POOL, _POOL_SIZE
    with _POOL_LOCK:
        if _POOL is None or _POOL_SIZE != n_workers:
            if _POOL is not None:
                _POOL.shutdown(wait=False)
            _POOL = ThreadPoolExecutor(max_workers=n_workers, thread_name_prefix="sss-solver")
            _POOL_SIZE = n_workers
        return _POOL


def default_workers() -> int:
    """Solver threads: numba's thread count, at most the cores this process may use."""
    try:
        cores = len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        cores = os.cpu_count() or 1
    return max(1, min(cores, numba.get_num_threads()))
