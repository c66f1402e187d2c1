"""What a Dask worker runs for one case: the comparison, the panel as bytes, the rows; never an exception.

The worker writes nothing into the sweep's folder: it returns the panel and
the case's JSON, and the process that runs the sweep writes them
(:func:`sss_core.sweep.results.write_case_files`), so the folder need not be
shared with the workers. What workers share is the project's cache
(:mod:`sss_core.cache`: tetrahedral meshes, path-traced images) and numba's
cache of compiled kernels; :func:`worker_environment` names them, and
:func:`run_case` sets them in the worker's environment before the first
kernel module is imported (a ``LocalCluster`` also starts its workers with
them).

This module imports nothing heavy at the top: unpickling :func:`run_case` on
a fresh worker must not import numba before ``NUMBA_CACHE_DIR`` is set.
"""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Mapping
from typing import Any

#: Test-only hook: a worker given a case of this id ends its own process (``os._exit``) instead of running it,
#: as a worker killed mid-case (out of memory, a pre-empted node) would.
TEST_EXIT_VARIABLE = "SSS_SWEEP_TEST_EXIT_CASE"
#: numba's variable for its cache of compiled kernels.
NUMBA_CACHE_VARIABLE = "NUMBA_CACHE_DIR"


def worker_environment() -> dict[str, str]:
    """The variables every worker gets: the project's cache folder, numba's cache folder and threading layer.

    The project's cache is this process's (:func:`sss_core.cache.cache_root`).
    numba's is ``NUMBA_CACHE_DIR`` when this process has it; otherwise the
    workers keep numba's default, the ``__pycache__`` beside the code, which
    every process of this installation shares (``sss render`` included), so
    that a worker reads the kernels compiled before instead of compiling them
    again (a fresh folder costs each worker every kernel once: 90 s here).

    Examples
    --------
    >>> import os
    >>> from sss_core.sweep.task import worker_environment
    >>> os.environ["SSS_CACHE_DIR"], os.environ["NUMBA_CACHE_DIR"] = "/tmp/sss-cache-example", "/tmp/numba-example"
    >>> environment = worker_environment()
    >>> environment["SSS_CACHE_DIR"], environment["NUMBA_CACHE_DIR"]
    ('/tmp/sss-cache-example', '/tmp/numba-example')
    >>> del os.environ["SSS_CACHE_DIR"], os.environ["NUMBA_CACHE_DIR"]
    """
    from sss_core import numba_environment
    from sss_core.cache import ENV_VAR, cache_root

    environment = {ENV_VAR: str(cache_root()), **numba_environment()}
    for name in (NUMBA_CACHE_VARIABLE, TEST_EXIT_VARIABLE):
        if os.environ.get(name):
            environment[name] = os.environ[name]
    return environment


def apply_environment(environment: Mapping[str, str]) -> None:
    """Set ``environment`` in this process (a worker started by hand did not get it at its start)."""
    os.environ.update(environment)
    numba_config = sys.modules.get("numba.core.config")
    if numba_config is not None and NUMBA_CACHE_VARIABLE in environment:
        # numba is imported already: kernel modules imported from now on cache there too.
        numba_config.CACHE_DIR = environment[NUMBA_CACHE_VARIABLE]  # type: ignore[attr-defined]


def worker_address() -> str:
    """The Dask worker's address, or ``local`` outside a worker."""
    try:
        from distributed import get_worker

        return str(get_worker().address)
    except (ImportError, ValueError):
        return "local"


def describe_failure(error: BaseException) -> str:
    """One sentence for why a case failed: the library's own sentence, or the exception's type and text.

    Examples
    --------
    >>> from sss_core.errors import SSSInputError
    >>> from sss_core.sweep.task import describe_failure
    >>> describe_failure(SSSInputError("The disk is full.")), describe_failure(KeyError("x"))
    ('The disk is full.', "KeyError: 'x'")
    """
    from sss_core.errors import SSSInputError

    if isinstance(error, SSSInputError):
        return " ".join(str(error).split())
    if isinstance(error, MemoryError):
        return "There was not enough memory on its worker for this case; choose a lower resolution."
    if isinstance(error, SystemExit):
        return f"A component stopped the case (SystemExit {error.code!r})."
    text = " ".join(str(error).split())
    return f"{type(error).__name__}: {text}" if text else type(error).__name__


def run_case(payload: Mapping[str, Any], environment: Mapping[str, str], *waited_for: Any) -> dict[str, Any]:
    """Run one case; returns its record: ``status`` ``done`` (rows, panel bytes, JSON text) or ``failed`` (error).

    ``payload`` is :meth:`SweepCase.payload <sss_core.sweep.cases.SweepCase.payload>`: plain values, made into
    the case here, after ``environment`` is set.

    ``waited_for`` are the records of the cases this one waited for (the
    builders of what it shares, see :func:`sss_core.sweep.cases.placement`);
    they are not used, only waited for.
    """
    import tempfile
    import warnings
    from pathlib import Path

    apply_environment(environment)
    case_id = str(payload["case_id"])
    if environment.get(TEST_EXIT_VARIABLE) == case_id:
        os._exit(70)
    start = time.perf_counter()
    worker = worker_address()
    try:
        from sss_core.compare.case import case_document, compute_case
        from sss_core.sweep.cases import SweepCase
        from sss_core.sweep.results import SECTION, done_rows

        case = SweepCase.from_payload(payload)

        with tempfile.TemporaryDirectory(prefix="sss-sweep-") as scratch, warnings.catch_warnings():
            # A method left out of the comparison has its reason in the table; its warning would only fill the log.
            warnings.simplefilter("ignore")
            panel = Path(scratch) / "panel.png"
            result = compute_case(case.settings, case.methods, reference=case.reference, options=case.options,
                                  label=case.label, panel_path=panel, panel_size=case.panel_size,
                                  table_methods=case.table_methods, exposure=case.exposure)
            panel_bytes = panel.read_bytes()
        rows = done_rows(case, result, worker=worker, case_ms=(time.perf_counter() - start) * 1000.0)
        document = case_document(result.comparison, SECTION, {"key": case.case_id, "label": case.label,
                                                              "rows": rows})
    except (Exception, SystemExit) as error:  # the case fails and the sweep goes on
        return {"case_id": case_id, "status": "failed", "error": describe_failure(error), "worker": worker}
    return {"case_id": case_id, "status": "done", "rows": rows, "panel": panel_bytes, "document": document,
            "worker": worker}
