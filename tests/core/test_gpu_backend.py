"""The gpu backend: its numba-cuda kernels, run on numba-cuda's simulator, against scipy and the numba stages.

The root conftest.py turns the simulator on (``NUMBA_ENABLE_CUDASIM=1``)
unless the variable is set already, so every test here runs the real kernels
without a GPU, as Python, one thread at a time: tiny grids and meshes only.
On a GPU (``NUMBA_ENABLE_CUDASIM=0``, as scripts/device-check-gpu.sh runs
them) the same tests run the compiled kernels, and the ones marked
``needs_cuda`` run too; under the simulator those skip.
"""

from __future__ import annotations

import os
import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest

from sss_core.backends.gpu.device import SIMULATOR_VARIABLE, cuda_device_count, resolve_backend, simulated
from sss_core.errors import SSSInputError
from sss_core.geometry.mesh import scale_to_mm
from sss_core.geometry.models import load_box, load_sphere
from sss_core.lighting.light import Light
from sss_core.pipeline import Pipeline
from sss_core.settings import SceneSettings
from sss_core.solver.graph import scipy_graph

from ..refusals import assert_one_sentence_refusal

pytest.importorskip("numba_cuda", reason="the gpu extra (numba-cuda) is not installed")

from sss_core.backends.gpu.geometry import (  # noqa: E402
    seeds_on_device,
    shadow_map_on_device,
    vertex_radiance_on_device,
    voxelize_on_device,
)
from sss_core.backends.gpu.memory import check_device_memory, device_memory_bytes  # noqa: E402
from sss_core.backends.gpu.solver import ALGORITHM, prepare_device_medium, solve_on_device  # noqa: E402

needs_device = pytest.mark.skipif(not (simulated() or cuda_device_count() > 0),
                                  reason="neither a CUDA device nor numba-cuda's simulator")
needs_cuda = pytest.mark.skipif(cuda_device_count() == 0, reason="no CUDA device: the GPU-only checks need one")
pytestmark = needs_device


def _scipy_depth(occupancy, kappa, h, seeds, depth, neighbourhood):  # type: ignore[no-untyped-def]
    from scipy.sparse.csgraph import dijkstra

    out = []
    for channel in range(kappa.shape[-1]):
        matrix, nodes = scipy_graph(occupancy, kappa, h, seeds, depth[:, channel], neighbourhood=neighbourhood,
                                    channel=channel)
        full = np.full(occupancy.size, np.inf)
        full[nodes] = dijkstra(matrix, indices=matrix.shape[0] - 1)[:-1] - 1.0
        out.append(full)
    return np.stack(out)


def _assert_equal_depth(mine, reference):  # type: ignore[no-untyped-def]
    assert np.array_equal(np.isfinite(mine), np.isfinite(reference))
    finite = np.isfinite(reference)
    assert finite.sum() > 10
    rel = np.abs(mine[finite] - reference[finite]) / np.maximum(np.abs(reference[finite]), 1e-12)
    assert rel.max() <= 1e-9


def _assert_paths_consistent(paths, seeds):  # type: ignore[no-untyped-def]
    """Every reached non-seed voxel's predecessor is a reached voxel with a smaller D; only seeds have none."""
    depth = paths.depth_by_channel.reshape(paths.depth_by_channel.shape[0], -1)
    pred = paths.predecessor_by_channel.reshape(depth.shape)
    for channel in range(depth.shape[0]):
        reached = np.flatnonzero(np.isfinite(depth[channel]))
        linked = reached[pred[channel, reached] >= 0]
        assert np.all(depth[channel, pred[channel, linked]] <= depth[channel, linked])
        assert set(reached[pred[channel, reached] < 0]) <= set(seeds.tolist())


@pytest.mark.slow  # the simulator: about a millisecond per CUDA thread
@pytest.mark.parametrize("neighbourhood", [6, 290])
def test_the_cuda_solver_equals_scipy_on_random_heterogeneous_grids(neighbourhood):
    rng = np.random.default_rng(neighbourhood)
    shape = (10, 6, 6)  # more than one brick along x, under the simulator's bricks of 4 and a GPU's of 8
    occupancy = np.zeros(shape, dtype=bool)
    occupancy[1:-1, 1:-1, 1:-1] = rng.random((8, 4, 4)) < 0.8  # holes, so the 290 stencil's crossed-voxel rule bites
    kappa = rng.uniform(0.05, 3.0, (*shape, 3))
    seeds = rng.choice(np.flatnonzero(occupancy), 3, replace=False)
    depth = rng.uniform(0.0, 1.0, (3, 3))
    paths = solve_on_device(prepare_device_medium(occupancy, kappa, 0.7, neighbourhood=neighbourhood), seeds, depth)
    assert paths.algorithm == ALGORITHM and paths.rounds >= 2
    _assert_equal_depth(paths.depth_by_channel.reshape(3, -1),
                        _scipy_depth(occupancy, kappa, 0.7, seeds, depth, neighbourhood))
    _assert_paths_consistent(paths, seeds)


def test_the_cuda_solver_equals_scipy_with_a_uniform_kappa_and_zero_cost_edges():
    occupancy = np.zeros((9, 6, 6), dtype=bool)
    occupancy[1:-1, 1:-1, 1:-1] = True
    seeds = np.array([np.ravel_multi_index((1, 2, 2), occupancy.shape), np.ravel_multi_index((7, 4, 3), occupancy.shape)])
    depth = np.array([[0.3, 0.0, 1.0], [0.0, 2.0, 0.5]])
    paths = solve_on_device(prepare_device_medium(occupancy, np.array([0.4, 1.5, 0.0]), 0.5), seeds, depth)
    field = np.broadcast_to(np.array([0.4, 1.5, 0.0]), (*occupancy.shape, 3)) * occupancy[..., None]
    reference = _scipy_depth(occupancy, field, 0.5, seeds, depth, 26)
    _assert_equal_depth(paths.depth_by_channel[:2].reshape(2, -1), reference[:2])
    # κ = 0: every voxel connected to a seed gets the smallest seed depth of its component (scipy drops zero edges)
    assert np.all(paths.depth_by_channel[2][occupancy] == 0.5)


def test_the_device_solver_refuses_bad_grids_and_seeds_in_one_sentence():
    occupancy = np.zeros((6, 6, 6), dtype=bool)
    occupancy[1:5, 1:5, 1:5] = True
    with pytest.raises(SSSInputError, match="empty outer layer"):
        prepare_device_medium(np.ones((4, 4, 4), dtype=bool), np.ones(3), 1.0)
    with pytest.raises(SSSInputError, match="finite and non-negative"):
        prepare_device_medium(occupancy, np.array([1.0, -1.0, 1.0]), 1.0)
    with pytest.raises(SSSInputError, match="does not match the grid"):
        prepare_device_medium(occupancy, np.ones((5, 6, 6, 3)), 1.0)
    medium = prepare_device_medium(occupancy, np.ones(3), 1.0)
    with pytest.raises(SSSInputError, match="empty voxel"):
        solve_on_device(medium, np.array([0]), np.zeros(1))
    with pytest.raises(SSSInputError, match="must be finite"):
        solve_on_device(medium, np.array([np.ravel_multi_index((2, 2, 2), occupancy.shape)]), np.array([np.inf]))
    with pytest.raises(SSSInputError, match="sweeps_per_side must be a whole number of at least 1; got 0"):
        solve_on_device(medium, np.array([np.ravel_multi_index((2, 2, 2), occupancy.shape)]), np.zeros(1),
                        sweeps_per_side=0)


@pytest.mark.parametrize(("mesh", "resolution"), [(load_box(), 8), (load_sphere(subdivisions=2), 11)])
def test_voxelization_on_the_device_equals_the_scan_voxelizer(mesh, resolution):
    from sss_core.geometry.voxelize import solid_voxelize

    mesh = scale_to_mm(mesh, size_mm=20.0)
    mine, reference = voxelize_on_device(mesh, resolution=resolution), solid_voxelize(mesh, resolution=resolution)
    assert mine.shape == reference.shape and np.allclose(mine.origin, reference.origin)
    assert np.array_equal(mine.device_occupancy.copy_to_host().view(bool), mine.occupancy)
    if simulated():  # the numba voxelizer's arithmetic, run as Python: the very same grid
        assert np.array_equal(mine.occupancy, reference.occupancy)
    else:  # a fused multiply-add may move a centre within ~1e-15 voxel of the surface across it
        assert np.mean(mine.occupancy != reference.occupancy) <= 1e-3


def test_the_shadow_map_and_seeds_on_the_device_are_the_cpu_stages():
    from sss_core.geometry.voxelize import solid_voxelize
    from sss_core.lighting.light import render_shadow_map
    from sss_core.lighting.seeds import seeds_from_shadow_map

    mesh = scale_to_mm(load_sphere(subdivisions=2), size_mm=20.0)
    grid = solid_voxelize(mesh, resolution=8)
    for light in (Light(direction=(-1.0, 0.3, 0.2)), Light(kind="point", position=(0.0, -40.0, 15.0))):
        mine = shadow_map_on_device(mesh, light, resolution=20)
        reference = render_shadow_map(mesh, light, resolution=20, cull_back_faces=True)
        assert reference.lit.sum() > 50
        if simulated():  # the same raster, tie rule and arithmetic, run as Python: the very same map
            np.testing.assert_array_equal(mine.data, reference.data)
            np.testing.assert_array_equal(mine.distance, reference.distance)
        else:  # a fused multiply-add may give a pixel centre on an edge to the triangle beside it
            same = np.isclose(mine.data, reference.data, rtol=1e-5, atol=1e-5, equal_nan=True).all(axis=-1)
            assert np.mean(same) >= 0.99
        on_device, on_host = seeds_on_device(grid, mine, light), seeds_from_shadow_map(grid, mine, light)
        assert len(on_device) > 10
        assert np.array_equal(on_device.voxel_index, on_host.voxel_index)
        assert np.array_equal(on_device.hits, on_host.hits)
        np.testing.assert_allclose(on_device.factor, on_host.factor, rtol=1e-12)


def test_shading_on_the_device_equals_the_cpu_shading_from_the_same_depth():
    from numba import cuda

    from sss_core.backends.gpu.solver import DeviceOpticalPaths
    from sss_core.geometry.voxelize import solid_voxelize
    from sss_core.shading.radiance import vertex_radiance, vertex_sampler

    mesh = scale_to_mm(load_sphere(subdivisions=2), size_mm=20.0)
    grid = solid_voxelize(mesh, resolution=8)
    rng = np.random.default_rng(3)
    depth = np.where(grid.occupancy, rng.uniform(0.0, 4.0, (3, *grid.shape)), np.inf)
    depth[:, grid.shape[0] // 2:] = np.inf  # half the object unreached: its vertices take the nearest reached voxel
    flat = depth.reshape(3, -1)
    paths = DeviceOpticalPaths(cuda.to_device(flat), cuda.to_device(np.full(flat.shape, -1, np.int32)), grid.shape, 0)
    rgb = np.array([1.0, 0.8, 0.5])
    sampler = vertex_sampler(grid, mesh.vertices)
    mine = vertex_radiance_on_device(grid, paths, rgb, mesh.vertices, sampler=sampler)
    np.testing.assert_allclose(mine, vertex_radiance(grid, depth, rgb, mesh.vertices, sampler=sampler),
                               rtol=1e-12, atol=1e-300)


@pytest.mark.slow  # the simulator: about a millisecond per CUDA thread
def test_the_pipeline_on_the_gpu_backend_gives_the_cpu_result_and_keeps_its_caching():
    from sss_core.solver.paths import trace_path

    # The 6-stencil: the simulator's cost is Python's per neighbour read, and the stencils are tested above.
    settings = SceneSettings(model="box", resolution=8, shadow_map_resolution=24, neighbourhood=6)
    cpu = Pipeline().update(settings)
    pipeline = Pipeline()
    gpu = pipeline.update(replace(settings, backend="gpu"))
    assert gpu.backend == "gpu" and gpu.paths.algorithm == ALGORITHM and cpu.backend == "cpu"
    assert gpu.statistics()["backend"] == "gpu"
    assert np.array_equal(gpu.grid.occupancy, cpu.grid.occupancy)
    assert np.array_equal(gpu.seeds.voxel_index, cpu.seeds.voxel_index)
    _assert_equal_depth(gpu.paths.depth_by_channel, cpu.paths.depth_by_channel)
    np.testing.assert_allclose(gpu.vertex_radiance, cpu.vertex_radiance, rtol=1e-9, atol=1e-300)
    reached = np.flatnonzero(np.isfinite(gpu.paths.depth_by_channel[0]).reshape(-1))
    deepest = int(reached[np.argmax(gpu.paths.depth_by_channel[0].reshape(-1)[reached])])
    path = trace_path(gpu.paths, deepest)
    assert len(path) > 1 and int(path[-1]) in set(gpu.seeds.voxel_index.tolist())
    moved = pipeline.update(replace(gpu.settings, light=replace(gpu.settings.light, direction=(0.0, 1.0, 0.0))))
    assert moved.recomputed == ("shadow", "seeds", "solve", "shade")
    # The spreading model's seed sum on the device, which reads D there: no copy of it comes to the host.
    spreading = pipeline.update(replace(moved.settings, radiance_model="spreading"))
    assert spreading.recomputed == ("shade",) and "depth_by_channel" not in spreading.paths.__dict__
    on_cpu = Pipeline().update(replace(moved.settings, backend="cpu", radiance_model="spreading"))
    np.testing.assert_allclose(spreading.vertex_radiance, on_cpu.vertex_radiance, rtol=1e-9, atol=1e-300)
    back = pipeline.update(settings)  # switching the backend recomputes from the grid on
    assert back.backend == "cpu" and "grid" in back.recomputed and "solve" in back.recomputed


def test_the_seed_sum_on_the_device_equals_the_numba_one():
    from sss_core.backends.gpu.seed_sum import dipole_seed_sum_on_device
    from sss_core.shading.seed_sum import dipole_seed_sum

    rng = np.random.default_rng(5)
    shape = (9, 8, 7)
    inside = np.zeros(shape, dtype=bool)
    inside[1:-1, 1:-1, 1:-1] = True
    seeds = np.sort(rng.choice(np.flatnonzero(inside), 12, replace=False))
    flux, voxels = rng.uniform(0.1, 1.0, 12), np.flatnonzero(inside)
    sigma_s, sigma_a = np.array([2.19, 2.62, 3.0]), np.array([0.0021, 0.0041, 0.0071])  # marble: every pyramid level
    mine = dipole_seed_sum_on_device(shape, 0.5, seeds, flux, voxels, sigma_s, sigma_a, A=2.0)
    reference = dipole_seed_sum(shape, 0.5, seeds, flux, voxels, sigma_s, sigma_a, A=2.0)
    assert mine.shape == (3, len(voxels)) and np.all(reference > 0)
    # The same arithmetic per value; only the atomic sums' order differs.
    np.testing.assert_allclose(mine, reference, rtol=1e-12)


def test_auto_never_picks_the_simulator():
    if cuda_device_count() > 0:
        pytest.skip("this machine has a CUDA device, so auto picks it")
    assert resolve_backend("auto") == "cpu"
    assert resolve_backend("gpu") == "gpu"  # asked for by name, the simulator runs it


def test_the_gpu_backend_without_a_gpu_is_one_sentence_and_exit_2(tmp_path):
    """In a process of its own with the simulator off, as on a user's machine with no GPU."""
    if cuda_device_count() > 0:
        pytest.skip("this machine has a CUDA device")
    out = tmp_path / "box.png"
    run = subprocess.run(
        [sys.executable, "-m", "sss_core.commands.cli", "render", "--model", "box", "--resolution", "8", "--backend", "gpu",
         "--out", str(out)],
        env=dict(os.environ, **{SIMULATOR_VARIABLE: "0"}), capture_output=True, text=True, timeout=300)
    assert run.returncode == 2, run.stderr
    message = assert_one_sentence_refusal(run.stderr, names="--backend", value="gpu")
    assert "needs an NVIDIA GPU" in message and "--backend cpu" in message
    assert not out.exists()


def test_bad_backend_names_are_refused(capsys):
    from sss_core.commands.cli import main

    with pytest.raises(SSSInputError, match="The setting backend must be one of cpu, gpu, auto; got 'cuda'"):
        SceneSettings(backend="cuda")
    assert main(["render", "--backend", "fast"]) == 2
    assert_one_sentence_refusal(capsys.readouterr().err, names="--backend", value="fast")


def test_device_memory_is_counted_and_a_grid_that_does_not_fit_is_refused():
    assert device_memory_bytes((258, 258, 258)) == 258**3 * 58
    assert device_memory_bytes((258, 258, 258), heterogeneous=True) == 258**3 * 82
    check_device_memory((258, 258, 258), resolution=256, free_and_total=(2 * 10**9, 80 * 10**9))
    with pytest.raises(SSSInputError, match=r"Resolution 512 needs about 7\.9 GB on the GPU .*; 2\.0 GB of its "
                                            r"80\.0 GB is free, so choose a lower resolution or --backend cpu\."):
        check_device_memory((514, 514, 514), resolution=512, free_and_total=(2 * 10**9, 80 * 10**9))
    check_device_memory((10, 10, 10))  # what the device (or the simulator) reports: a thousand voxels fit


@needs_cuda
def test_the_cuda_solver_equals_scipy_on_a_larger_grid():
    """On a GPU only: more bricks than blocks run at once, so blocks really race (the simulator runs them in turn)."""
    rng = np.random.default_rng(11)
    shape = (42, 40, 38)
    occupancy = np.zeros(shape, dtype=bool)
    occupancy[1:-1, 1:-1, 1:-1] = rng.random((40, 38, 36)) < 0.9
    kappa = rng.uniform(0.05, 3.0, (*shape, 3))
    seeds = rng.choice(np.flatnonzero(occupancy), 20, replace=False)
    depth = rng.uniform(0.0, 1.0, (20, 3))
    for neighbourhood in (26, 98):
        paths = solve_on_device(prepare_device_medium(occupancy, kappa, 0.3, neighbourhood=neighbourhood), seeds,
                                depth)
        _assert_equal_depth(paths.depth_by_channel.reshape(3, -1),
                            _scipy_depth(occupancy, kappa, 0.3, seeds, depth, neighbourhood))
        _assert_paths_consistent(paths, seeds)


@needs_cuda
def test_the_cuda_pipeline_gives_the_cpu_result_on_the_sphere():
    settings = SceneSettings(model="sphere", resolution=64)
    cpu, gpu = Pipeline().update(settings), Pipeline().update(replace(settings, backend="auto"))
    assert gpu.backend == "gpu"
    # A fused multiply-add on the GPU may move a voxel centre or a pixel within ~1e-15 of a surface across it.
    assert np.mean(gpu.grid.occupancy == cpu.grid.occupancy) > 0.9999
    np.testing.assert_allclose(gpu.vertex_radiance, cpu.vertex_radiance, rtol=0.02, atol=1e-6)
