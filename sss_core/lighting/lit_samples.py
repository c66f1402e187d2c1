"""The lit surface samples of a reflective shadow map, with the flux each one brings in.

Every lit pixel of the map (N·L > 0) is a sample of the surface at its first
hit x_i. The map samples the surface evenly in what the light sees, so the
flux reaching the patch of surface a pixel covers does not depend on the
slope of that patch:

- directional light: the pixel covers an area a (mm²) of the plane facing the
  light, hence a / (N·L) of the surface, where the irradiance is I N·L; the
  flux is Φ_i = I a;
- point light: the pixel covers a solid angle ω_i (sr) seen from the light,
  hence ω_i r² / (N·L) of the surface at distance r, where the irradiance is
  I N·L / r²; the flux is Φ_i = I ω_i.

a and ω_i come from the map's own :class:`~sss_core.lighting.light.ShadowMapFrame`
(:meth:`~sss_core.lighting.light.ShadowMapFrame.pixel_footprint`), so a method that
uses these samples follows any change of the light's framing. Summed over the
samples, the flux is the light's power through the object's silhouette
(directional: I times its projected area; point: I times the solid angle it
subtends), to the map's pixel size. The flux is what arrives at the surface;
what crosses a dielectric boundary is F_t(η, N·L) of it
(:func:`sss_core.medium.optics.fresnel_transmittance`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from sss_core.lighting.light import Light, ShadowMap


@dataclass(frozen=True, eq=False)
class LitSamples:
    """The lit samples of a shadow map.

    Parameters
    ----------
    positions : numpy.ndarray
        ``(k, 3)`` first hits x_i, mm.
    towards_light : numpy.ndarray
        ``(k, 3)`` unit vectors L from each hit towards the light.
    cos_theta : numpy.ndarray
        ``(k,)`` N·L with the hit face's normal, in (0, 1].
    footprint : numpy.ndarray
        ``(k,)`` each pixel's measure: mm² of the plane facing a directional
        light, or the solid angle in sr seen from a point light.
    flux : numpy.ndarray
        ``(k, 3)`` Φ_i = I · footprint per RGB channel, the light reaching the
        sample's patch of surface.
    pixels : numpy.ndarray
        ``(k, 2)`` the (row, col) of each sample in the map.
    """

    positions: NDArray[np.float64]
    towards_light: NDArray[np.float64]
    cos_theta: NDArray[np.float64]
    footprint: NDArray[np.float64]
    flux: NDArray[np.float64]
    pixels: NDArray[np.int64]

    def __len__(self) -> int:
        return int(len(self.positions))


def lit_samples(shadow_map: ShadowMap, light: Light) -> LitSamples:
    """The lit surface samples of ``shadow_map`` and the flux of ``light`` each receives (see the module doc).

    ``light`` gives the intensity and colour; its geometry must be the one
    the map was traced from (a map is refused with one sentence otherwise).

    Examples
    --------
    >>> import numpy as np
    >>> from sss_core.geometry.models import load_sphere
    >>> from sss_core.lighting.light import Light, render_shadow_map
    >>> from sss_core.lighting.lit_samples import lit_samples
    >>> sphere, light = load_sphere(radius=10.0), Light(direction=(0, 0, 1), intensity=2.0)
    >>> samples = lit_samples(render_shadow_map(sphere, light, resolution=256), light)
    >>> power = samples.flux[:, 0].sum()  # about I times the silhouette, a disc of radius 10 mm
    >>> bool(abs(power / (2.0 * np.pi * 10.0**2) - 1) < 0.01)
    True
    """
    frame = shadow_map.frame
    frame.check_light(light)
    lit = shadow_map.lit
    rows, cols = np.nonzero(lit)
    positions = shadow_map.position[rows, cols].astype(np.float64)
    cos_theta = shadow_map.n_dot_l[rows, cols].astype(np.float64)
    footprint = frame.pixel_footprint(rows, cols)
    if frame.kind == "directional":
        towards = np.broadcast_to(-frame.w, positions.shape).copy()
    else:
        towards = frame.eye - positions
        towards /= np.linalg.norm(towards, axis=1, keepdims=True)
    flux = footprint[:, None] * light.rgb_intensity[None, :]
    return LitSamples(positions, towards, cos_theta, footprint, flux, np.column_stack([rows, cols]).astype(np.int64))
