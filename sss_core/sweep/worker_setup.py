"""What every worker of a sweep does once, when it joins: set the sweep's environment, import pymeshlab on its main thread.

A Dask worker runs tasks on a thread of its own pool. pymeshlab first
imported on such a thread corrupts the heap at the process's exit
(``malloc_consolidate(): unaligned fastbin chunk detected``, the abort the
GUI's engine avoids too, see :mod:`sss_core.geometry.mesh`); imported on the main
thread it does not. A worker plugin's ``setup`` runs on the worker's main
thread, for the workers there now and for any that join or restart later,
on a ``LocalCluster`` and on a cluster started by hand alike.

The environment (:func:`sss_core.sweep.task.worker_environment`) is set
there too, before the worker imports numba, so that ``NUMBA_CACHE_DIR``
takes effect on workers started without it.

The workers of a ``LocalCluster`` are in the terminal's process group, so
Ctrl-C reaches them as well as the sweep; they ignore it
(``ignore_interrupt``) and the sweep, which handles it, closes them.
Otherwise each would print a traceback of its own.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from distributed import WorkerPlugin


class SweepWorkerSetup(WorkerPlugin):
    """Sets ``environment``, imports pymeshlab on the worker's main thread and, if asked, ignores Ctrl-C."""

    name = "sss-sweep-worker-setup"

    def __init__(self, environment: Mapping[str, str], *, ignore_interrupt: bool = False) -> None:
        self.environment = dict(environment)
        self.ignore_interrupt = ignore_interrupt

    def setup(self, worker: Any) -> None:
        import signal
        import threading

        from sss_core.sweep.task import apply_environment

        apply_environment(self.environment)
        if self.ignore_interrupt and threading.current_thread() is threading.main_thread():
            signal.signal(signal.SIGINT, signal.SIG_IGN)
        import pymeshlab  # noqa: F401  (on this thread, see the module's docstring)
