"""Compare the shortest-path method with other estimates of the same scene: metrics, a PNG panel, JSON.

:func:`compare` runs every named :class:`~sss_core.plugins.ComparisonMethod`
on one :class:`~sss_core.result.SceneResult` and measures each against a
reference method after the best single scale factor (see
:mod:`sss_core.analysis.metrics`).

Where the comparison happens
----------------------------
``vertex`` (the usual case)
    Every method gives radiance per scene-mesh vertex; samples are the
    vertices, weighted by their share of the surface area.
``image``
    When the reference returns an ``image`` (a path tracer rendering with the
    comparison's camera), the others are put in the same image space, either
    their own ``image`` of the same size or their per-vertex values
    ray-cast through :func:`sss_core.geometry.raster.render_linear_image`, and the
    metrics are taken over the pixels where the object is seen.

The reference defaults to the first method that is not ``dijkstra`` (the
method under test); a method that fails to load, crashes or returns NaN is
skipped with an :class:`~sss_core.warnings.SSSWarning`, unless it is the
reference (``sss compare`` and the suite skip one that refuses the scene
too, with its reason). A noisy reference's noise is reported and taken out
of ``relative_rmse_debiased`` (:mod:`sss_core.analysis.metrics`).

The parts
---------
:mod:`sss_core.compare.result`
    The result model: :class:`MethodResult`, :class:`Comparison`.
:mod:`sss_core.compare.engine`
    :func:`compare` and :func:`difference_maps`.
:mod:`sss_core.compare.report`
    The PNG panel, the JSON report, the terminal table.
:mod:`sss_core.compare.console`
    What the commands share: progress on stderr, SIGTERM as Ctrl-C, ``--method-option`` parsing.
:mod:`sss_core.compare.suite`, :mod:`sss_core.compare.suite_table`
    The accuracy suite (``sss compare --suite standard|quick --out FOLDER``): fixed scenes against the
    path-traced reference, one table.

The commands themselves (``sss compare`` and its ``--suite``) are :mod:`sss_core.commands.compare` and
:mod:`sss_core.commands.suite`.
"""

from sss_core.compare.console import parse_method_options
from sss_core.compare.engine import DEFAULT_METHOD, UNDER_TEST, check_estimate, compare, difference_maps
from sss_core.compare.report import format_comparison, write_comparison_json, write_panel
from sss_core.compare.result import Comparison, MethodResult, Space
from sss_core.compare.suite import SUITES, Suite, SuiteScene, run_suite

__all__ = [
    "DEFAULT_METHOD",
    "UNDER_TEST",
    "Comparison",
    "MethodResult",
    "SUITES",
    "Space",
    "Suite",
    "SuiteScene",
    "check_estimate",
    "compare",
    "difference_maps",
    "format_comparison",
    "parse_method_options",
    "run_suite",
    "write_comparison_json",
    "write_panel",
]
