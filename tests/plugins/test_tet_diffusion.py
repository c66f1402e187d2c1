"""The tetrahedral diffusion plugin: the FEM core against the analytic slab, the source, the mesher's cache, the method.

The slab tests use a structured tetrahedral box whose four sides have the
natural (zero-flux) condition: a mirror plane, so the box is exactly a piece
of an infinitely wide slab and the 1D solution is the exact answer. The
partial-current condition is applied on the lit face z = 0 and the far face
z = d.
"""

from __future__ import annotations

import doctest
import math
import re
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import plugins.tet_diffusion.fem as fem
from plugins.tet_diffusion import TetDiffusionMethod
from plugins.tet_diffusion.fem import (
    TetMesh,
    boundary_mass,
    lumped_boundary_area,
    slab_fluence,
    solve_diffusion,
    structured_box,
)
from plugins.tet_diffusion.mesher import TetSettings, cache_key, tetrahedralize
from plugins.tet_diffusion.method import boundary_source, entering_power, material_at_tets
from sss_core.errors import SSSInputError
from sss_core.geometry.camera import default_camera
from sss_core.geometry.mesh import scale_to_mm
from sss_core.geometry.models import load_sphere
from sss_core.lighting.light import Light
from sss_core.medium.material import PRESETS
from sss_core.medium.optics import diffuse_fresnel_reflectance, fresnel_transmittance
from sss_core.pipeline import Pipeline
from sss_core.plugins import ComparisonMethod
from sss_core.result import SceneResult
from sss_core.settings import SceneSettings
from sss_core.shading.single_scattering import exit_radiance, view_cosines

from ..refusals import assert_one_sentence_refusal

THICKNESS = 2.0  # mm
SIGMA_S_PRIME, SIGMA_A = 1.0, 0.1  # mm^-1: transport length 1.74 mm, comparable to the thickness
FAST_MESH = {"target_faces": 600, "edge_length_fac": 0.1}


def _slab_error(cells_z: int, *, eta: float = 1.0) -> tuple[float, float]:
    """Max and volume-RMS error of φ relative to the analytic peak, on a slab of ``cells_z`` cells deep."""
    lateral = max(1, cells_z // 4)
    box = structured_box((0.0, 0.0, 0.0), (0.5, 0.5, THICKNESS), (lateral, lateral, cells_z))
    faces = box.boundary_faces()
    z = box.vertices[faces][:, :, 2]
    lit = faces[np.all(z == 0.0, axis=1)]
    far = faces[np.all(z == THICKNESS, axis=1)]
    flux = 0.7
    load = boundary_mass(box, lit) @ np.full(box.n_vertices, flux)
    phi = solve_diffusion(box, np.full(box.n_tets, SIGMA_S_PRIME), np.full(box.n_tets, SIGMA_A), load, eta=eta,
                          robin_faces=np.concatenate([lit, far]))[:, 0]
    exact = slab_fluence(box.vertices[:, 2], thickness=THICKNESS, sigma_s_prime=SIGMA_S_PRIME, sigma_a=SIGMA_A,
                         flux=flux, eta=eta)
    error = (phi - exact) / exact.max()
    weights = np.bincount(box.tets.ravel(), weights=np.repeat(box.volumes() / 4.0, 4), minlength=box.n_vertices)
    return float(np.abs(error).max()), float(np.sqrt(np.sum(weights * error**2) / weights.sum()))


@pytest.mark.parametrize("eta", [1.0, 1.4])
def test_the_slab_matches_the_analytic_1d_solution(eta: float) -> None:
    # 16 cells through 2 mm: h = 0.125 mm, a tenth of the transport length. Tolerance: 1 % of the peak fluence.
    max_error, _ = _slab_error(16, eta=eta)
    assert max_error < 0.01


def test_the_slab_error_falls_as_the_mesh_is_refined() -> None:
    errors = [_slab_error(n)[1] for n in (4, 8, 16)]
    assert errors[0] > errors[1] > errors[2]
    # P1 elements converge at second order in L2 on this smooth solution: at least a factor 3 per halving.
    assert errors[0] / errors[1] > 3.0 and errors[1] / errors[2] > 3.0


def test_the_analytic_slab_satisfies_its_boundary_conditions() -> None:
    d, eta = THICKNESS, 1.4
    diffusion = 1.0 / (3.0 * (SIGMA_S_PRIME + SIGMA_A))
    reflectance = diffuse_fresnel_reflectance(eta)
    a = (1.0 + reflectance) / (1.0 - reflectance)
    step = 1e-6
    phi = lambda z: float(slab_fluence(z, thickness=d, sigma_s_prime=SIGMA_S_PRIME, sigma_a=SIGMA_A, eta=eta))  # noqa: E731
    slope = lambda z: (phi(z + step) - phi(z - step)) / (2 * step)  # noqa: E731
    assert phi(0.0) - 2 * a * diffusion * slope(0.0) == pytest.approx(4.0 / (1.0 - reflectance), rel=1e-6)
    assert phi(d) + 2 * a * diffusion * slope(d) == pytest.approx(0.0, abs=1e-6)


def test_the_fem_module_examples() -> None:
    failures, tried = doctest.testmod(fem, optionflags=doctest.NORMALIZE_WHITESPACE)
    assert tried > 0 and failures == 0


def test_bad_coefficients_are_refused() -> None:
    box = structured_box((0, 0, 0), (1, 1, 1), (1, 1, 1))
    with pytest.raises(SSSInputError, match="σs' \\+ σa > 0"):
        solve_diffusion(box, np.zeros(box.n_tets), np.zeros(box.n_tets), np.zeros(box.n_vertices))
    with pytest.raises(SSSInputError, match="non-negative"):
        solve_diffusion(box, np.full(box.n_tets, -1.0), np.zeros(box.n_tets), np.zeros(box.n_vertices))


def test_the_iterative_solver_agrees_with_the_direct_one() -> None:
    box = structured_box((0, 0, 0), (2, 2, 2), (4, 4, 4))
    load = boundary_mass(box) @ np.random.default_rng(0).uniform(0, 1, box.n_vertices)
    s, a = np.full(box.n_tets, 2.0), np.full(box.n_tets, 0.05)
    direct = solve_diffusion(box, s, a, load, solver="direct")
    iterative = solve_diffusion(box, s, a, load, solver="amg")
    np.testing.assert_allclose(iterative, direct, rtol=1e-6)


def test_point_sources_keep_their_power() -> None:
    box = structured_box((0, 0, 0), (1, 1, 1), (2, 2, 2))
    rng = np.random.default_rng(3)
    points = rng.uniform(-0.2, 1.2, (50, 3))  # some outside: they snap to the nearest boundary point
    power = rng.uniform(0, 1, (50, 3))
    load = boundary_source(box, points, power)
    np.testing.assert_allclose(load.sum(axis=0), power.sum(axis=0))
    interior = lumped_boundary_area(box) == 0
    assert np.all(load[interior] == 0)


@pytest.fixture(scope="module")
def sphere_scene() -> SceneResult:
    from sss_core.lighting.light import Light

    # Lit from the left (-x): the tests read the lit side at x < -0.9.
    return Pipeline().update(SceneSettings(model="sphere", size_mm=20, resolution=24, shadow_map_resolution=128,
                                           light=Light(direction=(-1.0, 0.0, 0.0))))


def test_the_shadow_map_pixels_carry_the_light_the_object_intercepts(sphere_scene: SceneResult) -> None:
    _, power = entering_power(sphere_scene, 1.0)
    radius = np.linalg.norm(sphere_scene.mesh.vertices, axis=1).mean()
    assert power[:, 0].sum() == pytest.approx(math.pi * radius**2, rel=0.02)


@pytest.mark.parametrize("map_side", [256, 480])
def test_the_power_put_on_the_boundary_is_the_light_through_the_silhouette(map_side: int) -> None:
    # A 20 mm cube lit along (0.3, -0.5, 0.8) shadows s² (|dx| + |dy| + |dz|) of the plane facing the light.
    # The plugin takes its samples from the core (sss_core.lighting.lit_samples), which reads the pixel footprint from the
    # map's own frame: two map sizes, two footprints, one total.
    direction = np.array([0.3, -0.5, 0.8])
    light = Light(direction=(0.3, -0.5, 0.8), intensity=2.0, colour=(1.0, 0.5, 0.25))
    scene = Pipeline().update(SceneSettings(model="box", size_mm=20.0, resolution=8, light=light,
                                            shadow_map_resolution=map_side))
    samples, power = entering_power(scene, 1.0)
    pitch = 2.0 * scene.shadow_map.frame.scale / map_side
    expected = light.rgb_intensity * 400.0 * np.abs(direction / np.linalg.norm(direction)).sum()
    np.testing.assert_allclose(power.sum(axis=0), expected, rtol=2.0 * pitch / 20.0)
    _, through_glass = entering_power(scene, 1.4)
    np.testing.assert_allclose(through_glass, power * fresnel_transmittance(samples.cos_theta, 1.4)[:, None])


def test_a_point_light_delivers_intensity_times_solid_angle() -> None:
    light = Light(kind="point", position=(-40.0, 0.0, 0.0), intensity=2.0)
    scene = Pipeline().update(SceneSettings(model="sphere", size_mm=20, resolution=16, shadow_map_resolution=128,
                                            light=light))
    _, power = entering_power(scene, 1.0)
    radius = np.linalg.norm(scene.mesh.vertices, axis=1).mean()
    solid_angle = 2 * math.pi * (1 - math.sqrt(1 - (radius / 40.0) ** 2))
    assert power[:, 0].sum() == pytest.approx(2.0 * solid_angle, rel=0.03)


@pytest.mark.parametrize("eta", [0.5, -1.0, 0.0, float("nan"), 3.5, "glass"])
def test_an_eta_outside_one_to_three_is_refused(sphere_scene: SceneResult, eta: object) -> None:
    # eta = 0.5 once gave F_dr = -3.6 and a negative boundary factor A: a nonsense solve instead of a sentence.
    with pytest.raises(SSSInputError, match="tet-diffusion option eta must be a .*number from 1 to 3; got"):
        TetDiffusionMethod().estimate(sphere_scene, options={"eta": eta})


@pytest.mark.slow
def test_the_mesher_caches_on_disk(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("SSS_CACHE_DIR", str(tmp_path))
    monkeypatch.chdir(tmp_path)  # fTetWild in this process writes a debugging file into the working folder
    box = scale_to_mm(load_sphere(subdivisions=2), size_mm=10)
    settings = TetSettings(target_faces=0, edge_length_fac=0.25)
    seen: list[tuple[float, str]] = []
    cold, cold_info = tetrahedralize(box, settings, progress=lambda f, m: seen.append((f, m)))
    warm, warm_info = tetrahedralize(box, settings)
    assert not cold_info["cache_hit"] and warm_info["cache_hit"]
    assert Path(warm_info["cache_path"]).parent == tmp_path / "tets"
    np.testing.assert_array_equal(cold.tets, warm.tets)
    np.testing.assert_array_equal(cold.vertices, warm.vertices)
    assert cold.volumes().sum() == pytest.approx(box.volume(), rel=1e-3)
    assert seen[-1][0] == 1.0 and any("fTetWild" in m for _, m in seen)
    assert cache_key(box, settings) != cache_key(box, TetSettings(target_faces=0, edge_length_fac=0.2))
    Path(warm_info["cache_path"]).write_bytes(b"not an npz")  # a damaged entry is rebuilt, not trusted
    rebuilt, rebuilt_info = tetrahedralize(box, settings, subprocess=False)
    assert not rebuilt_info["cache_hit"] and rebuilt.n_tets > 0


@pytest.mark.parametrize(("name", "value", "says"), [
    ("target_faces", 50, "0 (no decimation) or at least 100"),
    ("edge_length_fac", 0.0, "0.001 to 0.5 of the bounding-box diagonal"),
    ("edge_length_fac", 0.9, "0.001 to 0.5 of the bounding-box diagonal"),
    ("stop_energy", 2.0, "above 3 (the energy of a perfect tetrahedron)"),
    ("epsilon", 1.0, "1e-5 to 0.1 of the bounding-box diagonal"),
])
def test_bad_mesher_settings_are_refused(name: str, value: float, says: str) -> None:
    with pytest.raises(SSSInputError, match=re.escape(says)) as refused:
        TetSettings(**{name: value})
    assert_one_sentence_refusal(str(refused.value), names=name, value=repr(value))


def test_the_method_on_a_lit_sphere(sphere_scene: SceneResult, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("SSS_CACHE_DIR", str(tmp_path))
    method = TetDiffusionMethod()
    assert isinstance(method, ComparisonMethod)
    seen: list[float] = []
    options = {**FAST_MESH, "single_scattering": False}
    estimate = method.estimate(sphere_scene, options=options, progress=lambda f, m: seen.append(f))
    # The radiance towards the default camera is (2 + 3μ_o)/(4π) M index matched: M back from it.
    _, cos_out = view_cosines(sphere_scene.mesh, default_camera(sphere_scene.mesh))
    exitance = estimate.vertex_radiance / exit_radiance(np.ones((len(cos_out), 1)), cos_out, eta=1.0)
    assert exitance.shape == sphere_scene.vertex_radiance.shape and np.all(exitance >= 0)
    assert seen == sorted(seen) and seen[-1] == 1.0
    with_single = method.estimate(sphere_scene, options={**FAST_MESH, "volume": False})
    seen_vertices = cos_out > 0.1
    assert np.all(with_single.vertex_radiance[seen_vertices] > estimate.vertex_radiance[seen_vertices])
    assert "path tracer's unit" in with_single.info["vertex_radiance"]
    # Lit from -x: the lit cap is bright, about the diffuse albedo of marble; the far cap much darker.
    x = sphere_scene.mesh.vertices[:, 0] / 10.0
    lit, far = exitance[x < -0.9].mean(axis=0), exitance[x > 0.9].mean(axis=0)
    assert np.all((0.6 < lit) & (lit < 1.0)) and np.all(far < 0.5 * lit)
    # Red travels furthest in marble, so the far side is redder than it is blue.
    assert far[0] > far[2]
    correlation = np.corrcoef(np.log(exitance[:, 1] + 1e-6), np.log(sphere_scene.vertex_radiance[:, 1]))[0, 1]
    assert correlation > 0.9
    assert estimate.volume_radiance is not None
    inside = estimate.volume_radiance[sphere_scene.grid.occupancy]
    # P1 elements on fTetWild's coarse, partly obtuse test mesh may undershoot a little below 0 far from the
    # light (no discrete maximum principle); the fluence is otherwise positive throughout. fTetWild's mesh is not
    # the same on every run (its threads), and under load one run undershot by 1.9 % of the peak: allow 3 %.
    assert np.all(np.isfinite(inside)) and np.mean(inside[:, 0] > 0) > 0.99
    assert inside[:, 0].min() > -0.03 * inside[:, 0].max()
    assert not estimate.volume_radiance[~sphere_scene.grid.occupancy].any()
    assert estimate.info["cache_hit"] is False and estimate.info["tets"] > 100
    again = method.estimate(sphere_scene, options={**options, "volume": False})
    assert again.info["cache_hit"] is True and again.volume_radiance is None
    np.testing.assert_allclose(again.vertex_radiance, estimate.vertex_radiance)


def test_the_coefficients_come_from_the_voxel_material() -> None:
    # A layered material: skin1 in a skin at the top (+z) of the sphere, marble below. No fTetWild needed: a
    # structured box of tetrahedra over the sphere samples the field just as the real mesh does.
    scene = Pipeline().update(SceneSettings(model="sphere", size_mm=20, resolution=20, shadow_map_resolution=32,
                                            material="layered:skin1+marble"))
    box = structured_box((-6.0, -6.0, -9.5), (6.0, 6.0, 9.5), (3, 3, 19))
    sigma_s_prime, sigma_a = material_at_tets(scene, box)
    z = box.centroids()[:, 2]
    np.testing.assert_allclose(sigma_a[z > 9.0], np.tile(PRESETS["skin1"].sigma_a, (int((z > 9.0).sum()), 1)))
    np.testing.assert_allclose(sigma_s_prime[z < 0.0][0], PRESETS["marble"].sigma_s_prime)


def test_absorption_darkens_the_far_side(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("SSS_CACHE_DIR", str(tmp_path))
    settings = SceneSettings(model="sphere", size_mm=20, resolution=20, shadow_map_resolution=96)
    pipeline = Pipeline()
    marble = TetDiffusionMethod().estimate(pipeline.update(settings), options={**FAST_MESH, "volume": False})
    ketchup_scene = pipeline.update(replace(settings, material="ketchup"))
    ketchup = TetDiffusionMethod().estimate(ketchup_scene, options={**FAST_MESH, "volume": False})
    # Ketchup absorbs blue within a millimetre, marble hardly at all: its far side is far darker in blue.
    far = ketchup_scene.mesh.vertices[:, 0] > 8.0
    assert ketchup.vertex_radiance[far, 2].mean() < 0.1 * marble.vertex_radiance[far, 2].mean()
    assert ketchup.info["cache_hit"]  # same mesh, same tetrahedra


def test_unknown_options_are_refused(sphere_scene: SceneResult) -> None:
    with pytest.raises(SSSInputError, match="Unknown tet-diffusion options \\['edge'\\]"):
        TetDiffusionMethod().estimate(sphere_scene, options={"edge": 1.0})


def test_the_plugin_is_declared_as_an_entry_point() -> None:
    # Read pyproject.toml rather than the installed metadata, so the test does not depend on the installation.
    tomllib = pytest.importorskip("tomllib")  # Python 3.11+
    pyproject = tomllib.loads((Path(__file__).resolve().parents[2] / "pyproject.toml").read_text())
    declared = pyproject["project"]["entry-points"]["sss_explorer.methods"]
    module_name, _, attribute = declared["tet-diffusion"].partition(":")
    module = __import__(module_name, fromlist=[attribute])
    assert getattr(module, attribute) is TetDiffusionMethod
    assert TetDiffusionMethod.name == "tet-diffusion"


def test_a_tet_mesh_validates_its_arrays() -> None:
    with pytest.raises(SSSInputError, match="\\(m, 4\\)"):
        fem.tet_mesh_from_arrays(np.zeros((4, 3)), np.zeros((1, 3), dtype=int))
    flat = fem.tet_mesh_from_arrays(np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 0.0]]),
                                    np.array([[0, 1, 2, 3], [0, 1, 2, 4]]))
    assert isinstance(flat, TetMesh) and flat.n_tets == 1  # the flat second tetrahedron is dropped
