"""The main window driven like a person would: controls, the light handle, clicks in the 3D view, files."""

from __future__ import annotations

import json

import numpy as np
import pytest
import pyvista as pv
from qtpy import QtCore, QtGui, QtWidgets

from app.state import direction_from_angles
from sss_core.medium.material import PRESETS, attenuation
from sss_core.pipeline import STAGES

from .conftest import needs_window, settle

pytestmark = needs_window


def display_xy(win, point):  # type: ignore[no-untyped-def]
    """Where a world point (mm) appears in the 3D view, in VTK display pixels (origin bottom left)."""
    renderer = win.plotter.renderer
    renderer.SetWorldPoint(*map(float, point), 1.0)
    renderer.WorldToDisplay()
    x, y, _ = renderer.GetDisplayPoint()
    return int(round(x)), int(round(y))


def qt_pos(win, xy):  # type: ignore[no-untyped-def]
    """VTK display pixels to the Qt widget position of the interactor (origin top left)."""
    ratio = win.plotter.interactor.devicePixelRatioF()
    height = win.plotter.interactor.height()
    return QtCore.QPoint(int(round(xy[0] / ratio)), int(round(height - 1 - xy[1] / ratio)))


def test_window_opens_on_the_settings_and_shows_timings(window):
    result = window.state.result
    assert result.settings.model == "sphere" and result.grid.shape == (26, 26, 26)
    assert set(result.recomputed) == set(STAGES)
    status, details = window.status.text(), window.status.toolTip()
    assert status.startswith("Ready · new scene, ") and " ms · 26×26×26 grid, " in status and "seeds" in status
    assert "paths (solve)" in details and "shading (shade)" in details and result.paths.algorithm in details
    colours = window.renderer.surface_colours()
    assert colours is not None and colours.dtype == np.uint8 and colours.max() > 100


def test_resolution_spin_box_re_voxelizes(window, qtbot):
    spin = window.scene_panel.resolution
    spin.setValue(32)
    settle(window)
    result = window.state.result
    assert window.state.settings.resolution == 32 and result.grid.shape == (34, 34, 34)
    assert "grid" in result.recomputed and "mesh" not in result.recomputed
    assert result.settings.shadow_map_resolution == 128


def test_material_choice_re_solves_without_re_tracing(window):
    combo = window.scene_panel.preset
    index = combo.findText("skin1")
    combo.setCurrentIndex(index)
    combo.activated.emit(index)
    settle(window)
    result = window.state.result
    assert str(result.settings.material) == "skin1"
    assert {"material", "kappa", "solve", "shade"} <= set(result.recomputed)
    assert not {"mesh", "grid", "shadow", "seeds"} & set(result.recomputed)
    inside = result.grid.occupancy
    expected = attenuation(np.array(PRESETS["skin1"].sigma_s_prime), np.array(PRESETS["skin1"].sigma_a))
    assert np.allclose(result.kappa[inside], expected)
    # A veined mix of two presets makes kappa vary inside the object.
    window.scene_panel.mix.setCurrentText("veined")
    window.scene_panel.mix.activated.emit(window.scene_panel.mix.currentIndex())
    settle(window)
    assert str(window.state.result.settings.material).startswith("veined:skin1+")
    assert not window.state.result.material.homogeneous


def test_the_radiance_toggle_reshades_the_same_paths(window):
    before = window.state.result
    box = window.scene_panel.spreading
    assert not box.isChecked() and before.settings.radiance_model == "paper"
    box.setChecked(True)
    settle(window)
    after = window.state.result
    assert after.settings.radiance_model == "spreading" and after.recomputed == ("shade",)
    assert after.paths is before.paths  # the light-path view shows the same path
    assert np.all(after.vertex_radiance < before.vertex_radiance)
    box.setChecked(False)
    settle(window)
    assert window.state.result.settings.radiance_model == "paper"
    np.testing.assert_allclose(window.state.result.vertex_radiance, before.vertex_radiance)


def test_light_spin_boxes_move_the_light_and_only_light_stages_run(window):
    before = window.state.result
    window.light_panel.azimuth.setValue(-90.0)
    window.light_panel.elevation.setValue(0.0)
    settle(window)
    result = window.state.result
    assert np.allclose(result.settings.light.direction, direction_from_angles(-90.0, 0.0), atol=1e-9)
    assert {"shadow", "seeds", "solve", "shade"} <= set(result.recomputed)
    assert not {"mesh", "grid", "material", "kappa"} & set(result.recomputed)
    assert result.grid is before.grid
    # Light from -y: the seeds sit on the -y half of the sphere.
    seeds = result.grid.centres(result.seeds.voxel_index)
    assert np.mean(seeds[:, 1] < 0) > 0.95


def test_dragging_the_light_handle_aims_the_light(window):
    renderer = window.renderer
    widget = renderer._light_widget
    iren = window.plotter.iren
    start = display_xy(window, widget.GetCenter())
    old = np.array(window.state.settings.light.direction)
    iren._mouse_left_button_press(*start)
    assert window.state.dragging
    for step in range(1, 6):
        iren._mouse_move(start[0] - 25 * step, start[1])
    settle(window)
    during = window.state.result
    iren._mouse_left_button_release()
    assert not window.state.dragging
    settle(window)
    new = np.array(window.state.settings.light.direction)
    assert np.degrees(np.arccos(np.clip(old @ new, -1, 1))) > 5.0
    centre = np.zeros(3)
    towards_widget = np.asarray(widget.GetCenter()) - centre
    assert np.allclose(towards_widget / np.linalg.norm(towards_widget), new, atol=1e-3)
    assert during.settings.light.direction == window.state.result.settings.light.direction
    # The full shadow map is traced again once the drag ends.
    assert window.state.result.settings.shadow_map_resolution == window.state.settings.shadow_map_resolution


def test_click_traces_a_path_from_the_clicked_voxel_to_a_seed(window, qtbot):
    result = window.state.result
    # A surface point facing the camera, on the side away from the light, so its path runs through the object.
    camera = np.asarray(window.plotter.camera.position)
    points = result.mesh.vertices
    facing = points @ (camera / np.linalg.norm(camera))
    target = points[np.argmax(facing - 0.5 * (points @ result.settings.light.unit_direction))]
    position = qt_pos(window, display_xy(window, target))
    qtbot.mouseClick(window.plotter.interactor, QtCore.Qt.MouseButton.RightButton, pos=position)
    qtbot.waitUntil(lambda: window.state.path is not None, timeout=5000)
    picked = window.state.picked_voxel
    path = window.state.path
    # The pick landed on the surface near the target, and the picked voxel is the occupied voxel nearest to it.
    picked_centre = result.grid.centres([picked])[0]
    assert np.linalg.norm(picked_centre - target) < 3 * result.grid.voxel_size
    line = window.plotter.actors["path"].mapper.dataset
    assert np.allclose(line.points[0], picked_centre)
    assert path.voxels[0] == picked
    assert path.seed in set(result.seeds.voxel_index.tolist())
    end_voxel = result.grid.voxel_of(line.points[-1:])[0]
    assert np.ravel_multi_index(tuple(end_voxel), result.grid.shape) == path.seed
    # Optical depth rises from the seed to the picked voxel, and the panel reports the picked value.
    depth = path.optical_depth
    assert np.all(np.diff(depth[::-1]) >= -1e-12)
    assert np.isclose(depth[0], result.paths.optical_depth.reshape(-1, 3)[picked, 0])
    assert f"D = {depth[0]:.3f}" in window.path_panel.info.text()
    # A new light keeps the pick and re-traces its path.
    window.light_panel.azimuth.setValue(window.light_panel.azimuth.value() + 40.0)
    settle(window)
    assert window.state.picked_voxel == picked and window.state.path.voxels[0] == picked
    window.path_panel.clear.click()
    assert window.state.path is None and "path" not in window.plotter.actors


def test_slices_show_the_chosen_field(window):
    view = window.state.view
    window.view_panel.show_slices.setChecked(True)
    assert view.show_slices and view.surface_opacity < 1.0
    result = window.state.result
    slices = window.renderer.slice_datasets()
    assert len(slices) == 3
    index = int(round(0.5 * (result.grid.shape[0] - 1)))
    x_slice = slices[0]
    # Every point of the x slice is an occupied voxel centre on plane `index`, carrying that voxel's red D.
    ijk = result.grid.voxel_of(np.asarray(x_slice.points))
    assert np.all(ijk[:, 0] == index) and result.grid.occupancy[tuple(ijk.T)].all()
    assert np.allclose(np.asarray(x_slice.points), result.grid.origin + ijk * result.grid.voxel_size)
    expected = result.paths.optical_depth[tuple(ijk.T)][:, 0]
    values = np.asarray(x_slice.point_data["field"])
    reached = np.isfinite(expected)
    assert reached.all() and np.allclose(values, expected)
    assert x_slice.n_points == pytest.approx(result.grid.occupancy[index].sum(), rel=0.25)
    combo = window.view_panel.field
    combo.setCurrentIndex(combo.findData("kappa"))
    combo.activated.emit(combo.currentIndex())
    window.view_panel.channel.setCurrentIndex(2)
    window.view_panel.channel.activated.emit(2)
    assert view.slice_field == "kappa" and view.slice_channel == 2
    field = np.asarray(window.renderer.slice_datasets()[2].point_data["field"])
    assert np.allclose(np.unique(field[np.isfinite(field)]), result.kappa[result.grid.occupancy][0, 2])
    window.view_panel.positions[2].setValue(250)
    assert view.slice_position[2] == 0.25
    z_slice = window.renderer.slice_datasets()[2]
    expected_z = result.grid.origin[2] + round(0.25 * (result.grid.shape[2] - 1)) * result.grid.voxel_size
    assert np.allclose(np.asarray(z_slice.points)[:, 2], expected_z)


def test_seed_glyphs_and_shadow_map_view(window):
    window.view_panel.show_seeds.setChecked(True)
    seeds = window.plotter.actors["seeds"].mapper.dataset
    assert seeds.n_points == len(window.state.result.seeds)
    tiles = window.shadow_view.tiles()
    data = window.state.result.shadow_map.data
    assert tiles.shape == (data.shape[0], 4 * data.shape[1] + 9, 3)
    # The N·L tile is white where the map faces the light.
    n_dot_l = tiles[:, -data.shape[1]:, 0]
    assert np.corrcoef(n_dot_l.ravel(), data[..., 3].ravel())[0, 1] > 0.99


def test_exposure_brightens_the_surface(window):
    before = window.renderer.surface_colours().astype(int).sum()
    window.view_panel.exposure.setValue(2.0)
    assert window.state.view.exposure == 2.0
    assert window.renderer.surface_colours().astype(int).sum() > before
    window.view_panel.auto_exposure.click()
    assert window.state.view.exposure != 2.0


def test_bad_mesh_file_keeps_the_last_good_scene(window, tmp_path):
    before = window.state.result
    bad = tmp_path / "broken.ply"
    bad.write_bytes(b"ply\nformat ascii 1.0\nelement vertex 3\nend_header\n1 2\n")
    window.open_mesh(bad)
    settle(window)
    assert window.last_error is not None and "broken.ply" in window.last_error
    assert window.error_box is not None and window.error_box.isVisible()
    assert window.state.settings.model == "sphere"
    assert window.state.result.mesh is before.mesh
    assert window.scene_panel.model.currentText() == "sphere"
    # The window still works after the refusal.
    window.scene_panel.resolution.setValue(20)
    settle(window)
    assert window.state.result.grid.shape == (22, 22, 22)


BAD_MESH_FILES = {
    "missing": None,
    "empty": b"",
    "garbage": bytes(range(256)) * 2,
    "not_a_mesh": b"hello\n",
    "folder": "folder",
}


@pytest.mark.parametrize("case", sorted(BAD_MESH_FILES))
def test_every_kind_of_unusable_mesh_file_is_one_sentence_and_the_scene_stays(window, tmp_path, case):
    content = BAD_MESH_FILES[case]
    path = tmp_path / {"not_a_mesh": "notes.txt", "folder": "meshes.ply"}.get(case, f"{case}.stl")
    if content == "folder":
        path.mkdir()
    elif content is not None:
        path.write_bytes(content)
    before = window.state.result
    window.open_mesh(path)
    settle(window)
    message = window.last_error
    assert message is not None and path.name in message and message.endswith(".")
    assert "\n" not in message and "Traceback" not in message and "unexpectedly" not in message
    assert window.state.result is before and window.state.settings.model == "sphere"
    assert window.scene_panel.model.currentText() == "sphere"


def test_open_a_good_mesh_file(window, tmp_path):
    path = tmp_path / "cube.stl"
    pv.Cube(x_length=2.0, y_length=1.0, z_length=1.0).triangulate().save(path)
    window.open_mesh(path)
    settle(window)
    assert window.last_error is None
    result = window.state.result
    assert result.mesh.name == "cube" and np.isclose(result.mesh.longest_side, 50.0)


def test_session_save_and_load(window, tmp_path):
    window.view_panel.exposure.setValue(1.5)
    window.light_panel.elevation.setValue(40.0)
    settle(window)
    window.plotter.camera.azimuth = 30.0
    camera = window.renderer.camera()
    path = window.save_session(tmp_path / "session.json")
    data = json.loads(path.read_text())
    assert data["settings"]["model"] == "sphere" and data["view"]["exposure"] == 1.5
    saved = window.state.settings
    window.view_panel.exposure.setValue(0.0)
    window.light_panel.elevation.setValue(-10.0)
    window.plotter.camera_position = "xy"
    settle(window)
    assert window.load_session(path)
    settle(window)
    assert window.state.settings == saved and window.state.view.exposure == 1.5
    assert np.allclose(window.renderer.camera().position, camera.position)
    assert window.light_panel.elevation.value() == pytest.approx(40.0)
    (tmp_path / "bad.json").write_text("{not json")
    assert not window.load_session(tmp_path / "bad.json")
    assert "could not be read" in window.last_error and window.state.settings == saved


def test_exports(window, tmp_path):
    fields = window.export_fields(tmp_path / "fields.vti")
    surface = window.export_surface(tmp_path / "surface.vtp")
    shot = window.export_screenshot(tmp_path / "view.png")
    image = pv.read(fields)
    for name in ("occupancy", "kappa", "seed_irradiance", "optical_depth", "radiance"):
        assert name in image.point_data
    assert image.dimensions == window.state.result.grid.shape
    mesh = pv.read(surface)
    assert mesh.point_data["radiance"].shape == (len(window.state.result.mesh.vertices), 3)
    assert shot.stat().st_size > 1000


def test_a_failed_screenshot_gives_a_message_and_keeps_the_old_file(window, tmp_path, monkeypatch):
    import errno

    missing = tmp_path / "no_such_folder" / "view.png"
    assert window.export_screenshot(missing) is None
    assert "does not exist" in window.last_error and "view.png" in window.last_error and not missing.parent.exists()
    good = window.export_screenshot(tmp_path / "view.png")
    old = good.read_bytes()

    def disk_full(*args, **kwargs):  # type: ignore[no-untyped-def]
        raise OSError(errno.ENOSPC, "No space left on device")

    assert window.export_screenshot(tmp_path / "view.gif") is None  # no format of the 3D view's screenshots
    assert "must end in .png" in window.last_error and not (tmp_path / "view.gif").exists()
    monkeypatch.setattr(window.plotter, "screenshot", disk_full)
    window.last_error = None
    assert window.export_screenshot(good) is None
    assert "disk is full" in window.last_error and window.error_box.isVisible()
    assert good.read_bytes() == old and sorted(p.name for p in tmp_path.iterdir()) == ["view.png"]


def test_every_section_opens_from_its_tab_and_the_view_menu_and_the_panel_folds(window, qtbot):
    from app.state.layout import SECTIONS

    panel = window.side_panel
    assert panel.keys() == list(SECTIONS)
    view_menu = next(a.menu() for a in window.menuBar().actions() if a.text() == "&View")
    section_menu = next(a.menu() for a in view_menu.actions() if a.text() == "&Panel")
    for number, (key, action) in enumerate(zip(SECTIONS, section_menu.actions(), strict=True), start=1):
        panel.fold()
        action.trigger()
        QtWidgets.QApplication.processEvents()
        assert panel.current() == key and not panel.folded and window.state.layout.section == key
        assert action.shortcut().toString() == f"Alt+{number}"
        assert not panel.section(key).widget().visibleRegion().isEmpty()
    # A click on the open tab folds the panel to its tabs: the view takes the width; a second click opens it.
    width = window.plotter.interactor.width()
    panel.tabs.tabBarClicked.emit(panel.tabs.currentIndex())
    QtWidgets.QApplication.processEvents()
    qtbot.waitUntil(lambda: window.plotter.interactor.width() > width + 150, timeout=5000)
    assert panel.folded and window.state.layout.folded and panel.width() <= panel.tabs.sizeHint().width() + 2
    panel.tabs.tabBarClicked.emit(panel.tabs.currentIndex())
    QtWidgets.QApplication.processEvents()
    assert not panel.folded and not window.state.layout.folded


def test_drag_benchmark_runs_and_the_image_follows_the_drag(qtbot):
    from app import bench_drag

    # The docks need about 760 pixels of the width: a window of 1280 leaves the 3D view about 500. The drag goes on
    # until images came during it (not for a fixed time), so a stalled machine makes it longer, never a failure.
    figures = bench_drag.run(resolution=48, seconds=1.0, model="sphere", window_size=(1280, 800), min_images=2,
                             min_moves=4)
    assert figures["seconds"] < bench_drag.MAX_DRAG_S, "no image came during five minutes of dragging"
    from sss_core.geometry.mesh import scale_to_mm
    from sss_core.geometry.models import load_sphere
    from sss_core.lighting.light import bounding_sphere, shadow_map_resolution_for

    # The scripted drag reached the handle, moved the light, and new images came while dragging, computed with
    # the drag-time shadow map (1.5 pixels per voxel); the full one (3 per voxel) is traced once the drag ends.
    assert figures["input_events"] > 3 and figures["updates"] >= 1
    radius = bounding_sphere(scale_to_mm(load_sphere(), size_mm=50.0))[1]
    full = shadow_map_resolution_for(50.0 / 48, radius)
    during = shadow_map_resolution_for(50.0 / 48, radius, pixels_per_voxel=1.5)
    assert figures["shadow_map_during_drag"][0] == during < full == figures["shadow_map_after_drag"]
    # R = 48 is too coarse for a preview (half would be 24): the drag keeps the full grid.
    assert figures["resolutions_during_drag"] == [48] and figures["final_resolution"] == 48


def test_drag_benchmark_with_a_preview_ends_on_the_full_grid_and_voxelizes_each_grid_once(qtbot):
    from app import bench_drag

    figures = bench_drag.run(resolution=24, seconds=1.0, model="sphere", window_size=(1280, 800), min_images=3,
                             min_moves=4, preview_floor=8)
    assert figures["seconds"] < bench_drag.MAX_DRAG_S, "no image came during five minutes of dragging"
    assert figures["resolutions_during_drag"] == [12]
    assert figures["final_resolution"] == 24
    # The preview grid was voxelized by its first result only, and the full grid not again after the drag.
    assert figures["voxelizations_during_drag"] == 1 and figures["voxelizations_after_drag"] == 0
    assert figures["rate"] == figures["updates_per_second"] > 0


def test_point_light_and_colour(window):
    panel = window.light_panel
    index = panel.kind.findText("point")
    panel.kind.setCurrentIndex(index)
    panel.kind.activated.emit(index)
    settle(window)
    light = window.state.result.settings.light
    assert light.kind == "point" and np.isclose(np.linalg.norm(light.position), 150.0)
    assert np.isclose(light.intensity, 150.0**2) and len(window.state.result.seeds) > 0
    assert panel.distance.isEnabled() and panel.distance.value() == pytest.approx(150.0)
    lit = window.state.result.vertex_radiance.max()
    assert 0.05 < lit < 20.0  # the d² intensity keeps the object about as bright as under the directional light
    panel.distance.setValue(300.0)
    settle(window)
    assert np.isclose(np.linalg.norm(window.state.result.settings.light.position), 300.0)
    # Colour only re-shades.
    window.state.update_light(colour=(1.0, 0.5, 0.25))
    settle(window)
    result = window.state.result
    assert "shade" in result.recomputed and not {"shadow", "seeds", "solve"} & set(result.recomputed)
    assert panel.colour.text() == "1.00, 0.50, 0.25"


def test_click_on_a_slice_through_the_see_through_surface(window, qtbot):
    window.view_panel.show_slices.setChecked(True)
    window.state.view.slice_handles = False
    settle(window)
    result = window.state.result
    # Below and right of the centre, clear of the light handle's ray that ends at the centre.
    centre = result.grid.origin + (np.asarray(result.grid.shape) - 1) / 2.0 * result.grid.voxel_size
    position = qt_pos(window, display_xy(window, centre + np.array([6.0, 0.0, -6.0])))
    qtbot.mouseClick(window.plotter.interactor, QtCore.Qt.MouseButton.RightButton, pos=position)
    qtbot.waitUntil(lambda: window.state.picked_voxel is not None, timeout=5000)
    # The pick went through the surface to a slice: the voxel lies on one of the three slice planes.
    ijk = np.unravel_index(window.state.picked_voxel, result.grid.shape)
    planes = [round(0.5 * (n - 1)) for n in result.grid.shape]
    assert any(int(ijk[axis]) == planes[axis] for axis in range(3))
    assert window.state.path is not None and window.state.path.seed in set(result.seeds.voxel_index.tolist())


def test_p_key_picks_under_the_mouse(window, qtbot):
    result = window.state.result
    target = result.mesh.vertices[np.argmin(result.mesh.vertices[:, 1])]  # the point nearest the camera side
    position = qt_pos(window, display_xy(window, target))
    # A synthetic move event: QTest.mouseMove warps the X pointer, which sends nothing when it is already there.
    widget = window.plotter.interactor
    move = QtGui.QMouseEvent(
        QtCore.QEvent.Type.MouseMove, QtCore.QPointF(position), QtCore.QPointF(widget.mapToGlobal(position)),
        QtCore.Qt.MouseButton.NoButton, QtCore.Qt.MouseButton.NoButton, QtCore.Qt.KeyboardModifier.NoModifier,
    )
    QtWidgets.QApplication.sendEvent(widget, move)
    qtbot.keyClick(widget, QtCore.Qt.Key.Key_P)
    qtbot.waitUntil(lambda: window.state.path is not None, timeout=5000)
    picked = result.grid.centres([window.state.picked_voxel])[0]
    assert np.linalg.norm(picked - target) < 3 * result.grid.voxel_size


def test_neighbourhood_coefficient_mode_and_size(window):
    panel = window.scene_panel
    panel.neighbourhood.setCurrentText("6")
    panel.neighbourhood.activated.emit(panel.neighbourhood.currentIndex())
    settle(window)
    result = window.state.result
    assert result.settings.neighbourhood == 6
    assert "solve" in result.recomputed and not {"grid", "kappa", "shadow"} & set(result.recomputed)
    assert [panel.neighbourhood.itemText(i) for i in range(panel.neighbourhood.count())] == ["6", "18", "26", "98",
                                                                                             "290"]
    panel.neighbourhood.setCurrentText("98")
    panel.neighbourhood.activated.emit(panel.neighbourhood.currentIndex())
    settle(window)
    result = window.state.result
    assert result.settings.neighbourhood == 98 and "medium" in result.recomputed
    panel.mode.setCurrentText("extinction")
    panel.mode.activated.emit(panel.mode.currentIndex())
    settle(window)
    result = window.state.result
    marble = PRESETS["marble"]
    assert np.allclose(result.kappa[result.grid.occupancy][0], np.add(marble.sigma_a, marble.sigma_s_prime))
    assert "kappa" in result.recomputed and "material" not in result.recomputed
    panel.size.setValue(20.0)
    settle(window)
    assert np.isclose(window.state.result.mesh.longest_side, 20.0) and "mesh" in window.state.result.recomputed
