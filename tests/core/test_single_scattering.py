"""One unit (exitance to the path tracer's radiance) and single scattering along the ray to the light.

Analytic answers only: the P1 exit radiance's hemispherical flux, and the closed-form single
scattering of a homogeneous slab (half-space, finite thickness, oblique light and view, a part in
the light's way). The path-traced check is in tests/plugins/test_single_scattering_reference.py.
"""

from __future__ import annotations

import numpy as np
import pytest

from sss_core.geometry.camera import Camera
from sss_core.geometry.mesh import mesh_from_arrays
from sss_core.geometry.models import load_box
from sss_core.geometry.voxelize import solid_voxelize
from sss_core.lighting.light import Light
from sss_core.shading.single_scattering import (
    exit_radiance,
    single_scattering,
    slab_single_scattering,
)

SIGMA_S = np.array([1.0, 0.5, 0.2])
SIGMA_A = np.array([0.01, 0.2, 1.0])
ALBEDO = SIGMA_S / (SIGMA_S + SIGMA_A)


def _slab(thickness: float, z_top: float = 0.0, width: float = 60.0):
    box = load_box(size=(width, width, thickness), divisions=6)
    return mesh_from_arrays(box.vertices + [0.0, 0.0, z_top - thickness / 2.0], box.faces, name="slab")


def _top_centre(mesh, z_top: float = 0.0) -> int:
    return int(np.argmin(np.linalg.norm(mesh.vertices - [0.0, 0.0, z_top], axis=1)))


def _towards(cosine: float, azimuth: float = 0.0) -> np.ndarray:
    sine = np.sqrt(1.0 - cosine**2)
    return np.array([sine * np.cos(azimuth), sine * np.sin(azimuth), cosine])


@pytest.mark.parametrize("eta", [1.0, 1.05, 1.3, 1.5, 2.0])
def test_exit_radiance_leaves_with_the_exitance_over_the_hemisphere(eta):
    mu = (np.arange(20000) + 0.5) / 20000
    radiance = exit_radiance(np.full((len(mu), 1), 2.0), mu, eta=eta)[:, 0]
    assert 2.0 * np.pi * np.mean(radiance * mu) == pytest.approx(2.0, rel=1e-3)
    assert np.all(np.diff(radiance) >= 0)  # brighter towards the normal


def test_exit_radiance_index_matched_is_the_p1_field():
    exitance = np.array([[np.pi, 2 * np.pi, 0.0]] * 3)
    radiance = exit_radiance(exitance, np.array([1.0, 2.0 / 3.0, -0.5]), eta=1.0)
    # (2 + 3μ)/4 · M/π: 1.25 M/π along the normal, Lambert's M/π at μ = 2/3, half of it at grazing (and behind).
    np.testing.assert_allclose(radiance, [[1.25, 2.5, 0.0], [1.0, 2.0, 0.0], [0.5, 1.0, 0.0]])


@pytest.mark.parametrize(("cos_light", "cos_view"), [(1.0, 1.0), (0.6, 1.0), (1.0, 0.5), (0.7, 0.8)])
def test_half_space_single_scattering_equals_its_closed_form(cos_light, cos_view):
    slab = _slab(40.0)  # 40 mm against free paths under 1 mm: a half-space
    camera = Camera(position=tuple(1e5 * _towards(cos_view, 2.0)))
    light = Light(direction=tuple(_towards(cos_light, 0.7)), intensity=2.0)
    value = single_scattering(slab, camera, light, sigma_s_prime=SIGMA_S, sigma_a=SIGMA_A)[_top_centre(slab)]
    expected = slab_single_scattering(ALBEDO, cos_light=cos_light, cos_view=cos_view) * light.rgb_intensity
    np.testing.assert_allclose(value, expected, rtol=0.005)


def test_thin_slab_keeps_only_what_scatters_before_the_far_face():
    thickness = 1.5  # optical thickness 1.5, 1.05 and 1.8
    slab = _slab(thickness)
    light = Light(direction=(0.0, 0.0, 1.0))
    value = single_scattering(slab, Camera(position=(0.0, 0.0, 1e5)), light, sigma_s_prime=SIGMA_S,
                              sigma_a=SIGMA_A)[_top_centre(slab)]
    expected = slab_single_scattering(ALBEDO, optical_thickness=thickness * (SIGMA_S + SIGMA_A))
    np.testing.assert_allclose(value, expected, rtol=0.01)
    assert np.all(expected < 0.99 * slab_single_scattering(ALBEDO))  # the far face does cut it


def test_a_part_in_the_light_s_way_costs_its_optical_thickness_and_the_gap_of_air_nothing():
    lower, upper = _slab(20.0), _slab(2.0, z_top=7.0)  # an air gap of 5 mm between them
    both = mesh_from_arrays(np.vstack([lower.vertices, upper.vertices]),
                            np.vstack([lower.faces, upper.faces + len(lower.vertices)]), name="two slabs")
    light = Light(direction=(0.0, 0.0, 1.0))
    value = single_scattering(both, Camera(position=(0.0, 0.0, 1e5)), light, sigma_s_prime=SIGMA_S,
                              sigma_a=SIGMA_A)[_top_centre(lower)]
    expected = slab_single_scattering(ALBEDO) * np.exp(-2.0 * (SIGMA_S + SIGMA_A))
    np.testing.assert_allclose(value, expected, rtol=0.01)


def test_per_voxel_coefficients_give_the_homogeneous_answer():
    slab = _slab(10.0, width=20.0)
    grid = solid_voxelize(slab, resolution=24)
    field_s = grid.occupancy[..., None] * SIGMA_S
    field_a = grid.occupancy[..., None] * SIGMA_A
    camera, light = Camera(position=tuple(1e5 * _towards(0.8, 1.0))), Light(direction=tuple(_towards(0.6)))
    homogeneous = single_scattering(slab, camera, light, sigma_s_prime=SIGMA_S, sigma_a=SIGMA_A)
    per_voxel = single_scattering(slab, camera, light, sigma_s_prime=field_s, sigma_a=field_a, grid=grid)
    np.testing.assert_allclose(per_voxel, homogeneous, rtol=1e-6, atol=1e-12)
    assert homogeneous[_top_centre(slab)].min() > 0


def test_a_dielectric_boundary_lets_less_through_and_vertices_facing_away_get_nothing():
    slab = _slab(20.0)
    camera, light = Camera(position=(0.0, 0.0, 1e5)), Light(direction=(0.0, 0.0, 1.0))
    matched = single_scattering(slab, camera, light, sigma_s_prime=SIGMA_S, sigma_a=SIGMA_A)
    glass = single_scattering(slab, camera, light, sigma_s_prime=SIGMA_S, sigma_a=SIGMA_A, eta=1.5)
    top = _top_centre(slab)
    np.testing.assert_allclose(glass[top], matched[top] * 0.96**2, rtol=0.005)  # F_t(1)² at normal incidence
    bottom = slab.vertices[:, 2] < -19.9
    assert np.all(matched[bottom] == 0.0)
