"""The gpu backend: its Warp kernels, run on Warp's CPU device, against scipy and the numba stages.

Every test here runs the real kernels (``SSS_WARP_DEVICE=cpu``); the ones
marked ``cuda`` need an NVIDIA GPU and skip without one. Warp compiles each
kernel module once into ~/.cache/warp, so only a first run pays for it.
"""

from __future__ import annotations

import contextlib
import io
from dataclasses import replace

import numpy as np
import pytest

from sss_core.backends.gpu.device import DEVICE_VARIABLE, resolve_backend
from sss_core.commands.cli import main
from sss_core.errors import SSSInputError
from sss_core.pipeline import Pipeline
from sss_core.settings import SceneSettings
from sss_core.solver.graph import NEIGHBOURHOODS, scipy_graph

from ..refusals import assert_one_sentence_refusal

wp = pytest.importorskip("warp", reason="the gpu extra (warp-lang) is not installed")

from sss_core.backends.gpu.device import cuda_device_count  # noqa: E402
from sss_core.backends.gpu.geometry import seeds_on_device, shadow_map_on_device, voxelize_on_device  # noqa: E402
from sss_core.backends.gpu.memory import check_device_memory, device_memory_bytes  # noqa: E402
from sss_core.backends.gpu.solver import prepare_device_medium, solve_on_device  # noqa: E402

needs_cuda = pytest.mark.skipif(cuda_device_count() == 0, reason="no CUDA device: the GPU-only checks need one")


@pytest.fixture
def warp_cpu(monkeypatch):  # type: ignore[no-untyped-def]
    """The gpu backend's kernels on Warp's CPU device."""
    monkeypatch.setenv(DEVICE_VARIABLE, "cpu")


@pytest.fixture
def no_override(monkeypatch):  # type: ignore[no-untyped-def]
    monkeypatch.delenv(DEVICE_VARIABLE, raising=False)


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
    assert finite.any()
    rel = np.abs(mine[finite] - reference[finite]) / np.maximum(np.abs(reference[finite]), 1e-12)
    assert rel.max() <= 1e-9


def _assert_paths_consistent(paths, occupancy, seeds):  # type: ignore[no-untyped-def]
    """Every reached non-seed voxel's predecessor is a reached neighbour with a smaller D; no cycles."""
    depth = paths.depth_by_channel.reshape(paths.depth_by_channel.shape[0], -1)
    pred = paths.predecessor_by_channel.reshape(depth.shape)
    for channel in range(depth.shape[0]):
        reached = np.flatnonzero(np.isfinite(depth[channel]))
        linked = reached[pred[channel, reached] >= 0]
        assert np.all(depth[channel, pred[channel, linked]] <= depth[channel, linked])
        assert set(reached[pred[channel, reached] < 0]) <= set(seeds.tolist())


@pytest.mark.parametrize("neighbourhood", NEIGHBOURHOODS)
def test_the_warp_solver_equals_scipy_on_random_heterogeneous_grids(warp_cpu, neighbourhood):
    rng = np.random.default_rng(neighbourhood)
    shape = (13, 11, 10)  # more than one brick along x and y
    occupancy = np.zeros(shape, dtype=bool)
    occupancy[1:-1, 1:-1, 1:-1] = rng.random((11, 9, 8)) < 0.8  # holes, so the 98/290 crossed-voxel rule bites
    kappa = rng.uniform(0.05, 3.0, (*shape, 3))
    seeds = rng.choice(np.flatnonzero(occupancy), 4, replace=False)
    depth = rng.uniform(0.0, 1.0, (4, 3))
    paths = solve_on_device(prepare_device_medium(occupancy, kappa, 0.7, neighbourhood=neighbourhood), seeds, depth)
    _assert_equal_depth(paths.depth_by_channel.reshape(3, -1),
                        _scipy_depth(occupancy, kappa, 0.7, seeds, depth, neighbourhood))
    _assert_paths_consistent(paths, occupancy, seeds)


def test_the_sweeps_per_round_change_the_rounds_not_the_result(warp_cpu):
    rng = np.random.default_rng(7)
    occupancy = np.zeros((20, 10, 10), dtype=bool)
    occupancy[1:-1, 1:-1, 1:-1] = True
    kappa = rng.uniform(0.2, 2.0, (*occupancy.shape, 3))
    medium = prepare_device_medium(occupancy, kappa, 0.5, neighbourhood=18)
    seeds, depth = np.array([np.ravel_multi_index((1, 5, 5), occupancy.shape)]), np.zeros((1, 3))
    one, eight = (solve_on_device(medium, seeds, depth, sweeps_per_round=n) for n in (1, 8))
    np.testing.assert_allclose(one.depth_by_channel, eight.depth_by_channel, rtol=1e-12)
    assert eight.rounds < one.rounds
    with pytest.raises(SSSInputError, match="sweeps_per_round must be a whole number of at least 1; got 0"):
        solve_on_device(medium, seeds, depth, sweeps_per_round=0)


def test_the_warp_solver_equals_scipy_with_a_uniform_kappa_and_zero_cost_edges(warp_cpu):
    occupancy = np.zeros((12, 9, 9), dtype=bool)
    occupancy[1:-1, 1:-1, 1:-1] = True
    seeds = np.array([np.ravel_multi_index((2, 4, 4), occupancy.shape), np.ravel_multi_index((9, 2, 6), occupancy.shape)])
    depth = np.array([[0.3, 0.0, 1.0], [0.0, 2.0, 0.5]])
    paths = solve_on_device(prepare_device_medium(occupancy, np.array([0.4, 1.5, 0.0]), 0.5), seeds, depth)
    field = np.broadcast_to(np.array([0.4, 1.5, 0.0]), (*occupancy.shape, 3)) * occupancy[..., None]
    reference = _scipy_depth(occupancy, field, 0.5, seeds, depth, 26)
    _assert_equal_depth(paths.depth_by_channel[:2].reshape(2, -1), reference[:2])
    # κ = 0: every voxel connected to a seed gets the smallest seed depth of its component (scipy drops zero edges)
    assert np.all(paths.depth_by_channel[2][occupancy] == 0.5)


def test_the_warp_solver_equals_scipy_on_the_bunny(warp_cpu, bunny_result):
    grid, seeds = bunny_result.grid, bunny_result.seeds
    kappa = bunny_result.kappa
    paths = solve_on_device(prepare_device_medium(grid.occupancy, kappa, grid.voxel_size), seeds.voxel_index,
                            seeds.initial_depth)
    reference = _scipy_depth(grid.occupancy, kappa, grid.voxel_size, seeds.voxel_index,
                             np.repeat(seeds.initial_depth[:, None], 3, axis=1), 26)
    _assert_equal_depth(paths.depth_by_channel.reshape(3, -1), reference)
    _assert_paths_consistent(paths, grid.occupancy, seeds.voxel_index)


def test_the_device_solver_refuses_bad_grids_and_seeds_in_one_sentence(warp_cpu):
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


@pytest.mark.parametrize(("model", "resolution"), [("bunny", 24), ("box", 8), ("torus", 16)])
def test_voxelization_on_the_device_equals_the_scan_voxelizer(warp_cpu, model, resolution):
    from sss_core.geometry.mesh import check_and_repair, scale_to_mm
    from sss_core.geometry.models import load_model
    from sss_core.geometry.voxelize import solid_voxelize

    mesh = scale_to_mm(check_and_repair(load_model(model)), size_mm=50.0)
    mine, reference = voxelize_on_device(mesh, resolution=resolution), solid_voxelize(mesh, resolution=resolution)
    assert mine.shape == reference.shape and np.allclose(mine.origin, reference.origin)
    # The documented tolerance is voxel centres within float32 rounding of the surface; none on these models.
    assert np.array_equal(mine.occupancy, reference.occupancy)


@pytest.mark.parametrize("model", ["bunny", "torus"])
def test_the_winding_number_fallback_alone_gives_the_scan_voxelizer_s_grid(model):
    """The kernel that settles the columns whose ray crossings do not pair up, run here on every column."""
    from sss_core.backends.gpu import kernels
    from sss_core.backends.gpu.device import warp_device
    from sss_core.backends.gpu.geometry import device_mesh
    from sss_core.geometry.mesh import check_and_repair, scale_to_mm
    from sss_core.geometry.models import load_model
    from sss_core.geometry.voxelize import grid_for_mesh, solid_voxelize

    mesh = scale_to_mm(check_and_repair(load_model(model)), size_mm=50.0)
    origin, h, shape = grid_for_mesh(mesh, 20)
    device = warp_device("cpu")
    inside = wp.zeros(shape, dtype=wp.uint8, device=device)
    columns = np.argwhere(np.ones(shape[:2], dtype=bool)).astype(np.int32)
    wp.launch(kernels.voxelize_by_winding, dim=(len(columns), shape[2]), device=device,
              inputs=[device_mesh(mesh, device, winding_number=True).id, wp.array(columns, dtype=wp.vec2i, device=device),
                      wp.vec3(*origin.tolist()), float(h), inside])
    assert np.array_equal(inside.numpy().astype(bool), solid_voxelize(mesh, resolution=20).occupancy)


def test_shadow_map_and_seeds_on_the_device_match_the_cpu_stages(warp_cpu):
    from sss_core.geometry.mesh import check_and_repair, scale_to_mm
    from sss_core.geometry.models import load_model
    from sss_core.geometry.voxelize import solid_voxelize
    from sss_core.lighting.light import Light, render_shadow_map
    from sss_core.lighting.seeds import seeds_from_shadow_map

    mesh = scale_to_mm(check_and_repair(load_model("bunny")), size_mm=50.0)
    grid = solid_voxelize(mesh, resolution=24)
    for light in (Light(direction=(-1.0, 0.3, 0.2)), Light(kind="point", position=(0.0, -90.0, 30.0))):
        mine = shadow_map_on_device(mesh, light, resolution=96)
        reference = render_shadow_map(mesh, light, resolution=96, cull_back_faces=True)
        assert np.array_equal(mine.lit, reference.lit)
        lit = reference.lit
        assert np.abs(mine.position[lit] - reference.position[lit]).max() < 1e-3  # mm, float32 ray hits
        assert np.abs(mine.n_dot_l - reference.n_dot_l).max() < 1e-5
        # The seeds rule on the device is the numba one: from the same map, the same seeds.
        on_device, on_host = seeds_on_device(grid, mine, light), seeds_from_shadow_map(grid, mine, light)
        assert np.array_equal(on_device.voxel_index, on_host.voxel_index)
        assert np.array_equal(on_device.hits, on_host.hits)
        np.testing.assert_allclose(on_device.factor, on_host.factor, rtol=1e-12)
        # From the CPU's own map: the same seed voxels (a hit within rounding of a voxel face may change sides).
        cpu = seeds_from_shadow_map(grid, reference, light)
        assert np.array_equal(on_device.voxel_index, cpu.voxel_index)


def test_the_pipeline_on_the_gpu_backend_gives_the_cpu_result(warp_cpu):
    settings = SceneSettings(model="bunny", resolution=24, shadow_map_resolution=128)
    cpu = Pipeline().update(settings)
    pipeline = Pipeline()
    gpu = pipeline.update(replace(settings, backend="gpu"))
    assert gpu.backend == "gpu" and gpu.paths.algorithm == "warp-bricks" and cpu.backend == "cpu"
    assert gpu.statistics()["backend"] == "gpu"
    assert np.array_equal(gpu.grid.occupancy, cpu.grid.occupancy)
    assert np.array_equal(gpu.seeds.voxel_index, cpu.seeds.voxel_index)
    # Seeds from float32 hits: a seed's mean N·L may take one hit more or less than the float64 map gives it.
    np.testing.assert_allclose(gpu.vertex_radiance, cpu.vertex_radiance, rtol=0.02, atol=1e-6)
    moved = pipeline.update(replace(gpu.settings, light=replace(gpu.settings.light, direction=(0.0, 1.0, 0.0))))
    assert moved.recomputed == ("shadow", "seeds", "solve", "shade")
    back = pipeline.update(settings)  # switching the backend recomputes from the grid on
    assert back.backend == "cpu" and "grid" in back.recomputed and "solve" in back.recomputed


def test_auto_falls_back_to_the_cpu_without_a_gpu(no_override):
    if cuda_device_count() > 0:
        pytest.skip("this machine has a CUDA device, so auto picks it")
    assert resolve_backend("auto") == "cpu"
    result = Pipeline().update(SceneSettings(model="box", resolution=8, shadow_map_resolution=32, backend="auto"))
    assert result.backend == "cpu" and result.paths.algorithm != "warp-bricks"


def test_the_gpu_backend_without_a_gpu_is_one_sentence_and_exit_2(no_override, tmp_path):
    if cuda_device_count() > 0:
        pytest.skip("this machine has a CUDA device")
    with pytest.raises(SSSInputError, match="needs an NVIDIA GPU"):
        resolve_backend("gpu")
    stderr = io.StringIO()
    with contextlib.redirect_stderr(stderr):
        code = main(["render", "--model", "box", "--resolution", "8", "--backend", "gpu",
                     "--out", str(tmp_path / "box.png")])
    assert code == 2
    assert "--backend cpu" in assert_one_sentence_refusal(stderr.getvalue(), names="--backend", value="gpu")
    assert not (tmp_path / "box.png").exists()


def test_bad_backend_names_are_refused(warp_cpu, monkeypatch):
    with pytest.raises(SSSInputError, match="backend must be cpu, gpu or auto; got 'cuda'"):
        SceneSettings(backend="cuda")
    monkeypatch.setenv(DEVICE_VARIABLE, "tpu:7")
    with pytest.raises(SSSInputError, match="is not a Warp device"):
        resolve_backend("gpu")
    stderr = io.StringIO()
    with contextlib.redirect_stderr(stderr):
        assert main(["render", "--backend", "fast"]) == 2
    assert_one_sentence_refusal(stderr.getvalue(), names="--backend", value="fast")


def test_device_memory_is_reported_and_a_grid_that_does_not_fit_is_refused(warp_cpu):
    assert device_memory_bytes((258, 258, 258)) == 258**3 * 61
    assert device_memory_bytes((258, 258, 258), heterogeneous=True) == 258**3 * 85
    free = wp.get_device("cpu").free_memory
    side = int((free / 61) ** (1 / 3)) + 200  # a grid larger than what is free
    with pytest.raises(SSSInputError, match=r"Resolution 512 needs about .* GB on the GPU"):
        check_device_memory((side, side, side), resolution=512)


def test_bench_prints_the_backend_it_ran(warp_cpu, capsys):
    assert main(["bench", "--model", "box", "--resolution", "8", "--repeats", "1", "--no-scipy", "--backend",
                 "gpu", "--shadow-map", "32"]) == 0
    table = capsys.readouterr().out.splitlines()
    header, row = table[0].split(), table[1].split()
    assert header[1] == "backend" and row[1] == "gpu"


@needs_cuda
def test_the_cuda_solver_equals_scipy_on_the_bunny(bunny_result, no_override):
    grid, seeds = bunny_result.grid, bunny_result.seeds
    medium = prepare_device_medium(grid.occupancy, bunny_result.kappa, grid.voxel_size, neighbourhood=98)
    assert medium.device.is_cuda
    paths = solve_on_device(medium, seeds.voxel_index, seeds.initial_depth)
    reference = _scipy_depth(grid.occupancy, bunny_result.kappa, grid.voxel_size, seeds.voxel_index,
                             np.repeat(seeds.initial_depth[:, None], 3, axis=1), 98)
    _assert_equal_depth(paths.depth_by_channel.reshape(3, -1), reference)


@needs_cuda
def test_the_cuda_pipeline_gives_the_cpu_result(no_override):
    settings = SceneSettings(model="bunny", resolution=64)
    cpu, gpu = Pipeline().update(settings), Pipeline().update(replace(settings, backend="auto"))
    assert gpu.backend == "gpu"
    assert np.array_equal(gpu.grid.occupancy, cpu.grid.occupancy)
    np.testing.assert_allclose(gpu.vertex_radiance, cpu.vertex_radiance, rtol=0.02, atol=1e-6)



def test_a_gpu_result_converts_at_the_boundary_exports_paths_and_the_spreading_model(warp_cpu, tmp_path):
    import pyvista as pv

    from sss_core.solver.paths import trace_path

    fields = {}
    for backend in ("cpu", "gpu"):
        assert main(["render", "--model", "sphere", "--resolution", "16", "--shadow-map", "64", "--backend", backend,
                     "--fields", str(tmp_path / f"{backend}.vti"), "--json", str(tmp_path / f"{backend}.json")]) == 0
        fields[backend] = np.asarray(pv.read(tmp_path / f"{backend}.vti").point_data["optical_depth"])
        assert f'"backend": "{backend}"' in (tmp_path / f"{backend}.json").read_text()
    finite = np.isfinite(fields["cpu"])
    assert finite.any() and np.array_equal(finite, np.isfinite(fields["gpu"]))
    # Not 1e-9: a few seeds take one float32 hit more or less than from the CPU's map (see the pipeline test).
    np.testing.assert_allclose(fields["gpu"][finite], fields["cpu"][finite], rtol=1e-3)
    settings = SceneSettings(model="sphere", resolution=16, shadow_map_resolution=64, backend="gpu")
    gpu = Pipeline().update(settings)
    reached = np.flatnonzero(np.isfinite(gpu.paths.depth_by_channel[0]).reshape(-1))
    deepest = int(reached[np.argmax(gpu.paths.depth_by_channel[0].reshape(-1)[reached])])
    path = trace_path(gpu.paths, deepest)
    assert len(path) > 1 and int(path[-1]) in set(gpu.seeds.voxel_index.tolist())
    spreading = Pipeline().update(replace(settings, radiance_model="spreading"))
    on_cpu = Pipeline().update(replace(settings, backend="cpu", radiance_model="spreading"))
    # The seed sum reads every seed's hits, which the two shadow maps bin a little differently at the lit
    # region's edge: within 2 % almost everywhere, 7 % at worst (measured).
    ratio = spreading.vertex_radiance / np.maximum(on_cpu.vertex_radiance, 1e-12)
    assert np.mean(np.abs(ratio - 1.0) < 0.02) > 0.98 and np.all(np.abs(ratio - 1.0) < 0.1)


def test_the_kernels_compile_for_an_h100_with_nvrtc_even_without_a_gpu():
    """CUDA code generation is checked here too: Warp compiles the module to PTX for sm_90 without a driver.

    Into the tests' cache folder, where Warp finds the PTX of unchanged kernels again (10 s the first time).
    """
    import os
    from pathlib import Path

    from sss_core.backends.gpu import kernels
    from sss_core.backends.gpu.device import warp_module

    warp_module()
    if 90 not in wp.get_cuda_supported_archs():
        pytest.skip("this Warp build has no NVRTC for sm_90, so it cannot compile CUDA code here")
    folder = Path(os.environ["SSS_CACHE_DIR"]) / "warp-ptx"
    artifacts = wp.compile_aot_module(kernels, arch=90, module_dir=folder, use_ptx=True)
    assert len(artifacts) == 1 and artifacts[0].suffix == ".ptx"
    assert ".entry" in artifacts[0].read_text()  # the kernels' PTX entry points


def test_shading_on_the_device_equals_the_cpu_shading_from_the_same_depth(bunny_result):
    from sss_core.backends.gpu.geometry import vertex_radiance_on_device
    from sss_core.backends.gpu.solver import DeviceOpticalPaths

    depth = bunny_result.paths.depth_by_channel
    flat = depth.reshape(depth.shape[0], -1)
    on_device = DeviceOpticalPaths(wp.array(flat, dtype=wp.float64, device="cpu"),
                                   wp.array(np.full(flat.shape, -1, np.int32), dtype=wp.int32, device="cpu"),
                                   bunny_result.grid.shape, 0)
    light = bunny_result.settings.light
    mine = vertex_radiance_on_device(bunny_result.grid, on_device, light.rgb_intensity, bunny_result.mesh.vertices)
    np.testing.assert_allclose(mine, bunny_result.vertex_radiance, rtol=1e-12, atol=1e-300)
