"""The seed sum (sss_core.shading.seed_sum) against the direct sum of every seed's dipole profile, and its plan."""

from __future__ import annotations

import numpy as np
import pytest

from sss_core.medium.material import PRESETS
from sss_core.medium.optics import dipole_disc_reflectance, dipole_profile, total_diffuse_reflectance
from sss_core.shading.seed_sum import dipole_seed_sum, sum_plan


def _direct(shape, h, seeds, flux, voxels, ss, sa):
    """Σ_s Φ_s R_d(|x_v − x_s|), a seed's own voxel holding the disc of one voxel's area, by brute force."""
    at = np.stack(np.unravel_index(voxels, shape), axis=1) * h
    sources = np.stack(np.unravel_index(seeds, shape), axis=1) * h
    r = np.linalg.norm(at[:, None, :] - sources[None, :, :], axis=2)
    kernel = dipole_profile(r, ss, sa)  # (n, k, C)
    own = r == 0
    kernel[own] = dipole_disc_reflectance(h / np.sqrt(np.pi), ss, sa) / (h * h)
    return np.einsum("nkc,k->cn", kernel, flux)


@pytest.mark.parametrize("preset", ["marble", "skin1"])
def test_the_seed_sum_is_the_direct_sum_of_every_seed_profile(preset):
    """A lit curved shell of seeds: the pyramid's sum within a few per cent of the brute-force one in the median."""
    shape, h = (48, 40, 44), 0.4
    i, j, k = np.indices(shape)
    radius = np.sqrt((i - 24.0) ** 2 + (j - 20.0) ** 2 + (k - 22.0) ** 2)
    shell = np.flatnonzero(((radius > 15) & (radius <= 16.5)).reshape(-1))
    seeds = np.flatnonzero(((radius > 15) & (radius <= 16.5) & (k > 30)).reshape(-1))  # the lit cap
    flux = np.random.default_rng(3).uniform(0.5, 1.5, len(seeds)) * h * h
    ss, sa = np.array(PRESETS[preset].sigma_s_prime), np.array(PRESETS[preset].sigma_a)
    fast = dipole_seed_sum(shape, h, seeds, flux, shell, ss, sa)
    exact = _direct(shape, h, seeds, flux, shell, ss, sa)
    for c in range(3):
        visible = exact[c] > 1e-4 * exact[c].max()  # what a picture of 13 stops shows
        error = np.abs(fast[c, visible] / exact[c, visible] - 1.0)
        # Measured: median 2-3 %, 95th percentile 7-13 % for marble; skin1's blue falls by e within two voxels,
        # where the Gaussians are coarsest (95th percentile 34 %, at voxels 10⁻³ of the brightest).
        assert np.median(error) < 0.04 and np.quantile(error, 0.95) < (0.15 if preset == "marble" else 0.4), c


def test_a_broadly_lit_plane_sums_to_the_total_diffuse_reflectance():
    """∫ R_d dA = R_d: the middle of a lit plane of seeds (unit irradiance: Φ = h² each) gets Jensen's R_d."""
    shape, h = (64, 64, 5), 0.25
    plane = np.ravel_multi_index(np.indices((64, 64)).reshape(2, -1) + np.array([[0], [0]]), (64, 64)) * 5 + 2
    ss, sa = np.array([1.0, 1.0]), np.array([0.05, 0.5])  # short mean free paths: the plane is "infinite"
    m = dipole_seed_sum(shape, h, plane, np.full(len(plane), h * h), np.array([(32 * 64 + 32) * 5 + 2]), ss, sa)
    # Measured: 0.4 % and 6.4 % high (the strongly absorbing channel, whose profile falls within a few voxels).
    np.testing.assert_allclose(m[:, 0], total_diffuse_reflectance(ss / (ss + sa)), rtol=0.08)


def test_the_plan_fits_the_profile_beyond_the_near_table_and_is_cached():
    plan = sum_plan((2.19, 0.74), (0.0021, 0.032), 0.4, 60.0)
    r = np.geomspace(1.2, 30.0, 50)
    fit = np.exp(-r[:, None] ** 2 / (2 * plan.widths**2)) @ plan.weights.T
    exact = dipole_profile(r, np.array([2.19, 0.74]), np.array([0.0021, 0.032]))
    assert np.all(np.abs(fit / exact - 1) < 0.25)
    assert np.all(plan.weights >= 0) and np.all(np.diff(plan.levels) >= 0)
    assert sum_plan((2.19, 0.74), (0.0021, 0.032), 0.4, 60.0) is plan


def test_nothing_to_sum_is_zero():
    assert dipole_seed_sum((4, 4, 4), 1.0, np.array([], int), np.array([]), np.array([5]),
                           np.array([1.0]), np.array([0.1])).tolist() == [[0.0]]
