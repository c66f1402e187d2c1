"""Parameter sweeps on ``dask.distributed``: ``sss sweep SPEC.toml --out FOLDER``.

A spec (TOML) names the swept scene options and the comparison; their
product is the list of cases, each one scene compared as ``sss compare``
compares it (:mod:`sss_core.compare.case`, which the accuracy suite runs
too). The cases run on a ``LocalCluster`` or on a running scheduler; each
finished case leaves its panel and JSON in ``FOLDER/cases/<id>/``, and the
whole sweep one table (Parquet and CSV) and summary plots.

The parts
---------
:mod:`sss_core.sweep.spec`
    The TOML spec, checked: :func:`~sss_core.sweep.spec.load_spec`, :class:`~sss_core.sweep.spec.SweepSpec`.
:mod:`sss_core.sweep.cases`
    The product of the axes, stable case ids, placement (expensive references first, shared work built once).
:mod:`sss_core.sweep.task`
    What a worker runs for one case.
:mod:`sss_core.sweep.run`
    The cluster, submission, progress, resuming, Ctrl-C: :func:`~sss_core.sweep.run.run_sweep`.
:mod:`sss_core.sweep.network`
    What the local cluster listens on (loopback; the dashboard's address), and how a scheduler is reached
    (``tcp://``, or ``tls://`` with its certificate files checked): :func:`~sss_core.sweep.network.scheduler_connection`.
:mod:`sss_core.sweep.results`
    The case files and the table.
:mod:`sss_core.sweep.report`
    The summary plots, and ``--report``'s redraw.
:mod:`sss_core.commands.sweep`
    The ``sss sweep`` command.

Nothing here imports Dask until a sweep runs (``import sss_core.sweep`` is light), and unpickling a case on a
worker imports no numba kernel before the worker's cache folders are set.
"""
