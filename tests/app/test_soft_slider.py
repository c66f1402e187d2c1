"""The "one path ↔ all paths" slider (the soft model's T) and the picked voxel's path density, in the real window."""

from __future__ import annotations

import numpy as np
import pytest

from app.state.path_density import temperature_at, temperature_position
from app.state.session import parse_session, session_data
from sss_core.options import declared
from sss_core.settings import SceneSettings
from tests.app.conftest import needs_window, settle

pytestmark = needs_window
MAXIMUM = float(declared(SceneSettings, "temperature").maximum or 0.0)


def move_slider(win, temperature: float) -> None:  # type: ignore[no-untyped-def]
    """Move the slider as a person does (held, moved, let go) to the position of ``temperature``, and wait."""
    slider = win.scene_panel.temperature
    slider.sliderPressed.emit()
    slider.setValue(temperature_position(temperature, MAXIMUM))
    slider.sliderReleased.emit()
    settle(win)


def wait_density(qtbot, win):  # type: ignore[no-untyped-def]
    """The path density of the pick on screen, once computed."""
    qtbot.waitUntil(lambda: win.density_bridge.idle and win.state.path_density is not None, timeout=120_000)
    return win.state.path_density


def test_the_slider_sets_the_soft_model_and_its_left_end_is_the_paper_model(window) -> None:  # type: ignore[no-untyped-def]
    state, panel = window.state, window.scene_panel
    paper = state.result.radiance.copy()
    assert panel.temperature.value() == 0 and "paper" in panel.temperature_label.text()
    move_slider(window, 0.32)
    assert (state.settings.radiance_model, state.settings.temperature) == ("soft", 0.32)
    assert state.result.settings.temperature == 0.32
    assert panel.temperature_label.text().startswith("T = 0.32")
    soft = state.result.radiance
    assert np.nanmax(np.abs(soft - paper)) > 1e-3 * np.nanmax(paper)
    # One held move is one undo step.
    assert state.history.undo() and state.settings.radiance_model == "paper"
    assert state.history.redo() and state.settings.temperature == 0.32
    # The left end: the paper model, bit for bit.
    move_slider(window, 0.0)
    assert state.settings.radiance_model == "paper"
    settle(window)
    np.testing.assert_array_equal(state.result.radiance, paper)
    # Spreading is another model: checking it puts the slider at its left end and says so.
    panel.spreading.setChecked(True)
    assert state.settings.radiance_model == "spreading" and panel.temperature.value() == 0
    assert panel.temperature_label.text().startswith("Off")
    move_slider(window, 1.0)
    assert state.settings.radiance_model == "soft" and not panel.spreading.isChecked()


def test_a_pick_draws_its_path_density_and_it_follows_t(qtbot, window) -> None:  # type: ignore[no-untyped-def]
    state = window.state
    move_slider(window, 0.32)
    mesh = state.result.mesh
    state.pick_point(mesh.vertices[np.argmin(mesh.vertices[:, 0])])  # the far side from the light
    density = wait_density(qtbot, window)
    assert density.temperature == 0.32 and density.voxel == state.picked_voxel
    drawn = window.renderer.density.surfaces
    assert drawn and all(surface.n_points > 0 for surface in drawn)
    assert window.renderer.density.actors[0].GetVisibility()
    assert "Path density" in window.path_panel.density_legend.text()
    move_slider(window, 3.2)
    wider = wait_density(qtbot, window)
    assert wider.temperature == 3.2 and wider is not density
    # More paths spread further from the best one: more voxels carry a visit.
    assert np.count_nonzero(wider.values > 1e-3) > np.count_nonzero(density.values > 1e-3)
    # The paper model draws none.
    move_slider(window, 0.0)
    qtbot.waitUntil(lambda: state.path_density is None and not window.renderer.density.surfaces, timeout=60_000)
    assert not window.path_panel.density_legend.isVisible()


def test_at_t_zero_the_density_is_the_drawn_path(qtbot, window) -> None:  # type: ignore[no-untyped-def]
    state = window.state
    state.update_settings(radiance_model="soft", temperature=0.0)
    settle(window)
    mesh = state.result.mesh
    state.pick_point(mesh.vertices[np.argmin(mesh.vertices[:, 0])])
    density = wait_density(qtbot, window)
    on_path = np.zeros(density.values.size, bool)
    on_path[state.path.voxels] = True
    assert density.levels == (0.5,)
    np.testing.assert_array_equal(density.values.ravel(), on_path.astype(float))
    # Its surface lies around the path's voxels: every point within a voxel of the path.
    points = window.renderer.density.surfaces[0].points
    nearest = np.min(np.linalg.norm(points[:, None, :] - state.path.points[None, :, :], axis=2), axis=1)
    assert nearest.max() <= state.result.grid.voxel_size * 1.01


@pytest.mark.parametrize("temperature", [0.32])
def test_sessions_keep_t(window, temperature: float) -> None:  # type: ignore[no-untyped-def]
    move_slider(window, temperature)
    session = parse_session(session_data(window.state, None))
    assert (session.settings.radiance_model, session.settings.temperature) == ("soft", temperature)
    window.state.settings = session.settings
    assert window.scene_panel.temperature.value() == temperature_position(temperature, MAXIMUM)
    assert temperature_at(window.scene_panel.temperature.value(), MAXIMUM) == temperature
