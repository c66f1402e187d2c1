"""Scenes menu, presentation mode, Help, the line probe and the comparison table's copy and CSV, in the window."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest
from qtpy import QtWidgets

from sss_core.compare import compare
from sss_core.compare.suite_table import comparison_table
from sss_core.plugins import MethodEstimate
from sss_core.scenes.presets import PRESETS

from .conftest import needs_window, settle

pytestmark = needs_window

TINY = 12


class Doubled:
    name, label = "double", "twice the shortest-path radiance"

    def estimate(self, scene, **_):  # type: ignore[no-untyped-def]
        return MethodEstimate(vertex_radiance=2.0 * scene.vertex_radiance, volume_radiance=2.0 * scene.radiance)


def test_every_preset_loads_and_renders_in_the_window(window) -> None:  # type: ignore[no-untyped-def]
    menu_names = [action.data() for action in window.teaching.scenes_menu.actions()]
    assert menu_names == list(PRESETS)
    for name, chosen in PRESETS.items():
        assert window.teaching.apply_preset(name, resolution=TINY)
        settle(window)
        result = window.state.result
        assert result.settings == chosen.settings_at(TINY), name
        assert window.state.preset is chosen
        colours = window.renderer.surface_colours()
        assert colours is not None and colours.max() > 0, name  # (a decimated copy of large meshes is shown)
        assert window.state.view.show_slices == bool(chosen.view.get("show_slices", False)), name
        # The preset's camera was put on the view once its result arrived.
        np.testing.assert_allclose(window.renderer.camera().position, chosen.camera(result.mesh).position,
                                   rtol=1e-6, atol=1e-6)


def test_the_scenes_menu_applies_a_preset_at_its_own_resolution(window) -> None:  # type: ignore[no-untyped-def]
    action = next(a for a in window.teaching.scenes_menu.actions() if a.data() == "stencil-18")
    action.trigger()
    settle(window)
    assert window.state.result.settings == PRESETS["stencil-18"].settings
    assert window.state.view.show_slices and window.state.view.slice_field == "optical_depth"


def test_an_unknown_preset_is_a_message_and_the_scene_stays(window) -> None:  # type: ignore[no-untyped-def]
    before = window.state.settings
    assert not window.teaching.apply_preset("statue")
    assert "no scene preset 'statue'" in window.last_error
    assert window.state.settings == before and window.state.preset is None


def test_another_edit_leaves_the_preset_and_the_caption_describes_the_scene(window) -> None:  # type: ignore[no-untyped-def]
    window.teaching.apply_preset("stencil-26", resolution=TINY)
    settle(window)
    assert window.state.caption().startswith(PRESETS["stencil-26"].caption)
    assert "26-neighbour graph, D is on average" in window.state.caption()
    window.state.update_settings(neighbourhood=6)
    settle(window)
    assert window.state.preset is None
    assert window.state.caption() == "sphere in marble, κ = σtr (transport), 6 neighbours, directional light, " \
                                     f"{TINY} voxels across."


def test_presentation_mode_hides_the_docks_enlarges_fonts_and_comes_back(window, qtbot) -> None:  # type: ignore[no-untyped-def]
    presentation = window.teaching.presentation
    shown = [dock for dock in window.docks() if dock.isVisible()]
    points = window.font().pointSizeF()
    assert shown and not presentation.caption_dock.isVisible()
    action = window.teaching.presentation_action
    # (Key presses reach shortcuts only in the active window, which a test's X server without a window manager
    # does not always grant: the test checks the keys and triggers what they trigger.)
    assert [key.toString() for key in action.shortcuts()] == ["F5", "F11"] and action in window.actions()
    action.trigger()  # View → Presentation mode, F5 or F11
    qtbot.waitUntil(lambda: window.isFullScreen())
    assert not any(dock.isVisible() for dock in window.docks())
    assert window.font().pointSizeF() == pytest.approx(points * 1.5)
    assert presentation.caption_dock.isVisible() and not window.menuBar().isVisible()
    assert presentation.caption_text() == window.state.caption() != ""
    assert window.teaching.presentation_action.isChecked()
    escape = presentation._escape
    assert escape.key().toString() == "Esc" and escape.isEnabled() and not window._escape.isEnabled()
    escape.activated.emit()  # Esc leaves it
    qtbot.waitUntil(lambda: not window.isFullScreen())
    assert not presentation.active and not window.teaching.presentation_action.isChecked()
    assert [dock for dock in window.docks() if dock.isVisible()] == shown
    assert window.font().pointSizeF() == pytest.approx(points) and window.menuBar().isVisible()
    assert not presentation.caption_dock.isVisible() and not escape.isEnabled()
    action.trigger()  # the same entry toggles it back
    assert presentation.active
    action.trigger()
    assert not presentation.active


def test_presentation_fits_a_1280_by_720_screen(window) -> None:  # type: ignore[no-untyped-def]
    window.teaching.apply_preset("thin-thick", resolution=TINY)
    settle(window)
    window.resize(1280, 720)
    window.teaching.presentation.enter(full_screen=False)
    QtWidgets.QApplication.processEvents()
    caption = window.teaching.presentation.caption
    # The caption wraps within the window and leaves most of the height to the 3D view.
    assert caption.width() <= 1280 and caption.height() < 720 / 4
    assert window.plotter.interactor.height() > 720 / 2
    window.teaching.presentation.leave()


def test_help_and_about_open(window, qtbot) -> None:  # type: ignore[no-untyped-def]
    window.teaching.help_action.trigger()
    dialog = window.teaching.help_dialog
    qtbot.waitUntil(dialog.isVisible)
    text = dialog.text()
    for words in ("Voxelize", "Shadow map", "seeds", "Dijkstra", "I·exp(−D)", "F5", "Line probe"):
        assert words in text
    dialog.close()
    box = window.teaching.show_about()
    qtbot.waitUntil(box.isVisible)
    assert "SSS Explorer" in box.text()
    box.close()


def test_the_probe_from_two_picks_plots_its_fields_and_exports_csv(window, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    state, panel = window.state, window.probe_panel
    lower, upper = state.result.mesh.bounds
    panel.pick.click()
    assert state.probe.waiting_for == "start"
    state.pick_point(lower)  # what a right-click in the 3D view does
    assert state.probe.waiting_for == "end" and state.picked_voxel is None  # the picks went to the probe
    state.pick_point(upper)
    probe = state.probe.probe
    assert probe is not None and state.probe.waiting_for is None and probe.inside.any()
    np.testing.assert_allclose(probe.start, lower)
    panel._draw()
    assert panel.plotted() == [("optical_depth", 3), ("radiance", 3), ("kappa", 3)]
    assert "probe-line" in window.plotter.actors
    path = panel.export_csv(tmp_path / "probe.csv")
    with path.open(newline="") as handle:
        rows = list(csv.DictReader(handle))
    assert len(rows) == len(probe.distance_mm)
    inside = np.flatnonzero(probe.inside)
    assert float(rows[inside[0]]["optical_depth_red"]) == probe.values["optical_depth"][inside[0], 0]
    # Moving the light samples the same line in the new result.
    state.update_light(direction=(0.0, 0.0, 1.0))
    settle(window)
    assert state.probe.probe is not probe
    np.testing.assert_allclose(state.probe.probe.start, lower)


def test_a_bad_probe_line_is_a_message_and_the_last_line_stays(window) -> None:  # type: ignore[no-untyped-def]
    state = window.state
    lower, upper = state.result.mesh.bounds
    assert state.probe.set_line(lower, upper, state.result)
    good = state.probe.probe
    assert not state.probe.set_line(lower, lower, state.result)
    assert "starts and ends at the same point" in window.last_error
    far = upper + 10 * (upper - lower)
    assert not state.probe.set_line(far, far + 1.0, state.result)
    assert "does not pass through the object" in window.last_error
    assert state.probe.probe is good and "probe-line" in window.plotter.actors
    window.probe_panel.clear.click()
    assert state.probe.probe is None and "probe-line" not in window.plotter.actors
    assert window.probe_panel.export_csv(Path("never.csv")) is None
    assert "no probe line to export" in window.last_error


def test_the_probe_shows_the_compared_methods_and_the_table_copies_and_saves(window, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    state = window.state
    comparison = compare(state.result, [Doubled(), "dijkstra"], reference="double")
    lower, upper = state.result.mesh.bounds
    state.probe.set_line(lower, upper, state.result)
    state.comparison.accept(comparison)
    assert "radiance:double" in state.probe.probe.values and "radiance:dijkstra" in state.probe.probe.values
    window.probe_panel._draw()
    assert dict(window.probe_panel.plotted())["radiance"] == 3 * 3  # dijkstra's field and the two compared
    panel = window.comparison_panel
    text = panel.copy_to_clipboard()
    assert QtWidgets.QApplication.clipboard().text() == text
    lines = [line.split("\t") for line in text.splitlines()]
    assert lines[0][:2] == ["scene", "method"] and [line[1] for line in lines[1:]] == ["double", "dijkstra"]
    saved = panel.save_csv(tmp_path / "table.csv")
    with saved.open(newline="") as handle:
        rows = list(csv.DictReader(handle))
    expected = comparison_table(comparison)
    assert float(rows[1]["best_scale"]) == expected[1]["best_scale"] == pytest.approx(2.0)
    assert panel.save_csv(tmp_path / "table.txt") is None and "written as .csv" in window.last_error


def test_the_path_plot_shows_the_radiance_along_the_path(window) -> None:  # type: ignore[no-untyped-def]
    state = window.state
    lower, upper = state.result.mesh.bounds
    state.pick_point((lower + upper) / 2)
    path = state.path
    assert path is not None
    window.path_panel._draw_plot()
    lines = window.path_panel._radiance_axes.lines
    assert len(lines) == 1
    np.testing.assert_allclose(lines[0].get_ydata(), np.exp(-path.optical_depth[::-1]))
