"""What a person at a laptop gets from the window: the picked path in sight, the first-start hint, undo, standard
views, colour maps, the value under the cursor, recent files, captions and the layout kept in sessions.

Every test drives the real window (a small sphere, pytest-xvfb) at 1280 x 680, a 1280 x 720 screen less a title bar.
"""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest
from qtpy import QtGui, QtWidgets

from app.render.visuals.hint import HINT_TEXT, NAME
from app.state.preferences import CONFIG_ENV, Preferences
from app.state.readout import readout_at

from .conftest import needs_window, open_window, settle

pytestmark = needs_window


def process(rounds: int = 10) -> None:
    for _ in range(rounds):
        QtWidgets.QApplication.processEvents()


@pytest.fixture
def laptop(qtbot, small_settings, tmp_path, monkeypatch):  # type: ignore[no-untyped-def]
    """The window at 1280 x 680 with its own (empty) preferences folder."""
    monkeypatch.setenv(CONFIG_ENV, str(tmp_path / "config"))
    for win in open_window(qtbot, small_settings):
        win.resize(1280, 680)
        process()
        yield win


def facing_vertex(win) -> np.ndarray:  # type: ignore[no-untyped-def]
    """A vertex of the object that faces the camera head-on: its path runs back through the body."""
    result = win.state.result
    camera = np.asarray(win.plotter.camera.position)
    vertices = result.mesh.vertices
    facing = (camera - vertices) / np.linalg.norm(camera - vertices, axis=1, keepdims=True)
    return vertices[np.argmax(np.einsum("ij,ij->i", result.mesh.vertex_normals(), facing))]


def to_pixel(win, point) -> tuple[int, int]:  # type: ignore[no-untyped-def]
    """A world point's (row, column) in the view's screenshot."""
    renderer = win.plotter.renderer
    renderer.SetWorldPoint(*point, 1.0)
    renderer.WorldToDisplay()
    x, y, _ = renderer.GetDisplayPoint()
    height = renderer.GetSize()[1]
    return int(round(height - 1 - y)), int(round(x))


def view_image(win) -> np.ndarray:  # type: ignore[no-untyped-def]
    win.plotter.render()
    return np.asarray(win.plotter.screenshot(None, return_img=True), dtype=np.int16)


def test_a_picked_path_shows_along_its_length_through_the_opaque_surface(laptop):
    win = laptop
    assert win.state.view.surface_opacity == 1.0 and not win.state.view.show_slices
    win.hint.dismiss()  # the pick would take it away too: only the path may differ between the pictures
    before = view_image(win)
    win.state.pick_point(facing_vertex(win))
    settle(win)
    path = win.state.path
    assert path is not None and len(path.points) >= 6
    after = view_image(win)
    changed = np.abs(after - before).max(axis=2) > 40
    start = np.asarray(to_pixel(win, path.points[0]))
    # The path's inner points, away from the picked dot: each has changed pixels within two pixels of it.
    inner = [to_pixel(win, point) for point in path.points[2:-2]]
    inner = [rc for rc in inner if np.hypot(*(np.asarray(rc) - start)) > 8]
    assert len(inner) >= 3, "the path runs straight at the camera: choose another point"
    seen = [changed[max(r - 2, 0):r + 3, max(c - 2, 0):c + 3].any() for r, c in inner]
    assert np.mean(seen) >= 0.8, f"only {np.mean(seen):.0%} of the path shows"
    # The bold path is inside the object, hidden: what shows is its ghost, drawn over the surface.
    assert all(ghost.visibility for ghost in win.renderer.path.ghosts.values())
    win.state.pick_point(None)
    settle(win)
    assert not any(ghost.visibility for ghost in win.renderer.path.ghosts.values())
    cleared = view_image(win)
    assert np.abs(cleared - before).max() <= 8  # nothing of the path is left behind


def test_the_first_start_hint_names_both_gestures_and_goes_for_good_on_first_use(laptop, qtbot, small_settings):
    win = laptop
    assert win.hint.shown and NAME in win.plotter.actors
    assert "Drag the yellow ball" in HINT_TEXT and "Right-click" in HINT_TEXT
    win.state.dragging = True  # the light handle's drag starts
    win.state.dragging = False
    process()
    assert not win.hint.shown and NAME not in win.plotter.actors
    assert Preferences.load().hint_seen
    # The next start (same preferences) shows no hint.
    for second in open_window(qtbot, small_settings):
        assert not second.hint.shown and NAME not in second.plotter.actors


def test_a_pick_also_dismisses_the_hint_and_opens_the_path_section(laptop):
    win = laptop
    win.side_panel.show_section("scene")
    win.state.pick_point(facing_vertex(win))
    settle(win)
    assert not win.hint.shown and win.side_panel.current() == "path"
    assert "Optical depth" in win.path_panel.info.text()


def test_undo_and_redo_of_settings_from_the_edit_menu_with_a_drag_as_one_step(laptop):
    win = laptop
    first = win.state.settings
    assert not win.undo_action.isEnabled() and not win.redo_action.isEnabled()
    win.scene_panel.resolution.setValue(20)
    settle(win)
    assert win.state.result.settings.resolution == 20 and win.undo_action.isEnabled()
    # A light drag: many moves, one step.
    win.state.dragging = True
    for azimuth in (0.1, 0.2, 0.3, 0.4):
        win.state.update_light(direction=(np.cos(azimuth), np.sin(azimuth), 0.2))
    win.state.dragging = False
    settle(win)
    dragged = win.state.settings
    assert win.undo_action.shortcut() == QtGui.QKeySequence(QtGui.QKeySequence.StandardKey.Undo)
    win.undo_action.trigger()
    settle(win)
    assert win.state.settings == replace(dragged, light=replace(dragged.light, direction=first.light.direction))
    assert win.state.result.settings.light.direction == first.light.direction
    win.undo_action.trigger()
    settle(win)
    assert win.state.settings == first and win.state.result.settings.resolution == first.resolution
    assert not win.undo_action.isEnabled() and win.redo_action.isEnabled()
    win.redo_action.trigger()
    win.redo_action.trigger()
    settle(win)
    assert win.state.settings == dragged and not win.redo_action.isEnabled()


def test_the_readout_under_the_cursor_equals_the_fields_of_that_voxel(laptop):
    win = laptop
    seen = []
    win.state.hover_changed.connect(seen.append)
    width, height = win.plotter.renderer.GetSize()
    win.renderer.hover_at(width // 2, height // 2)
    process()
    found = seen[-1]
    assert found is not None
    result = win.state.result
    i, j, k = found.ijk
    assert result.grid.occupancy[i, j, k]
    assert found.optical_depth == tuple(float(v) for v in result.paths.optical_depth[i, j, k])
    assert found.radiance == tuple(float(v) for v in result.radiance[i, j, k])
    assert found.kappa == tuple(float(v) for v in result.kappa[i, j, k])
    assert found.seed_irradiance == tuple(float(v) for v in result.seed_irradiance[i, j, k])
    assert win.readout.text() == found.text() and f"({i}, {j}, {k})" in win.readout.text()
    assert readout_at(result, win.renderer.picker.point_at(width // 2, height // 2)) == found
    win.renderer.hover_at(2, 2)  # the corner: empty background
    process()
    assert seen[-1] is None and win.readout.text() == ""


def test_standard_views_and_the_projection(laptop):
    win = laptop
    focal = np.asarray(win.renderer.camera().focal_point)
    for name, axis, sign in (("+x", 0, 1), ("-x", 0, -1), ("+y", 1, 1), ("-y", 1, -1), ("+z", 2, 1), ("-z", 2, -1)):
        win.renderer.view_from(name)
        offset = np.asarray(win.renderer.camera().position) - focal
        assert np.sign(offset[axis]) == sign and np.allclose(np.delete(offset, axis), 0.0, atol=1e-6), name
    assert "+X" in [action.iconText() for action in win.camera_toolbar.actions()]
    assert not win.plotter.camera.parallel_projection
    win.parallel_action.setChecked(True)
    assert win.plotter.camera.parallel_projection
    win.parallel_action.setChecked(False)
    assert not win.plotter.camera.parallel_projection
    # The orientation axes are on.
    assert win.plotter.renderer.axes_widget is not None and win.plotter.renderer.axes_widget.GetEnabled()


def test_the_slices_take_a_chosen_colour_map_and_a_typed_range(laptop):
    win = laptop
    win.state.view.show_slices = True
    settle(win)
    panel = win.view_panel
    auto_low, auto_high = panel.shown_range()
    assert panel.auto_range.isChecked() and not panel.range_low.isEnabled()
    assert win.renderer.slices.actors[0].mapper.scalar_range == pytest.approx((auto_low, auto_high))
    panel.cmap.setCurrentIndex(panel.cmap.findData("magma"))
    panel.cmap.activated.emit(panel.cmap.currentIndex())
    process()
    assert win.state.view.slice_cmap == "magma"
    table = win.renderer.slices.actors[0].mapper.lookup_table
    assert table.cmap.name == "magma"
    panel.auto_range.setChecked(False)
    panel.range_low.setValue(0.5)
    panel.range_high.setValue(1.5)
    process()
    assert win.state.view.slice_range == (0.5, 1.5)
    assert win.renderer.slices.actors[0].mapper.scalar_range == pytest.approx((0.5, 1.5))
    # Back to automatic; another field starts from its own span.
    panel.auto_range.setChecked(True)
    process()
    assert win.state.view.slice_range is None
    assert win.renderer.slices.actors[0].mapper.scalar_range == pytest.approx((auto_low, auto_high))
    panel.auto_range.setChecked(False)
    panel.range_high.setValue(2.0)
    win.state.view.slice_field = "radiance"
    assert win.state.view.slice_range is None


def test_the_layout_colour_map_and_range_are_kept_in_the_session_file(laptop, tmp_path):
    win = laptop
    win.side_panel.show_section("probe")
    win.side_panel.fold()
    win.state.view.slice_cmap = "cividis"
    win.state.view.slice_range = (0.25, 2.0)
    path = win.save_session(tmp_path / "s.json")
    data = json.loads(path.read_text())
    assert data["layout"] == {"section": "probe", "folded": True}
    assert data["view"]["slice_cmap"] == "cividis" and data["view"]["slice_range"] == [0.25, 2.0]
    win.side_panel.show_section("scene")
    win.state.view.slice_cmap = "auto"
    assert win.load_session(path)
    process()
    assert win.side_panel.folded and win.state.layout.section == "probe"
    win.side_panel.unfold()
    assert win.side_panel.current() == "probe"
    assert win.state.view.slice_cmap == "cividis" and win.state.view.slice_range == (0.25, 2.0)


def test_recent_files_list_what_was_opened_and_saved_and_open_it_again(laptop, tmp_path):
    import pyvista as pv

    win = laptop
    mesh_file = tmp_path / "ball.ply"
    pv.Sphere(radius=1.0, theta_resolution=12, phi_resolution=12).save(mesh_file)
    win.open_mesh(mesh_file)
    settle(win)
    session = win.save_session(tmp_path / "s.json")
    win.recent_menu.aboutToShow.emit()
    names = [action.text() for action in win.recent_menu.actions()]
    assert names[0].startswith("s.json") and names[1].startswith("ball.ply")
    assert Preferences.load().recent[:2] == [str(session.resolve()), str(mesh_file.resolve())]
    win.state.update_settings(model="sphere")
    settle(win)
    win.recent_menu.actions()[1].trigger()
    settle(win)
    assert win.state.result.settings.model == str(mesh_file.resolve())


def test_a_preset_caption_shows_above_the_view_and_presentation_mode_has_its_own(laptop):
    win = laptop
    assert win.caption.isHidden()
    assert win.teaching.apply_preset("stencil-26", resolution=16)
    settle(win)
    process()
    assert win.caption.isVisible() and win.state.preset.title in win.caption.text()
    assert win.state.caption()[:40] in win.caption.text()
    win.teaching.presentation.toggle()
    process()
    assert win.caption.isHidden() and win.camera_toolbar.isHidden()
    win.teaching.presentation.toggle()
    process()
    assert win.caption.isVisible() and win.camera_toolbar.isVisible()
    win.state.update_settings(material="skin1")  # another edit: no longer the preset's scene
    settle(win)
    process()
    assert win.caption.isHidden()


def test_help_lists_the_mouse_and_keyboard_controls(laptop):
    dialog = laptop.teaching.show_help()
    text = dialog.text()
    for words in ("Right-click", "Left-drag", "Scroll", "Ctrl+Z", "Ctrl+B", "Alt+1", "drag the yellow ball"):
        assert words.lower() in text.lower(), words
