"""The state tier on its own: no Qt, no window."""

from __future__ import annotations

import numpy as np

from app.state import (
    SEE_THROUGH_OPACITY,
    AppState,
    angles_from_direction,
    default_settings,
    direction_from_angles,
    nearest_occupied_voxel,
)
from sss_core.geometry.voxelize import VoxelGrid


def test_angles_round_trip():
    for azimuth, elevation in [(0.0, 0.0), (75.0, 25.0), (-120.0, -40.0), (179.0, 80.0)]:
        direction = direction_from_angles(azimuth, elevation)
        assert np.isclose(np.linalg.norm(direction), 1.0)
        assert np.allclose(angles_from_direction(direction), (azimuth, elevation))


def test_nearest_occupied_voxel_matches_brute_force():
    rng = np.random.default_rng(3)
    occupancy = rng.random((9, 8, 7)) < 0.08
    grid = VoxelGrid(occupancy, np.array([-4.0, -3.5, -3.0]), 1.0)
    index = np.flatnonzero(occupancy)
    for point in rng.uniform(-6, 6, size=(50, 3)):
        got = nearest_occupied_voxel(grid, point)
        distances = np.linalg.norm(grid.centres(index) - point, axis=1)
        assert np.isclose(np.linalg.norm(grid.centres([got])[0] - point), distances.min())


def test_the_shadow_map_follows_the_grid_unless_fixed():
    state = AppState(default_settings(64))
    state.update_settings(resolution=128)
    assert state.settings.shadow_map_resolution is None
    assert state.settings.shadow_map_side(voxel_size=50.0 / 128, radius=30.0) == 480  # 3 px per voxel, multiple of 32
    state.update_settings(resolution=32, shadow_map_resolution=300)
    assert state.settings.shadow_map_resolution == 300 and state.settings.shadow_map_side(1.0, 30.0) == 300


def test_unchanged_settings_emit_nothing():
    state = AppState()
    seen = []
    state.settings_changed.connect(seen.append)
    state.update_settings(material=state.settings.material)
    state.update_light(direction=state.settings.light.direction)
    assert seen == []
    state.update_light(intensity=2.0)
    assert len(seen) == 1 and seen[0].light.intensity == 2.0


def test_bad_light_value_is_reported_not_raised():
    state = AppState()
    errors = []
    state.error.connect(errors.append)
    before = state.settings
    state.update_light(intensity=-1.0)
    assert state.settings == before
    assert errors and "intensity" in errors[0]


def test_slices_make_the_surface_see_through_and_hiding_them_makes_it_opaque_again():
    state = AppState()
    state.view.show_slices = True
    assert state.view.surface_opacity == SEE_THROUGH_OPACITY
    state.front.enabled = True
    state.view.show_slices = False
    assert state.view.surface_opacity == SEE_THROUGH_OPACITY  # the front still lies inside
    state.front.enabled = False
    assert state.view.surface_opacity == 1.0
    # An opacity the person chose stays when the slices go.
    state.view.show_slices = True
    state.view.surface_opacity = 0.6
    state.view.show_slices = False
    assert state.view.surface_opacity == 0.6


def test_reject_goes_back_to_what_was_asked_for_not_to_a_reduced_variant():
    from dataclasses import replace

    from sss_core.pipeline import run_scene
    from sss_core.settings import SceneSettings

    asked = SceneSettings(model="sphere", resolution=12, shadow_map_resolution=256)
    reduced = run_scene(replace(asked, shadow_map_resolution=128))
    state = AppState(asked)
    state.accept(reduced, asked)
    state.update_settings(model="no_such_model")
    errors = []
    state.error.connect(errors.append)
    state.reject("Unknown model 'no_such_model'.")
    assert state.settings == asked and errors == ["Unknown model 'no_such_model'."]


def test_a_drag_halves_the_shadow_map_whether_automatic_or_fixed():
    from dataclasses import replace

    from app.qt.bridge import drag_settings

    automatic = default_settings(128)
    assert drag_settings(automatic).shadow_map_pixels_per_voxel == 1.5
    assert drag_settings(drag_settings(automatic)) == drag_settings(automatic)
    fixed = replace(automatic, shadow_map_resolution=512)
    assert drag_settings(fixed).shadow_map_resolution == 256
    assert drag_settings(replace(fixed, shadow_map_resolution=128)).shadow_map_resolution == 128
