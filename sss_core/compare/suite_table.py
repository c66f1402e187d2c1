"""Comparison tables: rows from a comparison (the suite's and one comparison's), CSV and Markdown, medians.

See :mod:`sss_core.compare.suite` for what the suite runs.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from sss_core.outputs import tables

if TYPE_CHECKING:
    from sss_core.compare.result import Comparison
    from sss_core.settings import SceneSettings

#: The table's columns, in the CSV's order. ``relative_rmse_debiased`` has the reference's noise taken out and
#: ``reference_relative_noise`` is what a perfect method would score (:mod:`sss_core.analysis.metrics`);
#: ``reference_contrast_stops_noise_aware`` is the reference's contrast that its noise does not inflate (from its
#: two halves; empty where it has none), the one contrast gaps are taken against, and
#: ``reference_contrast_trusted`` is false where even that is not resolved (the plain one, for a reference
#: without halves: where its noise inflates it); ``contrast_within_1_stop`` is whether the method's contrast is
#: within a stop of the reference's truth, empty where undecided (:func:`sss_core.compare.result.contrast_within`).
TABLE_COLUMNS: tuple[str, ...] = (
    "scene", "method", "relative_rmse", "relative_rmse_debiased", "correlation_log_luminance", "best_scale",
    "contrast_stops", "reference_contrast_stops", "reference_contrast_stops_noise_aware", "reference_contrast_trusted",
    "contrast_within_1_stop", "reference_relative_noise", "time_s", "note",
)

def _number(value: Any) -> float | None:
    return float(value) if isinstance(value, (int, float)) and math.isfinite(value) else None


def comparison_rows(comparison: Comparison, scene_label: str, methods: Sequence[str],
                    absent: Sequence[str]) -> list[dict[str, Any]]:
    """The table's rows of one compared scene, in the order of ``methods``: absent, failed and refusing ones with a note.

    A method in neither the comparison, its skipped ones nor ``absent`` was
    left out on purpose and gets no row.
    """
    reference = comparison.results[comparison.reference]
    rows: list[dict[str, Any]] = []
    for name in methods:
        row: dict[str, Any] = dict.fromkeys(TABLE_COLUMNS)
        row.update(scene=scene_label, method=name, reference_contrast_stops=_number(reference.contrast_stops),
                   reference_contrast_stops_noise_aware=_number(reference.contrast_stops_noise_aware),
                   reference_contrast_trusted=reference.contrast_trusted,
                   reference_relative_noise=_number(comparison.reference_relative_noise), note="")
        if name in comparison.results:
            result = comparison.results[name]
            metrics = result.metrics or {}
            row.update(relative_rmse=_number(metrics.get("relative_rmse")),
                       relative_rmse_debiased=_number(metrics.get("relative_rmse_debiased")),
                       correlation_log_luminance=_number(metrics.get("correlation_log_luminance")),
                       best_scale=_number(metrics.get("scale")), contrast_stops=_number(result.contrast_stops),
                       contrast_within_1_stop=comparison.contrast_within_goal(name),
                       time_s=_number(result.wall_ms / 1000.0))
            if name == comparison.reference:
                row["note"] = "reference"
        elif name in comparison.skipped:
            reason = " ".join(comparison.skipped[name].split())
            row["note"] = reason if reason.startswith("refused: ") else f"failed: {reason}"
        elif name in absent:
            row["note"] = "not available: no such method is installed"
        else:
            continue  # left out on purpose (--method)
        rows.append(row)
    return rows


def format_csv(rows: Sequence[Mapping[str, Any]]) -> str:
    """The table as CSV text, :data:`TABLE_COLUMNS` in order, numbers to 4 significant digits, missing ones empty.

    Examples
    --------
    >>> from sss_core.compare.suite_table import format_csv
    >>> print(format_csv([{"scene": "s", "method": "dijkstra", "best_scale": 0.123456}]).splitlines()[1])
    s,dijkstra,,,,0.1235,,,,,,,,
    """
    return tables.format_csv(rows, TABLE_COLUMNS, significant=4)


def scene_label(settings: SceneSettings) -> str:
    """The ``scene`` cell of one comparison's rows: model, material and resolution.

    Examples
    --------
    >>> from sss_core.compare.suite_table import scene_label
    >>> from sss_core.settings import SceneSettings
    >>> scene_label(SceneSettings(model="meshes/statue.ply", resolution=32))
    'statue, marble, resolution 32'
    """
    return f"{Path(settings.model).stem or settings.model}, {settings.material}, resolution {settings.resolution}"


def comparison_table(comparison: Comparison) -> list[dict[str, Any]]:
    """The rows of one comparison (every method it ran or left out), as ``sss compare --csv`` and the window
    write them.

    Examples
    --------
    >>> from sss_core.compare import compare
    >>> from sss_core.compare.suite_table import comparison_table
    >>> from sss_core.pipeline import Pipeline
    >>> from sss_core.settings import SceneSettings
    >>> scene = Pipeline().update(SceneSettings(model="sphere", resolution=12, shadow_map_resolution=32))
    >>> [(row["method"], row["note"]) for row in comparison_table(compare(scene, ["dijkstra"]))]
    [('dijkstra', 'reference')]
    """
    methods = [*comparison.results, *[name for name in comparison.skipped if name not in comparison.results]]
    return comparison_rows(comparison, scene_label(comparison.scene.settings), methods, ())


def format_table(rows: Sequence[Mapping[str, Any]]) -> str:
    """The table as Markdown, for the terminal and the docs (docs/benchmarks.md).

    "ref stops" is the reference's plain contrast, "ref stops noise-aware" the one contrast gaps are taken
    against; the latter (the former, for a reference without halves) carries "(noisy)" where it is not to be
    trusted (``reference_contrast_trusted`` false). "within 1 stop" is ``contrast_within_1_stop``.

    Examples
    --------
    >>> from sss_core.compare.suite_table import format_table
    >>> print(format_table([{"scene": "s", "method": "dijkstra", "best_scale": 0.5, "note": ""}]).splitlines()[2])
    | s | dijkstra |  |  |  |  | 0.5 |  |  |  |  |  |  |
    >>> print(format_table([{"scene": "s", "method": "dipole", "reference_contrast_stops": 12.6,
    ...                      "reference_contrast_stops_noise_aware": 7.4,
    ...                      "reference_contrast_trusted": False}]).splitlines()[2])
    | s | dipole |  |  |  |  |  |  | 12.6 | 7.4 (noisy) |  |  |  |
    """
    headers = ("scene", "method", "rRMSE", "rRMSE debiased", "ref noise", "corr log L", "best scale", "stops",
               "ref stops", "ref stops noise-aware", "within 1 stop", "time s", "note")
    lines = ["| " + " | ".join(headers) + " |", "|" + "---|" * len(headers)]
    for row in rows:
        cells = [str(row.get("scene") or ""), str(row.get("method") or "")]
        judged = ("reference_contrast_stops_noise_aware" if row.get("reference_contrast_stops_noise_aware") is not None
                  else "reference_contrast_stops")
        for column, digits in (("relative_rmse", ".3f"), ("relative_rmse_debiased", ".3f"),
                               ("reference_relative_noise", ".3f"), ("correlation_log_luminance", ".3f"),
                               ("best_scale", ".3g"), ("contrast_stops", ".1f"), ("reference_contrast_stops", ".1f"),
                               ("reference_contrast_stops_noise_aware", ".1f"), ("time_s", ".2f")):
            value = row.get(column)
            text = "" if value is None else format(value, digits)
            if column == judged and text and row.get("reference_contrast_trusted") is False:
                text += " (noisy)"
            cells.append(text)
            if column == "reference_contrast_stops_noise_aware":
                within = row.get("contrast_within_1_stop")
                cells.append("" if within is None else ("yes" if within is True or within == "True" else "no"))
        cells.append(str(row.get("note") or ""))
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


#: The summary's columns: per method, medians over the scenes it ran on (the contrast gaps over those whose
#: reference contrast is trusted, ``contrast_scenes`` of them).
SUMMARY_COLUMNS: tuple[str, ...] = (
    "method", "scenes", "median_relative_rmse", "median_relative_rmse_debiased", "median_reference_relative_noise",
    "median_correlation_log_luminance", "median_best_scale", "contrast_scenes", "median_contrast_gap_stops",
    "median_back_lit_contrast_gap_stops", "contrast_judged_scenes", "contrast_within_1_stop_scenes", "median_time_s",
)


def summarize_rows(rows: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """Per method, the medians over the scenes it ran on: the figures the issue's goals are stated in.

    The contrast gap is the method's stops minus the reference's (negative:
    flatter than the truth), the reference's being its noise-aware contrast
    where the row has one (its plain one otherwise); the back-lit one is over
    the ``back-lit`` scenes. Both are taken only where that reference contrast
    is trusted (``reference_contrast_trusted`` is not false), and
    ``contrast_scenes`` says over how many. ``contrast_within_1_stop_scenes``
    counts the scenes whose ``contrast_within_1_stop`` is true, of the
    ``contrast_judged_scenes`` where it is decided (a bracketing untrusted
    reference decides some). Rows without figures (absent, failed, the
    reference's) are left out.

    Examples
    --------
    >>> from sss_core.compare.suite_table import summarize_rows
    >>> rows = [{"scene": f"s{i}, marble, back-lit", "method": "dipole", "relative_rmse": r, "best_scale": 1.0,
    ...          "correlation_log_luminance": 0.9, "contrast_stops": 5.0, "reference_contrast_stops": 6.0,
    ...          "time_s": 1.0} for i, r in enumerate((0.1, 0.3, 0.2))]
    >>> summary = summarize_rows(rows)[0]
    >>> summary["scenes"], summary["median_relative_rmse"], summary["median_back_lit_contrast_gap_stops"]
    (3, 0.2, -1.0)
    """
    import numpy as np

    def median(values: list[float]) -> float | None:
        return float(np.median(values)) if values else None

    summary = []
    methods = list(dict.fromkeys(str(row.get("method")) for row in rows))
    for method in methods:
        measured = [r for r in rows if r.get("method") == method and r.get("relative_rmse") is not None]
        if not measured:
            continue

        def column(name: str, among: Sequence[Mapping[str, Any]] = measured) -> list[float]:
            return [float(r[name]) for r in among if r.get(name) is not None]

        contrasted = [r for r in measured if r.get("contrast_stops") is not None
                      and reference_contrast(r) is not None and r.get("reference_contrast_trusted") is not False]
        gaps = [float(r["contrast_stops"]) - float(reference_contrast(r) or 0.0) for r in contrasted]
        back = [float(r["contrast_stops"]) - float(reference_contrast(r) or 0.0) for r in contrasted
                if str(r.get("scene", "")).endswith("back-lit")]
        summary.append({
            "method": method, "scenes": len(measured), "median_relative_rmse": median(column("relative_rmse")),
            "median_relative_rmse_debiased": median(column("relative_rmse_debiased")),
            "median_reference_relative_noise": median(column("reference_relative_noise")),
            "median_correlation_log_luminance": median(column("correlation_log_luminance")),
            "median_best_scale": median(column("best_scale")), "contrast_scenes": len(contrasted),
            "median_contrast_gap_stops": median(gaps),
            "median_back_lit_contrast_gap_stops": median(back),
            "contrast_judged_scenes": sum(r.get("contrast_within_1_stop") is not None for r in measured),
            "contrast_within_1_stop_scenes": sum(r.get("contrast_within_1_stop") is True for r in measured),
            "median_time_s": median(column("time_s")),
        })
    return summary


def reference_contrast(row: Mapping[str, Any]) -> float | None:
    """The reference contrast a row's method is judged against: the noise-aware one where there is one.

    Examples
    --------
    >>> from sss_core.compare.suite_table import reference_contrast
    >>> reference_contrast({"reference_contrast_stops": 11.2, "reference_contrast_stops_noise_aware": 7.3})
    7.3
    >>> reference_contrast({"reference_contrast_stops": 6.0, "reference_contrast_stops_noise_aware": None})
    6.0
    """
    for column in ("reference_contrast_stops_noise_aware", "reference_contrast_stops"):
        value = row.get(column)
        if value is not None:
            return float(value)
    return None


def format_summary(summary: Sequence[Mapping[str, Any]]) -> str:
    """The summary as Markdown.

    Examples
    --------
    >>> from sss_core.compare.suite_table import format_summary
    >>> print(format_summary([{"method": "dipole", "scenes": 3, "median_relative_rmse": 0.2}]).splitlines()[2])
    | dipole | 3 | 0.200 |  |  |  |  |  |  |  |  |  |
    """
    headers = ("method", "scenes", "median rRMSE", "median rRMSE debiased", "median ref noise", "median corr log L",
               "median best scale", "contrast scenes", "median stops − ref", "back-lit stops − ref",
               "within 1 stop (judged)", "median time s")
    lines = ["| " + " | ".join(headers) + " |", "|" + "---|" * len(headers)]
    for entry in summary:
        cells = [str(entry.get("method", "")), str(entry.get("scenes", ""))]
        for column, digits in (("median_relative_rmse", ".3f"), ("median_relative_rmse_debiased", ".3f"),
                               ("median_reference_relative_noise", ".3f"), ("median_correlation_log_luminance", ".3f"),
                               ("median_best_scale", ".3g"), ("contrast_scenes", "d"),
                               ("median_contrast_gap_stops", "+.1f"), ("median_back_lit_contrast_gap_stops", "+.1f"),
                               ("contrast_within_1_stop_scenes", "d"), ("median_time_s", ".2f")):
            value = entry.get(column)
            text = "" if value is None else format(value, digits)
            if column == "contrast_within_1_stop_scenes" and text:
                text += f" ({entry.get('contrast_judged_scenes', '')})"
            cells.append(text)
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)
