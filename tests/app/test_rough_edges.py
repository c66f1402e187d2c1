"""The window's rough edges (issue 22): presentation's tab bar, the side-by-side framing, colour bars, the Graph
lab's slice and close, the probe's reset, legend and summary; each asserted on state or pixels of the real window."""

from __future__ import annotations

import numpy as np
import pytest
from qtpy import QtCore, QtWidgets

from app.qt.probe_panel import HINT
from app.state.graph_lab import CELL_LABEL_POINTS
from app.state.probe import inside_segments
from sss_core.compare import compare
from sss_core.plugins import MethodEstimate

from .conftest import needs_window, settle

pytestmark = needs_window


class Doubled:
    name, label = "double", "twice the shortest-path radiance"

    def estimate(self, scene, **_):  # type: ignore[no-untyped-def]
        return MethodEstimate(vertex_radiance=2.0 * scene.vertex_radiance, volume_radiance=2.0 * scene.radiance)


def test_presentation_mode_hides_the_views_tab_bar(window) -> None:  # type: ignore[no-untyped-def]
    # A second view (what a comparison adds) makes the auto-hiding tab bar appear.
    window.views.addTab(QtWidgets.QWidget(), "Side by side")
    tabs = window.views.tabBar()
    QtWidgets.QApplication.processEvents()
    assert tabs.isVisible()
    presentation = window.teaching.presentation
    presentation.enter(full_screen=False)
    QtWidgets.QApplication.processEvents()
    assert not tabs.isVisible()
    window.views.addTab(QtWidgets.QWidget(), "another view")  # a view arriving while presenting stays tab-less
    QtWidgets.QApplication.processEvents()
    assert not tabs.isVisible()
    presentation.leave()
    QtWidgets.QApplication.processEvents()
    assert tabs.isVisible() and tabs.autoHide()
    window.views.removeTab(2)
    window.views.removeTab(1)
    QtWidgets.QApplication.processEvents()
    assert not tabs.isVisible()  # auto-hide is back: one view, no bar


def test_the_probe_summary_lists_each_stretch_inside_a_torus(window) -> None:  # type: ignore[no-untyped-def]
    state = window.state
    state.update_settings(model="torus")
    settle(window)
    lower, upper = state.result.mesh.bounds
    centre = (lower + upper) / 2
    # Across the ring through its hole: inside, out through the hole, inside again.
    start, end = centre.copy(), centre.copy()
    start[0], end[0] = lower[0] - 1.0, upper[0] + 1.0
    assert state.probe.set_line(start, end, state.result)
    probe = state.probe.probe
    stretches = inside_segments(probe)
    assert len(stretches) == 2
    (_, first_out), (second_in, _) = stretches
    hole = float(np.linalg.norm(centre - start))  # the hole's centre, distance along the line
    assert first_out < hole < second_in
    # A torus of radii 1 and 0.4: the hole is 1.2 / 2.8 of the width, each tube 0.8 / 2.8 (a voxel or so less).
    width = upper[0] - lower[0]
    assert 0.38 * width < second_in - first_out < 0.48 * width
    for stretch_in, stretch_out in stretches:
        assert 0.22 * width < stretch_out - stretch_in < 0.3 * width
    text = window.probe_panel.info.text()
    assert f"inside the object from {stretches[0][0]:.1f} to {first_out:.1f} mm and from {second_in:.1f}" in text


def test_a_preset_or_another_model_clears_the_probe_line(window) -> None:  # type: ignore[no-untyped-def]
    state = window.state
    lower, upper = state.result.mesh.bounds
    assert state.probe.set_line(lower, upper, state.result)
    assert "probe-line" in window.plotter.actors
    state.update_light(direction=(0.0, 0.0, 1.0))  # the same object: the line stays, sampled again
    settle(window)
    assert state.probe.line is not None
    assert window.teaching.apply_preset("thin-thick", resolution=12)
    assert state.probe.line is None and state.probe.probe is None
    assert "probe-line" not in window.plotter.actors and "probe-ends" not in window.plotter.actors
    settle(window)
    lower, upper = state.result.mesh.bounds
    assert state.probe.set_line(lower, upper, state.result)
    state.probe.arm()
    state.update_settings(model="sphere")  # another model: the line and the pick in progress go
    assert state.probe.line is None and state.probe.waiting_for is None
    assert window.probe_panel.info.text() == HINT


def test_the_probe_legend_is_outside_the_curves(window) -> None:  # type: ignore[no-untyped-def]
    state, panel = window.state, window.probe_panel
    lower, upper = state.result.mesh.bounds
    state.probe.set_line(lower, upper, state.result)
    state.comparison.accept(compare(state.result, [Doubled(), "dijkstra"], reference="double"))
    panel._draw()
    panel.canvas.draw()
    legend = panel.legend()
    assert legend is not None
    labels = [text.get_text() for text in legend.get_texts()]
    assert labels[:3] == ["red", "green", "blue"] and "double (scaled)" in labels and "dijkstra (scaled)" in labels
    box = legend.get_window_extent()
    for axes in panel._axes:
        plot = axes.get_window_extent()
        assert not box.overlaps(plot), (box, plot)
    figure = panel.canvas.figure.bbox
    assert figure.x0 <= box.x0 and box.x1 <= figure.x1 and figure.y0 <= box.y0  # whole, within the figure
    state.probe.clear()
    panel._draw()
    assert panel.legend() is None


def _slice_lab(window, qtbot, size=(1100, 680)):  # type: ignore[no-untyped-def]
    lab_window = window.open_graph_lab()
    lab_window.resize(*size)
    qtbot.waitExposed(lab_window)
    lab_window.source.setCurrentIndex(1)
    lab_window.source.activated.emit(1)
    assert lab_window.lab.graph.kind == "slice"
    QtWidgets.QApplication.processEvents()
    return lab_window


def _cell_labels(lab_window):  # type: ignore[no-untyped-def]
    """(label's box, its cell's box) in pixels for every value written in the left panel's cells."""
    from matplotlib.transforms import Bbox

    lab_window.canvas.draw()
    axes = lab_window.rounds_axes
    renderer = lab_window.canvas.get_renderer()
    pairs = []
    for text in axes.texts:
        x, y = text.get_position()
        corners = axes.transData.transform([(x - 0.5, y - 0.5), (x + 0.5, y + 0.5)])
        pairs.append((text.get_window_extent(renderer), Bbox(np.sort(corners, axis=0))))
    return pairs


@pytest.mark.parametrize(("resolution", "size"), [(12, (1100, 680)), (16, (800, 520))])
def test_the_graph_lab_slice_writes_values_only_where_they_fit_their_cells(window, qtbot, resolution, size):  # type: ignore[no-untyped-def]
    window.state.update_settings(resolution=resolution)
    settle(window)
    lab_window = _slice_lab(window, qtbot, size)
    lab_window.lab.set_step(4)
    pairs = _cell_labels(lab_window)
    if resolution == 12:  # cells of 25 pixels or so: every reached value is written
        reached = int(np.isfinite(lab_window.lab.rounds_values()).sum())
        assert len(pairs) == reached > 0
    assert all(text.get_fontsize() >= CELL_LABEL_POINTS[0] for text in lab_window.rounds_axes.texts)
    for label, cell in pairs:
        # Inside its own cell (so no two labels overlap), with a pixel of rounding.
        assert cell.x0 - 1 <= label.x0 and label.x1 <= cell.x1 + 1, (label, cell)
        assert cell.y0 - 1 <= label.y0 and label.y1 <= cell.y1 + 1, (label, cell)
    lab_window.close()


def test_the_graph_lab_panels_keep_their_size_between_steps(window, qtbot) -> None:  # type: ignore[no-untyped-def]
    lab_window = _slice_lab(window, qtbot)
    lab = lab_window.lab
    layouts = set()
    for step in range(min(lab.last_step, 8) + 1):
        lab.set_step(step)
        QtWidgets.QApplication.processEvents()
        lab_window.canvas.draw()
        layouts.add((lab_window.canvas.size().toTuple(),
                     tuple(np.round(lab_window.rounds_axes.get_position().bounds, 6)),
                     tuple(np.round(lab_window.dijkstra_axes.get_position().bounds, 6))))
    assert len(layouts) == 1, layouts
    lab_window.close()


def test_the_graph_lab_closes_with_its_button_and_esc(window, qtbot) -> None:  # type: ignore[no-untyped-def]
    lab_window = window.open_graph_lab()
    qtbot.waitExposed(lab_window)
    assert lab_window.close_button.isVisible() and lab_window.close_button.text() == "Close"
    qtbot.mouseClick(lab_window.close_button, QtCore.Qt.MouseButton.LeftButton)
    assert not lab_window.isVisible()
    assert window.open_graph_lab() is lab_window and lab_window.isVisible()
    # (A shortcut needs the active window, which an X server without a window manager does not always grant:
    # the test checks the key and its context, then triggers what the key triggers.)
    escape = lab_window._escape
    assert escape.key().toString() == "Esc" and escape.isEnabled()
    assert escape.context() == QtCore.Qt.ShortcutContext.WindowShortcut and escape.parent() is lab_window
    escape.activated.emit()
    assert not lab_window.isVisible()


def test_the_dialogs_close_with_esc_and_a_button(window, qtbot) -> None:  # type: ignore[no-untyped-def]
    window.teaching.help_action.trigger()
    dialog = window.teaching.help_dialog
    qtbot.waitExposed(dialog)
    qtbot.keyClick(dialog, QtCore.Qt.Key.Key_Escape)
    assert not dialog.isVisible()
    window.teaching.help_action.trigger()
    qtbot.waitExposed(dialog)
    close = dialog.findChild(QtWidgets.QDialogButtonBox).button(QtWidgets.QDialogButtonBox.StandardButton.Close)
    assert close.isVisible()
    qtbot.mouseClick(close, QtCore.Qt.MouseButton.LeftButton)
    assert not dialog.isVisible()
    for box in (window.teaching.show_about(), _error_box(window)):
        qtbot.waitExposed(box)
        assert box.button(QtWidgets.QMessageBox.StandardButton.Ok).isVisible()
        qtbot.keyClick(box, QtCore.Qt.Key.Key_Escape)
        assert not box.isVisible()


def _error_box(window):  # type: ignore[no-untyped-def]
    window.show_error("The resolution must be 8 to 512 voxels; got 2.")
    return window.error_box
