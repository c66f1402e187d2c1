"""The comparison in the window: panel, background run with progress, failures, cancel, side-by-side view.

Fake methods are registered with :func:`sss_core.plugins.register_method` and
measured against ``dijkstra`` (the scene's own result), so nothing slow or
installed-by-chance runs.
"""

from __future__ import annotations

import threading

import numpy as np
import pytest
from qtpy import QtCore, QtWidgets

from sss_core import plugins
from sss_core.analysis.metrics import luminance
from sss_core.plugins import MethodEstimate

from .conftest import needs_window

pytestmark = needs_window


class DoubleMethod:
    """Twice the shortest-path radiance, on the surface and in the volume."""

    name = "double"
    label = "Twice the shortest-path radiance"

    def estimate(self, scene, *, camera=None, options=None, progress=None):  # type: ignore[no-untyped-def]
        if progress is not None:
            progress(0.5, "doubling")
        return MethodEstimate(vertex_radiance=2.0 * scene.vertex_radiance, volume_radiance=2.0 * scene.radiance)


class GatedMethod:
    """Reports 25 %, then waits until the GUI thread opens its gate (or 30 s pass)."""

    name = "gated"
    label = "Waits for the GUI"

    def __init__(self) -> None:
        self.gate = threading.Event()
        self.waiting = threading.Event()
        self.opened_by_gui = False

    def estimate(self, scene, *, camera=None, options=None, progress=None):  # type: ignore[no-untyped-def]
        progress(0.25, "waiting for the GUI")
        self.waiting.set()
        self.opened_by_gui = self.gate.wait(30)
        progress(0.75, "the GUI answered")
        return MethodEstimate(vertex_radiance=np.asarray(scene.vertex_radiance, dtype=np.float64))


class EndlessMethod:
    """Reports progress until it is stopped (at most 30 s)."""

    name = "endless"
    label = "Never finishes by itself"

    def estimate(self, scene, *, camera=None, options=None, progress=None):  # type: ignore[no-untyped-def]
        stop = threading.Event()
        for step in range(3000):
            progress(min(step / 100.0, 0.99), f"step {step}")
            stop.wait(0.01)
        return MethodEstimate(vertex_radiance=np.asarray(scene.vertex_radiance, dtype=np.float64))


class CrashingMethod:
    name = "crashing"
    label = "Has a bug"

    def estimate(self, scene, *, camera=None, options=None, progress=None):  # type: ignore[no-untyped-def]
        raise RuntimeError("the plugin has a bug")


def broken_factory():  # type: ignore[no-untyped-def]
    raise ImportError("No module named 'not_installed'")


@pytest.fixture
def fakes(monkeypatch):  # type: ignore[no-untyped-def]
    """Register the fake methods for one test only."""
    monkeypatch.setattr(plugins, "_registered", dict(plugins._registered))
    monkeypatch.setattr(plugins, "_instances", dict(plugins._instances))
    gated = GatedMethod()
    for name, factory in (("double", DoubleMethod), ("gated", lambda: gated), ("endless", EndlessMethod),
                          ("crashing", CrashingMethod), ("broken", broken_factory)):
        plugins.register_method(name, factory)
    return {"gated": gated}


def open_panel(window, methods, reference="dijkstra"):  # type: ignore[no-untyped-def]
    """Show the Comparison dock and tick ``methods`` against ``reference`` with the panel's widgets."""
    window.side_panel.show_section("compare")  # as from its tab, or View > Panel > Compare
    QtWidgets.QApplication.processEvents()
    # On screen, not only "visible" behind another section.
    assert not window.comparison_panel.visibleRegion().isEmpty()
    panel = window.comparison_panel
    names = [panel.methods.item(i).text() for i in range(panel.methods.count())]
    assert {"dijkstra", "double", "tet-diffusion"} <= set(names)
    panel.reference.setCurrentText(reference)
    panel.reference.activated.emit(panel.reference.currentIndex())
    for i, name in enumerate(names):
        wanted = QtCore.Qt.CheckState.Checked if name in methods else QtCore.Qt.CheckState.Unchecked
        panel.methods.item(i).setCheckState(wanted)
    assert window.state.comparison.settings.methods == tuple(n for n in names if n in methods)
    assert window.state.comparison.settings.reference == reference
    return panel


def run(window, qtbot, panel, timeout_ms=60000):  # type: ignore[no-untyped-def]
    comparison = window.state.comparison
    qtbot.mouseClick(panel.run, QtCore.Qt.MouseButton.LeftButton)
    assert comparison.running
    qtbot.waitUntil(lambda: not comparison.running, timeout=timeout_ms)


def test_panel_lists_the_methods_and_defaults_to_the_diffusion_reference(window):
    window.side_panel.show_section("compare")  # as from its tab, or View > Panel > Compare
    QtWidgets.QApplication.processEvents()
    # On screen, not only "visible" behind another section.
    assert not window.comparison_panel.visibleRegion().isEmpty()
    panel = window.comparison_panel
    names = [panel.methods.item(i).text() for i in range(panel.methods.count())]
    assert "dijkstra" in names and "tet-diffusion" in names
    # (The start-up test checks that listing them imports no plugin.)
    assert window.state.comparison.settings.reference == "tet-diffusion"
    assert not panel.cancel.isEnabled() and panel.run.isEnabled()


def test_a_comparison_fills_the_state_table_and_side_by_side_view(window, qtbot, fakes):
    panel = open_panel(window, {"double"})
    run(window, qtbot, panel)
    comparison = window.state.comparison.comparison
    assert comparison is not None and comparison.reference == "dijkstra"
    metrics = comparison.results["double"].metrics
    # Twice the reference: the best scale is one half and then the two agree.
    assert metrics["scale"] == pytest.approx(0.5) and metrics["relative_rmse"] == pytest.approx(0.0, abs=1e-9)
    assert metrics["correlation_log_luminance"] == pytest.approx(1.0)
    rows = panel.table_rows()
    assert [row[0] for row in rows] == ["dijkstra", "double"]
    assert rows[0][1] == "reference" and rows[1][1] == "0.5" and rows[1][2] == "0.000"
    assert panel.progress.value() == panel.progress.maximum() and panel.message.text() == "comparison done"
    assert window.state.comparison.settings.shown == "double"
    # The side-by-side view appeared as the central area's current tab (the 3D view is the other one), with the
    # method on the left and the reference on the right.
    assert window.views.count() == 2 and window.views.currentWidget() is window.compare_plotter.interactor
    assert window.compare_plotter.interactor.isVisible() and not window.plotter.interactor.isVisible()
    left, right = window.compare_renderer.surfaces()
    assert left.n_points == right.n_points > 0
    plotter = window.compare_plotter
    assert plotter.renderers[0].camera is plotter.renderers[1].camera  # linked cameras


def test_difference_map_toggles_and_has_the_expected_sign(window, qtbot, fakes):
    panel = open_panel(window, {"double"})
    run(window, qtbot, panel)
    renderer = window.compare_renderer
    assert renderer.shown_difference is None
    panel.difference.setChecked(True)
    assert window.state.comparison.settings.show_difference
    # After the best scale (×0.5) the method equals the reference: log2 ratio 0 everywhere.
    assert renderer.shown_difference is not None
    assert np.allclose(renderer.shown_difference, 0.0, atol=1e-9)
    panel.raw.setChecked(True)
    scene = window.state.comparison.comparison.scene
    left = renderer.surfaces()[0]
    reference = luminance(scene.vertex_radiance)[np.asarray(left.point_data["vertex_index"])]
    reached = reference > 1e-3 * reference.max()
    assert reached.mean() > 0.3
    # Before the scale the method is twice as bright where light arrives: +1 stop, shown in red (upper half).
    assert np.allclose(renderer.shown_difference[reached], 1.0, atol=1e-6)
    assert renderer.difference_limit == pytest.approx(1.0)
    assert "log2 ratio" in left.point_data
    # Slices show the volume ratio too, with the same sign.
    panel.slices.setChecked(True)
    slices = renderer.slice_datasets()
    assert slices, "no difference slices shown"
    values = np.concatenate([np.asarray(s.point_data["field"]) for s in slices[:3]])
    finite = values[np.isfinite(values)]
    assert len(finite) > 0 and np.median(finite) == pytest.approx(1.0, abs=1e-6)
    panel.difference.setChecked(False)
    assert renderer.shown_difference is None and "log2 ratio" not in renderer.surfaces()[0].point_data


def test_a_slow_method_leaves_the_gui_responsive_and_moves_the_progress_bar(window, qtbot, fakes):
    gated = fakes["gated"]
    panel = open_panel(window, {"gated"})
    seen: list[int] = []
    ticks = []
    timer = QtCore.QTimer()
    timer.timeout.connect(lambda: ticks.append(gated.waiting.is_set() and not gated.gate.is_set()))
    timer.start(10)

    def on_progress(fraction, message):  # type: ignore[no-untyped-def]
        seen.append(panel.progress.value())
        if message.endswith("waiting for the GUI"):
            # Opened from the GUI thread's event loop: a frozen window would never get here and the method's
            # wait would time out.
            QtCore.QTimer.singleShot(100, gated.gate.set)

    window.state.comparison.progress_changed.connect(on_progress)
    try:
        run(window, qtbot, panel)
    finally:
        timer.stop()
        window.state.comparison.progress_changed.disconnect(on_progress)
    assert gated.opened_by_gui
    assert sum(ticks) > 0, "the event loop did not run while the method was working"
    assert any(0 < value < panel.progress.maximum() for value in seen)
    assert panel.progress.value() == panel.progress.maximum()
    assert window.state.comparison.comparison.results["gated"].metrics["scale"] == pytest.approx(1.0)


@pytest.mark.parametrize(
    ("method", "reason"),
    [
        ("crashing", "the plugin has a bug"),
        pytest.param("crashing", "the plugin has a bug",
                     marks=pytest.mark.filterwarnings("ignore::sss_core.warnings.SSSWarning"), id="warnings-off"),
        pytest.param("broken", "not_installed", id="broken-plugin"),
        # With the warning ignored, compare()'s 'skipped' reason still carries the cause.
        pytest.param("broken", "not_installed",
                     marks=pytest.mark.filterwarnings("ignore::sss_core.warnings.SSSWarning"), id="broken-quiet"),
    ],
)
def test_a_failing_method_gives_a_message_and_keeps_the_previous_results(window, qtbot, fakes, method, reason):
    panel = open_panel(window, {"double"})
    run(window, qtbot, panel)
    good = window.state.comparison.comparison
    rows = panel.table_rows()
    open_panel(window, {method})
    run(window, qtbot, panel)
    assert window.state.comparison.comparison is good
    assert panel.table_rows() == rows
    assert reason in panel.note.text() and "Traceback" not in panel.note.text()
    assert reason in (window.last_error or "")
    assert panel.run.isEnabled() and not panel.cancel.isEnabled()
    # The view still shows the good comparison.
    assert len(window.compare_renderer.surfaces()) == 2


def test_cancel_stops_the_run_and_keeps_the_previous_results(window, qtbot, fakes):
    panel = open_panel(window, {"double"})
    run(window, qtbot, panel)
    good = window.state.comparison.comparison
    open_panel(window, {"endless"})
    qtbot.mouseClick(panel.run, QtCore.Qt.MouseButton.LeftButton)
    qtbot.waitUntil(lambda: panel.progress.value() > 0 and "endless" in panel.message.text(), timeout=30000)
    assert panel.cancel.isEnabled()
    qtbot.mouseClick(panel.cancel, QtCore.Qt.MouseButton.LeftButton)
    qtbot.waitUntil(lambda: not window.state.comparison.running, timeout=10000)
    assert "Cancelled" in panel.note.text()
    assert window.state.comparison.comparison is good
    assert window.compare_bridge.runner.wait_idle(10)


def test_run_without_a_second_method_says_what_to_do(window, fakes):
    panel = open_panel(window, set())
    panel.run.click()
    assert not window.state.comparison.running
    assert "Tick at least one method" in panel.note.text()
