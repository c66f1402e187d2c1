"""The classical dipole of Jensen, Marschner, Levoy and Hanrahan (SIGGRAPH 2001), as pure functions.

For a homogeneous medium with reduced scattering σs', absorption σa (mm⁻¹)
and relative index of refraction η, the diffuse reflectance profile is

    R_d(r) = α'/(4π) [ z_r (σtr d_r + 1) e^(−σtr d_r) / d_r³ + z_v (σtr d_v + 1) e^(−σtr d_v) / d_v³ ]

with σt' = σa + σs', α' = σs'/σt', σtr = sqrt(3 σa σt'), the real source at
depth z_r = 1/σt', the virtual source at height z_v = z_r (1 + 4A/3),
d_r = sqrt(r² + z_r²), d_v = sqrt(r² + z_v²), and A = (1 + F_dr)/(1 − F_dr)
from the diffuse Fresnel reflectance F_dr (:mod:`sss_core.medium.optics`, shared
with the other methods: A = 1 exactly at an index-matched boundary).

Its integral over the plane has the closed form (Jensen et al., eq. 14)

    R_d = ∫ R_d(r) 2πr dr = (α'/2) (1 + e^(−(4/3) A sqrt(3(1 − α')))) e^(−sqrt(3(1 − α')))

which the tests check against numerical quadrature.
"""

from __future__ import annotations

import numba
import numpy as np
from numpy.typing import NDArray

from sss_core.plugins import SSSInputError, dipole_profile, transport_coefficient


def _coefficients(
    sigma_s_prime: NDArray[np.floating], sigma_a: NDArray[np.floating]
) -> tuple[NDArray[np.float64], ...]:
    sigma_s_prime = np.asarray(sigma_s_prime, dtype=np.float64)
    sigma_a = np.asarray(sigma_a, dtype=np.float64)
    if np.any(~np.isfinite(sigma_s_prime)) or np.any(~np.isfinite(sigma_a)) or np.any(sigma_a < 0):
        raise SSSInputError("The dipole needs finite, non-negative absorption and reduced scattering coefficients.")
    sigma_t = sigma_s_prime + sigma_a
    if np.any(sigma_t <= 0):
        raise SSSInputError(
            "The dipole needs a positive extinction (absorption plus reduced scattering) in every channel."
        )
    return sigma_t, sigma_s_prime / sigma_t, transport_coefficient(sigma_s_prime, sigma_a)


def diffuse_reflectance_profile(
    r: NDArray[np.floating], sigma_s_prime: NDArray[np.floating], sigma_a: NDArray[np.floating], *, A: float = 1.0
) -> NDArray[np.float64]:
    """R_d(r) in mm⁻², shape ``r.shape + sigma.shape`` (r in mm).

    Examples
    --------
    >>> import numpy as np
    >>> from plugins.dipole.model import diffuse_reflectance_profile
    >>> profile = diffuse_reflectance_profile(np.array([0.0, 1.0, 10.0]), np.array([2.19]), np.array([0.0021]))
    >>> bool(np.all(np.diff(profile[:, 0]) < 0))
    True
    """
    _coefficients(sigma_s_prime, sigma_a)  # checked here: one sentence for impossible coefficients
    return dipole_profile(r, sigma_s_prime, sigma_a, A=A)


@numba.njit(cache=True)
def _profile(r2: float, z_r: float, z_v: float, sigma_tr: float, scale: float) -> float:
    d_r = np.sqrt(r2 + z_r * z_r)
    d_v = np.sqrt(r2 + z_v * z_v)
    return scale * (
        z_r * (sigma_tr * d_r + 1.0) * np.exp(-sigma_tr * d_r) / (d_r * d_r * d_r)
        + z_v * (sigma_tr * d_v + 1.0) * np.exp(-sigma_tr * d_v) / (d_v * d_v * d_v)
    )


@numba.njit(parallel=True, cache=True)
def _exitance_kernel(
    targets: NDArray[np.float64],
    points: NDArray[np.float64],
    weights: NDArray[np.float64],
    cluster_start: NDArray[np.int64],
    centroids: NDArray[np.float64],
    cluster_weight: NDArray[np.float64],
    near2: float,
    z_r: NDArray[np.float64],
    z_v: NDArray[np.float64],
    sigma_tr: NDArray[np.float64],
    scale: NDArray[np.float64],
) -> NDArray[np.float64]:
    n_targets = targets.shape[0]
    n_channels = z_r.shape[0]
    n_clusters = centroids.shape[0]
    out = np.zeros((n_targets, n_channels))
    for t in numba.prange(n_targets):
        x, y, z = targets[t, 0], targets[t, 1], targets[t, 2]
        for k in range(n_clusters):
            dx, dy, dz = centroids[k, 0] - x, centroids[k, 1] - y, centroids[k, 2] - z
            d2 = dx * dx + dy * dy + dz * dz
            if d2 >= near2:
                for c in range(n_channels):
                    out[t, c] += cluster_weight[k] * _profile(d2, z_r[c], z_v[c], sigma_tr[c], scale[c])
            else:
                for s in range(cluster_start[k], cluster_start[k + 1]):
                    ex, ey, ez = points[s, 0] - x, points[s, 1] - y, points[s, 2] - z
                    e2 = ex * ex + ey * ey + ez * ez
                    for c in range(n_channels):
                        out[t, c] += weights[s] * _profile(e2, z_r[c], z_v[c], sigma_tr[c], scale[c])
    return out


def dipole_exitance(
    targets: NDArray[np.floating],
    points: NDArray[np.floating],
    power: NDArray[np.floating],
    sigma_s_prime: NDArray[np.floating],
    sigma_a: NDArray[np.floating],
    *,
    A: float = 1.0,
    cluster_mm: float = 1.0,
    near_clusters: float = 3.0,
) -> tuple[NDArray[np.float64], int]:
    """Radiant exitance M(x) = Σ_i R_d(|x − x_i|) Φ_i at ``targets`` from surface samples.

    Parameters
    ----------
    targets : numpy.ndarray
        ``(n, 3)`` points (mm) where M is wanted.
    points : numpy.ndarray
        ``(k, 3)`` lit surface samples x_i (mm).
    power : numpy.ndarray
        ``(k,)`` Φ_i = E_i A_i, the flux entering at each sample (same units as the result × mm²).
    sigma_s_prime, sigma_a : numpy.ndarray
        ``(C,)`` coefficients per channel, mm⁻¹.
    A : float, default: 1.0
    cluster_mm : float, default: 1.0
        Samples are grouped in cubic cells of this size; a cell further than
        ``near_clusters * cluster_mm`` from a target counts as one sample at
        its power-weighted centroid, nearer cells sample by sample.
    near_clusters : float, default: 3.0

    Returns
    -------
    exitance : numpy.ndarray
        ``(n, C)``.
    n_clusters : int

    Examples
    --------
    >>> import numpy as np
    >>> from plugins.dipole.model import dipole_exitance
    >>> m, _ = dipole_exitance(np.zeros((1, 3)), np.array([[1.0, 0, 0]]), np.array([1.0]),
    ...                        np.array([1.0]), np.array([0.01]))
    >>> m.shape
    (1, 1)
    """
    targets = np.ascontiguousarray(targets, dtype=np.float64).reshape(-1, 3)
    points = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 3)
    power = np.ascontiguousarray(power, dtype=np.float64).reshape(-1)
    if len(points) != len(power):
        raise SSSInputError(
            f"Each surface sample needs one power value; got {len(points)} samples and {len(power)} values."
        )
    if not np.isfinite(cluster_mm) or cluster_mm <= 0:
        raise SSSInputError(f"The dipole cluster size must be a positive length in mm; got {cluster_mm}.")
    sigma_t, albedo, sigma_tr = _coefficients(sigma_s_prime, sigma_a)
    n_channels = len(sigma_t)
    if len(points) == 0 or len(targets) == 0:
        return np.zeros((len(targets), n_channels)), 0
    z_r = 1.0 / sigma_t
    z_v = z_r * (1.0 + 4.0 * A / 3.0)
    cell = np.floor((points - points.min(axis=0)) / cluster_mm).astype(np.int64)
    _, cluster_of = np.unique(cell, axis=0, return_inverse=True)
    cluster_of = cluster_of.reshape(-1)
    order = np.argsort(cluster_of, kind="stable")
    points, power, cluster_of = points[order], power[order], cluster_of[order]
    counts = np.bincount(cluster_of)
    cluster_start = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    cluster_weight = np.bincount(cluster_of, weights=power).astype(np.float64)
    safe = np.where(cluster_weight != 0, cluster_weight, 1.0)
    centroids = np.stack([np.bincount(cluster_of, weights=power * points[:, k]) / safe for k in range(3)], axis=1)
    exitance = _exitance_kernel(
        targets,
        points,
        power,
        cluster_start,
        np.ascontiguousarray(centroids),
        cluster_weight,
        float((near_clusters * cluster_mm) ** 2),
        z_r,
        z_v,
        sigma_tr,
        albedo / (4.0 * np.pi),
    )
    return exitance, len(counts)
