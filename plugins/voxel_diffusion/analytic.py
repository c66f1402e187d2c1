r"""The exact 1-D diffusion solution of a layered slab lit by a plane source at a depth: the tests' answer.

An infinitely wide slab 0 ≤ z ≤ d is made of layers, each with its own σs'
and σa (mm⁻¹). A plane source of S W mm⁻² sits at depth z₀ inside it (the
voxel method deposits the entering light at z₀ = 1/σt'). Per layer the fluence
solves −D φ'' + σa φ = 0, so φ = a e^{−(z−z_lo)/L} + b e^{(z−z_hi)/L} on each
piece [z_lo, z_hi] between consecutive break points (the layer interfaces
and z₀), L = sqrt(D/σa) (φ is linear where σa = 0). Conditions:

- the partial-current (Robin) boundary with no incident flux on both faces,
  φ − 2AD φ' = 0 at z = 0 and φ + 2AD φ' = 0 at z = d;
- at every interface φ and the current D φ' are continuous;
- at z₀ φ is continuous and the current jumps by the source,
  D φ'(z₀⁻) − D φ'(z₀⁺) = S.

Two unknowns per piece, one linear system. The radiant exitance of the faces
is M = φ/(2A) there: the slab's diffuse reflectance and transmittance.

As z₀ → 0 the source becomes the boundary flux of
:func:`plugins.tet_diffusion.fem.slab_fluence`: φ − 2AD φ' = 2AS at z = 0,
that function's condition with flux (1 − F_dr)·A·S/2 (the tests check it).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from sss_core.plugins import SSSInputError, boundary_coefficient_a


def layered_slab_fluence(
    depth: NDArray[np.floating] | float,
    *,
    layers: Sequence[tuple[float, float, float]],
    source_depth: float,
    source: float = 1.0,
    eta: float = 1.0,
) -> NDArray[np.float64]:
    """φ(z) of a layered slab with a plane source of ``source`` W mm⁻² at ``source_depth`` (see the module doc).

    Parameters
    ----------
    depth : array_like
        Depths z in mm, 0 to the slab's thickness.
    layers : sequence of (thickness, sigma_s_prime, sigma_a)
        From the lit face z = 0 down, mm and mm⁻¹; σa > 0 or σa = 0 both work.
    source_depth : float
        z₀, strictly inside the slab.
    source : float, default: 1.0
    eta : float, default: 1.0
        Relative index of refraction of both faces.

    Examples
    --------
    >>> from plugins.voxel_diffusion.analytic import layered_slab_fluence
    >>> phi = layered_slab_fluence([0.0, 1.0], layers=[(1.0, 1.0, 0.0)], source_depth=0.5)
    >>> [round(float(v), 6) for v in phi]  # no absorption, symmetric: each face lets out S/2, φ = 2A·S/2
    [1.0, 1.0]
    """
    if not layers:
        raise SSSInputError("A layered slab needs at least one layer.")
    thickness = float(sum(t for t, _, _ in layers))
    if not 0.0 < source_depth < thickness:
        raise SSSInputError(f"The source depth must lie inside the slab (0 to {thickness} mm); got {source_depth}.")
    coefficient_a = boundary_coefficient_a(eta)
    interfaces = np.cumsum([t for t, _, _ in layers])
    breaks = np.unique(np.concatenate([[0.0], interfaces, [source_depth]]))
    pieces = []
    for lo, hi in zip(breaks[:-1], breaks[1:], strict=True):
        layer = min(int(np.searchsorted(interfaces, 0.5 * (lo + hi))), len(layers) - 1)
        _, scattering, absorption = layers[layer]
        diffusion = 1.0 / (3.0 * (scattering + absorption))
        pieces.append((lo, hi, diffusion, np.sqrt(diffusion / absorption) if absorption > 0 else np.inf))

    def basis(piece: int, z: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Values and derivatives of the piece's two functions at z."""
        lo, hi, _, length = pieces[piece]
        if np.isinf(length):  # φ = a + b (z − lo)/(hi − lo): linear without absorption
            return np.array([1.0, (z - lo) / (hi - lo)]), np.array([0.0, 1.0 / (hi - lo)])
        down, up = np.exp(-(z - lo) / length), np.exp((z - hi) / length)
        return np.array([down, up]), np.array([-down / length, up / length])

    count = len(pieces)
    matrix = np.zeros((2 * count, 2 * count))
    rhs = np.zeros(2 * count)
    value, slope = basis(0, 0.0)
    matrix[0, 0:2] = value - 2 * coefficient_a * pieces[0][2] * slope
    value, slope = basis(count - 1, thickness)
    matrix[1, 2 * count - 2:] = value + 2 * coefficient_a * pieces[-1][2] * slope
    for k in range(count - 1):
        z = pieces[k][1]
        left_value, left_slope = basis(k, z)
        right_value, right_slope = basis(k + 1, z)
        row = 2 + 2 * k
        matrix[row, 2 * k:2 * k + 2], matrix[row, 2 * k + 2:2 * k + 4] = left_value, -right_value
        matrix[row + 1, 2 * k:2 * k + 2] = pieces[k][2] * left_slope
        matrix[row + 1, 2 * k + 2:2 * k + 4] = -pieces[k + 1][2] * right_slope
        rhs[row + 1] = source if np.isclose(z, source_depth) else 0.0
    coefficients = np.linalg.solve(matrix, rhs)
    z = np.atleast_1d(np.asarray(depth, dtype=np.float64))
    out = np.empty_like(z)
    for position, point in enumerate(z):
        piece = min(max(int(np.searchsorted(breaks, point, side="right")) - 1, 0), count - 1)
        out[position] = basis(piece, float(point))[0] @ coefficients[2 * piece:2 * piece + 2]
    return out.reshape(np.shape(depth))
