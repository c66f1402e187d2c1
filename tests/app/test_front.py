"""The shortest-path front in the real window: the isosurface D = t, the masked slices, the label and Play."""

from __future__ import annotations

import re
from dataclasses import replace

import numpy as np
import pytest

from sss_core.pipeline import Pipeline

from .conftest import needs_window, open_window, settle

pytestmark = needs_window


@pytest.fixture(scope="module")
def pipeline():  # type: ignore[no-untyped-def]
    return Pipeline()  # shared, so the second window reuses the sphere's mesh and grid


@pytest.fixture
def window(qtbot, small_settings, pipeline):  # type: ignore[no-untyped-def]
    """The main window on a 20-voxel sphere with a 64-pixel shadow map (the front needs no more)."""
    yield from open_window(qtbot, replace(small_settings, resolution=20, shadow_map_resolution=64), pipeline=pipeline)


def reached_percent(win) -> float:  # type: ignore[no-untyped-def]
    match = re.search(r"reached ([0-9.]+)%", win.front_panel.label.text())
    assert match, win.front_panel.label.text()
    return float(match.group(1))


def test_front_shows_the_isosurface_and_hides_the_slices_beyond_it(window):
    state, renderer, panel = window.state, window.renderer, window.front_panel
    result = state.result
    grid, depth = result.grid, result.paths.optical_depth[..., 0]
    window.view_panel.show_slices.setChecked(True)
    panel.show_front.setChecked(True)
    assert state.front.enabled and "front" in window.plotter.actors
    assert state.view.surface_opacity < 1.0  # the front is inside: the surface turns see-through
    panel.threshold.setValue(panel.STEPS // 2)
    limit = state.front_limit()
    t = state.front.depth
    assert t == pytest.approx(0.5 * limit) and limit == np.max(depth[np.isfinite(depth)])
    assert f"{t:.4g}" in panel.label.text()

    # Every point of the isosurface lies on a voxel edge between D <= t and D > t (or empty), and where both
    # ends are inside the object, the nearer end's D is within one edge's weight (kappa h) of t.
    surface = renderer.front_surface()
    assert surface is not None and surface.n_points > 100
    assert window.plotter.actors["front"].mapper.GetInput() is surface and window.plotter.actors["front"].GetVisibility()
    u = (np.asarray(surface.points) - grid.origin) / grid.voxel_size
    axis = np.argmax(np.abs(u - np.round(u)), axis=1)
    rows = np.arange(len(u))
    lo = np.round(u).astype(int)
    lo[rows, axis] = np.floor(u[rows, axis]).astype(int)
    hi = lo.copy()
    hi[rows, axis] += 1
    beyond = np.where(grid.occupancy, depth, np.inf)
    d_lo, d_hi = beyond[tuple(lo.T)], beyond[tuple(hi.T)]
    eps = 1e-9
    assert np.all(np.minimum(d_lo, d_hi) <= t + eps) and np.all(np.maximum(d_lo, d_hi) >= t - eps)
    inside = np.isfinite(d_lo) & np.isfinite(d_hi)
    assert inside.mean() > 0.2  # the test sees the front inside the object, not only where it meets the boundary
    nearer = np.where(u[rows, axis] - np.floor(u[rows, axis]) < 0.5, d_lo, d_hi)[inside]
    kappa = float(result.kappa[grid.occupancy][0, 0])
    assert np.all(np.abs(nearer - t) <= kappa * grid.voxel_size + eps)

    # The slices keep D where the front has been and hide the rest.
    for data in renderer.slice_datasets():
        ijk = grid.voxel_of(np.asarray(data.points))
        expected = depth[tuple(ijk.T)]
        values = np.asarray(data.point_data["field"])
        assert np.isnan(values[expected > t]).all() and (expected > t).any()
        assert np.allclose(values[expected <= t], expected[expected <= t])

    # The label gives the fraction of occupied voxels reached.
    assert reached_percent(window) == pytest.approx(100.0 * np.mean(depth[grid.occupancy] <= t), abs=0.051)

    # Off again: no isosurface, whole slices.
    panel.show_front.setChecked(False)
    assert not state.front.enabled and "front" not in window.plotter.actors and renderer.front_surface() is None
    for data in renderer.slice_datasets():
        assert np.isfinite(np.asarray(data.point_data["field"])).all()


def test_play_advances_the_front_and_a_new_result_keeps_it(window, qtbot):
    state, panel = window.state, window.front_panel
    panel.play.click()
    assert state.front.playing and state.front.enabled and panel.play.text() == "Pause"
    qtbot.waitUntil(lambda: state.front.depth > 0.1 * state.front_limit(), timeout=10_000)
    assert window.renderer.front_surface() is not None
    panel.play.click()
    assert not state.front.playing and panel.play.text() == "Play"
    t = state.front.depth
    assert 0.0 < t < state.front_limit()
    # Moving the light gives a new result: t stays (it is within the new range), and the front follows it.
    state.update_light(direction=(1.0, 0.0, 0.0))
    settle(window)
    assert state.front.depth == t
    surface = window.renderer.front_surface()
    assert surface is not None and surface.n_points > 0
    centres = np.asarray(surface.points)
    assert centres[:, 0].mean() > 0  # lit from +x: the front is on the +x side
    # At the end, Play starts again from the seeds.
    state.front.depth = state.front_limit()
    panel.play.click()
    qtbot.waitUntil(lambda: 0.0 < state.front.depth < state.front_limit(), timeout=10_000)
    panel.play.click()
