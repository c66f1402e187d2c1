"""The Animation panel in the real window: playing, scrubbing, blobs, sequences, the light while playing, movies.

Scenes are tiny (a box or a sphere at resolution 20 to 24) and animations a few
frames long; nothing here asserts how fast anything runs.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import pyvista as pv
from qtpy import QtWidgets

from app.state import direction_from_angles
from sss_core.geometry.mesh import Mesh
from sss_core.geometry.models import load_box, load_sphere
from sss_core.scenes.animation import FRAME_MODEL, Animation

from .conftest import needs_window, open_window, settle

pytestmark = needs_window


@pytest.fixture
def box_window(qtbot, small_settings):  # type: ignore[no-untyped-def]
    """The window on a small box: a twist of a box changes its shape (a twisted sphere is still a sphere)."""
    yield from open_window(qtbot, replace(small_settings, model="box", resolution=20))


def displayed(window):  # type: ignore[no-untyped-def]
    """The surface the view draws: its points and, for each, the core vertex it shows."""
    surface = window.plotter.actors["surface"].mapper.dataset
    return np.array(surface.points), np.asarray(surface.point_data["vertex_index"])


def expected_mesh(window):  # type: ignore[no-untyped-def]
    """The mesh of the frame on screen, made again from its request on this thread."""
    frame = window.animation.frame
    animation = Animation.from_settings(frame.request.spec, window.state.settings)
    return animation.frame(time_s=frame.request.time_s).mesh_mm


def short(window, frames: int = 12, fps: float = 12.0) -> None:  # type: ignore[no-untyped-def]
    window.animation_panel.frames.setValue(frames)
    window.animation_panel.fps.setValue(fps)


def wait_frames(qtbot, window, count: int) -> None:  # type: ignore[no-untyped-def]
    start = window.animation_player.frames_played
    qtbot.waitUntil(lambda: window.animation_player.frames_played >= start + count, timeout=120_000)


def test_playing_a_twist_advances_frames_and_shows_each_newest_deformed_mesh(box_window, qtbot):
    win = box_window
    rest = win.state.result.mesh.vertices.copy()
    short(win)
    shown = []

    def on_frame(frame):  # type: ignore[no-untyped-def]
        # When the panel hears of a frame, its result is the scene's and the view's surface is that result's mesh.
        points, index = displayed(win)
        shown.append((frame.index, frame.request.time_s, points, win.state.result.mesh.vertices[index]))

    win.animation.frame_changed.connect(on_frame)
    win.animation_panel.play.click()
    assert win.animation.settings.playing and win.animation_panel.play.text() == "Pause"
    wait_frames(qtbot, win, 4)
    win.animation_panel.play.click()
    settle(win)
    assert not win.animation.settings.playing
    result = win.state.result
    assert result.settings.model == FRAME_MODEL and "mesh" in result.recomputed
    for _, _, points, vertices in shown:
        np.testing.assert_allclose(points, vertices)
    times = [t for _, t, _, _ in shown]
    assert len(set(times)) >= 4
    assert len({index for index, _, _, _ in shown}) >= 2  # frames advance
    # The last shown is the newest result's mesh, the frame the core makes for that time, and not the rest pose.
    points, index = displayed(win)
    np.testing.assert_allclose(points, result.mesh.vertices[index])
    np.testing.assert_allclose(result.mesh.vertices, expected_mesh(win).vertices, atol=1e-9)
    assert not np.allclose(shown[1][2], shown[-1][2])
    assert not np.allclose(result.mesh.vertices, rest)
    assert "Frame" in win.animation_panel.frame_label.text()


def test_scrubbing_shows_that_frame_and_a_light_move_then_redraws_it_in_place(box_window):
    win = box_window
    short(win)
    win.animation_panel.time.setValue(5)
    settle(win)
    frame = win.animation.frame
    assert frame.index == 5 and frame.request.time_s == pytest.approx(5 / 12)
    assert win.animation.settings.active and not win.animation.settings.playing
    result = win.state.result
    np.testing.assert_allclose(result.mesh.vertices, expected_mesh(win).vertices, atol=1e-9)
    points, index = displayed(win)
    np.testing.assert_allclose(points, result.mesh.vertices[index])
    assert "Frame 6 of 12" in win.animation_panel.frame_label.text()
    # Paused, the scene is interactive on that frame: a light move re-runs only the light stages, and the view
    # refills the surface it has instead of making a new one (a new mesh, above, made a new one).
    actor = win.plotter.actors["surface"]
    before = np.array(actor.mapper.dataset.point_data["colour"])
    win.light_panel.azimuth.setValue(-90.0)
    settle(win)
    after = win.state.result
    assert after.mesh is result.mesh and after.grid is result.grid
    assert {"shadow", "solve"} <= set(after.recomputed) and not {"mesh", "grid"} & set(after.recomputed)
    assert win.plotter.actors["surface"] is actor
    assert not np.array_equal(np.asarray(actor.mapper.dataset.point_data["colour"]), before)
    assert win.animation.frame.index == 5
    # Another frame is a new mesh with the same triangles: the surface's vertices move, in the same actor.
    win.animation_panel.time.setValue(9)
    settle(win)
    assert win.state.result.mesh is not result.mesh and win.animation.frame.index == 9
    assert win.plotter.actors["surface"] is actor
    points, index = displayed(win)
    np.testing.assert_allclose(points, win.state.result.mesh.vertices[index])
    np.testing.assert_allclose(win.state.result.mesh.vertices, expected_mesh(win).vertices, atol=1e-9)


def test_blobs_report_two_components_then_one(window):
    panel = window.animation_panel
    panel.source.setCurrentIndex(panel.source.findData("blobs"))
    panel.source.activated.emit(panel.source.currentIndex())
    short(window, frames=8, fps=8.0)
    panel.time.setValue(1)  # phase 1/8: still apart
    settle(window)
    apart = window.animation.frame
    assert apart.index == 1 and apart.components == 2
    assert "2 parts" in panel.frame_label.text()
    vertices_apart = len(window.state.result.mesh.vertices)
    actor = window.plotter.actors["surface"]
    panel.time.setValue(4)  # phase 1/2: one blob
    settle(window)
    together = window.animation.frame
    assert together.index == 4 and together.components == 1
    assert "1 part" in panel.frame_label.text()
    # A change of topology: another vertex count, and the view draws the new surface whole.
    result = window.state.result
    assert len(result.mesh.vertices) != vertices_apart and window.plotter.actors["surface"] is not actor
    points, index = displayed(window)
    np.testing.assert_allclose(points, result.mesh.vertices[index])


def _save(mesh: Mesh, path) -> None:  # type: ignore[no-untyped-def]
    faces = np.hstack([np.full((len(mesh.faces), 1), 3), mesh.faces]).ravel()
    pv.PolyData(mesh.vertices, faces).save(path)


def test_a_sequence_with_a_bad_frame_keeps_the_last_good_frame_and_says_which_file(window, tmp_path, qtbot):
    for number, radius in ((1, 1.0), (2, 1.3)):
        sphere = load_sphere(radius=radius, subdivisions=2)
        _save(Mesh(sphere.vertices + [0.2 * number, 0.0, 0.0], sphere.faces, "sphere"), tmp_path / f"frame_{number}.ply")
    box = load_box()
    _save(Mesh(box.vertices, box.faces[2:], "open"), tmp_path / "frame_3.ply")  # two faces short of closed
    panel = window.animation_panel
    panel.choose_sequence(tmp_path)
    assert window.animation.settings.kind == "sequence" and panel.path.text() == str(tmp_path)
    panel.fps.setValue(4.0)
    panel.loop.setChecked(False)  # without loop, Play must reach the last file
    panel.play.click()
    qtbot.waitUntil(lambda: not window.animation.settings.playing, timeout=120_000)
    settle(window)
    assert "frame_3.ply" in window.animation.message and "not a closed mesh" in window.animation.message
    assert "frame_3.ply" in panel.message.text()
    assert window.last_error is not None and "frame_3.ply" in window.last_error
    assert "Traceback" not in window.animation.message
    # The last good frame stays on screen, and the scene stays interactive on it.
    good = window.animation.frame
    assert good.label in ("frame_1.ply", "frame_2.ply") and good.n_frames == 3
    result = window.state.result
    points, index = displayed(window)
    np.testing.assert_allclose(points, result.mesh.vertices[index])
    window.light_panel.azimuth.setValue(-90.0)
    settle(window)
    relit = window.state.result
    assert relit.mesh is result.mesh and relit.settings.light != result.settings.light
    assert relit.settings.light == window.state.settings.light and "mesh" not in relit.recomputed
    assert window.animation.frame.label == good.label


def test_bad_sequence_inputs_give_a_message_and_keep_the_scene(window, tmp_path):
    still = window.state.result
    panel = window.animation_panel
    (tmp_path / "notes.txt").write_text("no meshes here")
    panel.choose_sequence(tmp_path)
    panel.play.click()
    settle(window)
    assert "mesh" in window.animation.message.lower() and str(tmp_path) in window.animation.message
    assert not window.animation.settings.playing and not window.animation.settings.active
    assert window.state.result.settings.model == still.settings.model  # the still scene stays
    panel.choose_sequence(tmp_path / "missing.pvd", folder=False)
    panel.play.click()
    settle(window)
    assert "missing.pvd" in window.animation.message and "does not exist" in window.animation.message
    assert window.state.result.settings.model == still.settings.model
    assert "Traceback" not in (window.last_error or "")


def test_the_light_moves_while_playing_and_the_next_frame_uses_it(box_window, qtbot):
    win = box_window
    short(win)
    win.animation_panel.play.click()
    wait_frames(qtbot, win, 1)
    sent = win.bridge.engine._ticket
    new = direction_from_angles(-120.0, 10.0)
    win.state.update_light(direction=new)  # what a drag of the light handle does at each mouse move
    # While playing a light change sends nothing of its own: the player's next frame is computed with it.
    assert win.bridge.engine._ticket == sent
    qtbot.waitUntil(lambda: np.allclose(win.state.result.settings.light.direction, new), timeout=120_000)
    result = win.state.result
    assert win.animation.settings.playing
    assert result.settings.model == FRAME_MODEL and "mesh" in result.recomputed  # a new frame, not a relight
    wait_frames(qtbot, win, 1)
    assert np.allclose(win.state.result.settings.light.direction, new)
    win.animation_panel.play.click()
    settle(win)


def test_pausing_stops_new_requests_and_still_model_returns_to_the_model(box_window, qtbot):
    win = box_window
    short(win)
    win.animation_panel.play.click()
    wait_frames(qtbot, win, 2)
    win.animation_panel.play.click()
    settle(win)
    assert win.animation_panel.rate_label.text() == "Paused"
    requests, completed = win.animation_player.requests, win.bridge.engine.completed
    frame = win.animation.frame
    qtbot.wait(600)
    assert win.animation_player.requests == requests and win.bridge.engine.completed == completed
    assert win.animation.frame is frame
    win.animation_panel.still.click()
    settle(win)
    assert not win.animation.settings.active
    assert win.state.result.settings.model == "box"
    assert "Still model" in win.animation_panel.frame_label.text()


def test_the_panel_shows_the_frames_per_second_it_displays(box_window, qtbot):
    win = box_window
    short(win)
    win.animation_panel.play.click()
    qtbot.waitUntil(lambda: win.animation.rate > 0, timeout=120_000)
    assert "frames/s shown" in win.animation_panel.rate_label.text()
    win.animation_panel.play.click()
    settle(win)
    assert win.animation.rate == 0.0


def test_movie_export_from_the_panel_writes_every_frame(box_window, qtbot, tmp_path):
    import imageio.v2 as imageio

    win = box_window
    short(win, frames=4)
    combo = win.animation_panel.movie_size
    assert combo.currentText() == "640 x 480"
    combo.setCurrentIndex(combo.findText("320 x 240"))
    combo.activated.emit(combo.currentIndex())
    assert win.animation.settings.movie_size == (320, 240)
    aa = win.animation_panel.movie_antialias
    assert aa.currentText() == "fxaa" and win.animation.settings.movie_antialias == "fxaa"
    aa.setCurrentIndex(aa.findText("msaa"))
    aa.activated.emit(aa.currentIndex())
    assert win.animation.settings.movie_antialias == "msaa"
    win.animation.settings.movie_size = (32, 24)  # tiny, for the test
    target = tmp_path / "twist.mp4"
    runner = win.movie_bridge.runner
    submitted = []
    submit = runner.submit
    runner.submit = lambda request: (submitted.append(request), submit(request))  # the real runner writes it
    assert win.animation_panel.export_movie(target)
    assert [request.antialias for request in submitted] == ["msaa"]
    assert win.animation.export_running and win.movie_progress.isVisible()
    assert not win.animation_panel.export.isEnabled()
    qtbot.waitUntil(lambda: not win.animation.export_running, timeout=120_000)
    assert not win.movie_progress.isVisible()
    assert win.animation.last_movie == target and str(target) in win.animation_panel.export_note.text()
    reader = imageio.get_reader(target)
    try:
        assert reader.count_frames() == 4
        assert reader.get_data(0).shape == (24, 32, 3)
    finally:
        reader.close()
    assert win.animation.export_progress == (4, 4)


def test_a_cancelled_movie_leaves_no_file_and_a_bad_path_gives_a_message(box_window, qtbot, tmp_path):
    win = box_window
    short(win, frames=200)
    win.animation.settings.movie_size = (32, 24)
    target = tmp_path / "long.gif"
    assert win.animation_panel.export_movie(target)
    win.movie_progress.findChild(QtWidgets.QPushButton).click()  # the progress dialog's Cancel
    qtbot.waitUntil(lambda: not win.animation.export_running, timeout=120_000)
    assert "Cancelled" in win.animation.export_note
    assert not target.exists() and list(tmp_path.iterdir()) == []
    assert win.animation_panel.export_movie(tmp_path / "twist.avi")
    qtbot.waitUntil(lambda: not win.animation.export_running, timeout=120_000)
    assert ".avi" in win.animation.export_note and "Traceback" not in win.animation.export_note
    assert win.last_error is not None and "twist.avi" in win.last_error


def test_the_stanford_dragon_is_never_animated(window, tmp_path):
    # A sphere saved under the dragon's name: the refusal is by name, and no dragon is deformed to test it.
    path = tmp_path / "dragon.ply"
    _save(load_sphere(subdivisions=2), path)
    window.state.update_settings(model=str(path))
    settle(window)
    window.animation_panel.play.click()
    settle(window)
    assert "Stanford Dragon" in window.animation.message and "may not be animated" in window.animation.message
    assert window.last_error is not None and "Stanford Dragon" in window.last_error
    assert not window.animation.settings.playing and not window.animation.settings.active
    assert window.animation_player.requests == 0
    assert window.state.result.settings.model == str(path)


def test_still_model_right_after_play_ends_on_the_still_model(box_window):
    win = box_window
    win.animation_panel.play.click()  # its first frame is still being computed ...
    win.animation_panel.still.click()  # ... when the animation is switched off
    settle(win)
    assert not win.animation.settings.active and win.animation.frame is None
    assert win.state.result.settings.model == "box"
    points, index = displayed(win)
    np.testing.assert_allclose(points, win.state.result.mesh.vertices[index])


def test_dragging_the_light_handle_while_playing_aims_the_next_frames(box_window, qtbot):
    win = box_window
    win.state.update_settings(shadow_map_resolution=256)  # a drag halves it (not below 128)
    settle(win)
    short(win)
    win.animation_panel.play.click()
    wait_frames(qtbot, win, 1)
    widget, iren, renderer = win.renderer._light_widget, win.plotter.iren, win.plotter.renderer
    renderer.SetWorldPoint(*map(float, widget.GetCenter()), 1.0)
    renderer.WorldToDisplay()
    x, y, _ = (int(round(c)) for c in renderer.GetDisplayPoint())
    old = np.array(win.state.settings.light.direction)
    iren._mouse_left_button_press(x, y)
    assert win.state.dragging
    for step in range(1, 6):
        iren._mouse_move(x - 25 * step, y)
    moved = np.array(win.state.settings.light.direction)
    assert np.degrees(np.arccos(np.clip(old @ moved, -1.0, 1.0))) > 5.0
    qtbot.waitUntil(lambda: np.allclose(win.state.result.settings.light.direction, moved), timeout=120_000)
    during = win.state.result
    assert during.settings.model == FRAME_MODEL and win.animation.settings.playing
    # While dragging, frames are traced with the drag's smaller shadow map, as a still scene's light drag is.
    assert during.settings.shadow_map_resolution < win.state.settings.shadow_map_resolution
    iren._mouse_left_button_release()
    assert not win.state.dragging
    # The frame in flight at the release was asked for during the drag; the ones after it have the full map.
    qtbot.waitUntil(lambda: win.state.result.settings.shadow_map_resolution == 256, timeout=120_000)
    after = win.state.result
    assert after.settings.model == FRAME_MODEL and np.allclose(after.settings.light.direction, moved)
    win.animation_panel.play.click()
    settle(win)
