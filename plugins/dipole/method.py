"""The Jensen dipole as a comparison method, fed by the scene's own reflective shadow map.

Surface samples. Every lit pixel of the shadow map (N·L > 0) is a sample
x_i at its world position, with the flux Φ_i = E_i A_i that reaches its patch
of surface: I times the pixel's area facing a directional light, or I times
its solid angle seen from a point light, whatever the patch's N·L
(:func:`sss_core.lighting.lit_samples.lit_samples`, which reads both from the map's
own frame). With a dielectric boundary the entering flux is further
multiplied by the Fresnel transmittance F_t(η, N·L), and η defaults to the
material's own (:attr:`sss_core.medium.material.MaterialSpec.eta`).

Exitance and radiance. At every scene-mesh vertex x the radiant exitance is
M(x) = Σ_i R_d(|x − x_i|) E_i A_i (Euclidean distance, as in the paper's use
of the dipole on curved objects), and the estimate's ``vertex_radiance`` is
the outgoing radiance towards the camera in the path tracer's unit
(:mod:`sss_core.shading.single_scattering`): diffusion's P1 radiance
F_t(μ_o) (2A + 3μ_i) M / (4π η²), normalised to leave with M
((2 + 3μ_o)/4 · M/π index matched, where Jensen et al.'s S_d has the
Lambertian M/π), plus Jensen et al.'s single-scattering term (eq. 3-5)
along the straight ray to the light, in the same homogeneous medium
(option ``single_scattering``, on by default).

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

from plugins.dipole.model import dipole_exitance
from plugins.dipole.options import DipoleOptions
from sss_core.plugins import (
    Camera,
    MethodEstimate,
    ProgressCallback,
    SSSInputError,
    boundary_coefficient_a,
    check_eta,
    diffuse_fresnel_reflectance,
    fresnel_transmittance,
    lit_samples,
    method_radiance,
    no_progress,
    total_diffuse_reflectance,
    transport_coefficient,
    validate_options,
)

if TYPE_CHECKING:
    from sss_core.plugins import SceneResult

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
        eta = check_eta(opts.eta if opts.eta is not None else scene.settings.material.eta,
                        what="dipole option eta (the index of refraction)")
        index_matched = boundary == "index-matched"
        cluster_mm, near_clusters = opts.cluster_mm, opts.near_clusters
        sigma_s, sigma_a, source = homogeneous_coefficients(scene, policy)
        A = boundary_coefficient_a(1.0 if index_matched else eta)
        progress(0.0, "surface samples from the shadow map")
        light = scene.settings.light
        samples = lit_samples(scene.shadow_map, light)
        points = samples.positions
        # The flux per unit intensity: the kernel weights samples by one number, the colour scales its result.
        power = samples.footprint if index_matched else samples.footprint * fresnel_transmittance(samples.cos_theta, eta)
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
        progress(0.9, "outgoing radiance" + (" and single scattering" if opts.single_scattering else ""))
        radiance, unit_info = method_radiance(scene, camera, exitance, eta=1.0 if index_matched else eta,
                                              coefficients=(sigma_s, sigma_a),
                                              with_single_scattering=opts.single_scattering)
        t_radiance = time.perf_counter()
        progress(1.0, "done")
        sigma_t = sigma_s + sigma_a
        info: dict[str, Any] = {
            "incident_power_w": samples.flux.sum(axis=0).tolist(),
            "entering_power_w": (power.sum() * light.rgb_intensity).tolist(),
            "material": source,
            "sigma_s_prime": sigma_s.tolist(),
            "sigma_a": sigma_a.tolist(),
            "sigma_tr": transport_coefficient(sigma_s, sigma_a).tolist(),
            "boundary": boundary if index_matched else f"dielectric eta {eta}",
            "F_dr": diffuse_fresnel_reflectance(1.0 if index_matched else eta),
            "A": A,
            "total_diffuse_reflectance": total_diffuse_reflectance(sigma_s / sigma_t, A=A).tolist(),
            "surface_samples": int(len(points)),
            "clusters": int(n_clusters),
            "cluster_mm": cluster_mm,
            **unit_info,
        }
        timings = {
            "samples": (t_samples - start) * 1000.0,
            "sum": (t_sum - t_samples) * 1000.0,
            "radiance": (t_radiance - t_sum) * 1000.0,
            "total": (time.perf_counter() - start) * 1000.0,
        }
        return MethodEstimate(radiance, timings_ms=timings, info=info)
