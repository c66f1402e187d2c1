"""Running a sweep on ``dask.distributed``: the cluster, the submission, the progress bar, resuming, Ctrl-C.

Where it runs
    By default a ``LocalCluster`` on this machine: ``n_workers`` worker
    processes (one per core unless told), one thread each (numba's kernels
    use the cores a case has; two cases per process would only contend).
    Every socket of that cluster (the scheduler, the nannies, the workers,
    the dashboard) listens on 127.0.0.1 only, the dashboard on a free port
    unless ``dashboard`` names another address, or none (``dashboard=None``).
    With ``scheduler="tcp://HOST:8786"`` or ``"tls://HOST:8786"`` it
    connects to a running cluster instead (``dask scheduler`` and ``dask
    worker``, or dask-jobqueue), with the TLS files of
    :func:`sss_core.sweep.network.scheduler_connection`; an address that
    does not answer within ``connect_timeout`` seconds, or that refuses the
    TLS handshake, is one sentence, and nothing is written.
What runs
    Only the cases without results in the folder (:func:`sss_core.sweep.results.read_done`),
    placed by :func:`sss_core.sweep.cases.placement`. A case that fails (its
    error, or its worker dying: a worker killed mid-case is retried once on
    another, then the case is recorded as failed) has its sentence in the
    table, and the others go on. A failed case is tried again by the next run.
Interrupting
    Ctrl-C (or SIGTERM from the command) cancels what has not finished,
    writes the table of what has, and stops; the next run does the rest.
"""

from __future__ import annotations

import contextlib
import json
import logging
import os
import re
import ssl
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from sss_core.errors import SSSInputError
from sss_core.sweep.cases import SweepCase, placement
from sss_core.sweep.network import DEFAULT_DASHBOARD, SchedulerConnection, scheduler_connection
from sss_core.sweep.results import (
    SECTION,
    SWEEP_JSON,
    failed_rows,
    need_sweep_packages,
    pending_rows,
    read_done,
    write_case_error,
    write_case_files,
    write_table,
)

#: Seconds to wait for a scheduler given by address.
CONNECT_TIMEOUT_S = 10.0
#: How often the progress bar and the table are brought up to date while cases run, seconds.
TICK_S, TABLE_EVERY_S = 1.0, 5.0
#: Times the scheduler gives a case to a new worker after the one running it died (a pre-empted node) before
#: the case is recorded as failed.
RETRIES_AFTER_WORKER_DEATH = 1


def start_local_cluster(workers: int, environment: dict[str, str], *,
                        dashboard: str | None = DEFAULT_DASHBOARD) -> Any:
    """A ``LocalCluster`` of ``workers`` processes of one thread, started with ``environment``, on 127.0.0.1 only.

    Its scheduler, nannies and workers listen on loopback. Its HTTP server
    (the dashboard, and Dask's JSON and Prometheus pages) listens on
    ``dashboard``: by default 127.0.0.1 on a free port, so that two sweeps,
    or another cluster, never clash over 8787; with ``dashboard=None`` it is
    closed as soon as the cluster is up (Dask's scheduler always opens one).
    Its logs below CRITICAL are silenced: a failing case or a dying worker is
    reported in the table, not as a log line in the middle of the progress bar.
    """
    import dask
    from distributed import LocalCluster

    if not isinstance(workers, int) or isinstance(workers, bool) or not 1 <= workers <= 1024:
        raise SSSInputError(f"--workers must be a whole number from 1 to 1024; got {workers!r}.")
    with dask.config.set({"distributed.scheduler.allowed-failures": RETRIES_AFTER_WORKER_DEATH}):
        try:
            cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, env=environment,
                                   host="127.0.0.1", dashboard_address=dashboard or DEFAULT_DASHBOARD,
                                   scheduler_kwargs={"dashboard": dashboard is not None},
                                   silence_logs=logging.CRITICAL)
        except (OSError, RuntimeError) as error:
            if dashboard in (DEFAULT_DASHBOARD, None):
                raise
            # An address given to --dashboard that this machine does not have, or a name that does not resolve.
            raise SSSInputError(f"The cluster on this machine did not start with its dashboard on '{dashboard}' "
                                f"({' '.join(str(error).split())}); give --dashboard an address of this machine "
                                "(such as 127.0.0.1:8787) or off.") from None
    if dashboard is None:
        async def close_http_server() -> None:
            if cluster.scheduler is not None:
                cluster.scheduler.http_server.stop()

        cluster.sync(close_http_server)  # on the cluster's own event loop, which owns the socket
    return cluster


def _first_clause(error: BaseException) -> str:
    """A library's message as a clause of our one sentence: its first sentence, without its full stop.

    Examples
    --------
    >>> from sss_core.sweep.run import _first_clause
    >>> _first_clause(ValueError("TLS certificate does not match. Check your security settings. More info at x"))
    'TLS certificate does not match'
    >>> _first_clause(OSError())
    'OSError'
    """
    text = " ".join(str(error).split())
    first = re.split(r"(?<=[.!?])\s+(?=[A-Z])", text, maxsplit=1)[0].rstrip(".")
    return first[:200] or type(error).__name__


def _connect_error(connection: SchedulerConnection, timeout: float, error: BaseException) -> SSSInputError:
    """The sentence for a scheduler that could not be reached, by what went wrong."""
    from distributed.comm.core import CommClosedError

    address = connection.address
    detail = _first_clause(error)
    handshake = isinstance(error, CommClosedError | ssl.SSLError) or (
        connection.encrypted and isinstance(error, ValueError))
    if handshake and connection.encrypted:
        return SSSInputError(f"The Dask scheduler at '{address}' did not complete a TLS handshake with this sweep "
                             f"({detail}); check that it runs with TLS (dask scheduler --protocol tls) and that its "
                             "certificate and this sweep's (--tls-cert) are signed by the CA of --tls-ca-file.")
    if handshake:
        return SSSInputError(f"The Dask scheduler at '{address}' closed the connection ({detail}); if it runs with "
                             "TLS, give tls://HOST:PORT with --tls-ca-file, --tls-cert and --tls-key.")
    if isinstance(error, OSError | TimeoutError):
        return SSSInputError(f"The Dask scheduler at '{address}' did not answer within {timeout:g} s ({detail}); "
                             "start it (dask scheduler, then dask worker on each machine) or check the address.")
    if isinstance(error, ValueError):
        return SSSInputError(f"'{address}' is not a scheduler address ({detail}); give one such as "
                             "tcp://HOST:8786.")
    return SSSInputError(f"The Dask scheduler at '{address}' could not be reached ({detail}); check the address "
                         "and the TLS options.")


def connect(scheduler: str | SchedulerConnection, *, timeout: float = CONNECT_TIMEOUT_S) -> Any:
    """A ``Client`` of the scheduler at ``scheduler``; one sentence when it does not answer within ``timeout`` s.

    One connection is made first, on an event loop of its own, with Dask's
    handshake and the TLS of ``scheduler``: a scheduler that is not there,
    that speaks TLS to a ``tcp://`` address (or not to a ``tls://`` one) or
    that refuses the certificate is a sentence, and no half-made
    ``Client`` is left to complain when it is collected.
    """
    import asyncio
    import concurrent.futures

    from distributed import Client
    from distributed.comm.core import connect as open_comm

    connection = scheduler if isinstance(scheduler, SchedulerConnection) else scheduler_connection(scheduler)
    arguments = connection.security.get_connection_args("client")

    async def handshake() -> None:
        comm = await open_comm(connection.address, timeout=timeout, **arguments)
        await comm.close()

    try:
        # On a thread of its own: the caller may be running an event loop already (a notebook's).
        with concurrent.futures.ThreadPoolExecutor(1, thread_name_prefix="sss-sweep-connect") as pool:
            pool.submit(asyncio.run, handshake()).result()
        return Client(connection.address, security=connection.security, timeout=timeout)
    except (OSError, TimeoutError, ValueError, TypeError, RuntimeError) as error:
        raise _connect_error(connection, timeout, error) from None


@contextlib.contextmanager
def client_for(*, workers: int | None = None, scheduler: str | SchedulerConnection | None = None,
               connect_timeout: float = CONNECT_TIMEOUT_S, environment: dict[str, str] | None = None,
               dashboard: str | None = DEFAULT_DASHBOARD,
               announce: Callable[[str], None] | None = None) -> Iterator[Any]:
    """A ``Client`` of a new ``LocalCluster`` (``workers``, default one per core) or of ``scheduler``; closed after.

    ``scheduler`` wins when both are given (:func:`run_sweep` refuses that in a sentence). ``announce``, if
    given, is told the local cluster's dashboard address when it has one.
    """
    from distributed import Client

    from sss_core.sweep.task import worker_environment

    need_sweep_packages()
    if scheduler is not None:
        client = connect(scheduler, timeout=connect_timeout)
        try:
            yield client
        finally:
            client.close()
        return
    cluster = start_local_cluster(workers or os.cpu_count() or 1, environment or worker_environment(),
                                  dashboard=dashboard)
    try:
        if announce is not None and dashboard is not None:
            announce(f"sweep: the Dask dashboard is at {cluster.dashboard_link}")
        with Client(cluster) as client:
            yield client
    finally:
        cluster.close()


@dataclass
class SweepRun:
    """What :func:`run_sweep` did.

    Parameters
    ----------
    computed, reused : list of str
        Ids of the cases computed now and of those read back from the folder.
    failed : dict
        Id to the sentence of each case that failed now.
    rows : list of dict
        The table (:func:`sss_core.sweep.results.table_columns`).
    table_paths : tuple of Path
        ``results.parquet`` and ``results.csv``.
    plots : list of Path
    interrupted : bool
    """

    computed: list[str] = field(default_factory=list)
    reused: list[str] = field(default_factory=list)
    failed: dict[str, str] = field(default_factory=dict)
    rows: list[dict[str, Any]] = field(default_factory=list)
    table_paths: tuple[Path, ...] = ()
    plots: list[Path] = field(default_factory=list)
    interrupted: bool = False


def write_sweep_json(folder: Path, spec: dict[str, Any], cases: Sequence[SweepCase]) -> None:
    """The sweep's own JSON: the spec and each case's id, label and parameters (``--report`` reads it)."""
    from sss_core.atomic import write_text
    from sss_core.compare.result import plain

    write_text(folder / SWEEP_JSON, json.dumps(plain({"spec": spec, "cases": [c.entry() for c in cases]}),
                                               indent=2, allow_nan=False))


class _Progress:
    """A tqdm bar over the cases to run, with done, failed and running in its postfix (its ETA is tqdm's)."""

    def __init__(self, total: int, enabled: bool) -> None:
        from tqdm import tqdm

        self.bar = tqdm(total=total, unit="case", file=sys.stderr, disable=not enabled, desc="sweep",
                        dynamic_ncols=True)
        self.done = self.failed = self.running = 0

    def show(self) -> None:
        self.bar.set_postfix_str(f"done {self.done}, failed {self.failed}, running {self.running}", refresh=True)

    def finished(self, ok: bool) -> None:
        if ok:
            self.done += 1
        else:
            self.failed += 1
        self.bar.update()
        self.show()

    def close(self) -> None:
        self.bar.close()


def _running(client: Any, keys: set[str]) -> int:
    """How many of ``keys`` are running now: those on a worker, at most one per worker thread.

    A worker may hold a task it has not started (the scheduler sends a little
    ahead), so the count on workers is capped by their threads.
    """
    try:
        processing, threads = client.processing(), sum(client.nthreads().values())
    except Exception:  # a scheduler that went away is reported by the futures themselves
        return 0
    return min(sum(1 for tasks in processing.values() for key in tasks if key in keys), threads)


def run_sweep(
    cases: Sequence[SweepCase],
    folder: str | os.PathLike[str],
    *,
    spec: dict[str, Any] | None = None,
    client: Any = None,
    workers: int | None = None,
    scheduler: str | SchedulerConnection | None = None,
    tls_ca_file: str | os.PathLike[str] | None = None,
    tls_cert: str | os.PathLike[str] | None = None,
    tls_key: str | os.PathLike[str] | None = None,
    connect_timeout: float = CONNECT_TIMEOUT_S,
    dashboard: str | None = DEFAULT_DASHBOARD,
    announce: Callable[[str], None] | None = None,
    progress: bool = True,
    plots: bool = True,
) -> SweepRun:
    """Run every case of ``cases`` without results in ``folder``, on Dask, and write the table and the plots.

    Parameters
    ----------
    cases : sequence of SweepCase
        :func:`sss_core.sweep.cases.expand` of a spec.
    folder : path
        Created if missing (its parent must exist).
    spec : dict, optional
        :meth:`SweepSpec.to_dict <sss_core.sweep.spec.SweepSpec.to_dict>`, kept in ``sweep.json``.
    client : distributed.Client, optional
        Run on this client's cluster (tests share one); else one is made by
        :func:`client_for` from ``workers``, ``scheduler`` and ``connect_timeout``.
    scheduler : str or SchedulerConnection, optional
        ``tcp://HOST:PORT`` or ``tls://HOST:PORT`` (with ``tls_ca_file``,
        ``tls_cert``, ``tls_key`` or Dask's configuration, see
        :func:`sss_core.sweep.network.scheduler_connection`), or one made by it.
    dashboard : str or None, default: "127.0.0.1:0"
        Where the local cluster's dashboard listens; None for none.
    announce : callable, optional
        Told, as one line, what a person may want to know as the sweep starts:
        the notes of ``scheduler`` (unencrypted traffic beyond this machine)
        and the local dashboard's address.
    progress : bool, default: True
        The progress bar on stderr.
    plots : bool, default: True
        Draw the summary plots at the end (:func:`sss_core.sweep.report.write_plots`).

    Returns
    -------
    SweepRun
    """
    from sss_core.compare.suite import check_suite_folder

    if workers is not None and scheduler is not None:
        raise SSSInputError("Give --workers (a cluster on this machine) or --scheduler (a running one), not both.")
    tls_given = [name for name, value in (("--tls-ca-file", tls_ca_file), ("--tls-cert", tls_cert),
                                          ("--tls-key", tls_key)) if value is not None]
    if isinstance(scheduler, str):
        scheduler = scheduler_connection(scheduler, tls_ca_file=tls_ca_file, tls_cert=tls_cert, tls_key=tls_key)
        for note in scheduler.notes:
            if announce is not None:
                announce(f"note: {note}")
    elif scheduler is None and tls_given and client is None:
        raise SSSInputError(f"{', '.join(tls_given)} {'is' if len(tls_given) == 1 else 'are'} for a TLS "
                            "scheduler; give its address with --scheduler tls://HOST:PORT.")
    need_sweep_packages()
    created = not Path(folder).exists()
    target = check_suite_folder(folder, what="sweep")
    entries = {case.case_id: case.entry() for case in cases}
    rows_of: dict[str, list[dict[str, Any]]] = {}
    run = SweepRun()
    for case in cases:
        done = read_done(target, entries[case.case_id])
        if done is not None:
            rows_of[case.case_id] = done
            run.reused.append(case.case_id)
    plan = placement(cases, finished=rows_of)
    for item in plan:  # until it finishes now; a failure of an earlier run is tried again
        rows_of[item.case.case_id] = pending_rows(entries[item.case.case_id])

    def table() -> list[dict[str, Any]]:
        return [row for case in cases for row in rows_of[case.case_id]]

    if plan:
        context = contextlib.nullcontext(client) if client is not None else client_for(
            workers=workers, scheduler=scheduler, connect_timeout=connect_timeout, dashboard=dashboard,
            announce=announce)
        with contextlib.ExitStack() as stack:
            try:
                active = stack.enter_context(context)
            except SSSInputError:  # a scheduler that does not answer: nothing is left behind, not even the folder
                if created:
                    with contextlib.suppress(OSError):
                        target.rmdir()
                raise
            write_sweep_json(target, spec or {}, cases)
            _run_plan(active, plan, target, entries, rows_of, run, table, progress)
    else:
        write_sweep_json(target, spec or {}, cases)
    run.rows = table()
    run.table_paths = write_table(target, run.rows)
    if plots:
        from sss_core.sweep.report import write_plots

        run.plots = write_plots(target, run.rows)
    return run


def _run_plan(client: Any, plan: Sequence[Any], target: Path, entries: dict[str, dict[str, Any]],
              rows_of: dict[str, list[dict[str, Any]]], run: SweepRun, table: Any, progress: bool) -> None:
    """Submit ``plan``, collect each case as it finishes, keep the table current; Ctrl-C cancels what is left."""
    from distributed import wait

    from sss_core.sweep.task import run_case, worker_environment
    from sss_core.sweep.worker_setup import SweepWorkerSetup

    environment = worker_environment()
    from distributed import LocalCluster

    # A LocalCluster's workers share the terminal: Ctrl-C is the sweep's to handle, not theirs.
    local = isinstance(getattr(client, "cluster", None), LocalCluster)
    client.register_plugin(SweepWorkerSetup(environment, ignore_interrupt=local))
    futures: dict[str, Any] = {}
    for item in plan:  # builders first: a case's waits are always submitted before it
        key = f"sss-sweep-case-{item.case.case_id}-{time.time_ns()}"
        futures[item.case.case_id] = client.submit(run_case, item.case.payload(), environment,
                                                   *(futures[i] for i in item.after if i in futures),
                                                   key=key, priority=item.priority, pure=False, retries=0)
    waits = {item.case.case_id: item.after for item in plan}
    # A builder's future is kept until the end: whether it erred tells its waiting cases why they did.
    builders = {case_id for after in waits.values() for case_id in after}
    owner = {future.key: case_id for case_id, future in futures.items()}
    pending = set(futures.values())
    bar = _Progress(len(futures), progress)
    last_table = time.monotonic()
    try:
        while pending:
            try:
                finished, _ = wait(list(pending), timeout=TICK_S, return_when="FIRST_COMPLETED")
            except TimeoutError:
                finished = set()
            for future in finished:
                pending.discard(future)
                case_id = owner[future.key]
                record = _record_of(future, case_id, waits.get(case_id, ()), futures)
                ok = _keep(record, target, entries[case_id], rows_of, run)
                if case_id not in builders:
                    future.release()  # its record (a panel, a JSON) need not stay in the cluster's memory
                bar.finished(ok)
            bar.running = _running(client, {f.key for f in pending})
            bar.show()
            if time.monotonic() - last_table > TABLE_EVERY_S:
                write_table(target, table())
                last_table = time.monotonic()
    except KeyboardInterrupt:
        run.interrupted = True
        client.cancel(list(pending))
        write_table(target, table())  # what finished is kept; the next run does the rest
        raise
    finally:
        bar.close()


def _record_of(future: Any, case_id: str, after: Sequence[str], futures: dict[str, Any]) -> dict[str, Any]:
    """The case's record; a future that erred is a worker that died (the task itself never raises)."""
    if future.status != "error":
        record: dict[str, Any] = future.result()
        return record
    died = [i for i in after if i in futures and futures[i].status == "error"]
    if died:
        reason = (f"It waited for the case {died[0]}, whose worker died; the next run of the sweep computes "
                  "both.")
    else:
        error = future.exception()
        reason = (f"Its worker died while running it ({type(error).__name__}: {' '.join(str(error).split())[:200]}); "
                  "the next run of the sweep computes it again.")
    return {"case_id": case_id, "status": "failed", "error": reason, "worker": ""}


def _keep(record: dict[str, Any], target: Path, entry: dict[str, Any], rows_of: dict[str, list[dict[str, Any]]],
          run: SweepRun) -> bool:
    """Write a finished case's files, or its error; True when the case is done."""
    case_id = str(entry["case_id"])
    if record["status"] == "done":
        try:
            write_case_files(target, case_id, record)
        except SSSInputError as refusal:  # a full disk: this case fails, nothing half-written is left
            record = {**record, "status": "failed", "error": str(refusal)}
        else:
            # The rows as written (JSON: NaN as null), so that a table is the same read back or made now.
            rows_of[case_id] = json.loads(record["document"])[SECTION]["rows"]
            run.computed.append(case_id)
            return True
    error = str(record["error"])
    write_case_error(target, case_id, error, str(record.get("worker", "")))
    rows_of[case_id] = failed_rows(entry, error, worker=str(record.get("worker", "")))
    run.failed[case_id] = error
    return False
