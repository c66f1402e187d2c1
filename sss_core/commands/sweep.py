"""``sss sweep SPEC.toml --out FOLDER`` and ``sss sweep --report FOLDER``: the command's options and its run.

This module does not import :mod:`sss_core.commands.cli`: the ``sss`` command passes
its own ``add_scene_arguments`` and ``settings_from_args`` to
:func:`add_sweep_parser`, so the spec reads scene options exactly as
``sss render`` does and the dependency goes one way only.
"""

from __future__ import annotations

import argparse
import functools
import sys
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from sss_core.commands import arguments as cli_types
from sss_core.errors import SSSInputError
from sss_core.sweep.spec import SceneReader

if TYPE_CHECKING:
    from sss_core.settings import SceneSettings


def add_sweep_parser(commands: Any, *, add_scene_arguments: Callable[[argparse.ArgumentParser], None],
                     settings_from_args: Callable[[argparse.Namespace], SceneSettings]) -> None:
    """Register ``sss sweep`` on the ``sss`` command's sub-parsers."""
    from sss_core.sweep.network import DEFAULT_DASHBOARD, TLS_CONFIG_KEYS
    from sss_core.sweep.run import CONNECT_TIMEOUT_S

    sweep = commands.add_parser(
        "sweep", help="run the product of scene options (a TOML spec) as comparisons on dask.distributed, "
                      "resumable, into one table and summary plots")
    sweep.add_argument("spec", nargs="?", metavar="SPEC.toml",
                       help="the sweep: [axes] (scene options of sss render, each a list), [scene], [compare]")
    sweep.add_argument("--out", metavar="FOLDER", help="the folder of results; a rerun skips the finished cases")
    sweep.add_argument("--report", metavar="FOLDER", help="redraw the table and the plots of an existing sweep")
    sweep.add_argument("--workers", type=cli_types.whole(1, 1024), default=None,
                       help="worker processes of the cluster on this machine (default: one per core)")
    sweep.add_argument("--scheduler", metavar="tls://HOST:8786", default=None,
                       help="run on the Dask cluster of this scheduler instead of one on this machine: tls:// "
                            "(with the --tls options) or tcp://, which is unencrypted")
    for option, what in (("--tls-ca-file", "the cluster's certificate authority"),
                         ("--tls-cert", "this sweep's certificate, signed by that authority"),
                         ("--tls-key", "the certificate's private key, unless it is in the certificate's file")):
        sweep.add_argument(option, metavar="PEM", default=None,
                           help=f"{what} (as for dask worker; default: Dask's configuration, "
                                f"{TLS_CONFIG_KEYS[option]})")
    sweep.add_argument("--dashboard", metavar="ADDRESS", default=None,
                       help=f"where the dashboard of the cluster on this machine listens (default {DEFAULT_DASHBOARD}: "
                            "this machine only, a free port; off for none; :8787 for every network interface)")
    sweep.add_argument("--connect-timeout", type=cli_types.real(0.0, 600.0, " s", exclusive_low=True),
                       default=CONNECT_TIMEOUT_S, help=f"seconds to wait for --scheduler (default {CONNECT_TIMEOUT_S:g})")
    sweep.add_argument("--dry-run", action="store_true", help="print the cases and their count; run nothing")
    sweep.add_argument("--no-progress", dest="progress", action="store_false", help="no progress bar on stderr")
    reader = SceneReader(add_scene_arguments, settings_from_args)
    sweep.set_defaults(run=functools.partial(run_sweep_command, reader=reader))


def _report(args: argparse.Namespace) -> int:
    from sss_core.sweep.report import redraw

    if args.spec is not None or args.out is not None:
        raise SSSInputError("--report redraws an existing sweep's folder; give it alone (sss sweep --report FOLDER).")
    rows, tables, plots = redraw(args.report)
    statuses = [row["status"] for row in rows]
    print(f"{len(rows)} rows ({statuses.count('done')} done, {statuses.count('failed')} failed, "
          f"{statuses.count('pending')} pending)")
    for path in (*tables, *plots):
        print(f"  wrote {path}")
    return 0


def _dry_run(cases: list[Any], folder: str | None) -> int:
    from sss_core.sweep.results import read_done

    finished = 0
    for case in cases:
        done = folder is not None and read_done(folder, case.entry()) is not None
        finished += done
        print(f"{case.case_id}  {'done   ' if done else 'to run '} {case.label}  [{', '.join(case.table_methods)}]")
    to_run = len(cases) - finished
    print(f"{len(cases)} case(s)" + (f": {finished} done, {to_run} to run" if folder is not None else ""))
    return 0


def _where(args: argparse.Namespace) -> tuple[Any, str | None]:
    """The scheduler's connection (its TLS files checked) or the local dashboard's address; notes on stderr.

    Read before the spec, so that a bad certificate is refused, and an unencrypted address noted, first.
    """
    from sss_core.sweep.network import dashboard_address, dashboard_note, scheduler_connection

    tls = {"tls_ca_file": args.tls_ca_file, "tls_cert": args.tls_cert, "tls_key": args.tls_key}
    if args.scheduler is None:
        given = [f"--{name.replace('_', '-')}" for name, value in tls.items() if value is not None]
        if given:
            raise SSSInputError(f"{', '.join(given)} {'is' if len(given) == 1 else 'are'} for a TLS scheduler; "
                                "give its address with --scheduler tls://HOST:PORT.")
        dashboard = dashboard_address(args.dashboard)
        note = dashboard_note(dashboard)
        if note is not None:
            print(f"note: {note}", file=sys.stderr)
        return None, dashboard
    if args.workers is not None:
        raise SSSInputError("Give --workers (a cluster on this machine) or --scheduler (a running one), not both.")
    if args.dashboard is not None:
        raise SSSInputError("--dashboard is for the cluster on this machine; a running scheduler has its own "
                            "(dask scheduler --dashboard-address 127.0.0.1:8787).")
    connection = scheduler_connection(args.scheduler, **tls)
    for note in connection.notes:
        print(f"note: {note}", file=sys.stderr)
    return connection, None


def run_sweep_command(args: argparse.Namespace, *, reader: SceneReader) -> int:
    """Run ``sss sweep`` from parsed arguments; returns the exit code."""
    from sss_core.compare.console import sigterm_as_interrupt
    from sss_core.sweep.cases import expand
    from sss_core.sweep.spec import load_spec

    if args.report is not None:
        return _report(args)
    if args.spec is None:
        raise SSSInputError("Name the sweep's spec (sss sweep SPEC.toml --out FOLDER), or redraw one with "
                            "--report FOLDER.")
    connection, dashboard = (None, None) if args.dry_run else _where(args)
    spec = load_spec(args.spec, reader)
    cases = expand(spec, reader)
    if args.dry_run:
        return _dry_run(cases, args.out)
    if args.out is None:
        raise SSSInputError("The sweep writes a folder of results (a table, plots and a folder per case); name it "
                            "with --out FOLDER.")
    from sss_core.sweep.run import run_sweep

    with sigterm_as_interrupt():
        run = run_sweep(cases, args.out, spec=spec.to_dict(), workers=args.workers, scheduler=connection,
                        connect_timeout=args.connect_timeout, dashboard=dashboard, progress=args.progress,
                        announce=print)
    print(f"sweep: {len(cases)} case(s): computed {len(run.computed)}, read back {len(run.reused)}, "
          f"failed {len(run.failed)}")
    for case_id, error in list(run.failed.items())[:5]:
        print(f"  failed {case_id}: {error}", file=sys.stderr)
    for path in (*run.table_paths, *run.plots):
        print(f"  wrote {path}")
    return 0
