"""The shared optics against known values: Fresnel at normal incidence and beyond the critical angle, F_dr by
Egan and Hilgeman's polynomial and by integrating Fresnel, A, σtr, and the η range every method accepts."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import integrate

from sss_core.errors import SSSInputError
from sss_core.medium.optics import (
    ETA_RANGE,
    LUMINANCE_WEIGHTS,
    boundary_coefficient_a,
    check_eta,
    diffuse_fresnel_reflectance,
    fresnel_reflectance,
    fresnel_transmittance,
    luminance,
    transport_coefficient,
)


def _integrated_f_dr(eta: float) -> float:
    """2 ∫₀¹ F_r(μ; 1/η) μ dμ: light inside the medium meeting its boundary, cosine weighted."""
    critical = np.sqrt(1.0 - 1.0 / eta**2)  # beyond it (μ below it) everything is reflected
    value, _ = integrate.quad(lambda mu: 2.0 * mu * float(fresnel_reflectance(mu, 1.0 / eta)), 0.0, 1.0,
                              points=[critical], epsabs=1e-13)
    return float(value)


def test_f_dr_at_eta_1_3_by_the_polynomial_and_by_integrating_fresnel():
    # Egan and Hilgeman: -1.440/1.69 + 0.710/1.3 + 0.668 + 0.0636 * 1.3.
    assert diffuse_fresnel_reflectance(1.3) == pytest.approx(-1.440 / 1.69 + 0.710 / 1.3 + 0.668 + 0.0826800, abs=1e-12)
    assert diffuse_fresnel_reflectance(1.3) == pytest.approx(0.44476, abs=1e-5)
    # Integrating the exact Fresnel reflectance gives 0.44446: the fit is within 0.0004 of it.
    assert _integrated_f_dr(1.3) == pytest.approx(0.44446, abs=1e-5)
    assert diffuse_fresnel_reflectance(1.3) == pytest.approx(_integrated_f_dr(1.3), abs=4e-4)


@pytest.mark.parametrize("eta", [1.05, 1.2, 1.44, 1.5, 1.7, 2.0])
def test_the_polynomial_follows_the_integral_over_the_range_of_materials(eta):
    assert diffuse_fresnel_reflectance(eta) == pytest.approx(_integrated_f_dr(eta), abs=1.1e-3)


def test_an_index_matched_boundary_reflects_nothing():
    assert diffuse_fresnel_reflectance(1.0) == 0.0  # exactly, where the fit would give 0.0016
    assert _integrated_f_dr(1.0 + 1e-12) == pytest.approx(0.0, abs=1e-9)
    assert boundary_coefficient_a(1.0) == 1.0
    np.testing.assert_array_equal(fresnel_transmittance(np.array([1.0, 0.5, 0.01]), 1.0), [1.0, 1.0, 1.0])


def test_fresnel_at_normal_and_grazing_incidence_and_total_internal_reflection():
    for eta in (1.3, 1.5, 2.4):
        assert float(fresnel_reflectance(1.0, eta)) == pytest.approx(((eta - 1) / (eta + 1)) ** 2, abs=1e-15)
        assert float(fresnel_transmittance(0.0, eta)) == 0.0
    # Leaving glass (relative index 1/1.5) past the critical angle, cos θ < sqrt(1 - 1/1.5²) = 0.745.
    np.testing.assert_array_equal(fresnel_reflectance(np.array([0.1, 0.5, 0.74]), 1 / 1.5), [1.0, 1.0, 1.0])
    assert float(fresnel_reflectance(0.76, 1 / 1.5)) < 1.0
    # Stokes relations: entering and leaving at the matching angles transmit the same fraction.
    cos_out = 0.6
    cos_in = np.sqrt(1.0 - (1.0 - cos_out**2) / 1.5**2)
    assert float(fresnel_reflectance(cos_out, 1.5)) == pytest.approx(float(fresnel_reflectance(cos_in, 1 / 1.5)))
    # Brewster's angle: p-polarized light is not reflected, so the unpolarized reflectance is half of r_s².
    brewster = np.cos(np.arctan(1.5))
    r_s = (brewster - 1.5 * np.cos(np.arcsin(np.sin(np.arctan(1.5)) / 1.5))) / (
        brewster + 1.5 * np.cos(np.arcsin(np.sin(np.arctan(1.5)) / 1.5)))
    assert float(fresnel_reflectance(brewster, 1.5)) == pytest.approx(0.5 * r_s**2)


def test_the_boundary_factor_and_sigma_tr():
    f = diffuse_fresnel_reflectance(1.3)
    assert boundary_coefficient_a(1.3) == pytest.approx((1 + f) / (1 - f)) and boundary_coefficient_a(1.3) == pytest.approx(2.6020, abs=1e-4)
    assert boundary_coefficient_a(1.5) > boundary_coefficient_a(1.3) > 1.0
    np.testing.assert_allclose(transport_coefficient(np.array([1.0, 0.0]), np.array([0.01, 0.5])),
                               [np.sqrt(3 * 0.01 * 1.01), np.sqrt(3 * 0.25)])


def test_luminance_weights_are_rec_709_and_add_to_one():
    np.testing.assert_array_equal(LUMINANCE_WEIGHTS, [0.2126, 0.7152, 0.0722])
    assert luminance(np.array([1.0, 1.0, 1.0])) == pytest.approx(1.0)
    np.testing.assert_array_equal(luminance(np.array([[2.0], [3.0]])), [2.0, 3.0])


@pytest.mark.parametrize("bad", [0.0, -1.0, 0.99, 3.01, np.nan, np.inf, "glass", None, True, [1.3]])
def test_an_eta_outside_its_range_or_not_a_number_is_refused(bad):
    with pytest.raises(SSSInputError, match=f"must be a number from {ETA_RANGE[0]:g} to {ETA_RANGE[1]:g}; got"):
        check_eta(bad)
    with pytest.raises(SSSInputError, match="from 1 to 3"):
        diffuse_fresnel_reflectance(bad)  # type: ignore[arg-type]


def test_fresnel_reflectance_refuses_a_non_positive_relative_index():
    with pytest.raises(SSSInputError, match="positive number"):
        fresnel_reflectance(1.0, 0.0)
    assert check_eta("1.4") == 1.4  # a number written as text, as --method-option gives it
