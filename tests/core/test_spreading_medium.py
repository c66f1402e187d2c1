"""The ``spreading`` model follows the medium: no light straight across the air between parts, none changed on one body.

Tiny scenes (resolution 16–24): the ``gap`` is two marble boxes 0.3 mm apart
(1.8 voxels at R=24 on its 4 mm), lit from +x and above, so that the part at
+x takes most of the light and the part at −x its own top face's.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from numpy.typing import NDArray

from sss_core.lighting.light import Light
from sss_core.pipeline import run_scene
from sss_core.settings import SceneSettings
from sss_core.shading import between_parts
from sss_core.shading.between_parts import connected_parts
from sss_core.shading.spreading import seed_flux, spreading_depth

SIDE = Light(direction=(0.906, 0.0, 0.423))  # from +x, 25° up: the suite's "side" light


def _scene(model: str, resolution: int, **settings: Any) -> Any:
    return run_scene(SceneSettings(model=model, resolution=resolution, light=SIDE, **settings))


def _depth(result: Any, flux_scale: NDArray[np.float64] | None = None, **options: Any) -> NDArray[np.float64]:
    flux = seed_flux(result.shadow_map, result.settings.light, result.seeds.hits)
    if flux_scale is not None:
        flux = flux * flux_scale
    return spreading_depth(result.paths, result.seeds.voxel_index, result.seeds.initial_depth, result.material,
                           eta=1.0, seed_flux=flux, voxel_size=result.grid.voxel_size, **options)


@pytest.mark.parametrize(("model", "resolution"), [("sphere", 20), ("box", 16)])
def test_on_a_convex_body_following_the_medium_changes_nothing(model: str, resolution: int) -> None:
    result = _scene(model, resolution)
    new, old = _depth(result), _depth(result, follow_medium=False)
    assert np.isfinite(old).sum() > 1000
    np.testing.assert_array_equal(new, old)


def test_the_lit_part_s_light_reaches_the_far_part_only_from_face_to_face_across_the_gap(
        monkeypatch: pytest.MonkeyPatch) -> None:
    result = _scene("gap", 24, size_mm=4.0)
    occupancy = result.grid.occupancy
    labels = connected_parts(occupancy)
    assert labels is not None and labels.max() == 2  # the gap stays open at this resolution
    far = int(labels[np.flatnonzero(occupancy.reshape(-1))[0]])  # the part at −x, away from the light
    in_far = labels == far
    seed_part = labels[result.seeds.voxel_index]
    assert np.count_nonzero(seed_part == far) > 0  # its top is lit: it is reached, so its light shows
    old = np.exp(-_depth(result, follow_medium=False)).reshape(3, -1)
    # Its own seeds' light alone: the old straight sum with the lit part's seeds taken out.
    own = np.exp(-_depth(result, flux_scale=(seed_part == far).astype(float), follow_medium=False)).reshape(3, -1)
    assert np.all(old[:, in_far].mean(axis=1) > 1.5 * own[:, in_far].mean(axis=1))  # the straight sum crossed the air
    monkeypatch.setattr(between_parts, "EXCHANGE_PASSES", 0)  # nothing crosses the air: the far part's own light, exactly
    np.testing.assert_allclose(np.exp(-_depth(result)).reshape(3, -1)[:, in_far], own[:, in_far], rtol=1e-9)
    monkeypatch.setattr(between_parts, "EXCHANGE_PASSES", 1)  # what leaves the lit part's face enters the far one's
    crossed = np.exp(-_depth(result)).reshape(3, -1)[:, in_far] - own[:, in_far]
    assert np.all(crossed >= -1e-12) and np.all(crossed.mean(axis=1) > 0.3 * own[:, in_far].mean(axis=1))
