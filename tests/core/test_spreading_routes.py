"""Inside one part the spreading model's light goes round a bend through the medium, not across the part's air.

Tiny scenes: the ``ushape`` at R=24 on 5 mm (its arms 0.7 mm apart: 3.4
voxels, 4 columns of air), lit from +x and above, so that the arm at +x takes
most of the light; the sphere, where every route runs along its line.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from scipy import sparse
from scipy.sparse.csgraph import dijkstra

from sss_core.lighting.light import Light
from sss_core.pipeline import run_scene
from sss_core.settings import SceneSettings
from sss_core.shading import between_parts, routes
from sss_core.shading.seed_sum import dipole_seed_sum
from sss_core.shading.spreading import seed_flux, spreading_depth, surface_shell

SIDE = Light(direction=(0.906, 0.0, 0.423))  # from +x, 25° up: the suite's "side" light
MARBLE = (np.array([2.19, 2.62, 3.00]), np.array([0.0021, 0.0041, 0.0071]))


def _scene(model: str, resolution: int, **settings: Any) -> Any:
    return run_scene(SceneSettings(model=model, resolution=resolution, light=SIDE, **settings))


def _depth(result: Any) -> np.ndarray:
    flux = seed_flux(result.shadow_map, result.settings.light, result.seeds.hits)
    return spreading_depth(result.paths, result.seeds.voxel_index, result.seeds.initial_depth, result.material,
                           eta=1.0, seed_flux=flux, voxel_size=result.grid.voxel_size,
                           voxels=surface_shell(result.grid.occupancy))


def test_every_cluster_s_route_is_the_shortest_path_scipy_finds_on_the_coarse_cells() -> None:
    occupancy = np.zeros((30, 8, 30), bool)  # a U of coarse cells (f = 2): two arms and a base
    occupancy[2:12, 1:7, 2:28] = occupancy[18:28, 1:7, 2:28] = occupancy[2:28, 1:7, 2:8] = True
    grid = routes.route_grid(occupancy)
    assert grid.factor == 2
    n = len(grid.where)
    rows, cols, lengths = [], [], []
    for step, length in zip(routes._STEPS, routes._LENGTHS, strict=True):
        other = grid.where + step
        inside = np.all((other >= 0) & (other < grid.cell_id.shape), axis=1)
        target = np.full(n, -1)
        target[inside] = grid.cell_id[tuple(other[inside].T)]
        rows += list(np.flatnonzero(target >= 0))
        cols += list(target[target >= 0])
        lengths += [length] * int(np.count_nonzero(target >= 0))
    graph = sparse.csr_matrix((lengths, (rows, cols)), shape=(n, n))
    inner_top = grid.cell_id[5, 1, 13], grid.cell_id[9, 1, 13]  # the arms' inner edges at the top, 4 cells apart
    sources = np.append(np.random.default_rng(7).choice(n, 12, replace=False), inner_top[0]).astype(np.int64)
    start = np.array([0, 3, 7, 12, 13])
    found = routes.cluster_routes(grid.cell_id, grid.where, start, sources)
    for c in range(4):
        expected = dijkstra(graph, indices=sources[start[c]:start[c + 1]], min_only=True)
        np.testing.assert_allclose(found[c], expected, rtol=1e-6)
    assert found[3, inner_top[1]] > 5 * 4.0  # round the bend, not the 4 cells across the air


def test_on_a_sphere_no_route_is_longer_than_its_line_and_nothing_changes(monkeypatch: pytest.MonkeyPatch) -> None:
    result = _scene("sphere", 24)
    flux = seed_flux(result.shadow_map, result.settings.light, result.seeds.hits)
    occupancy = result.grid.occupancy
    assert routes.route_correction(routes.route_grid(occupancy), result.grid.voxel_size, result.seeds.voxel_index,
                                   flux, np.flatnonzero(occupancy), *MARBLE) is None
    new = _depth(result)
    monkeypatch.setattr(between_parts, "route_correction", lambda *args, **kwargs: None)
    np.testing.assert_array_equal(new, _depth(result))


def test_the_lit_arm_s_light_reaches_the_far_arm_s_inner_face_round_the_bend_not_across_the_air() -> None:
    result = _scene("ushape", 24, size_mm=5.0)
    occupancy = result.grid.occupancy
    shape = occupancy.shape
    top = occupancy[:, shape[1] // 2, shape[2] - 3]
    air = np.flatnonzero(~top[1:-1]) + 1
    air = air[(air > 2) & (air < shape[0] - 3)]  # the columns between the arms
    assert len(air) == 4
    base_top = int(np.flatnonzero(occupancy[air[0], shape[1] // 2, :]).max())
    shell = surface_shell(occupancy)
    x, _, z = np.unravel_index(shell, shape)
    inner = shell[(x == air.min() - 1) & (z > base_top + 2)]  # the far arm's face towards the air, above the base
    seed_x = np.unravel_index(result.seeds.voxel_index, shape)[0]
    lit_arm = seed_x > air.max()
    seeds = result.seeds.voxel_index[lit_arm]
    flux = seed_flux(result.shadow_map, result.settings.light, result.seeds.hits)[lit_arm]
    assert len(inner) > 100 and len(seeds) > 300
    h = result.grid.voxel_size
    straight = dipole_seed_sum(shape, h, seeds, flux, inner, *MARBLE)
    found = routes.route_correction(routes.route_grid(occupancy), h, seeds, flux, inner, *MARBLE)
    assert found is not None
    change, brought, _ = found
    routed = np.maximum(straight + change, brought)
    # Measured 0.49-0.53 of the straight sum's light (the channels); the rest went straight across the air.
    assert np.all(routed.sum(axis=1) < 0.6 * straight.sum(axis=1))
    assert np.all(routed <= straight)


def test_what_the_routes_took_from_the_far_arm_comes_back_across_the_air_face_to_face(
        monkeypatch: pytest.MonkeyPatch) -> None:
    result = _scene("ushape", 24, size_mm=5.0)
    shape = result.grid.occupancy.shape
    crossed = np.exp(-_depth(result)).reshape(3, -1)
    monkeypatch.setattr(between_parts, "CUT_LOSS", 2.0)  # no voxel loses that much: nothing crosses the air
    routed = np.exp(-_depth(result)).reshape(3, -1)
    monkeypatch.setattr(between_parts, "route_correction", lambda *args, **kwargs: None)
    straight = np.exp(-_depth(result)).reshape(3, -1)
    shell = surface_shell(result.grid.occupancy)
    far = shell[np.unravel_index(shell, shape)[0] < shape[0] // 2]
    assert np.all(routed[:, far].mean(axis=1) < straight[:, far].mean(axis=1))  # the routes took light
    assert np.all(crossed[:, shell] >= routed[:, shell] * (1 - 1e-12))  # what crosses only adds
    assert np.all(crossed[:, far].mean(axis=1) > routed[:, far].mean(axis=1) * 1.02)
