"""One compared scene as a unit of work: the pipeline, the comparison, the panel, the table's rows; read back when done.

The accuracy suite (:mod:`sss_core.compare.suite`) and the parameter sweep
(:mod:`sss_core.sweep`) both run their scenes through :func:`compute_case`,
write them with :func:`write_case_json` and skip a finished one with
:func:`read_finished_rows`, so that a row of either table is computed one way.

A finished case is two files: its panel (PNG) and its JSON, the
comparison's own :meth:`~sss_core.compare.result.Comparison.to_dict` with the
caller's record (its key and table rows) under one section name. The JSON is
written last, so a case interrupted before it is computed again.
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

from sss_core.atomic import write_text
from sss_core.compare.result import plain
from sss_core.compare.suite_table import TABLE_COLUMNS, comparison_rows
from sss_core.plugins import ProgressCallback

if TYPE_CHECKING:
    from sss_core.compare.result import Comparison
    from sss_core.settings import SceneSettings

#: The note on a dipole row when the material was heterogeneous and the dipole used its mean coefficients.
MEAN_DIPOLE_NOTE = "mean coefficients (the dipole is homogeneous)"


@dataclass(frozen=True, eq=False)
class CaseResult:
    """What :func:`compute_case` made.

    Parameters
    ----------
    comparison : Comparison
        The under-test method's wall time includes the pipeline's.
    rows : list of dict
        The table's rows (:data:`~sss_core.compare.suite_table.TABLE_COLUMNS`), one per method.
    scene_ms : float
        Wall time of the pipeline (voxels to shading).
    panel_ms : float
        Wall time of drawing and writing the panel.
    """

    comparison: Comparison
    rows: list[dict[str, Any]]
    scene_ms: float
    panel_ms: float


def compute_case(
    settings: SceneSettings,
    methods: Sequence[str],
    *,
    reference: str,
    options: Mapping[str, Mapping[str, Any]],
    label: str,
    panel_path: str | os.PathLike[str],
    panel_size: tuple[int, int],
    table_methods: Sequence[str] | None = None,
    absent: Sequence[str] = (),
    exposure: float = 0.0,
    progress: ProgressCallback | None = None,
    note: Callable[[str], None] | None = None,
) -> CaseResult:
    """Run the pipeline on ``settings``, compare ``methods`` against ``reference``, write the panel, make the rows.

    Parameters
    ----------
    settings : SceneSettings
    methods : sequence of str
        Every method to run (the reference among them or not).
    reference : str
    options : dict
        Options per method, as :func:`sss_core.compare.compare` takes them.
    label : str
        The ``scene`` column of the rows.
    panel_path : path
        The PNG panel (its folder must exist).
    panel_size : (int, int)
        Tile width and height of the panel, pixels (an image-space reference's own size wins).
    table_methods : sequence of str, optional
        The rows' methods and order (default ``methods``); see
        :func:`~sss_core.compare.suite_table.comparison_rows`.
    absent : sequence of str
        Methods that are not installed: a row with a note.
    exposure : float, default: 0.0
        Of the panel, stops.
    progress : callable, optional
        ``progress(fraction, message)`` over the case.
    note : callable, optional
        Called with each note of the scene's mesh (repairs and the like).

    Returns
    -------
    CaseResult

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> from sss_core.compare.case import compute_case
    >>> from sss_core.settings import SceneSettings
    >>> settings = SceneSettings(model="sphere", resolution=8, size_mm=20.0)
    >>> with tempfile.TemporaryDirectory() as folder:
    ...     case = compute_case(settings, ["dijkstra", "dipole"], reference="dipole", options={}, label="sphere",
    ...                         panel_path=Path(folder) / "panel.png", panel_size=(24, 18))
    >>> [(row["method"], row["note"]) for row in case.rows]
    [('dijkstra', ''), ('dipole', 'reference')]
    """
    from sss_core.compare.engine import UNDER_TEST, compare
    from sss_core.compare.report import write_panel
    from sss_core.geometry.camera import default_camera
    from sss_core.pipeline import Pipeline
    from sss_core.plugins import no_progress

    report = progress or no_progress
    report(0.0, "voxel graph and shortest paths")
    start = time.perf_counter()
    scene = Pipeline().update(settings)
    scene_ms = (time.perf_counter() - start) * 1000.0
    for text in scene.mesh.notes:
        if note is not None:
            note(text)
    comparison = compare(scene, list(methods), reference=reference, camera=default_camera(scene.mesh),
                         options=options, progress=report, skip_refusals=True)
    comparison.timings_ms["scene"] = scene_ms
    for under_test in (UNDER_TEST, "dijkstra-spreading"):
        if under_test in comparison.results:  # the pipeline is that method: its time is the pipeline's
            result = comparison.results[under_test]
            comparison.results[under_test] = replace(result, wall_ms=result.wall_ms + scene_ms)
            break
    start = time.perf_counter()
    write_panel(comparison, panel_path, width=panel_size[0], height=panel_size[1], exposure=exposure)
    panel_ms = (time.perf_counter() - start) * 1000.0
    rows = comparison_rows(comparison, label, list(table_methods or methods), absent)
    if options.get("dipole", {}).get("heterogeneous") == "mean":
        for row in rows:
            if row["method"] == "dipole":
                row["note"] = row["note"] or MEAN_DIPOLE_NOTE
    return CaseResult(comparison, rows, scene_ms, panel_ms)


def case_document(comparison: Comparison, section: str, record: Mapping[str, Any]) -> str:
    """The JSON text of a finished case: the comparison's :meth:`~Comparison.to_dict`, ``record`` under ``section``.

    Examples
    --------
    >>> import json
    >>> from sss_core.compare import compare
    >>> from sss_core.compare.case import case_document
    >>> from sss_core.pipeline import Pipeline
    >>> from sss_core.settings import SceneSettings
    >>> scene = Pipeline().update(SceneSettings(model="sphere", resolution=8, shadow_map_resolution=32))
    >>> json.loads(case_document(compare(scene, ["dijkstra"]), "suite", {"key": "k", "rows": []}))["suite"]
    {'key': 'k', 'rows': []}
    """
    document = comparison.to_dict()
    document[section] = dict(record)
    return json.dumps(plain(document), indent=2, allow_nan=False)


def write_case_json(path: str | os.PathLike[str], comparison: Comparison, section: str,
                    record: Mapping[str, Any]) -> Path:
    """Write :func:`case_document` to ``path`` atomically (last of a case's files: it marks the case finished)."""
    return write_text(path, case_document(comparison, section, record))


def read_finished_rows(path: str | os.PathLike[str], panel: str | os.PathLike[str], key: str, *,
                       section: str = "suite", columns: Sequence[str] = TABLE_COLUMNS) -> list[dict[str, Any]] | None:
    """The rows a finished case left, or None when it has to be computed (missing, stale, unreadable).

    A case is finished when its panel and its JSON are there and the JSON's
    ``section`` carries ``key`` and rows that have every one of ``columns``.

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> from sss_core.compare.case import read_finished_rows
    >>> with tempfile.TemporaryDirectory() as folder:
    ...     read_finished_rows(Path(folder) / "a.json", Path(folder) / "a.png", "k")
    """
    json_path, panel_path = Path(path), Path(panel)
    if not (json_path.is_file() and panel_path.is_file()):
        return None
    try:
        record = json.loads(json_path.read_text())[section]
        if record["key"] != key:
            return None
        rows = record["rows"]
    except (OSError, ValueError, KeyError, TypeError):
        return None  # a file we did not write, or an older format: compute it again
    if not isinstance(rows, list) or not all(isinstance(r, dict) and set(columns) <= set(r) for r in rows):
        return None
    return rows
