"""The shadow map drawn by two threads (half the faces each, merged; half the rows each) equals one thread's."""

from __future__ import annotations

import numpy as np
import pytest

from sss_core import shadow_raster, threads
from sss_core.data import load_model
from sss_core.light import Light, render_shadow_map
from sss_core.mesh import check_and_repair, scale_to_mm


@pytest.fixture(scope="module")
def bunny():
    return check_and_repair(scale_to_mm(load_model("bunny"), size_mm=60.0))


@pytest.mark.parametrize("light", [
    Light(direction=(0.3, -0.5, 0.8)),
    Light(direction=(-1.0, 0.2, 0.1)),
    Light(kind="point", position=(80.0, 60.0, 90.0)),
])
@pytest.mark.parametrize("cull", [False, True])
def test_two_threads_draw_the_same_map_bit_for_bit(bunny, light, cull, monkeypatch):
    monkeypatch.setattr(shadow_raster, "PARALLEL_MIN_PIXELS", 0)
    monkeypatch.setattr(threads, "default_workers", lambda: 2)
    halves = render_shadow_map(bunny, light, resolution=96, cull_back_faces=cull)
    monkeypatch.setattr(threads, "default_workers", lambda: 1)
    whole = render_shadow_map(bunny, light, resolution=96, cull_back_faces=cull)
    assert np.isfinite(whole.data[..., 0]).sum() > 1000  # the bunny fills a good part of the map
    np.testing.assert_array_equal(halves.data, whole.data)
    np.testing.assert_array_equal(halves.distance, whole.distance)
