"""The compiled material kernels give the values of the numpy formulations they replaced."""

from __future__ import annotations

import numpy as np
import pytest

from sss_core.errors import SSSInputError
from sss_core.geometry.mesh import scale_to_mm
from sss_core.geometry.models import load_bunny
from sss_core.geometry.voxelize import solid_voxelize
from sss_core.medium.material import (
    PRESETS,
    MaterialField,
    MaterialSpec,
    _value_noise,
    attenuation,
    attenuation_field,
    build_material,
)


def numpy_value_noise(points, *, scale_mm, seed):
    """The former numpy implementation of the veined noise, kept here as the reference."""
    rng = np.random.default_rng(seed)
    lattice = rng.uniform(-1.0, 1.0, size=(64, 64, 64))
    total = np.zeros(len(points))
    amplitude, norm = 1.0, 0.0
    for octave in range(3):
        p = points / (scale_mm / 2**octave) + 17.0 * octave
        base = np.floor(p).astype(np.int64)
        frac = p - base
        frac = frac * frac * (3 - 2 * frac)
        value = np.zeros(len(points))
        for corner in np.ndindex(2, 2, 2):
            idx = (base + corner) % 64
            weight = np.prod(np.where(corner, frac, 1 - frac), axis=1)
            value += weight * lattice[idx[:, 0], idx[:, 1], idx[:, 2]]
        total += amplitude * value
        norm += amplitude
        amplitude *= 0.5
    return total / norm


@pytest.mark.parametrize(("scale_mm", "seed"), [(6.0, 7), (0.37, 0), (250.0, 12345)])
def test_the_noise_equals_the_numpy_reference_on_random_points(scale_mm, seed):
    # Points on both sides of zero and beyond the 64-cell lattice, so the wrap-around of negative cells is exercised.
    points = np.random.default_rng(2024).uniform(-900.0, 900.0, size=(5000, 3))
    expected = numpy_value_noise(points, scale_mm=scale_mm, seed=seed)
    np.testing.assert_allclose(_value_noise(points, scale_mm=scale_mm, seed=seed), expected, rtol=1e-12, atol=0)
    assert expected.std() > 0.05  # the comparison is over varied values, not a constant


def test_a_veined_bunny_equals_the_numpy_reference():
    grid = solid_voxelize(scale_to_mm(load_bunny(), size_mm=40.0), resolution=24)
    spec = MaterialSpec.parse("veined:marble+ketchup,scale=3")
    field = build_material(grid, spec)
    index = np.flatnonzero(grid.occupancy)
    weight = np.clip((0.09 - np.abs(numpy_value_noise(grid.centres(index), scale_mm=3.0, seed=7))) / 0.06, 0.0, 1.0)
    mix = weight[:, None]
    for got, name in ((field.sigma_s_prime, "sigma_s_prime"), (field.sigma_a, "sigma_a")):
        first, second = (np.array(getattr(PRESETS[p], name)) for p in (spec.primary, spec.secondary))
        expected = np.zeros((*grid.shape, 3))
        expected.reshape(-1, 3)[index] = (1 - mix) * first + mix * second
        np.testing.assert_allclose(got, expected, rtol=1e-12, atol=0)
    assert 0.0 < weight.mean() < 1.0  # both presets appear


@pytest.mark.parametrize("mode", ["transport", "extinction"])
def test_a_heterogeneous_kappa_field_equals_the_numpy_attenuation(mode):
    grid = solid_voxelize(scale_to_mm(load_bunny(), size_mm=40.0), resolution=20)
    field = build_material(grid, MaterialSpec.parse("veined:marble+ketchup,scale=3"))
    kappa = attenuation_field(field, mode=mode)
    expected = attenuation(field.sigma_s_prime, field.sigma_a, mode=mode)
    np.testing.assert_allclose(kappa, expected, rtol=1e-12, atol=0)
    assert np.moveaxis(kappa, -1, 0).flags.c_contiguous  # the solver's layout
    assert len(np.unique(kappa[grid.occupancy][:, 0])) > 2  # a mix, not one value


@pytest.mark.parametrize(("where", "bad", "match"), [("sigma_a", -0.5, "absorption coefficient must not be negative"),
                                                     ("sigma_s_prime", np.nan, "reduced scattering coefficient has non-finite")])
def test_a_field_with_a_bad_coefficient_is_refused_with_one_sentence(where, bad, match):
    occupancy = np.ones((3, 3, 3), dtype=bool)
    arrays = {"sigma_s_prime": np.full((3, 3, 3, 3), 1.0), "sigma_a": np.full((3, 3, 3, 3), 0.01)}
    arrays[where][1, 2, 0, 1] = bad
    field = MaterialField(occupancy, "hand-made", arrays=(arrays["sigma_s_prime"], arrays["sigma_a"]))
    with pytest.raises(SSSInputError, match=match):
        attenuation_field(field)
