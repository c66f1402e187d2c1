"""The shortest-path front in the state tier: its range, reached fraction, Play's steps and clamping."""

from __future__ import annotations

import numpy as np
import pytest

from app.state import FRONT_PLAY_S, AppState
from app.state.session import session_data
from sss_core.pipeline import Pipeline
from sss_core.settings import SceneSettings


@pytest.fixture(scope="module")
def results():  # type: ignore[no-untyped-def]
    """The same small sphere at two sizes: the smaller one has half the optical depths."""
    from sss_core.lighting.light import Light

    pipeline = Pipeline()
    side = Light(direction=(-1.0, 0.0, 0.0))  # lit from the left: the deepest path crosses the whole sphere
    settings = SceneSettings(model="sphere", resolution=12, shadow_map_resolution=32, light=side)
    big = pipeline.update(settings)
    small = pipeline.update(SceneSettings(model="sphere", resolution=12, shadow_map_resolution=32,
                                          size_mm=settings.size_mm / 2, light=side))
    return big, small


def test_limit_and_fraction_follow_the_slice_channel(results):
    big, _ = results
    state = AppState(big.settings)
    assert state.front_limit() == 0.0 and state.front_fraction() == 0.0
    state.accept(big)
    for channel in range(3):
        state.view.slice_channel = channel
        depth = big.paths.optical_depth[..., channel]
        occupied = depth[big.grid.occupancy]
        assert state.front_limit() == np.max(occupied[np.isfinite(occupied)])
        for t in (0.0, 0.3 * state.front_limit(), state.front_limit()):
            state.front.depth = t
            assert state.front_fraction() == pytest.approx(np.mean(occupied <= t))
    assert state.front_fraction() == 1.0  # t at the largest D reaches every reachable voxel (all, on a sphere)


def test_play_sweeps_to_the_end_and_stops(results):
    big, _ = results
    state = AppState(big.settings)
    state.accept(big)
    limit = state.front_limit()
    state.advance_front(1.0)
    assert state.front.depth == 0.0  # not playing: nothing moves
    state.front.playing = True
    assert state.front.enabled  # Play shows the front
    state.advance_front(FRONT_PLAY_S / 4)
    assert state.front.depth == pytest.approx(limit / 4) and state.front.playing
    state.advance_front(FRONT_PLAY_S)
    assert state.front.depth == limit and not state.front.playing
    state.front.playing = True  # Play at the end starts again from the seeds
    assert state.front.depth == 0.0 and state.front.playing
    state.front.enabled = False
    assert not state.front.playing


def test_new_result_keeps_t_and_clamps_it(results):
    big, small = results
    state = AppState(big.settings)
    state.accept(big)
    t = 0.25 * state.front_limit()
    state.front.depth = t
    state.accept(small)
    assert state.front.depth == t  # still within the smaller range
    state.front.depth = state.front_limit()
    state.accept(big)
    assert state.front.depth == pytest.approx(0.5 * state.front_limit(), rel=0.05)
    state.front.depth = state.front_limit()
    state.accept(small)
    assert state.front.depth == state.front_limit()
    assert state.front_limit() == pytest.approx(0.5 * np.max(
        big.paths.optical_depth[..., 0][np.isfinite(big.paths.optical_depth[..., 0])]), rel=0.05)


def test_front_is_not_saved_in_sessions(results):
    big, _ = results
    state = AppState(big.settings)
    state.accept(big)
    state.front.enabled = True
    view = session_data(state, None)["view"]
    assert "front" not in view and "enabled" not in view and "depth" not in view


@pytest.mark.parametrize("subsample", [1, 2])
def test_front_surface_is_closed(results, subsample):
    from app.render import layers

    big, _ = results
    depth = big.paths.depth_by_channel[0]
    t = 0.5 * np.max(depth[np.isfinite(depth)])
    surface = layers.front_surface(layers.front_image(big, 0, subsample=subsample), t)
    assert surface.n_points > 0 and surface.n_open_edges == 0
