"""The Jensen dipole as a comparison method, fed by the scene's own reflective shadow map.

Surface samples. Every lit pixel of the shadow map (N·L > 0) is a sample
x_i at its world position. The map samples the surface evenly in the light's
projected area, so the flux entering through a pixel's patch does not depend
on its N·L:

- directional light: the patch has area A_i = a / (N·L) for the pixel's
  projected area a (perpendicular to the light) and irradiance E_i = I N·L,
  so E_i A_i = I a;
- point light: the pixel subtends a solid angle ω_i from the light, the patch
  has area ω_i r² / (N·L) and irradiance I N·L / r², so E_i A_i = I ω_i.

a and ω_i are measured from the map itself: the hits, projected on the plane
perpendicular to the light (directional) or onto the tangent plane at unit
distance (point), lie on the map's pixel lattice, and a least-squares fit of
that lattice gives the pixel's area (for a point light ω_i = a cos³θ_i); a fit
that is not a lattice (a map made some other way) is refused. With a
dielectric boundary the entering flux is further multiplied by the Fresnel
transmittance F_t(η, N·L).

Exitance and radiance. At every scene-mesh vertex x the radiant exitance is
M(x) = Σ_i R_d(|x − x_i|) E_i A_i (Euclidean distance, as in the paper's use
of the dipole on curved objects), and the estimate's ``vertex_radiance`` is
the outgoing radiance L = F_t(η, ω_o) M / π (S_d of Jensen et al. eq. 4, with
ω_o towards the camera; F_t = 1 at an index-matched boundary). Only multiple
scattering is modelled (no single-scattering term).

Materials. The dipole needs a homogeneous medium. A heterogeneous material is
refused with an :class:`~sss_core.errors.SSSInputError`, unless
``options={"heterogeneous": "mean"}``, which uses the mean σs' and σa over the
occupied voxels (and says so in ``info``).
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from plugins.dipole.model import (
    boundary_factor,
    dipole_exitance,
    fresnel_diffuse_reflectance,
    fresnel_transmittance,
    total_diffuse_reflectance,
)
from plugins.dipole.options import DipoleOptions
from sss_core.camera import Camera, default_camera
from sss_core.errors import SSSInputError
from sss_core.plugins import MethodEstimate, ProgressCallback, no_progress, validate_options

if TYPE_CHECKING:
    from sss_core.light import Light, ShadowMap
    from sss_core.mesh import Mesh
    from sss_core.pipeline import SceneResult

BOUNDARIES = ("index-matched", "dielectric")


def _orthonormal_pair(axis: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    helper = np.array([1.0, 0.0, 0.0]) if abs(axis[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    first = np.cross(axis, helper)
    first /= np.linalg.norm(first)
    return first, np.cross(axis, first)


def _lattice_cell_area(coords: NDArray[np.float64], rows: NDArray[np.int64], cols: NDArray[np.int64]) -> float:
    """Area of one pixel cell from a least-squares fit coords ≈ origin + col·g_x + row·g_y."""
    design = np.column_stack([np.ones(len(rows)), cols, rows]).astype(np.float64)
    solution, *_ = np.linalg.lstsq(design, coords, rcond=None)
    g_x, g_y = solution[1], solution[2]
    area = abs(float(g_x[0] * g_y[1] - g_x[1] * g_y[0]))
    residual = float(np.abs(design @ solution - coords).max())
    pitch = float(np.sqrt(area))
    if not np.isfinite(area) or area <= 0 or residual > 1e-3 * pitch + 1e-6 * float(np.abs(coords).max()):
        raise SSSInputError(
            "The shadow map's hits do not lie on a regular pixel lattice, so the dipole cannot weight them by area; "
            "it needs the orthographic (directional) or centred perspective (point) map of sss_core.light."
        )
    return area


def surface_samples(
    shadow_map: ShadowMap, light: Light, mesh: Mesh
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Lit samples of a shadow map: positions ``(k, 3)``, E_i A_i / I ``(k,)`` in mm² (or sr), and N·L ``(k,)``.

    Examples
    --------
    >>> import numpy as np
    >>> from sss_core.data import load_sphere
    >>> from sss_core.light import Light, render_shadow_map
    >>> from plugins.dipole.method import surface_samples
    >>> sphere = load_sphere(radius=10.0)
    >>> light = Light(direction=(0, 0, 1))
    >>> _, power, _ = surface_samples(render_shadow_map(sphere, light, resolution=256), light, sphere)
    >>> bool(abs(power.sum() / (np.pi * 10.0**2) - 1) < 0.01)
    True
    """
    lit = shadow_map.lit
    rows, cols = np.nonzero(lit)
    points = shadow_map.position[lit].astype(np.float64)
    n_dot_l = shadow_map.n_dot_l[lit].astype(np.float64)
    if len(points) < 3:
        return points, np.zeros(len(points)), n_dot_l
    if light.kind == "directional":
        towards = light.unit_direction
        e1, e2 = _orthonormal_pair(towards)
        coords = np.column_stack([points @ e1, points @ e2])
        power = np.full(len(points), _lattice_cell_area(coords, rows, cols))
    else:
        eye = np.asarray(light.position, dtype=np.float64)
        lower, upper = mesh.bounds
        forward = (lower + upper) / 2.0 - eye
        forward /= np.linalg.norm(forward)
        e1, e2 = _orthonormal_pair(forward)
        rays = points - eye
        along = rays @ forward
        tangent = rays / along[:, None]
        coords = np.column_stack([tangent @ e1, tangent @ e2])
        cos_theta = along / np.linalg.norm(rays, axis=1)
        power = _lattice_cell_area(coords, rows, cols) * cos_theta**3
    return points, power, n_dot_l


def homogeneous_coefficients(scene: SceneResult, policy: str) -> tuple[NDArray[np.float64], NDArray[np.float64], str]:
    """σs', σa ``(3,)`` of the scene's material, and a sentence on where they came from."""
    occupied = scene.grid.occupancy
    sigma_s = scene.material.sigma_s_prime[occupied]
    sigma_a = scene.material.sigma_a[occupied]
    if len(sigma_s) == 0:
        raise SSSInputError("The scene has no occupied voxels, so it has no material for the dipole.")
    if scene.material.homogeneous:
        return sigma_s[0].astype(np.float64), sigma_a[0].astype(np.float64), f"homogeneous {scene.material.description}"
    if policy == "mean":
        return (
            sigma_s.mean(axis=0),
            sigma_a.mean(axis=0),
            f"mean coefficients of the heterogeneous {scene.material.description} over its occupied voxels",
        )
    raise SSSInputError(
        f"The dipole models homogeneous materials only, and '{scene.material.description}' is heterogeneous; "
        "choose a preset material, or pass the option heterogeneous='mean' to use its mean coefficients."
    )


class DipoleMethod:
    """Jensen et al. 2001 dipole diffusion, integrated over the shadow map's lit samples per vertex."""

    name = "dipole"
    label = "Dipole diffusion (Jensen et al. 2001)"
    options_type = DipoleOptions

    def estimate(
        self,
        scene: SceneResult,
        *,
        camera: Camera | None = None,
        options: Mapping[str, Any] | None = None,
        progress: ProgressCallback | None = None,
    ) -> MethodEstimate:
        """Per-vertex outgoing radiance of the dipole for ``scene`` (see the module documentation)."""
        start = time.perf_counter()
        opts = validate_options("dipole", DipoleOptions, options)
        boundary, policy = opts.boundary, opts.heterogeneous
        progress = progress or no_progress
        description = scene.material.description
        eta = opts.eta if opts.eta is not None else (1.5 if description.split(":")[-1].split("+")[0] == "marble" else 1.3)
        index_matched = boundary == "index-matched"
        cluster_mm, near_clusters = opts.cluster_mm, opts.near_clusters
        sigma_s, sigma_a, source = homogeneous_coefficients(scene, policy)
        A = boundary_factor(eta, index_matched=index_matched)
        progress(0.0, "surface samples from the shadow map")
        light = scene.settings.light
        points, power, n_dot_l = surface_samples(scene.shadow_map, light, scene.mesh)
        if not index_matched:
            power = power * fresnel_transmittance(n_dot_l, eta)
        t_samples = time.perf_counter()
        progress(0.1, f"{len(points)} samples to {len(scene.mesh.vertices)} vertices")
        exitance, n_clusters = dipole_exitance(
            scene.mesh.vertices,
            points,
            power,
            sigma_s,
            sigma_a,
            A=A,
            cluster_mm=cluster_mm,
            near_clusters=near_clusters,
        )
        exitance = exitance * light.rgb_intensity
        t_sum = time.perf_counter()
        radiance = exitance / np.pi
        if not index_matched:
            camera = camera if camera is not None else default_camera(scene.mesh)
            to_eye = np.asarray(camera.position, float) - scene.mesh.vertices
            to_eye /= np.maximum(np.linalg.norm(to_eye, axis=1, keepdims=True), 1e-12)
            cos_out = np.einsum("ij,ij->i", scene.mesh.vertex_normals(), to_eye)
            radiance = radiance * fresnel_transmittance(cos_out, eta)[:, None]
        progress(1.0, "done")
        sigma_t = sigma_s + sigma_a
        info: dict[str, Any] = {
            "material": source,
            "sigma_s_prime": sigma_s.tolist(),
            "sigma_a": sigma_a.tolist(),
            "sigma_tr": np.sqrt(3.0 * sigma_a * sigma_t).tolist(),
            "boundary": boundary if index_matched else f"dielectric eta {eta}",
            "F_dr": 0.0 if index_matched else fresnel_diffuse_reflectance(eta),
            "A": A,
            "total_diffuse_reflectance": total_diffuse_reflectance(sigma_s / sigma_t, A=A).tolist(),
            "surface_samples": int(len(points)),
            "clusters": int(n_clusters),
            "cluster_mm": cluster_mm,
            "vertex_radiance": "outgoing radiance F_t(w_o) M / pi of multiple scattering",
        }
        timings = {
            "samples": (t_samples - start) * 1000.0,
            "sum": (t_sum - t_samples) * 1000.0,
            "total": (time.perf_counter() - start) * 1000.0,
        }
        return MethodEstimate(radiance, timings_ms=timings, info=info)
