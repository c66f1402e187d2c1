"""A sweep's summary plots (each metric against each swept axis, one line per method) and ``--report``'s redraw.

A swept axis is a scene option whose value differs between the finished
cases of the table; its plot, ``FOLDER/plots/<axis>.png``, has one panel per
metric of :data:`PLOT_METRICS`, the axis's values along x (in the order of
the spec, or by number when they are all numbers) and for each method the
median over the cases at that value (the other axes vary under it). Cases
that failed or are pending are not drawn.
"""

from __future__ import annotations

import functools
import json
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from sss_core.atomic import write_with
from sss_core.errors import SSSInputError
from sss_core.sweep.results import CASES, SWEEP_JSON, case_rows, need_sweep_packages, table_columns, write_table

#: The metrics plotted, with their axis labels.
PLOT_METRICS: dict[str, str] = {
    "relative_rmse": "rRMSE after the best scale",
    "correlation_log_luminance": "correlation of log luminance",
    "best_scale": "best scale",
    "contrast_stops": "contrast, stops",
    "time_s": "time, s",
}
PLOTS = "plots"


def swept_axes(rows: Sequence[Mapping[str, Any]]) -> list[str]:
    """The scene options whose value differs between the finished rows, in the table's order.

    Examples
    --------
    >>> from sss_core.sweep.report import swept_axes
    >>> rows = [{"status": "done", "model": m, "resolution": 8, "method": "dipole"} for m in ("sphere", "torus")]
    >>> swept_axes(rows)
    ['model']
    """
    fixed = set(table_columns([]))
    done = [row for row in rows if row.get("status") == "done"]
    names = dict.fromkeys(k for row in done for k in row if k not in fixed)
    return [name for name in names if len({repr(row.get(name)) for row in done}) > 1]


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def axis_lines(rows: Sequence[Mapping[str, Any]], axis: str,
               metric: str) -> tuple[list[Any], dict[str, list[float | None]]]:
    """The x values of ``axis`` and, per method, the median of ``metric`` at each (None where nothing was measured).

    Examples
    --------
    >>> from sss_core.sweep.report import axis_lines
    >>> rows = [{"status": "done", "method": "dipole", "resolution": r, "time_s": t}
    ...         for r, t in ((12, 3.0), (8, 1.0), (12, 5.0))]
    >>> axis_lines(rows, "resolution", "time_s")
    ([8, 12], {'dipole': [1.0, 4.0]})
    """
    import numpy as np

    done = [row for row in rows if row.get("status") == "done" and row.get(axis) is not None]
    xs = list(dict.fromkeys(row[axis] for row in done))
    if xs and all(_is_number(x) for x in xs):
        xs = sorted(xs)
    lines: dict[str, list[float | None]] = {}
    for method in dict.fromkeys(str(row.get("method")) for row in done):
        medians: list[float | None] = []
        for x in xs:
            values = [float(row[metric]) for row in done if row.get("method") == method and row[axis] == x
                      and _is_number(row.get(metric))]
            medians.append(float(np.median(values)) if values else None)
        if any(value is not None for value in medians):
            lines[method] = medians
    return xs, lines


def write_plots(folder: str | os.PathLike[str], rows: Sequence[Mapping[str, Any]]) -> list[Path]:
    """Draw ``FOLDER/plots/<axis>.png`` for each swept axis; returns the paths written."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    axes_swept = swept_axes(rows)
    if not axes_swept:
        return []
    target = Path(folder) / PLOTS
    try:
        target.mkdir(exist_ok=True)
    except OSError as error:
        from sss_core.atomic import describe_os_error

        raise SSSInputError(describe_os_error(error, target)) from None
    methods = dict.fromkeys(str(row.get("method")) for row in rows if row.get("status") == "done")
    colours = {method: f"C{index % 10}" for index, method in enumerate(methods)}  # one colour a method, every panel
    written = []
    for axis in axes_swept:
        figure, panels = plt.subplots(1, len(PLOT_METRICS), figsize=(3.4 * len(PLOT_METRICS), 3.2), dpi=100,
                                      layout="constrained", squeeze=False)
        for panel, (metric, label) in zip(panels[0], PLOT_METRICS.items(), strict=True):
            xs, lines = axis_lines(rows, axis, metric)
            numeric = bool(xs) and all(_is_number(x) for x in xs)
            positions = xs if numeric else list(range(len(xs)))
            for method, medians in lines.items():
                points = [(p, m) for p, m in zip(positions, medians, strict=True) if m is not None]
                panel.plot([p for p, _ in points], [m for _, m in points], marker="o", label=method,
                           color=colours.get(method))
            if not numeric:
                panel.set_xticks(positions, [str(x) for x in xs], rotation=30, ha="right", fontsize=7)
            panel.set_xlabel(axis)
            panel.set_ylabel(label, fontsize=8)
            panel.grid(alpha=0.3)
        handles, labels = panels[0][0].get_legend_handles_labels()
        for panel in panels[0][1:]:  # the reference has figures only in some panels: gather every method once
            for handle, text in zip(*panel.get_legend_handles_labels(), strict=True):
                if text not in labels:
                    handles.append(handle)
                    labels.append(text)
        figure.legend(handles, labels, loc="outside lower center", ncols=max(len(labels), 1), fontsize=8)
        figure.suptitle(f"each metric against {axis} (median over the other axes)", fontsize=10)
        path = target / f"{axis}.png"
        try:
            write_with(path, functools.partial(figure.savefig, format="png"))
        finally:
            plt.close(figure)
        written.append(path)
    return written


def _entries(folder: Path) -> list[dict[str, Any]]:
    """Every case the folder knows: from ``sweep.json``, else from the case folders' own JSON."""
    try:
        entries = json.loads((folder / SWEEP_JSON).read_text())["cases"]
        if isinstance(entries, list) and all(isinstance(e, dict) and "case_id" in e for e in entries):
            return entries
    except (OSError, ValueError, KeyError, TypeError):
        pass
    found = []
    for case_json in sorted((folder / CASES).glob("*/case.json")):
        try:
            record = json.loads(case_json.read_text())["sweep"]
            rows = record["rows"]
            found.append({"case_id": record["key"], "label": record["label"], "reference": rows[0]["reference"],
                          "methods": [r["method"] for r in rows],
                          "parameters": {k: v for k, v in rows[0].items() if k not in set(table_columns([]))}})
        except (OSError, ValueError, KeyError, TypeError, IndexError):
            continue
    return found


def redraw(folder: str | os.PathLike[str]) -> tuple[list[dict[str, Any]], tuple[Path, ...], list[Path]]:
    """Rebuild the table and the plots from the case files in ``folder`` (``sss sweep --report FOLDER``).

    Returns the rows, the table's paths and the plots' paths; one sentence
    when the folder holds no sweep.
    """
    need_sweep_packages()
    target = Path(folder)
    if not target.is_dir():
        raise SSSInputError(f"'{target}' is not a folder; give --report the --out folder of a sweep.")
    entries = _entries(target)
    if not entries:
        raise SSSInputError(f"'{target}' holds no sweep results ({SWEEP_JSON} or {CASES}/*/case.json); give "
                            "--report the --out folder of a sweep.")
    rows = [row for entry in entries for row in case_rows(target, entry)]
    return rows, write_table(target, rows), write_plots(target, rows)
