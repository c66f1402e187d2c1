"""The 3D view's layers in the real window: the surface over slices, the light handle's reach, picking, saving."""

from __future__ import annotations

import errno
import os

import numpy as np
import pytest
from qtpy import QtCore

from app.render.visuals.picked_path import NOTHING_PICKED
from app.state import direction_from_angles

from .conftest import needs_window, settle
from .test_main_window import display_xy, qt_pos

pytestmark = needs_window


def _handle_on_screen(window) -> tuple[int, int]:  # type: ignore[no-untyped-def]
    x, y = display_xy(window, window.renderer.light_widget.GetCenter())
    width, height = window.plotter.renderer.GetSize()
    assert 0 <= x < width and 0 <= y < height, f"the handle is at {(x, y)}, outside the {width} x {height} view"
    return x, y


def test_unticking_slices_makes_the_surface_opaque_again(window, tmp_path):
    window.view_panel.show_slices.setChecked(True)
    actor = window.renderer.surface.actor
    assert actor.prop.opacity < 1.0
    window.view_panel.show_slices.setChecked(False)
    assert window.state.view.surface_opacity == 1.0 and actor.prop.opacity == 1.0
    assert window.view_panel.opacity.value() == 1.0
    path = window.save_session(tmp_path / "s.json")
    assert '"surface_opacity": 1.0' in path.read_text()


def test_the_light_handle_stays_in_the_view_at_azimuth_180_and_after_reopening_a_session(window, tmp_path):
    window.state.update_light(direction=direction_from_angles(180.0, 0.0))
    settle(window)
    _handle_on_screen(window)
    path = window.save_session(tmp_path / "s.json")
    window.state.update_light(direction=direction_from_angles(0.0, 10.0))
    window.plotter.camera_position = "yz"
    settle(window)
    assert window.load_session(path)
    settle(window)
    assert np.allclose(window.state.settings.light.direction, direction_from_angles(180.0, 0.0), atol=1e-9)
    start = _handle_on_screen(window)
    # And it can be dragged from there: the light follows.
    iren = window.plotter.iren
    old = np.array(window.state.settings.light.direction)
    iren._mouse_left_button_press(*start)
    assert window.state.dragging
    for step in range(1, 5):
        iren._mouse_move(start[0], start[1] + 20 * step)
    iren._mouse_left_button_release()
    settle(window)
    assert not window.state.dragging
    assert np.degrees(np.arccos(np.clip(old @ np.array(window.state.settings.light.direction), -1, 1))) > 3.0
    _handle_on_screen(window)


def test_a_light_straight_behind_the_object_gets_its_handle_on_the_near_side_and_stays_behind_when_dragged(window):
    camera = window.renderer.camera()
    towards_camera = np.subtract(camera.position, camera.focal_point)
    towards_camera /= np.linalg.norm(towards_camera)
    behind = -towards_camera + np.array([0.0, 0.0, 0.05])
    window.state.update_light(direction=tuple(behind / np.linalg.norm(behind)))
    settle(window)
    handle = window.renderer.light
    assert handle.mirrored
    start = _handle_on_screen(window)
    centre = np.asarray(window.renderer.light_widget.GetCenter()) - np.asarray(camera.focal_point)
    assert centre @ towards_camera > 0  # on the camera's side, where the object cannot hide it
    iren = window.plotter.iren
    iren._mouse_left_button_press(*start)
    for step in range(1, 4):
        iren._mouse_move(start[0] + 15 * step, start[1])
    iren._mouse_left_button_release()
    settle(window)
    assert np.array(window.state.settings.light.direction) @ towards_camera < 0  # still behind the object


def test_with_slices_on_a_click_on_the_surface_with_no_slice_behind_picks_the_surface_point(window, qtbot):
    window.view_panel.show_slices.setChecked(True)
    window.state.view.slice_position = (0.0, 0.0, 0.0)  # the grid's empty border: no slice shows anywhere
    settle(window)
    assert all(data.n_cells == 0 for data in window.renderer.slice_datasets())
    result = window.state.result
    camera = np.asarray(window.renderer.camera().position)
    vertices = result.mesh.vertices
    target = vertices[np.argmax(vertices @ (camera / np.linalg.norm(camera)))]
    position = qt_pos(window, display_xy(window, target))
    qtbot.mouseClick(window.plotter.interactor, QtCore.Qt.MouseButton.RightButton, pos=position)
    qtbot.waitUntil(lambda: window.state.path is not None, timeout=5000)
    picked = result.grid.centres([window.state.picked_voxel])[0]
    assert np.linalg.norm(picked - target) < 3 * result.grid.voxel_size


def test_a_click_on_nothing_says_why_nothing_was_picked(window, qtbot):
    window.view_panel.show_slices.setChecked(True)
    qtbot.mouseClick(window.plotter.interactor, QtCore.Qt.MouseButton.RightButton, pos=QtCore.QPoint(3, 3))
    assert window.status.text() == NOTHING_PICKED
    assert window.state.picked_voxel is None


@pytest.mark.parametrize("code, match", [(errno.ENOSPC, "disk is full"), (errno.EACCES, "no permission")])
def test_a_failing_save_is_a_message_and_the_old_session_stays(window, tmp_path, monkeypatch, code, match):
    path = window.save_session(tmp_path / "s.json")
    old = path.read_bytes()
    window.view_panel.exposure.setValue(2.0)

    def failing(*_args, **_kwargs):  # type: ignore[no-untyped-def]
        raise OSError(code, os.strerror(code))

    monkeypatch.setattr(os, "replace", failing)
    assert window.save_session(path) is None
    monkeypatch.undo()
    assert path.read_bytes() == old
    assert window.last_error is not None and match in window.last_error and "\n" not in window.last_error
    assert window.error_box is not None and window.error_box.isVisible()
    assert window.save_session(tmp_path / "missing-folder" / "s.json") is None
    assert "does not exist" in window.last_error


def test_a_malformed_session_in_the_window_is_a_message_and_changes_nothing(window, tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text('{"format": "sss-explorer-session", "version": 1, "settings": {"light": [0, 0, 1]}, '
                   '"view": {"exposure": 3.0}}')
    before, exposure = window.state.settings, window.state.view.exposure
    assert not window.load_session(bad)
    assert "light must be a table" in window.last_error
    assert window.state.settings == before and window.state.view.exposure == exposure


def test_a_failing_screenshot_export_is_a_message_and_the_old_picture_stays(window, tmp_path, monkeypatch):
    shot = window.export_screenshot(tmp_path / "view.png")
    old = shot.read_bytes()

    def full_disk(*_args, **_kwargs):  # type: ignore[no-untyped-def]
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(os, "replace", full_disk)
    assert window.export_screenshot(shot) is None
    monkeypatch.undo()
    assert shot.read_bytes() == old and "disk is full" in window.last_error
    assert sorted(p.name for p in tmp_path.iterdir()) == ["view.png"]
    assert window.export_screenshot(tmp_path / "nowhere" / "view.png") is None
    assert "does not exist" in window.last_error


def test_the_light_handle_follows_the_camera_into_the_view(window):
    window.state.update_light(direction=direction_from_angles(180.0, 0.0))
    settle(window)
    window.plotter.camera.azimuth = 60.0  # turn the camera as a drag in the view does; the next render follows
    window.plotter.render()
    _handle_on_screen(window)
    window.plotter.camera.zoom(2.5)
    window.plotter.render()
    _handle_on_screen(window)


def test_the_light_ray_follows_the_light_from_the_object_s_centre(window):
    from app.render.visuals.light_handle import HANDLE_REACH

    ray = window.plotter.actors["light-ray"].mapper.dataset
    for azimuth in (30.0, 150.0):
        direction = direction_from_angles(azimuth, 20.0)
        window.state.update_light(direction=direction)
        settle(window)
        centre, diagonal = window.renderer.light.anchor(window.state.result)
        start = centre + np.asarray(direction) / np.linalg.norm(direction) * diagonal * HANDLE_REACH
        np.testing.assert_allclose(np.asarray(ray.points), [start, centre], atol=1e-4)
        assert window.plotter.actors["light-ray"].mapper.dataset is ray  # moved in place, not replaced
