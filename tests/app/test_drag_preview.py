"""Level of detail while the light is dragged: a coarser preview grid, then the full one when the drag stops.

The real window on a tiny sphere (R = 24). The preview's floor is lowered to 8
so that R = 24 has a preview (R = 12) without a large grid; the rule itself
(:func:`app.qt.bridge.preview_resolution`) is checked on its own.
"""

from __future__ import annotations

import numpy as np
import pytest

from app.qt.bridge import preview_resolution
from app.render.style import STATUS_DRAG_S
from app.state import AppState, direction_from_angles
from app.state.light_path import nearest_occupied_voxel
from app.state.session import parse_session, session_data
from sss_core.errors import SSSInputError
from sss_core.pipeline import run_scene

from .conftest import needs_window, open_window, settle

FULL = 24
PREVIEW = 12


@pytest.fixture
def window(qtbot, small_settings):  # type: ignore[no-untyped-def]
    for win in open_window(qtbot, small_settings):
        win.bridge.preview_floor = 8
        yield win


def drag_to(window, qtbot, azimuth: float) -> None:  # type: ignore[no-untyped-def]
    """One light move while the handle is held; waits a status interval first, so the result gets its line."""
    qtbot.wait(int(1000 * STATUS_DRAG_S) + 50)
    window.state.update_light(direction=direction_from_angles(azimuth, 20.0))
    settle(window)


def surface_point(result):  # type: ignore[no-untyped-def]
    """A point on the sphere's surface (mm), where a person would click."""
    vertices = result.mesh.vertices
    return vertices[np.argmax(vertices[:, 0])]


def test_preview_resolution_halves_until_within_its_range_and_is_none_below():
    assert [preview_resolution(r) for r in (512, 384, 256, 200, 192, 128, 97, 96, 95, 64)] == [
        64, 96, 64, 50, 96, 64, 48, 48, None, None]
    assert preview_resolution(24, floor=8) == 12
    assert preview_resolution(15, floor=8) is None
    assert preview_resolution(256, ceiling=128) == 128


@needs_window
def test_while_dragging_the_view_shows_the_coarser_grid_and_the_status_says_so(window, qtbot):
    window.state.dragging = True
    drag_to(window, qtbot, 60.0)
    result = window.state.result
    assert result.settings.resolution == PREVIEW
    assert result.grid.shape == run_scene(result.settings).grid.shape
    assert window.state.settings.resolution == FULL  # what the person asked for stays
    assert window.state.preview_of == FULL
    assert window.status.text().startswith(f"Preview at R={PREVIEW} while dragging (R={FULL} when the drag ends)")
    window.state.dragging = False
    settle(window)
    assert window.state.preview_of is None
    assert "Preview" not in window.status.text()


@needs_window
def test_after_the_drag_the_image_equals_a_fresh_full_resolution_compute(window, qtbot):
    window.state.dragging = True
    for azimuth in (40.0, 70.0, 100.0):
        drag_to(window, qtbot, azimuth)
    assert window.state.result.settings.resolution == PREVIEW
    window.state.dragging = False
    settle(window)
    shown = window.state.result
    fresh = run_scene(window.state.settings)
    assert shown.settings == fresh.settings
    assert shown.grid.shape == fresh.grid.shape
    assert shown.shadow_map.data.shape == fresh.shadow_map.data.shape  # the full map, not the drag's
    np.testing.assert_allclose(shown.vertex_radiance, fresh.vertex_radiance, rtol=1e-12, atol=0)
    np.testing.assert_allclose(shown.radiance, fresh.radiance, rtol=1e-12, atol=0)
    # What the view drew is that result: the surface actor's colours came from the full grid's radiance.
    assert window.plotter.actors["surface"].mapper.dataset.n_points == len(fresh.vertex_radiance)


@needs_window
def test_the_pick_survives_the_preview_and_comes_back_to_its_voxel(window, qtbot):
    point = surface_point(window.state.result)
    window.state.pick_point(point)
    picked = window.state.picked_voxel
    assert picked is not None and window.state.path is not None
    window.state.dragging = True
    drag_to(window, qtbot, 60.0)
    preview = window.state.result
    assert preview.settings.resolution == PREVIEW
    assert window.state.picked_voxel == nearest_occupied_voxel(preview.grid, point)
    assert window.state.path is not None and window.state.path.voxels[0] == window.state.picked_voxel
    window.state.dragging = False
    settle(window)
    assert window.state.result.settings.resolution == FULL
    assert window.state.picked_voxel == picked


@needs_window
def test_with_the_setting_off_the_drag_keeps_the_full_grid(window, qtbot):
    window.light_panel.drag_preview.setChecked(False)
    assert window.state.view.drag_preview is False
    window.state.dragging = True
    drag_to(window, qtbot, 60.0)
    assert window.state.result.settings.resolution == FULL
    assert window.state.preview_of is None
    assert not window.status.text().startswith("Preview")
    window.state.dragging = False
    settle(window)


def test_the_setting_is_kept_in_session_files_and_checked():
    state = AppState()
    assert state.view.drag_preview is True
    state.view.drag_preview = False
    session = parse_session(session_data(state, None))
    assert session.view["drag_preview"] is False
    with pytest.raises(SSSInputError, match="drag_preview must be true or false; got 'no'"):
        parse_session({**session_data(state, None), "view": {"drag_preview": "no"}})


def test_a_preview_leaves_the_front_where_it_was_and_the_full_result_clamps_it(small_settings):
    from dataclasses import replace

    full = run_scene(small_settings)
    preview = run_scene(replace(small_settings, resolution=PREVIEW))
    state = AppState(small_settings)
    state.accept(full)
    state.front.enabled = True
    limit = state.front_limit()
    state.front.depth = limit
    state.accept(preview, small_settings)
    assert state.preview_of == FULL
    assert state.front_limit() < limit  # the preview's range is narrower here: a clamp would lower t
    assert state.front.depth == limit  # not lowered to the preview's coarser range
    state.accept(full)
    assert state.preview_of is None and state.front.depth == limit
    state.result = preview  # a result set directly is never a preview
    assert state.preview_of is None


def test_the_pick_follows_its_point_onto_another_grid_of_the_object_and_not_onto_another_object(small_settings):
    from dataclasses import replace

    full = run_scene(small_settings)
    state = AppState(small_settings)
    state.accept(full)
    point = surface_point(full)
    state.pick_point(point)
    finer = run_scene(replace(small_settings, resolution=FULL + 8))
    state.accept(finer)  # another resolution asked for outright: the pick stays too
    assert state.picked_voxel == nearest_occupied_voxel(finer.grid, point) and state.path is not None
    state.accept(run_scene(replace(small_settings, model="box", resolution=8)))
    assert state.picked_voxel is None and state.path is None
