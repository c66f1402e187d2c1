"""The Jensen dipole: analytic properties of the profile, the shadow-map samples, and the plugin on simple solids."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import integrate

from plugins.dipole import DipoleMethod
from plugins.dipole.model import diffuse_reflectance_profile, dipole_exitance
from sss_core.errors import SSSInputError
from sss_core.geometry.camera import Camera
from sss_core.lighting.light import Light
from sss_core.medium.material import PRESETS
from sss_core.medium.optics import boundary_coefficient_a, fresnel_transmittance, total_diffuse_reflectance
from sss_core.pipeline import Pipeline
from sss_core.settings import SceneSettings
from sss_core.shading.single_scattering import exit_normalisation


@pytest.mark.parametrize("preset", ["marble", "skin1", "ketchup"])
@pytest.mark.parametrize("A", [1.0, boundary_coefficient_a(1.3)])
def test_profile_integrates_to_the_closed_form_total_reflectance(preset, A):
    sigma_s = np.array(PRESETS[preset].sigma_s_prime)
    sigma_a = np.array(PRESETS[preset].sigma_a)
    albedo = sigma_s / (sigma_s + sigma_a)
    for channel in range(3):

        def ring(r, c=channel):
            return (
                diffuse_reflectance_profile(np.array(r), sigma_s[c : c + 1], sigma_a[c : c + 1], A=A)[0] * 2 * np.pi * r
            )

        # The profile peaks within z_v of the origin and decays as exp(-sigma_tr r): split the range there.
        numeric = sum(integrate.quad(ring, a, b, limit=400)[0] for a, b in [(0, 1), (1, 20), (20, 400), (400, np.inf)])
        assert numeric == pytest.approx(float(total_diffuse_reflectance(albedo[channel], A=A)), rel=1e-5)


@pytest.mark.parametrize(("preset", "tolerance"), [("marble", 0.01), ("skin1", 0.03)])
def test_clustering_converges_to_the_sample_by_sample_sum(preset, tolerance):
    rng = np.random.default_rng(3)
    points = rng.uniform(-10, 10, size=(3000, 3)) * [1, 1, 0.05]
    power = rng.uniform(0.5, 1.5, size=3000)
    targets = rng.uniform(-12, 12, size=(50, 3)) * [1, 1, 0]
    sigma_s, sigma_a = np.array(PRESETS[preset].sigma_s_prime), np.array(PRESETS[preset].sigma_a)
    r = np.linalg.norm(targets[:, None] - points[None], axis=-1)
    exact = np.einsum("tsc,s->tc", diffuse_reflectance_profile(r, sigma_s, sigma_a), power)
    # With a near zone larger than the whole sample cloud, every pair is evaluated exactly.
    everything, _ = dipole_exitance(targets, points, power, sigma_s, sigma_a, near_clusters=1e6)
    np.testing.assert_allclose(everything, exact, rtol=1e-10)
    clustered, n_clusters = dipole_exitance(targets, points, power, sigma_s, sigma_a, cluster_mm=1.0)
    assert n_clusters < len(points)
    # A far cell counts at its centroid; the error grows as (sigma_tr * cell)^2, so steeply decaying skin is worse.
    np.testing.assert_allclose(clustered, exact, rtol=tolerance)


@pytest.mark.parametrize("map_side", [256, 480])
def test_the_flux_the_dipole_receives_is_the_light_through_the_silhouette(map_side):
    # A 20 mm cube lit along (0.3, -0.5, 0.8): its shadow covers s² (|dx| + |dy| + |dz|). The samples come from
    # the core's lit_samples, which reads the footprint from the map's own frame; two map sizes, two footprints.
    direction = np.array([0.3, -0.5, 0.8])
    light = Light(direction=tuple(direction), intensity=2.0, colour=(1.0, 0.5, 0.25))
    scene = Pipeline().update(SceneSettings(model="box", size_mm=20.0, resolution=8, material="skin1", light=light,
                                            shadow_map_resolution=map_side))
    expected = light.rgb_intensity * 400.0 * np.abs(direction / np.linalg.norm(direction)).sum()
    pitch = 2.0 * scene.shadow_map.frame.scale / map_side
    matched = DipoleMethod().estimate(scene).info
    np.testing.assert_allclose(matched["incident_power_w"], expected, rtol=2.0 * pitch / 20.0)
    np.testing.assert_allclose(matched["entering_power_w"], matched["incident_power_w"], rtol=1e-9)
    dielectric = DipoleMethod().estimate(scene, options={"boundary": "dielectric"}).info
    # Through a dielectric boundary only F_t(η, N·L) of it enters: between the normal and the most oblique face's.
    ratio = np.array(dielectric["entering_power_w"]) / np.array(dielectric["incident_power_w"])
    cosines = np.abs(direction / np.linalg.norm(direction))
    assert np.all((fresnel_transmittance(cosines.min(), 1.3) < ratio) & (ratio < fresnel_transmittance(1.0, 1.3)))


def test_eta_defaults_to_the_material_s_own_and_a_bad_eta_is_refused():
    scene = Pipeline().update(SceneSettings(model="sphere", size_mm=10.0, resolution=8, material="marble",
                                            shadow_map_resolution=32))
    assert DipoleMethod().estimate(scene, options={"boundary": "dielectric"}).info["boundary"] == "dielectric eta 1.5"
    for bad in (-1.0, 0.0, float("nan"), 0.5, 3.5, "glass"):
        with pytest.raises(SSSInputError, match="dipole option eta must be a .*number from 1 to 3; got"):
            DipoleMethod().estimate(scene, options={"boundary": "dielectric", "eta": bad})
    with pytest.raises(SSSInputError, match="dipole option eta"):
        DipoleMethod().estimate(scene, options={"eta": -1.0})  # refused even where the boundary does not use it
    custom = Pipeline().update(SceneSettings(model="sphere", size_mm=10.0, resolution=8, material="skin1,eta=1.44",
                                             shadow_map_resolution=32))
    assert DipoleMethod().estimate(custom, options={"boundary": "dielectric"}).info["boundary"] == "dielectric eta 1.44"


@pytest.fixture(scope="module")
def slab_scene():
    # 100 x 100 x 25 mm of skin, lit from straight above: far wider than skin's diffusion length (1 / 0.27 mm).
    light = Light(direction=(0.0, 0.0, 1.0), intensity=2.0)
    # The dipole integrates over the shadow map's samples, so they must be finer than skin's diffusion length: a
    # map sized to this coarse grid (96², 1.5 mm pixels) is not, a fixed 512² (0.3 mm) is.
    return Pipeline().update(SceneSettings(model="slab", size_mm=100.0, resolution=16, material="skin1", light=light,
                                           shadow_map_resolution=512))


def _top_centre(scene):
    v = scene.mesh.vertices
    return (v[:, 2] > v[:, 2].max() - 1e-6) & (np.abs(v[:, 0]) < 20.0) & (np.abs(v[:, 1]) < 20.0)


ABOVE = Camera(position=(0.0, 0.0, 300.0), focal_point=(0.0, 0.0, 0.0), view_up=(0.0, 1.0, 0.0))


def test_lit_slab_has_the_radiance_of_the_total_diffuse_reflectance_plus_single_scattering(slab_scene):
    # A lit half-space seen along its normal: diffusion's radiance (2 + 3)/4 · R_d E/π (the P1 exit radiance,
    # index matched) plus single scattering's closed form α' E/(8π), in the path tracer's unit.
    estimate = DipoleMethod().estimate(slab_scene, camera=ABOVE)
    diffuse = DipoleMethod().estimate(slab_scene, camera=ABOVE, options={"single_scattering": False})
    centre = _top_centre(slab_scene)
    assert centre.sum() >= 25
    irradiance = slab_scene.settings.light.intensity
    reflectance = np.array(estimate.info["total_diffuse_reflectance"])
    sigma_s, sigma_a = np.array(PRESETS["skin1"].sigma_s_prime), np.array(PRESETS["skin1"].sigma_a)
    single = sigma_s / (sigma_s + sigma_a) * irradiance / (8.0 * np.pi)
    # Vertices up to 20 mm off the centre see the camera at μ_o ≥ 0.998: (2 + 3μ_o)/5 within 0.2 %.
    np.testing.assert_allclose(diffuse.vertex_radiance[centre],
                               np.tile(1.25 * reflectance * irradiance / np.pi, (int(centre.sum()), 1)), rtol=0.01)
    np.testing.assert_allclose(estimate.vertex_radiance[centre] - diffuse.vertex_radiance[centre],
                               np.tile(single, (int(centre.sum()), 1)), rtol=0.01)
    assert "path tracer's unit" in estimate.info["vertex_radiance"]
    # The bottom, 25 mm under the light, gets almost nothing.
    bottom = slab_scene.mesh.vertices[:, 2] < slab_scene.mesh.vertices[:, 2].min() + 1e-6
    assert estimate.vertex_radiance[bottom].max() < 1e-3 * estimate.vertex_radiance[centre].min()


def test_dielectric_boundary_applies_fresnel_and_the_reflection_parameter(slab_scene):
    options = {"single_scattering": False}
    matched = DipoleMethod().estimate(slab_scene, camera=ABOVE, options=options)
    dielectric = DipoleMethod().estimate(slab_scene, camera=ABOVE,
                                         options={**options, "boundary": "dielectric", "eta": 1.3})
    centre = _top_centre(slab_scene)
    sigma_s, sigma_a = np.array(PRESETS["skin1"].sigma_s_prime), np.array(PRESETS["skin1"].sigma_a)
    albedo = sigma_s / (sigma_s + sigma_a)
    A = boundary_coefficient_a(1.3)
    transmit = float(fresnel_transmittance(1.0, 1.3))
    # In: F_t of the light and A's smaller R_d. Out along the normal: F_t (2A + 3)/(η² N) against 2 + 3.
    out = transmit * (2.0 * A + 3.0) / (1.3**2 * exit_normalisation(1.3)) / 5.0
    expected = total_diffuse_reflectance(albedo, A=A) / total_diffuse_reflectance(albedo) * transmit * out
    ratio = dielectric.vertex_radiance[centre] / matched.vertex_radiance[centre]
    # Vertices away from the centre see the camera slightly off-normal: within 0.3% of normal incidence.
    np.testing.assert_allclose(ratio, np.tile(expected, (int(centre.sum()), 1)), rtol=0.01)
    assert dielectric.info["A"] == pytest.approx(A)


def test_heterogeneous_material_is_refused_unless_the_mean_is_asked_for():
    scene = Pipeline().update(
        SceneSettings(model="sphere", size_mm=20.0, resolution=16, material="layered", shadow_map_resolution=64)
    )
    with pytest.raises(SSSInputError, match="homogeneous materials only"):
        DipoleMethod().estimate(scene)
    estimate = DipoleMethod().estimate(scene, options={"heterogeneous": "mean"})
    assert "mean coefficients" in estimate.info["material"]
    assert np.all(np.isfinite(estimate.vertex_radiance)) and estimate.vertex_radiance.max() > 0
    with pytest.raises(SSSInputError, match="Unknown dipole options"):
        DipoleMethod().estimate(scene, options={"spp": 3})


@pytest.mark.parametrize(
    ("option", "value", "match"),
    [
        ("cluster_mm", "abc", "cluster_mm must be a number above 0 and at most 1000; got 'abc'"),
        ("cluster_mm", 0.0, "cluster_mm must be a finite number above 0"),
        ("cluster_mm", float("inf"), "cluster_mm must be a finite number above 0"),
        ("near_clusters", -1.0, "near_clusters must be a finite number above 0 .*; got -1.0"),  # once squared into +1
        ("near_clusters", "nan", "near_clusters must be a number above 0"),
    ],
)
def test_bad_numeric_options_are_refused_with_one_sentence(option, value, match):
    scene = Pipeline().update(SceneSettings(model="sphere", size_mm=10.0, resolution=8, shadow_map_resolution=32))
    with pytest.raises(SSSInputError, match=match):
        DipoleMethod().estimate(scene, options={option: value})


def test_point_light_lights_the_near_side_of_a_sphere():
    light = Light(kind="point", position=(-80.0, 0.0, 0.0))
    scene = Pipeline().update(
        SceneSettings(
            model="sphere", size_mm=20.0, resolution=16, material="skin1", light=light, shadow_map_resolution=128
        )
    )
    messages = []
    estimate = DipoleMethod().estimate(scene, progress=lambda fraction, text: messages.append(fraction))
    x = scene.mesh.vertices[:, 0]
    near, far = estimate.vertex_radiance[x < -8].mean(axis=0), estimate.vertex_radiance[x > 8].mean(axis=0)
    assert np.all(near > 20 * far) and np.all(far >= 0)
    assert messages[0] == 0.0 and messages[-1] == 1.0
