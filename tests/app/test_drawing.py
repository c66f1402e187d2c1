"""What the window draws when only the light moves: the newest result, in the actors it already has, once.

A light drag brings 10 to 30 results a second, so the render layer refills the
existing actors' data in place instead of making new actors, draws each result
with one render, and the panels beside the view follow a few times a second.
These tests check that what is shown is still exactly the newest result.
"""

from __future__ import annotations

import numpy as np
import pytest
import pyvista as pv

from app.render import layers
from app.state import direction_from_angles, light_path
from sss_core.shading.radiance import tone_map

from .conftest import needs_window, settle

pytestmark = needs_window


def move_light(window, azimuth: float, elevation: float = 20.0) -> None:  # type: ignore[no-untyped-def]
    window.state.update_light(direction=direction_from_angles(azimuth, elevation))
    settle(window)


def drawn(actor):  # type: ignore[no-untyped-def]
    """What an actor's mapper drew at the last render: its VTK input (after PyVista's active-scalars step)."""
    return pv.wrap(actor.mapper.GetInput())


def drawn_surface(window):  # type: ignore[no-untyped-def]
    """The dataset the surface actor was given (the renderer refills it in place)."""
    return window.plotter.actors["surface"].mapper.dataset


def test_after_a_light_move_the_surface_shows_the_newest_radiance_in_the_same_actor(window):
    actor = window.plotter.actors["surface"]
    surface = drawn_surface(window)
    before = np.array(surface.point_data["colour"])
    move_light(window, 200.0)
    result = window.state.result
    assert window.plotter.actors["surface"] is actor
    assert drawn_surface(window).GetAddressAsString("vtkPolyData") == surface.GetAddressAsString("vtkPolyData")
    shown = np.asarray(drawn(actor).point_data["colour"])
    index = np.asarray(surface.point_data["vertex_index"])
    # The displayed colours are the core's radiance of this result at those vertices, tone mapped, to the bit.
    expected = tone_map(result.vertex_radiance[index], exposure=window.state.view.exposure)
    assert shown.dtype == np.uint8 and np.array_equal(shown, expected)
    assert not np.array_equal(shown, before)  # the light did move: a test that could not fail would prove nothing


def test_slices_seeds_and_path_follow_the_light_in_the_same_actors(window):
    view = window.state.view
    view.show_slices = True
    view.show_seeds = True
    result = window.state.result
    window.state.pick_point(result.mesh.vertices[np.argmin(result.mesh.vertices[:, 0])])
    settle(window)
    names = ("slice-0", "slice-1", "slice-2", "seeds", "path", "path-start", "path-seed")
    actors = {name: window.plotter.actors[name] for name in names}
    move_light(window, 20.0, -10.0)
    result = window.state.result
    assert all(window.plotter.actors[name] is actors[name] for name in names)
    # Each slice the actors draw holds this result's field at its voxels (NaN outside, as field_values gives it).
    field = layers.field_values(result, view.slice_field, view.slice_channel)
    given = [window.plotter.actors[f"slice-{axis}"].mapper.dataset for axis in range(3)]
    assert [d.GetAddressAsString("vtkDataSet") for d in given] == [
        d.GetAddressAsString("vtkDataSet") for d in window.renderer.slice_datasets()]
    for data in (drawn(window.plotter.actors[f"slice-{axis}"]) for axis in range(3)):
        ijk = result.grid.voxel_of(np.asarray(data.points))
        assert np.allclose(np.asarray(data.point_data["field"]), field[tuple(ijk.T)], equal_nan=True, rtol=0, atol=0)
    low, high = window.plotter.actors["slice-0"].mapper.scalar_range
    assert (low, high) == pytest.approx(layers.field_range(field, view.slice_field))
    # The seed glyphs are this result's seeds, the path is traced in this result.
    seeds = drawn(window.plotter.actors["seeds"])
    assert np.allclose(seeds.points, result.grid.centres(result.seeds.voxel_index))
    assert np.allclose(seeds.point_data["factor"], result.seeds.factor)
    path = light_path(result, window.state.picked_voxel, view.path_channel)
    assert path is not None
    assert np.allclose(drawn(window.plotter.actors["path"]).points, path.points)
    assert np.allclose(drawn(window.plotter.actors["path-seed"]).points, path.points[-1:])
    assert np.allclose(window.plotter.actors["path-seed"].mapper.dataset.points, path.points[-1:])


def test_one_render_per_new_result_with_every_layer_shown(window):
    view = window.state.view
    view.show_slices = True
    view.show_seeds = True
    result = window.state.result
    window.state.pick_point(result.mesh.vertices[0])
    settle(window)
    renders = []
    observer = window.plotter.ren_win.AddObserver("StartEvent", lambda *_: renders.append(1))
    try:
        move_light(window, 120.0)
    finally:
        window.plotter.ren_win.RemoveObserver(observer)
    # The path is traced again and the seeds and slices refilled before the one render of the new result.
    assert window.state.result is not result and window.state.path is not None
    assert len(renders) == 1


def test_culling_the_back_of_an_opaque_surface_changes_no_pixel(window):
    actor = window.plotter.actors["surface"]
    window.state.view.show_light_widget = False
    settle(window)
    assert actor.prop.culling == "back"
    culled = window.plotter.screenshot(None, return_img=True)
    actor.prop.culling = "none"
    everything = window.plotter.screenshot(None, return_img=True)
    assert np.array_equal(culled, everything) and culled.max() > 100
    # Seen through, the far side shows: every face is drawn.
    window.state.view.surface_opacity = 0.5
    assert actor.prop.culling == "none"
    window.state.view.surface_opacity = 1.0
    assert actor.prop.culling == "back"


def test_a_seed_irradiance_slice_leaves_the_result_unchanged(window):
    result = window.state.result
    before = np.array(result.seed_irradiance)
    window.state.view.show_slices = True
    window.state.view.slice_field = "seed_irradiance"
    settle(window)
    assert np.array_equal(result.seed_irradiance, before)  # no NaN written into the core's array


def test_the_light_panel_follows_a_drag_and_ends_on_its_last_direction(window, qtbot):
    panel = window.light_panel
    window.state.dragging = True
    for azimuth in (100.0, 110.0, 120.0, 130.0):
        window.state.update_light(direction=direction_from_angles(azimuth, 10.0))
    # While dragging the fields follow a few times a second, and always catch up with the last direction.
    qtbot.waitUntil(lambda: abs(panel.azimuth.value() - 130.0) < 0.05, timeout=2000)
    assert panel.elevation.value() == pytest.approx(10.0, abs=0.05)
    window.state.dragging = False
    settle(window)


def test_a_panel_refreshes_with_a_result_at_most_once_per_interval_and_always_catches_up(qtbot):
    """On a clock advanced by hand: what runs and what is scheduled never depends on how fast the machine is.

    Runs happen only in the event loop, so between two ``waitUntil`` calls none can sneak in; each wait is for an
    event (a zero-delay timer, or the catch-up timer), however late it comes.
    """
    from app.qt.throttle import Coalescer

    now = [100_000]  # ms, so that the runs' times compare exactly
    runs: list[int] = []
    refresh = Coalescer(lambda: runs.append(now[0]), 150, clock=lambda: now[0] / 1000.0)
    refresh.request_with_result(200)
    # With the result's draw (the next pass of zero-delay timers), not inside it.
    assert runs == [] and refresh.pending_delay_ms == 0
    qtbot.waitUntil(lambda: runs == [100_000], timeout=30_000)
    assert not refresh.pending
    now[0] += 100  # too soon after the last run: later, once for however many results come meanwhile
    refresh.request_with_result(200)
    refresh.request_with_result(200)
    assert runs == [100_000] and refresh.pending_delay_ms == 400
    now[0] += 50  # still too soon: the catch-up run stays where it was
    refresh.request_with_result(200)
    assert refresh.pending_delay_ms == 400
    qtbot.waitUntil(lambda: len(runs) == 2, timeout=30_000)  # the burst's last state is shown
    assert runs == [100_000, 100_150] and not refresh.pending  # once: nothing more is scheduled
    now[0] += 250  # more than an interval after that run: the next result is shown with its image
    refresh.request_with_result(200)
    assert refresh.pending_delay_ms == 0
    qtbot.waitUntil(lambda: len(runs) == 3, timeout=30_000)
    now[0] += 100  # a catch-up run pending ...
    refresh.request_with_result(200)
    assert refresh.pending_delay_ms == 400
    now[0] += 250  # ... is brought forward by a result that comes once the interval has passed
    refresh.request_with_result(200)
    assert refresh.pending_delay_ms == 0
    qtbot.waitUntil(lambda: len(runs) == 4, timeout=30_000)
    assert runs[2:] == [100_400, 100_750] and not refresh.pending
