"""Optics shared by every method: Fresnel terms, the diffusion boundary factor, σtr and luminance.

The dipole, the finite-element diffusion and the path-traced reference all
use these; none keeps its own copy, so a fix here reaches them all.

Fresnel reflectance. For unpolarized light meeting a smooth boundary at
incidence cosine μ_i = cos θ_i, from index 1 into relative index η
(η < 1 is light leaving a denser medium), with Snell's law
sin θ_t = sin θ_i / η,

    F_r(μ_i; η) = ½ (r_s² + r_p²),   r_s = (μ_i − η μ_t)/(μ_i + η μ_t),   r_p = (η μ_i − μ_t)/(η μ_i + μ_t),

and 1 beyond the critical angle (total internal reflection). The
transmittance is F_t = 1 − F_r.

Diffuse Fresnel reflectance. F_dr is the cosine-weighted hemispherical
average of F_r for light inside a medium of relative index η meeting its
boundary, ``2 ∫₀¹ F_r(μ; 1/η) μ dμ``. The methods use the polynomial fit of
Egan and Hilgeman (1973), as Jensen et al. (2001, eq. 5) do,

    F_dr(η) ≈ −1.440/η² + 0.710/η + 0.668 + 0.0636 η,

within 0.0011 of the integral for η from 1.05 to 2 (0.005 at 2.5, 0.016 at 3; the tests
check it).
At an index-matched boundary (η = 1) there is no reflection at all and F_dr
is exactly 0; the fit itself gives 0.0016 there, so η = 1 is special-cased.
The diffusion boundary factor is A = (1 + F_dr)/(1 − F_dr), 1 when matched.

Relative indices are accepted from :data:`ETA_RANGE` (1 to 3): below 1 the
fit is meaningless (it gives F_dr < 0 and a negative A at η = 0.5), and no
translucent material of interest is above 3.

σtr. The diffusion-theory decay rate σtr = sqrt(3 σa (σa + σs')) in mm⁻¹.

Luminance. Rec. 709 weights of linear RGB, :data:`LUMINANCE_WEIGHTS`.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from sss_core.errors import SSSInputError

#: The relative indices of refraction the methods accept, inclusive.
ETA_RANGE: tuple[float, float] = (1.0, 3.0)

#: Rec. 709 luminance weights of linear R, G, B.
LUMINANCE_WEIGHTS: NDArray[np.float64] = np.array([0.2126, 0.7152, 0.0722])


def check_eta(eta: object, *, what: str = "index of refraction eta") -> float:
    """``eta`` as a float, refused with one sentence unless it is a number in :data:`ETA_RANGE`.

    Examples
    --------
    >>> from sss_core.medium.optics import check_eta
    >>> check_eta(1.3)
    1.3
    """
    low, high = ETA_RANGE
    try:
        value = float(eta)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise SSSInputError(f"The {what} must be a number from {low:g} to {high:g}; got {eta!r}.") from None
    if isinstance(eta, bool) or not np.isfinite(value) or not low <= value <= high:
        raise SSSInputError(f"The {what} must be a number from {low:g} to {high:g}; got {eta!r}.")
    return value


def fresnel_reflectance(cos_incident: NDArray[np.floating] | float, eta: float) -> NDArray[np.float64]:
    """F_r for unpolarized light from index 1 into relative index ``eta`` (any positive η; see the module doc).

    ``cos_incident`` is the cosine to the normal on the incident side; its
    sign is ignored (the same boundary seen from either side of the normal).

    Examples
    --------
    >>> from sss_core.medium.optics import fresnel_reflectance
    >>> round(float(fresnel_reflectance(1.0, 1.5)), 4)  # ((1.5 - 1) / (1.5 + 1))²
    0.04
    >>> float(fresnel_reflectance(0.5, 1 / 1.5))  # beyond the critical angle going out
    1.0
    """
    eta = float(eta)
    if not np.isfinite(eta) or eta <= 0:
        raise SSSInputError(f"The relative index of refraction must be a positive number; got {eta}.")
    cos_i = np.clip(np.abs(np.asarray(cos_incident, dtype=np.float64)), 0.0, 1.0)
    sin_t2 = (1.0 - cos_i**2) / eta**2
    cos_t = np.sqrt(np.maximum(0.0, 1.0 - sin_t2))
    with np.errstate(divide="ignore", invalid="ignore"):
        r_s = (cos_i - eta * cos_t) / (cos_i + eta * cos_t)
        r_p = (eta * cos_i - cos_t) / (eta * cos_i + cos_t)
        reflectance = 0.5 * (r_s**2 + r_p**2)
    # Grazing incidence reflects everything, and so does total internal reflection.
    return np.asarray(np.where((cos_i > 0.0) & (sin_t2 < 1.0), reflectance, 1.0), dtype=np.float64)


def fresnel_transmittance(cos_incident: NDArray[np.floating] | float, eta: float) -> NDArray[np.float64]:
    """F_t = 1 − F_r crossing from outside (index 1) into relative index ``eta`` in :data:`ETA_RANGE`.

    By reciprocity the same value is the transmittance of light leaving the
    medium towards the direction at ``cos_incident`` outside. Exactly 1 for
    ``eta == 1`` (except at grazing incidence, where it is 0).

    Examples
    --------
    >>> import numpy as np
    >>> from sss_core.medium.optics import fresnel_transmittance
    >>> np.round(fresnel_transmittance(np.array([1.0, 0.5, 0.0]), 1.5), 3)
    array([0.96 , 0.911, 0.   ])
    """
    return 1.0 - fresnel_reflectance(cos_incident, check_eta(eta))


def diffuse_fresnel_reflectance(eta: float) -> float:
    """F_dr, the internal diffuse Fresnel reflectance (Egan and Hilgeman's fit), exactly 0 at ``eta == 1``.

    Examples
    --------
    >>> from sss_core.medium.optics import diffuse_fresnel_reflectance
    >>> diffuse_fresnel_reflectance(1.0), round(diffuse_fresnel_reflectance(1.3), 4)
    (0.0, 0.4448)
    """
    eta = check_eta(eta)
    if eta == 1.0:
        return 0.0
    return float(-1.440 / eta**2 + 0.710 / eta + 0.668 + 0.0636 * eta)


def boundary_coefficient_a(eta: float) -> float:
    """A = (1 + F_dr) / (1 − F_dr), the partial-current boundary factor; 1 when index matched.

    Examples
    --------
    >>> from sss_core.medium.optics import boundary_coefficient_a
    >>> boundary_coefficient_a(1.0), round(boundary_coefficient_a(1.3), 3)
    (1.0, 2.602)
    """
    reflectance = diffuse_fresnel_reflectance(eta)
    return (1.0 + reflectance) / (1.0 - reflectance)


def transport_coefficient(
    sigma_s_prime: NDArray[np.floating] | float, sigma_a: NDArray[np.floating] | float
) -> NDArray[np.float64]:
    """σtr = sqrt(3 σa (σa + σs')) in mm⁻¹, elementwise.

    Examples
    --------
    >>> import numpy as np
    >>> from sss_core.medium.optics import transport_coefficient
    >>> np.round(transport_coefficient(np.array([2.19, 2.62, 3.00]), np.array([0.0021, 0.0041, 0.0071])), 4)
    array([0.1175, 0.1797, 0.2531])
    """
    sigma_s_prime = np.asarray(sigma_s_prime, dtype=np.float64)
    sigma_a = np.asarray(sigma_a, dtype=np.float64)
    return np.asarray(np.sqrt(3.0 * sigma_a * (sigma_a + sigma_s_prime)), dtype=np.float64)


def total_diffuse_reflectance(albedo: NDArray[np.floating] | float, *, A: float = 1.0) -> NDArray[np.float64]:
    """R_d: the dipole's closed-form total diffuse reflectance ∫ R_d(r) 2πr dr for reduced albedo α' = σs'/σt'.

    With s0 = sqrt(3 (1 − α')): R_d = (α'/2) (1 + exp(−(4/3) A s0)) exp(−s0) (Jensen et al. 2001,
    eq. 5 integrated over the plane). The dipole plugin and the spreading model's lit-face level both use it.

    Examples
    --------
    >>> from sss_core.medium.optics import total_diffuse_reflectance
    >>> round(float(total_diffuse_reflectance(0.99904)), 4)
    0.9141
    """
    albedo = np.asarray(albedo, dtype=np.float64)
    root = np.sqrt(3.0 * np.clip(1.0 - albedo, 0.0, None))
    return np.asarray((albedo / 2.0) * (1.0 + np.exp(-(4.0 / 3.0) * A * root)) * np.exp(-root), dtype=np.float64)


def dipole_profile(r: NDArray[np.floating] | float, sigma_s_prime: NDArray[np.floating],
                   sigma_a: NDArray[np.floating], *, A: float = 1.0) -> NDArray[np.float64]:
    """The dipole's diffuse reflectance profile R_d(r) in mm⁻², shape ``r.shape + sigma.shape`` (r in mm).

    R_d(r) = α'/(4π) [z_r (σtr d_r + 1) e^(−σtr d_r) / d_r³ + z_v (σtr d_v + 1) e^(−σtr d_v) / d_v³]
    with z_r = 1/σt', z_v = z_r (1 + 4A/3), d = sqrt(r² + z²) (Jensen et al. 2001, eq. 4).
    The coefficients are taken as valid (positive extinction); the dipole
    plugin and the spreading model's seed sum check theirs.

    Examples
    --------
    >>> import numpy as np
    >>> from sss_core.medium.optics import dipole_profile
    >>> profile = dipole_profile(np.array([0.0, 1.0, 10.0]), np.array([2.19]), np.array([0.0021]))
    >>> bool(np.all(np.diff(profile[:, 0]) < 0))
    True
    """
    sigma_s_prime = np.asarray(sigma_s_prime, dtype=np.float64)
    sigma_a = np.asarray(sigma_a, dtype=np.float64)
    sigma_t = sigma_s_prime + sigma_a
    sigma_tr = transport_coefficient(sigma_s_prime, sigma_a)
    r = np.asarray(r, dtype=np.float64)[..., None]
    z_r = 1.0 / sigma_t
    z_v = z_r * (1.0 + 4.0 * A / 3.0)
    d_r = np.sqrt(r**2 + z_r**2)
    d_v = np.sqrt(r**2 + z_v**2)
    return np.asarray((sigma_s_prime / sigma_t / (4.0 * np.pi)) * (
        z_r * (sigma_tr * d_r + 1.0) * np.exp(-sigma_tr * d_r) / d_r**3
        + z_v * (sigma_tr * d_v + 1.0) * np.exp(-sigma_tr * d_v) / d_v**3), dtype=np.float64)


def dipole_disc_reflectance(radius: float, sigma_s_prime: NDArray[np.floating], sigma_a: NDArray[np.floating], *,
                            A: float = 1.0) -> NDArray[np.float64]:
    """∫₀^ρ R_d(r) 2πr dr, the dipole's reflectance within a disc of radius ρ (mm), in closed form.

    Each source's term z (σtr d + 1) e^(−σtr d)/d³ · 2πr is the r-derivative
    of −2πz e^(−σtr d)/d, so the disc holds (α'/2) Σ z (e^(−σtr z)/z − e^(−σtr d(ρ))/d(ρ)),
    which is :func:`total_diffuse_reflectance` as ρ → ∞.

    Examples
    --------
    >>> import numpy as np
    >>> from sss_core.medium.optics import dipole_disc_reflectance, total_diffuse_reflectance
    >>> ss, sa = np.array([2.19]), np.array([0.0021])
    >>> bool(np.isclose(dipole_disc_reflectance(1e4, ss, sa)[0], total_diffuse_reflectance(ss / (ss + sa))[0]))
    True
    """
    sigma_s_prime = np.asarray(sigma_s_prime, dtype=np.float64)
    sigma_a = np.asarray(sigma_a, dtype=np.float64)
    sigma_t = sigma_s_prime + sigma_a
    sigma_tr = transport_coefficient(sigma_s_prime, sigma_a)
    total = np.zeros_like(sigma_t)
    for z in (1.0 / sigma_t, (1.0 / sigma_t) * (1.0 + 4.0 * A / 3.0)):
        d = np.sqrt(radius * radius + z * z)
        total += z * (np.exp(-sigma_tr * z) / z - np.exp(-sigma_tr * d) / d)
    return np.asarray(sigma_s_prime / sigma_t / 2.0 * total, dtype=np.float64)


def luminance(rgb: NDArray[np.floating]) -> NDArray[np.float64]:
    """Rec. 709 luminance of ``(..., 3)`` linear RGB (a single channel ``(..., 1)`` is its own luminance).

    Examples
    --------
    >>> import numpy as np
    >>> from sss_core.medium.optics import luminance
    >>> float(luminance(np.array([1.0, 1.0, 1.0])))
    1.0
    """
    values = np.asarray(rgb, dtype=np.float64)
    if values.shape[-1] == 1:
        return np.asarray(values[..., 0], dtype=np.float64)
    return np.asarray(values @ LUMINANCE_WEIGHTS, dtype=np.float64)
