from __future__ import annotations

import numpy as np
import pytest

from sss_core.data import load_sphere
from sss_core.errors import SSSInputError
from sss_core.material import PRESETS, MaterialSpec, attenuation, attenuation_field, build_material
from sss_core.mesh import scale_to_mm
from sss_core.voxelize import solid_voxelize


def test_twelve_jensen_presets_with_marble_as_published():
    assert len(PRESETS) == 12
    assert PRESETS["marble"].sigma_s_prime == (2.19, 2.62, 3.00)
    assert PRESETS["marble"].sigma_a == (0.0021, 0.0041, 0.0071)


def test_transport_coefficient_is_the_diffusion_decay():
    sigma_s, sigma_a = np.array([1.0]), np.array([0.01])
    assert attenuation(sigma_s, sigma_a)[0] == pytest.approx(np.sqrt(3 * 0.01 * 1.01))
    assert attenuation(sigma_s, sigma_a, mode="extinction")[0] == pytest.approx(1.01)


@pytest.mark.parametrize("bad", [-0.1, np.nan, np.inf])
def test_negative_or_non_finite_coefficients_are_refused(bad):
    with pytest.raises(SSSInputError, match="coefficient"):
        attenuation(np.array([1.0]), np.array([bad]))


def test_unknown_materials_and_modes_are_refused():
    with pytest.raises(SSSInputError, match="Unknown material 'jade'"):
        MaterialSpec.parse("jade")
    with pytest.raises(SSSInputError, match="Unknown material 'jade'"):
        MaterialSpec.parse("veined:marble+jade")
    with pytest.raises(SSSInputError, match="coefficient mode"):
        attenuation(np.array([1.0]), np.array([0.1]), mode="bogus")  # type: ignore[arg-type]


@pytest.fixture(scope="module")
def sphere_grid():
    return solid_voxelize(scale_to_mm(load_sphere(), size_mm=30.0), resolution=40)


def test_presets_fill_only_occupied_voxels(sphere_grid):
    field = build_material(sphere_grid, MaterialSpec.parse("skin1"))
    assert field.homogeneous
    np.testing.assert_array_equal(field.sigma_a[sphere_grid.occupancy], np.tile(PRESETS["skin1"].sigma_a, (sphere_grid.n_occupied, 1)))
    assert not field.sigma_a[~sphere_grid.occupancy].any()


@pytest.mark.parametrize("mode", ["transport", "extinction"])
def test_a_uniform_material_gives_the_same_kappa_as_its_per_voxel_arrays(sphere_grid, mode):
    field = build_material(sphere_grid, MaterialSpec.parse("marble"))
    assert field.arrays is None  # nothing per voxel is made until someone asks
    kappa = attenuation_field(field, mode=mode)
    assert np.moveaxis(kappa, -1, 0).flags.c_contiguous  # the solver's layout, shared without a copy
    np.testing.assert_array_equal(kappa, attenuation(field.sigma_s_prime, field.sigma_a, mode=mode))
    assert not kappa[~sphere_grid.occupancy].any()


@pytest.mark.parametrize("text", ["veined:marble+ketchup", "layered:skin1+marble"])
def test_heterogeneous_materials_mix_two_presets(sphere_grid, text):
    spec = MaterialSpec.parse(text)
    field = build_material(sphere_grid, spec)
    assert not field.homogeneous
    values = field.sigma_a[sphere_grid.occupancy][:, 1]
    low, high = sorted([PRESETS[spec.primary].sigma_a[1], PRESETS[spec.secondary].sigma_a[1]])
    assert values.min() >= low - 1e-12 and values.max() <= high + 1e-12
    share_secondary = np.mean(np.isclose(values, PRESETS[spec.secondary].sigma_a[1]))
    assert 0.01 < share_secondary < 0.95
