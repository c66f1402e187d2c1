"""The ``spreading`` radiance model against diffusion theory's analytic answers, and its bad input.

The lit half-space and the slab are a wide marble slab lit straight from
above (200 mm across, so the lit patch's optical radius is about 13 and its
edges are 8 diffusion lengths from the centre column read here). The slab's
reference is an independent 1-D finite-difference diffusion solve with the
partial-current (Robin) boundary, not the model's own closed form.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import scipy.sparse
import scipy.sparse.linalg

from sss_core.cli import main
from sss_core.errors import SSSInputError
from sss_core.light import Light
from sss_core.material import PRESETS
from sss_core.optics import boundary_coefficient_a, fresnel_transmittance, total_diffuse_reflectance
from sss_core.pipeline import Pipeline, SceneSettings
from sss_core.plugins import get_method
from sss_core.spreading import lit_face_level, seed_flux, spreading_depth

from ..refusals import assert_one_sentence_refusal

MARBLE = PRESETS["marble"]


def _slab(thickness: float, radiance_model: str = "spreading", material: str = "marble"):
    # load_slab is 4 × 4 × thickness units; size_mm scales the 4 to 200 mm.
    from sss_core.data import load_slab

    return SceneSettings(model=f"slab-{thickness}", size_mm=200.0, resolution=24, shadow_map_resolution=128,
                         light=Light(direction=(0, 0, 1)), radiance_model=radiance_model,  # type: ignore[arg-type]
                         material=material), load_slab(thickness=thickness)


def _run(thickness: float, radiance_model: str = "spreading", material: str = "marble"):
    settings, mesh = _slab(thickness, radiance_model, material)
    pipeline = Pipeline()
    pipeline.set_mesh(settings.model, mesh)
    return pipeline.update(settings)


def _centre_column(result) -> tuple[np.ndarray, np.ndarray]:
    """Radiance ``(k, 3)`` down the centre column from the lit face, and each voxel's distance to it (mm)."""
    i, j = np.array(result.grid.shape[:2]) // 2
    ks = np.flatnonzero(result.grid.occupancy[i, j])[::-1]
    return result.radiance[i, j, ks], (ks[0] - ks) * result.grid.voxel_size


def _diffusion_slab(sigma_s_prime: float, sigma_a: float, A: float, thickness: float, n: int = 4000):
    """Reflected and transmitted flux of a slab with a unit collimated flux (source α' at 1/σt'), by finite differences."""
    sigma_t = sigma_s_prime + sigma_a
    D, albedo = 1.0 / (3.0 * sigma_t), sigma_s_prime / sigma_t
    dz = thickness / (n - 1)
    main_diag = np.full(n, 2.0 * D / dz**2 + sigma_a)
    main_diag[[0, -1]] += 1.0 / (A * dz)  # ghost nodes for φ ∓ 2AD φ' = 0
    upper = np.full(n - 1, -D / dz**2)
    lower = upper.copy()
    upper[0] = lower[-1] = -2.0 * D / dz**2
    matrix = scipy.sparse.diags([lower, main_diag, upper], [-1, 0, 1], format="csc")
    source = np.zeros(n)
    source[int(round(1.0 / sigma_t / dz))] = albedo / dz
    fluence = scipy.sparse.linalg.spsolve(matrix, source)
    return fluence[0] / (2.0 * A), fluence[-1] / (2.0 * A)  # the exit flux at each face


def test_lit_half_space_leaves_with_the_diffusion_reflectance():
    """A broadly lit face shows F_t² · R_d · E / π (Jensen's total diffuse reflectance, in and out), not E."""
    spreading, paper = _run(1.0), _run(1.0, "paper")
    face = _centre_column(spreading)[0][0]
    sigma_s, sigma_a = np.array(MARBLE.sigma_s_prime), np.array(MARBLE.sigma_a)
    A = boundary_coefficient_a(MARBLE.eta)
    expected = fresnel_transmittance(1.0, MARBLE.eta) ** 2 * total_diffuse_reflectance(sigma_s / (sigma_s + sigma_a), A=A)
    np.testing.assert_allclose(face, expected / np.pi, rtol=0.03)  # the seed sum over a 200 mm face, 8 mm voxels
    np.testing.assert_allclose(_centre_column(paper)[0][0], 1.0)  # the paper model's lit face is E itself


@pytest.mark.parametrize("thickness", [0.5, 1.0])
def test_slab_transmission_lies_between_the_half_space_sum_and_one_dimensional_diffusion(thickness):
    """Back face over lit face: the dipole summed over the lit face, e^(−t)/t-like, below the 1-D slab's e^(−t).

    The seed sum treats each seed's surface as a half-space (the module doc): through a slab of optical
    thickness t it gives about the 1-D diffusion slab's transmission divided by t, and never more.
    """
    result = _run(thickness)
    column, distance = _centre_column(result)
    d = distance[-1]
    A = boundary_coefficient_a(MARBLE.eta)
    sigma_s, sigma_a = np.array(MARBLE.sigma_s_prime), np.array(MARBLE.sigma_a)
    sigma_tr = np.sqrt(3.0 * sigma_a * (sigma_a + sigma_s))
    for c in range(3):
        reflected, _ = _diffusion_slab(MARBLE.sigma_s_prime[c], MARBLE.sigma_a[c], A, 40.0 / 0.1)
        _, transmitted = _diffusion_slab(MARBLE.sigma_s_prime[c], MARBLE.sigma_a[c], A, d)
        ratio = (column[-1, c] / column[0, c]) / (transmitted / reflected)
        t = sigma_tr[c] * d
        assert 1e-3 < ratio < 1.0 / (1.0 + 0.1 * t), (c, ratio, t)  # measured 0.02-0.3 for t from 7.5 down to 1.6


def test_every_reached_voxel_is_shaded_and_the_seeds_take_in_the_light_the_object_intercepts():
    """The seeds' flux adds up to the silhouette's area (a directional light), and no reached voxel is left dark."""
    pipeline = Pipeline()
    result = pipeline.update(SceneSettings(model="sphere", size_mm=20.0, resolution=24, shadow_map_resolution=256,
                                           light=Light(direction=(0.3, 0, 1)), radiance_model="spreading"))
    assert np.array_equal(np.isfinite(result.spreading_depth()), np.isfinite(result.paths.depth_by_channel))
    flux = seed_flux(result.shadow_map, result.settings.light, result.seeds.hits)
    assert flux.sum() == pytest.approx(np.pi * 10.0**2, rel=0.02)


def test_spreading_keeps_the_paths_and_only_shading_changes():
    """Same solve, same tree (the light-path view shows the same path); switching is a shade-only update."""
    pipeline = Pipeline()
    paper = pipeline.update(SceneSettings(model="sphere", resolution=16, shadow_map_resolution=64))
    spreading = pipeline.update(replace(paper.settings, radiance_model="spreading"))
    assert spreading.recomputed == ("shade",)
    assert spreading.paths is paper.paths
    np.testing.assert_allclose(paper.radiance, np.exp(-paper.paths.optical_depth))  # the paper model is unchanged
    reached = np.isfinite(paper.paths.optical_depth)
    assert np.all(spreading.radiance[reached] < paper.radiance[reached])
    assert np.array_equal(np.isfinite(spreading.spreading_depth()), np.moveaxis(reached, -1, 0))
    # A frame shades only the surface shell the vertices read, and the same values there.
    shell = np.isfinite(spreading.radiance_depth)
    assert 0 < shell.sum() < reached.sum()
    np.testing.assert_array_equal(spreading.radiance_depth[shell], spreading.spreading_depth()[shell])
    assert pipeline.update(paper.settings).recomputed == ("shade",)
    # The comparison methods give each model whatever the scene's own is.
    np.testing.assert_allclose(get_method("dijkstra-spreading").estimate(paper).vertex_radiance,
                               spreading.vertex_radiance)
    np.testing.assert_allclose(get_method("dijkstra").estimate(spreading).vertex_radiance, paper.vertex_radiance)
    assert spreading.statistics()["radiance_model"] == "spreading"


def test_a_material_without_absorption_shows_its_level_and_only_spreads():
    """σa = 0: the lit face shows all of R_d = 1 (times F_t²/π); deeper, light only spreads out, never vanishes."""
    result = _run(0.5, material="spectralon")
    column, _ = _centre_column(result)
    expected = lit_face_level(np.array(PRESETS["spectralon"].sigma_s_prime), np.zeros(3), eta=PRESETS["spectralon"].eta)
    np.testing.assert_allclose(column[0], expected, rtol=0.03)
    assert np.all(np.diff(column, axis=0) <= 1e-12) and np.all(column[-1] > 0)


def test_settings_round_trip_the_radiance_model():
    settings = SceneSettings(model="torus", resolution=24, radiance_model="spreading")
    assert SceneSettings.from_dict(settings.to_dict()) == settings
    assert SceneSettings().radiance_model == "paper"


@pytest.mark.parametrize("value", ["dipole", "Spreading", "", 1, None])
def test_an_unknown_radiance_model_is_one_sentence(value):
    with pytest.raises(SSSInputError, match=r"^Unknown radiance model .*; use one of paper, spreading, soft\.$"):
        SceneSettings(radiance_model=value)  # type: ignore[arg-type]
    with pytest.raises(SSSInputError, match="Unknown radiance model"):
        SceneSettings.from_dict({"radiance_model": value})


@pytest.mark.parametrize("command", ["render", "bench", "compare", "animate"])
def test_the_cli_refuses_an_unknown_radiance_model(command, capsys):
    assert main([command, "--radiance-model", "dipole"]) == 2
    err = capsys.readouterr().err
    assert "spreading" in assert_one_sentence_refusal(err, names="--radiance-model", value="dipole")


def test_impossible_inputs_of_the_model_are_one_sentence():
    with pytest.raises(SSSInputError, match="positive extinction"):
        lit_face_level(np.zeros(3), np.zeros(3), eta=1.3)
    with pytest.raises(SSSInputError, match="eta"):
        lit_face_level(np.ones(3), np.ones(3), eta=0.5)
    scene = _run(0.5)
    for flux in (np.full(len(scene.seeds), -1.0), np.full(len(scene.seeds), np.nan), np.ones(2)):
        with pytest.raises(SSSInputError, match="needs a finite, non-negative flux"):
            spreading_depth(scene.paths, scene.seeds.voxel_index, scene.seeds.initial_depth, scene.material,
                            eta=1.3, seed_flux=flux, voxel_size=scene.grid.voxel_size)


def test_compare_with_the_spreading_model_puts_it_under_test(tmp_path, capsys):
    """``sss compare --radiance-model spreading`` measures dijkstra-spreading; dijkstra stays the paper model."""
    out = tmp_path / "c.json"
    code = main(["compare", "--model", "sphere", "--size-mm", "20", "--resolution", "12", "--shadow-map", "48",
                 "--radiance-model", "spreading", "--method", "dijkstra", "--reference", "dijkstra", "--width", "40",
                 "--height", "30",
                 "--json", str(out)])
    assert code == 0, capsys.readouterr().err
    import json

    methods = json.loads(out.read_text())["methods"]
    assert set(methods) == {"dijkstra", "dijkstra-spreading"}
    # Against the paper model, the spreading one is dimmer: its best scale is above 1.
    assert methods["dijkstra-spreading"]["metrics"]["scale"] > 1.5
