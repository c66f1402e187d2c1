"""A sweep's results: each case's files, and the one table (Parquet, and CSV beside it) with a row per case and method.

Files in the sweep's folder::

    sweep.json                 the spec and every case's id, label and parameters
    cases/<id>/panel.png       the comparison panel of one case
    cases/<id>/case.json       the comparison's JSON, with the case's table rows under "sweep" (written last:
                               a case is finished when this is there and names its id)
    cases/<id>/error.json      why the case failed, when it did (removed when it succeeds)
    results.parquet            the table (pyarrow), rebuilt from the case files after every case
    results.csv                the same table as CSV (numbers in full, :func:`sss_core.outputs.tables.write_csv`)
    plots/<axis>.png           each metric against one swept axis, a line per method (:mod:`sss_core.sweep.report`)

Every file is written through :mod:`sss_core.atomic`; an error while writing
a case's files (a full disk) makes that case fail, with the sentence in the
table, and leaves no half-written file.

The table's columns (:func:`table_columns`): ``case_id``, ``status``
(``done``, ``failed`` or ``pending``), ``scene`` (the case's label),
``method``; the figures of ``sss compare --suite``
(:data:`~sss_core.compare.suite_table.TABLE_COLUMNS`); ``error``;
``reference``, ``space``, ``width``, ``height``, ``spp``; every scene option
of ``sss render`` as the case read it (``model``, ``resolution``,
``material``, ... vectors as ``X,Y,Z``); the per-stage wall times
(:data:`TIMING_COLUMNS`, ms); the ``worker`` that ran it; and the versions
(:data:`VERSION_COLUMNS`).
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from sss_core.atomic import write_bytes, write_text, write_with
from sss_core.compare.case import read_finished_rows
from sss_core.compare.suite_table import TABLE_COLUMNS
from sss_core.errors import SSSInputError
from sss_core.outputs.tables import write_csv
from sss_core.pipeline import STAGES

if TYPE_CHECKING:
    from sss_core.compare.case import CaseResult
    from sss_core.sweep.cases import SweepCase

CASES, CASE_JSON, PANEL, ERROR_JSON = "cases", "case.json", "panel.png", "error.json"
SWEEP_JSON, TABLE_PARQUET, TABLE_CSV = "sweep.json", "results.parquet", "results.csv"
#: The section of a case's JSON that holds its rows.
SECTION = "sweep"

HEAD_COLUMNS: tuple[str, ...] = ("case_id", "status", "scene", "method")
FIGURE_COLUMNS: tuple[str, ...] = tuple(c for c in TABLE_COLUMNS if c not in ("scene", "method"))
CASE_COLUMNS: tuple[str, ...] = ("error", "reference", "space", "width", "height", "spp")
#: Wall times, ms: each pipeline stage, the whole pipeline, the metrics, the panel, the whole case on its worker.
TIMING_COLUMNS: tuple[str, ...] = (*(f"time_{stage}_ms" for stage in STAGES), "time_scene_ms", "time_metrics_ms",
                                   "time_panel_ms", "time_case_ms")
VERSION_COLUMNS: tuple[str, ...] = ("version_sss_explorer", "version_mitsuba", "version_python")
TAIL_COLUMNS: tuple[str, ...] = (*TIMING_COLUMNS, "worker", *VERSION_COLUMNS)


def need_sweep_packages() -> None:
    """One sentence when dask.distributed or pyarrow (the ``sweep`` extra) is not installed."""
    try:
        import distributed  # noqa: F401
        import pyarrow  # noqa: F401
    except ImportError as error:
        raise SSSInputError(f"sss sweep needs dask.distributed and pyarrow ({error.name} is missing); install them "
                            "with pip install 'sss-explorer[sweep]'.") from None


def table_columns(parameters: Sequence[str]) -> tuple[str, ...]:
    """The table's columns, in order, for cases with these scene options.

    Examples
    --------
    >>> from sss_core.sweep.results import table_columns
    >>> columns = table_columns(["model", "resolution"])
    >>> columns[:4], columns.index("model") > columns.index("spp"), columns[-1]
    (('case_id', 'status', 'scene', 'method'), True, 'version_python')
    """
    return (*HEAD_COLUMNS, *FIGURE_COLUMNS, *CASE_COLUMNS, *parameters, *TAIL_COLUMNS)


def versions() -> dict[str, str]:
    """The versions of the project, Mitsuba (empty where it is not installed) and Python, as table columns."""
    import importlib.metadata
    import platform

    from sss_core import __version__

    try:
        mitsuba = importlib.metadata.version("mitsuba")
    except importlib.metadata.PackageNotFoundError:
        mitsuba = ""
    return {"version_sss_explorer": __version__, "version_mitsuba": mitsuba,
            "version_python": platform.python_version()}


def _case_part(entry: Mapping[str, Any], status: str, method: str, **figures: Any) -> dict[str, Any]:
    row: dict[str, Any] = dict.fromkeys(table_columns(list(entry["parameters"])))
    row.update(case_id=entry["case_id"], status=status, scene=entry["label"], method=method, error="",
               reference=entry["reference"], **entry["parameters"])
    row.update(figures)
    return row


def done_rows(case: SweepCase, result: CaseResult, *, worker: str, case_ms: float) -> list[dict[str, Any]]:
    """The table's rows of a case that ran: the comparison's rows, the case's parameters, timings, worker, versions."""
    comparison = result.comparison
    timings = {f"time_{stage}_ms": comparison.scene.timings_ms.get(stage) for stage in STAGES}
    timings.update(time_scene_ms=result.scene_ms, time_metrics_ms=comparison.timings_ms.get("metrics"),
                   time_panel_ms=result.panel_ms, time_case_ms=case_ms)
    spp = case.options.get("path-traced", {}).get("spp") if "path-traced" in case.table_methods else None
    shared = {"space": comparison.space, "width": case.panel_size[0], "height": case.panel_size[1], "spp": spp,
              "worker": worker, **timings, **versions()}
    rows = []
    for base in result.rows:
        figures = {k: base.get(k) for k in FIGURE_COLUMNS}
        rows.append(_case_part(case.entry(), "done", str(base["method"]), **figures, **shared))
    return rows


def failed_rows(entry: Mapping[str, Any], error: str, *, worker: str = "") -> list[dict[str, Any]]:
    """A row per method of a case that failed, with the sentence in ``error``."""
    return [_case_part(entry, "failed", method, error=" ".join(error.split()), worker=worker or None, **versions())
            for method in entry["methods"]]


def pending_rows(entry: Mapping[str, Any]) -> list[dict[str, Any]]:
    """A row per method of a case not computed yet."""
    return [_case_part(entry, "pending", method) for method in entry["methods"]]


def case_folder(folder: str | os.PathLike[str], case_id: str) -> Path:
    """``FOLDER/cases/<id>`` (not created here)."""
    return Path(folder) / CASES / case_id


def read_done(folder: str | os.PathLike[str], entry: Mapping[str, Any]) -> list[dict[str, Any]] | None:
    """The rows of a finished case, or None when it has to be computed (missing, stale, unreadable)."""
    where = case_folder(folder, str(entry["case_id"]))
    return read_finished_rows(where / CASE_JSON, where / PANEL, str(entry["case_id"]), section=SECTION,
                              columns=HEAD_COLUMNS)


def read_error(folder: str | os.PathLike[str], case_id: str) -> str | None:
    """Why a case failed when it last ran, or None."""
    try:
        error = json.loads((case_folder(folder, case_id) / ERROR_JSON).read_text())["error"]
    except (OSError, ValueError, KeyError, TypeError):
        return None
    return str(error)


def write_case_files(folder: str | os.PathLike[str], case_id: str, record: Mapping[str, Any]) -> None:
    """Write a finished case: its panel, then its JSON (the mark of a finished case); an earlier error is removed.

    An :class:`~sss_core.errors.SSSInputError` (a full disk, say) leaves no
    half-written file and no case JSON: the case is not finished.
    """
    where = case_folder(folder, case_id)
    try:
        where.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        from sss_core.atomic import describe_os_error

        raise SSSInputError(describe_os_error(error, where)) from None
    write_bytes(where / PANEL, record["panel"])
    write_text(where / CASE_JSON, record["document"])
    (where / ERROR_JSON).unlink(missing_ok=True)


def write_case_error(folder: str | os.PathLike[str], case_id: str, error: str, worker: str = "") -> bool:
    """Keep why a case failed in its folder (for ``--report``); False when even that cannot be written."""
    where = case_folder(folder, case_id)
    try:
        where.mkdir(parents=True, exist_ok=True)
        write_text(where / ERROR_JSON, json.dumps({"case_id": case_id, "error": error, "worker": worker}, indent=2))
    except (OSError, SSSInputError):
        return False
    return True


def case_rows(folder: str | os.PathLike[str], entry: Mapping[str, Any]) -> list[dict[str, Any]]:
    """A case's rows from its files: done, failed (with the error it left) or pending."""
    done = read_done(folder, entry)
    if done is not None:
        return done
    error = read_error(folder, str(entry["case_id"]))
    return failed_rows(entry, error) if error is not None else pending_rows(entry)


def _columns_of(rows: Sequence[Mapping[str, Any]]) -> tuple[str, ...]:
    known = set(table_columns([]))
    parameters = list(dict.fromkeys(k for row in rows for k in row if k not in known))
    return table_columns(parameters)


def write_table(folder: str | os.PathLike[str], rows: Sequence[Mapping[str, Any]]) -> tuple[Path, Path]:
    """Write the table as ``results.parquet`` and ``results.csv``; returns their paths.

    Examples
    --------
    >>> import tempfile
    >>> import pyarrow.parquet as pq
    >>> from sss_core.sweep.results import write_table
    >>> with tempfile.TemporaryDirectory() as folder:
    ...     parquet, csv = write_table(folder, [{"case_id": "a", "method": "dipole", "resolution": 8}])
    ...     table = pq.read_table(parquet)
    >>> table.column("resolution").to_pylist(), table.num_rows
    ([8], 1)
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    columns = _columns_of(rows)
    arrays = {}
    for name in columns:
        values = [row.get(name) for row in rows]
        try:
            arrays[name] = pa.array(values)
        except (pa.ArrowInvalid, pa.ArrowTypeError):  # mixed kinds (a number here, a text there): all as text
            arrays[name] = pa.array([None if v is None else str(v) for v in values])
    table = pa.table(arrays)
    target = Path(folder)
    parquet = write_with(target / TABLE_PARQUET, lambda temporary: pq.write_table(table, temporary))
    csv = write_csv(target / TABLE_CSV, rows, columns)
    return parquet, csv


def read_table(folder: str | os.PathLike[str]) -> list[dict[str, Any]]:
    """The rows of ``results.parquet``; one sentence when there is none."""
    import pyarrow.parquet as pq

    path = Path(folder) / TABLE_PARQUET
    if not path.is_file():
        raise SSSInputError(f"There is no sweep table in '{folder}' ({TABLE_PARQUET}); run the sweep first.")
    rows: list[dict[str, Any]] = pq.read_table(path).to_pylist()
    return rows
