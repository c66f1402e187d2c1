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


# -- colour bars and the side-by-side framing -------------------------------------------------------------------
def _scalar_bars(renderer):  # type: ignore[no-untyped-def]
    from vtkmodules.vtkRenderingAnnotation import vtkScalarBarActor

    props = renderer.GetViewProps()
    return [props.GetItemAsObject(i) for i in range(props.GetNumberOfItems())
            if isinstance(props.GetItemAsObject(i), vtkScalarBarActor)]


def _box(mask, height):  # type: ignore[no-untyped-def]
    """(x0, y0, x1, y1) in display pixels (y up, as VTK counts) of a mask's pixels, or None."""
    rows, cols = np.nonzero(mask)
    if len(rows) == 0:
        return None
    return (int(cols.min()), int(height - 1 - rows.max()), int(cols.max()), int(height - 1 - rows.min()))


def _overlap(a, b) -> bool:  # type: ignore[no-untyped-def]
    return a[0] <= b[2] and b[0] <= a[2] and a[1] <= b[3] and b[1] <= a[3]


def _text_boxes(plotter, bar):  # type: ignore[no-untyped-def]
    """The title's and the labels' boxes on screen: the pixels that change when each alone is made transparent."""
    def shot():  # type: ignore[no-untyped-def]
        plotter.render()
        return np.asarray(plotter.screenshot(None, return_img=True), dtype=np.int32)

    shot()  # a plotter not shown yet renders first in its first screenshot
    full = shot()
    title, labels = bar.GetTitleTextProperty(), bar.GetLabelTextProperty()
    title.SetOpacity(0.0)
    no_title = shot()
    title.SetOpacity(1.0)
    labels.SetOpacity(0.0)
    no_labels = shot()
    labels.SetOpacity(1.0)
    height = full.shape[0]
    changed = lambda other: np.abs(full - other).max(axis=2) > 40  # noqa: E731
    return _box(changed(no_title), height), _box(changed(no_labels), height), full.shape[1], height


def _assert_title_clear_of_labels(plotter, bar) -> None:  # type: ignore[no-untyped-def]
    title, labels, width, height = _text_boxes(plotter, bar)
    assert title is not None and labels is not None, "the bar shows no title or no labels"
    assert not _overlap(title, labels), (title, labels)
    for box in (title, labels):  # whole, inside the picture
        assert 0 < box[0] and box[2] < width - 1 and 0 < box[1] and box[3] < height - 1, box


def test_the_slice_colour_bar_title_is_clear_of_its_labels_in_the_window_and_presentation(window) -> None:  # type: ignore[no-untyped-def]
    window.resize(1280, 720)
    window.view_panel.show_slices.setChecked(True)
    settle(window)
    QtWidgets.QApplication.processEvents()
    (bar,) = _scalar_bars(window.plotter.renderer)
    _assert_title_clear_of_labels(window.plotter, bar)
    window.teaching.presentation.enter(full_screen=False)
    QtWidgets.QApplication.processEvents()
    _assert_title_clear_of_labels(window.plotter, bar)
    window.teaching.presentation.leave()


def test_the_notebook_picture_colour_bar_title_is_clear_of_its_labels(window) -> None:  # type: ignore[no-untyped-def]
    from app.notebook import WINDOW_SIZE, scene_view

    for size in (WINDOW_SIZE, (400, 300)):
        plotter = scene_view(window.state.result, slices="optical_depth", window_size=size)
        try:
            (bar,) = _scalar_bars(plotter.renderer)
            _assert_title_clear_of_labels(plotter, bar)
        finally:
            plotter.close()


def _projected_box(renderer, points):  # type: ignore[no-untyped-def]
    """(x0, y0, x1, y1) display pixels of the points seen through the renderer's camera."""
    camera = renderer.GetActiveCamera()
    matrix = camera.GetCompositeProjectionTransformMatrix(renderer.GetTiledAspectRatio(), -1, 1)
    m = np.array([[matrix.GetElement(i, j) for j in range(4)] for i in range(4)])
    clip = np.c_[points, np.ones(len(points))] @ m.T
    ndc = clip[:, :2] / clip[:, 3:4]
    (x0, y0), (width, height) = renderer.GetOrigin(), renderer.GetSize()
    x = x0 + (ndc[:, 0] + 1) / 2 * width
    y = y0 + (ndc[:, 1] + 1) / 2 * height
    return (x.min(), y.min(), x.max(), y.max())


def _bar_box(renderer, bar):  # type: ignore[no-untyped-def]
    lower = bar.GetPositionCoordinate().GetComputedDisplayValue(renderer)
    upper = bar.GetPosition2Coordinate().GetComputedDisplayValue(renderer)
    return (lower[0], lower[1], upper[0], upper[1])


@pytest.mark.parametrize("docks", ["shown", "hidden"])
def test_side_by_side_frames_both_objects_whole_and_clear_of_the_colour_bars(window, qtbot, docks) -> None:  # type: ignore[no-untyped-def]
    window.resize(1280, 720)
    if docks == "hidden":  # halves wider than high, instead of narrower
        for dock in window.docks():
            dock.hide()
        window.resize(1400, 560)
    state = window.state
    state.comparison.accept(compare(state.result, [Doubled(), "dijkstra"], reference="dijkstra"))
    qtbot.waitUntil(lambda: window.compare_renderer is not None and len(window.compare_renderer.surfaces()) == 2)
    plotter, renderer = window.compare_plotter, window.compare_renderer
    QtWidgets.QApplication.processEvents()
    width, height = plotter.renderers[0].GetSize()
    assert (width < height) == (docks == "shown"), (width, height)

    def check(with_bars: bool) -> None:
        plotter.render()
        for half, surface in zip(plotter.renderers, renderer.surfaces(), strict=True):
            (x0, y0), (width, height) = half.GetOrigin(), half.GetSize()
            box = _projected_box(half, np.asarray(surface.points))
            assert x0 <= box[0] and box[2] <= x0 + width and y0 <= box[1] and box[3] <= y0 + height, (box, width)
            for bar in _scalar_bars(half):
                assert with_bars
                title, labels, _, _ = _text_boxes(plotter, bar)
                for taken in (_bar_box(half, bar), title, labels):
                    assert not _overlap(box, taken), (box, taken)

    check(with_bars=False)
    # The difference map's bar on the left, the slices' luminance bar on the right.
    state.comparison.settings.show_difference = True
    state.comparison.settings.show_slices = True
    QtWidgets.QApplication.processEvents()
    assert len(_scalar_bars(plotter.renderers[0])) == 1 and len(_scalar_bars(plotter.renderers[1])) == 1
    check(with_bars=True)
    state.comparison.settings.show_slices = False
    QtWidgets.QApplication.processEvents()
    check(with_bars=True)
