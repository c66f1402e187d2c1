"""The voxel diffusion plugin: finite volumes against the analytic slab, the tet method on a sphere, the method's faults.

The slab tests use a column of voxels one voxel wide whose side faces have
zero flux (``robin_axes=(2,)``: a mirror plane), so the column is exactly a
piece of an infinitely wide slab and the 1-D solution
(:func:`plugins.voxel_diffusion.analytic.layered_slab_fluence`) is the exact
answer; the partial-current condition is on the lit face z = 0 and the far
face z = d, and the light is a plane source at depth 1/σt'.
"""

from __future__ import annotations

import doctest
import json
import math
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import plugins.voxel_diffusion.analytic as analytic
import plugins.voxel_diffusion.fvm as fvm
import plugins.voxel_diffusion.solver as solver
import plugins.voxel_diffusion.sources as sources
from plugins.tet_diffusion import TetDiffusionMethod
from plugins.tet_diffusion.fem import slab_fluence
from plugins.voxel_diffusion import VoxelDiffusionMethod
from plugins.voxel_diffusion.analytic import layered_slab_fluence
from plugins.voxel_diffusion.bench import main as bench_main
from plugins.voxel_diffusion.fvm import assemble, check_occupancy, exitance
from plugins.voxel_diffusion.solver import solve
from plugins.voxel_diffusion.sources import deposit
from sss_core.errors import SSSInputError
from sss_core.geometry.camera import Camera
from sss_core.geometry.voxelize import VoxelGrid
from sss_core.lighting.light import Light
from sss_core.medium.material import PRESETS
from sss_core.medium.optics import boundary_coefficient_a, diffuse_fresnel_reflectance
from sss_core.pipeline import Pipeline
from sss_core.plugins import ComparisonMethod
from sss_core.result import SceneResult
from sss_core.settings import SceneSettings

THICKNESS = 2.0  # mm
SIGMA_S_PRIME, SIGMA_A = 1.0, 0.1  # mm^-1, as the tet method's slab: transport length 1.74 mm
FAST_MESH = {"target_faces": 600, "edge_length_fac": 0.1, "volume": False}


def _column_slab(layers: list[tuple[float, float, float]], cells: int, *, eta: float = 1.0,
                 source_depth: float | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """FV fluence at the cell centres, their depths, the exitance of both faces, and the source depth."""
    thickness = sum(t for t, _, _ in layers)
    h = thickness / cells
    centres = (np.arange(cells) + 0.5) * h
    interfaces = np.cumsum([t for t, _, _ in layers])
    layer = np.minimum(np.searchsorted(interfaces, centres), len(layers) - 1)
    scattering = np.array([layers[k][1] for k in layer])
    absorption = np.array([layers[k][2] for k in layer])
    occupancy = np.ones((1, 1, cells), dtype=bool)
    system = assemble(occupancy, scattering, absorption, voxel_size=h, eta=eta, robin_axes=(2,))
    depth = 1.0 / (layers[0][1] + layers[0][2]) if source_depth is None else source_depth
    # One W/mm² over the column's h² cross-section, at the source depth.
    source = deposit(occupancy, origin=np.array([0.0, 0.0, 0.5 * h]), voxel_size=h,
                     points=np.array([[0.0, 0.0, depth]]), power=np.array([[h * h]]))
    phi, _ = solve(system, source, tolerance=1e-12)
    return phi[:, 0], centres, exitance(system, phi)[:, 0], depth


@pytest.mark.parametrize("eta", [1.0, 1.4])
def test_the_slab_matches_the_analytic_1d_solution(eta: float) -> None:
    # 16 cells through 2 mm: h = 0.125 mm. Tolerance: 0.5 % of the peak fluence, and of each face's exitance.
    phi, z, leaving, depth = _column_slab([(THICKNESS, SIGMA_S_PRIME, SIGMA_A)], 16, eta=eta)
    exact = layered_slab_fluence(z, layers=[(THICKNESS, SIGMA_S_PRIME, SIGMA_A)], source_depth=depth, eta=eta)
    assert np.abs(phi - exact).max() < 0.005 * exact.max()
    faces = layered_slab_fluence(np.array([0.0, THICKNESS]), layers=[(THICKNESS, SIGMA_S_PRIME, SIGMA_A)],
                                 source_depth=depth, eta=eta) / (2.0 * boundary_coefficient_a(eta))
    np.testing.assert_allclose(leaving, faces, rtol=0.005)


def test_a_two_material_slab_matches_the_analytic_layered_solution() -> None:
    # Heterogeneous coefficients: a thin-scattering, weakly absorbing top millimetre over a dense, absorbing one.
    # D jumps by a factor 3 at the interface, which lies on a cell face, where the harmonic mean is exact.
    layers = [(1.0, 1.0, 0.05), (1.0, 3.0, 0.3)]
    phi, z, leaving, depth = _column_slab(layers, 32)
    exact = layered_slab_fluence(z, layers=layers, source_depth=depth)
    assert np.abs(phi - exact).max() < 0.005 * exact.max()
    faces = layered_slab_fluence(np.array([0.0, 2.0]), layers=layers, source_depth=depth) / 2.0
    np.testing.assert_allclose(leaving, faces, rtol=0.01)
    # The layers matter: the same slab all of the top material lets far more light through.
    homogeneous = layered_slab_fluence(np.array([2.0]), layers=[(2.0, 1.0, 0.05)], source_depth=depth)[0] / 2.0
    assert leaving[1] < 0.5 * homogeneous


def test_the_analytic_slab_meets_its_conditions_and_the_tet_methods_slab() -> None:
    eta, depth, d = 1.4, 0.7, THICKNESS
    diffusion = 1.0 / (3.0 * (SIGMA_S_PRIME + SIGMA_A))
    a = boundary_coefficient_a(eta)
    layers = [(d, SIGMA_S_PRIME, SIGMA_A)]
    phi = lambda z: float(layered_slab_fluence(z, layers=layers, source_depth=depth, eta=eta))  # noqa: E731
    step = 1e-6
    slope = lambda z: (phi(z + step) - phi(z - step)) / (2 * step)  # noqa: E731
    assert phi(0.0) - 2 * a * diffusion * (phi(step) - phi(0.0)) / step == pytest.approx(0.0, abs=1e-4)
    assert phi(d) + 2 * a * diffusion * (phi(d) - phi(d - step)) / step == pytest.approx(0.0, abs=1e-4)
    # The current jumps by the source at its depth; φ is continuous there.
    assert diffusion * (slope(depth - 1e-4) - slope(depth + 1e-4)) == pytest.approx(1.0, rel=1e-3)
    # As the source rises to the face it becomes the tet method's boundary flux (1 - F_dr) A S / 2.
    z = np.linspace(0.0, d, 7)
    near_face = layered_slab_fluence(z, layers=layers, source_depth=1e-9, eta=eta)
    flux = (1.0 - diffuse_fresnel_reflectance(eta)) * a / 2.0
    np.testing.assert_allclose(near_face, slab_fluence(z, thickness=d, sigma_s_prime=SIGMA_S_PRIME,
                                                       sigma_a=SIGMA_A, flux=flux, eta=eta), rtol=1e-6)


def test_the_module_examples() -> None:
    for module in (fvm, sources, solver, analytic):
        failures, tried = doctest.testmod(module, optionflags=doctest.NORMALIZE_WHITESPACE)
        assert tried > 0 and failures == 0, module.__name__


def test_sources_keep_their_power_even_off_the_grid() -> None:
    occupancy = np.zeros((6, 6, 6), dtype=bool)
    occupancy[1:5, 1:5, 1:5] = True
    rng = np.random.default_rng(2)
    points = rng.uniform(-2.0, 8.0, (40, 3))  # many outside the object and the grid: they go to the nearest voxel
    power = rng.uniform(0.0, 1.0, (40, 3))
    source = deposit(occupancy, origin=np.zeros(3), voxel_size=1.0, points=points, power=power)
    assert source.shape == (64, 3) and np.all(source >= 0)
    np.testing.assert_allclose(source.sum(axis=0), power.sum(axis=0))


def test_the_two_solvers_agree() -> None:
    occupancy = np.zeros((10, 10, 10), dtype=bool)
    occupancy[1:9, 1:9, 1:9] = True
    n = int(occupancy.sum())
    rng = np.random.default_rng(0)
    system = assemble(occupancy, rng.uniform(0.5, 3.0, (n, 3)), rng.uniform(0.0, 0.2, (n, 3)), voxel_size=0.5)
    source = rng.uniform(0.0, 1.0, (n, 3))
    amg, amg_iterations = solve(system, source, solver="amg", tolerance=1e-10)
    jacobi, _ = solve(system, source, solver="cg", tolerance=1e-10)
    np.testing.assert_allclose(amg, jacobi, rtol=1e-6)
    warm, warm_iterations = solve(system, source, tolerance=1e-10, initial=amg)
    assert sum(warm_iterations) < sum(amg_iterations)


@pytest.fixture(scope="module")
def sphere_scene() -> SceneResult:
    from sss_core.lighting.light import Light

    # Lit from the left (-x): the tests read the lit side at x < -0.9.
    return Pipeline().update(SceneSettings(model="sphere", size_mm=20, resolution=24, shadow_map_resolution=128,
                                           light=Light(direction=(-1.0, 0.0, 0.0))))


def test_the_staircase_leaks_through_the_spheres_true_area(sphere_scene: SceneResult) -> None:
    grid = sphere_scene.grid
    n = grid.n_occupied
    corrected = assemble(grid.occupancy, np.full(n, 1.0), np.zeros(n), voxel_size=grid.voxel_size)
    staircase = assemble(grid.occupancy, np.full(n, 1.0), np.zeros(n), voxel_size=grid.voxel_size,
                         area_correction=False)
    area = 4.0 * math.pi * 10.0**2
    assert corrected.open_area.sum() == pytest.approx(area, rel=0.05)
    assert staircase.open_area.sum() > 1.3 * area  # ‖n‖₁ averages 1.5 over a sphere


def test_the_method_against_the_tet_method_on_a_lit_sphere(sphere_scene: SceneResult) -> None:
    method = VoxelDiffusionMethod()
    assert isinstance(method, ComparisonMethod)
    seen: list[float] = []
    estimate = method.estimate(sphere_scene, progress=lambda f, m: seen.append(f))
    assert seen == sorted(seen) and seen[0] == 0.0 and seen[-1] == 1.0
    voxel = estimate.vertex_radiance
    assert voxel.shape == sphere_scene.vertex_radiance.shape and np.all(np.isfinite(voxel)) and np.all(voxel >= 0)
    tet = TetDiffusionMethod().estimate(sphere_scene, options=FAST_MESH).vertex_radiance
    # Stated tolerance at R = 24 (h = 0.83 mm, twice marble's mean free path): per channel the correlation of
    # log exitance at least 0.9, the lit cap within 5 %, the total within 5 %, and the median relative
    # difference over the vertices under 0.3 in red and green (measured 0.17, 0.23; blue 0.28). fTetWild's
    # mesh is not the same on every run (its threads): the correlation measured 0.986 / 0.978 / 0.958 with one
    # cached mesh and 0.94 in green with a fresh one, so the bound is 0.9, still far from unrelated fields.
    for channel in range(3):
        correlation = np.corrcoef(np.log(voxel[:, channel] + 1e-9), np.log(tet[:, channel] + 1e-9))[0, 1]
        assert correlation > 0.9, channel
    x = sphere_scene.mesh.vertices[:, 0] / 10.0
    np.testing.assert_allclose(voxel[x < -0.9].mean(axis=0), tet[x < -0.9].mean(axis=0), rtol=0.05)
    np.testing.assert_allclose(voxel.sum(axis=0), tet.sum(axis=0), rtol=0.05)
    relative = np.abs(voxel - tet) / np.maximum(tet, 1e-12)
    assert np.all(np.median(relative[:, :2], axis=0) < 0.3)
    # Red travels furthest in marble, so the far side is redder than it is blue, in both.
    far = voxel[x > 0.9].mean(axis=0)
    assert far[0] > far[2] and far[0] < 0.05 * voxel[x < -0.9, 0].mean()


def test_every_watt_that_enters_leaves_or_is_absorbed(sphere_scene: SceneResult) -> None:
    estimate = VoxelDiffusionMethod().estimate(sphere_scene, options={"tolerance": 1e-8})
    info = estimate.info
    entering = np.array(info["entering_power_w"])
    assert entering[0] == pytest.approx(math.pi * 10.0**2, rel=0.02)  # the light through the silhouette
    np.testing.assert_allclose(np.add(info["exitant_power_w"], info["absorbed_power_w"]), entering, rtol=1e-5)
    volume = estimate.volume_radiance
    assert volume is not None and not volume[~sphere_scene.grid.occupancy].any()
    assert np.all(volume[sphere_scene.grid.occupancy] > 0)


def test_the_matrices_are_kept_while_only_the_light_moves() -> None:
    pipeline = Pipeline()
    settings = SceneSettings(model="sphere", size_mm=20, resolution=16, shadow_map_resolution=64)
    method = VoxelDiffusionMethod()
    first = method.estimate(pipeline.update(settings))
    moved_scene = pipeline.update(replace(settings, light=Light(direction=(-1.0, 0.5, 0.2))))
    moved = method.estimate(moved_scene, options={"tolerance": 1e-8})
    assert not first.info["matrix_reused"] and moved.info["matrix_reused"]
    fresh = VoxelDiffusionMethod().estimate(moved_scene, options={"tolerance": 1e-8})
    assert not fresh.info["matrix_reused"]
    np.testing.assert_allclose(moved.vertex_radiance, fresh.vertex_radiance, rtol=1e-5, atol=1e-12)
    assert not np.allclose(moved.vertex_radiance, first.vertex_radiance, rtol=0.1)
    # A new material (or a new mesh: a deforming object's next frame) assembles afresh.
    ketchup = method.estimate(pipeline.update(replace(settings, material="ketchup")))
    assert not ketchup.info["matrix_reused"]
    blobs = method.estimate(pipeline.update(replace(settings, model="blobs")))
    assert not blobs.info["matrix_reused"] and np.all(np.isfinite(blobs.vertex_radiance))


def test_a_heterogeneous_material_is_read_per_voxel() -> None:
    settings = SceneSettings(model="sphere", size_mm=20, resolution=16, shadow_map_resolution=64,
                             light=Light(direction=(0.0, 0.0, 1.0)))
    pipeline = Pipeline()
    marble = VoxelDiffusionMethod().estimate(pipeline.update(settings))
    layered_scene = pipeline.update(replace(settings, material="layered:skin1+marble"))
    layered = VoxelDiffusionMethod().estimate(layered_scene)
    # Lit from +z through a skin of skin1, which absorbs blue far more than marble: the lit cap is less blue.
    top = layered_scene.mesh.vertices[:, 2] > 9.0
    assert layered.vertex_radiance[top, 2].mean() < 0.9 * marble.vertex_radiance[top, 2].mean()


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"edge": 1.0}, "Unknown voxel-diffusion options \\['edge'\\]"),
        ({"solver": "lu"}, "option solver must be one of multigrid, amg, cg; got 'lu'"),
        ({"source": "boundary"}, "option source must be one of surface, depth"),
        ({"tolerance": 0.0}, "option tolerance must be a finite number from 1e-12 to 0.01; got 0.0"),
        ({"tolerance": float("nan")}, "option tolerance must be a finite number"),
        ({"eta": 0.5}, "option eta must be a finite number from 1 to 3; got 0.5"),
        ({"eta": "glass"}, "option eta must be a number"),
        ({"volume": 1}, "option volume must be true or false"),
    ],
)
def test_bad_options_are_refused(sphere_scene: SceneResult, options: dict[str, Any], message: str) -> None:
    with pytest.raises(SSSInputError, match=message):
        VoxelDiffusionMethod().estimate(sphere_scene, options=options)


def test_an_empty_grid_is_refused_in_one_sentence(sphere_scene: SceneResult) -> None:
    empty = VoxelGrid(np.zeros((6, 6, 6), dtype=bool), np.zeros(3), 1.0)
    with pytest.raises(SSSInputError, match="has no occupied voxel, so there is nothing to diffuse light through"):
        VoxelDiffusionMethod().estimate(replace(sphere_scene, grid=empty))
    with pytest.raises(SSSInputError, match="no occupied voxel"):
        assemble(np.zeros((3, 3, 3), dtype=bool), np.zeros(0), np.zeros(0), voxel_size=1.0)
    with pytest.raises(SSSInputError, match="needs a 3-D occupancy grid"):
        check_occupancy(np.ones((4, 4), dtype=bool))


@pytest.mark.parametrize(
    ("scattering", "absorption", "voxel_size", "message"),
    [
        (0.0, 0.0, 1.0, "σs' \\+ σa > 0 in every occupied voxel"),
        (-1.0, 0.1, 1.0, "finite and non-negative"),
        (float("nan"), 0.1, 1.0, "finite and non-negative"),
        (1.0, 0.1, 0.0, "voxel size must be a positive number of mm; got 0.0"),
    ],
)
def test_bad_coefficients_are_refused(scattering: float, absorption: float, voxel_size: float, message: str) -> None:
    with pytest.raises(SSSInputError, match=message):
        assemble(np.ones((2, 2, 2), dtype=bool), np.full(8, scattering), np.full(8, absorption),
                 voxel_size=voxel_size)


def test_coefficients_of_the_wrong_length_are_refused() -> None:
    with pytest.raises(SSSInputError, match="per occupied voxel \\(8 of them\\); got shape \\(3, 1\\)"):
        assemble(np.ones((2, 2, 2), dtype=bool), np.ones(3), np.zeros(8), voxel_size=1.0)


def test_the_plugin_is_declared_as_an_entry_point() -> None:
    # Read pyproject.toml rather than the installed metadata, so the test does not depend on the installation.
    tomllib = pytest.importorskip("tomllib")  # Python 3.11+
    pyproject = tomllib.loads((Path(__file__).resolve().parents[2] / "pyproject.toml").read_text())
    declared = pyproject["project"]["entry-points"]["sss_explorer.methods"]
    module_name, _, attribute = declared["voxel-diffusion"].partition(":")
    module = __import__(module_name, fromlist=[attribute])
    assert getattr(module, attribute) is VoxelDiffusionMethod
    assert VoxelDiffusionMethod.name == "voxel-diffusion"


def test_the_benchmark_prints_its_figures(capsys: pytest.CaptureFixture[str]) -> None:
    assert bench_main(["--model", "sphere", "--resolution", "8", "--frames", "1", "--new-grids", "1", "--no-tet",
                       "--solver", "multigrid", "cg"]) == 0
    figures = json.loads(capsys.readouterr().out)
    assert figures["voxel_relight_ms"] > 0 and figures["dijkstra_solve_ms"] > 0 and "tet_ms" not in figures
    assert figures["solver"] == "multigrid" and set(figures["solvers"]) == {"multigrid", "cg"}
    assert figures["solvers"]["multigrid"]["voxel_first_frame_ms"] == figures["voxel_first_frame_ms"]
    assert len(figures["voxel_relight_iterations"]) == 1 and len(figures["voxel_relight_iterations"][0]) == 3
    assert figures["voxel_relight_over_dijkstra_solve"] == pytest.approx(
        figures["voxel_relight_ms"] / figures["dijkstra_solve_ms"])


@pytest.mark.parametrize("argv", [["--resolution", "3"], ["--frames", "0"], ["--model", "no-such-model"],
                                  ["--solver", "lu"], ["--new-grids", "0"]])
def test_the_benchmark_refuses_bad_input_in_one_sentence(argv: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    try:
        status = bench_main(argv)
    except SystemExit as stop:
        status = int(stop.code or 0)
    error = capsys.readouterr().err
    assert status == 2 and error.startswith("error: ") and len(error.strip().splitlines()) == 1


def test_a_lit_slab_shows_diffusion_theory_s_radiance_on_both_faces() -> None:
    # 60 x 60 x 15 mm of skin1 lit straight from above, seen along the normal from above and from below: the
    # 1-D slab's exitance M (source at 1/σt', as the "depth" source puts it) leaves as (2 + 3)/4 · M/π.
    # Tolerance 5 %, in red and green, at h = 0.94 mm. The finite
    # volumes need σt' h and σtr h small: blue (σtr h = 1.4) and marble at this h (σt' h = 2-3) come out
    # 10-40 % low on the lit face, the solve's error at a coarse grid, not the unit's.
    light = Light(direction=(0.0, 0.0, 1.0))
    scene = Pipeline().update(SceneSettings(model="slab", size_mm=60.0, resolution=64, material="skin1,eta=1",
                                            light=light, shadow_map_resolution=256))
    options = {"source": "depth", "single_scattering": False, "volume": False, "tolerance": 1e-8}
    vertices = scene.mesh.vertices
    thickness = float(np.ptp(vertices[:, 2]))
    sigma_s, sigma_a = np.array(PRESETS["skin1"].sigma_s_prime[:2]), np.array(PRESETS["skin1"].sigma_a[:2])
    for face, sign in (("top", 1.0), ("bottom", -1.0)):
        camera = Camera(position=(0.0, 0.0, sign * 500.0), view_up=(0.0, 1.0, 0.0))
        radiance = VoxelDiffusionMethod().estimate(scene, camera=camera, options=options).vertex_radiance
        on_face = (sign * vertices[:, 2] > thickness / 2 - 1e-6) & (np.hypot(vertices[:, 0], vertices[:, 1]) < 10.0)
        assert on_face.sum() >= 4
        depth = 0.0 if face == "top" else thickness
        leaving = np.array([layered_slab_fluence(depth, layers=[(thickness, s, a)], source_depth=1.0 / (s + a))
                            / 2.0 for s, a in zip(sigma_s, sigma_a, strict=True)]).reshape(2)
        # The far face in green is 10⁻⁵ of the light (σtr T = 10), where the grid's error is 22 %.
        rtol = [0.05, 0.05] if face == "top" else [0.05, 0.25]
        for channel in range(2):
            np.testing.assert_allclose(radiance[on_face].mean(axis=0)[channel], 1.25 * leaving[channel] / np.pi,
                                       rtol=rtol[channel], err_msg=f"{face}, channel {channel}")
