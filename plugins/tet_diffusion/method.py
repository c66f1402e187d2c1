"""The tetrahedral diffusion comparison method: scene in, outgoing radiance per scene-mesh vertex out."""

from __future__ import annotations

import time
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from plugins.tet_diffusion.fem import (
    TetMesh,
    lumped_boundary_area,
    radiant_exitance,
    sample_on_grid,
    solve_diffusion,
)
from plugins.tet_diffusion.mesher import TetSettings, tetrahedralize
from plugins.tet_diffusion.options import TetDiffusionOptions
from sss_core.plugins import (
    LitSamples,
    MethodEstimate,
    ProgressCallback,
    boundary_coefficient_a,
    fresnel_transmittance,
    lit_samples,
    method_radiance,
    no_progress,
    sample_at_points,
    validate_options,
)

if TYPE_CHECKING:
    from sss_core.plugins import Camera, SceneResult

def entering_power(scene: SceneResult, eta: float) -> tuple[LitSamples, NDArray[np.float64]]:
    """The scene's lit samples and the power (W) each brings into the object, ``(k, 3)``: its flux times F_t(η, N·L).

    The samples and their flux are the core's (:func:`sss_core.lighting.lit_samples.lit_samples`), read from the shadow
    map's own frame, so this follows any change of the light's framing.
    """
    samples = lit_samples(scene.shadow_map, scene.settings.light)
    return samples, samples.flux * fresnel_transmittance(samples.cos_theta, eta)[:, None]


def material_at_tets(scene: SceneResult, tet_mesh: TetMesh) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """σs' and σa ``(m, 3)`` per tetrahedron: the scene's voxel material interpolated at the centroids.

    Only occupied voxels take part (:func:`sss_core.shading.radiance.sample_at_points`),
    so a tetrahedron at the surface is not diluted by the empty voxels outside.
    """
    centroids = tet_mesh.centroids()
    sigma_s_prime = sample_at_points(scene.grid, scene.material.sigma_s_prime, centroids)
    return sigma_s_prime, sample_at_points(scene.grid, scene.material.sigma_a, centroids)


def _closest_on_surface(vertices: NDArray[np.float64], faces: NDArray[np.int64],
                        points: NDArray[np.float64]) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
    """For each point, the nearest triangle and the barycentric weights of the nearest point on it."""
    import open3d as o3d

    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(o3d.core.Tensor(vertices.astype(np.float32)),  # type: ignore[call-overload]
                        o3d.core.Tensor(faces.astype(np.uint32)))  # type: ignore[call-overload]
    closest = scene.compute_closest_points(o3d.core.Tensor(points.astype(np.float32)))  # type: ignore[call-overload]
    triangle = closest["primitive_ids"].numpy().astype(np.int64)
    uv = closest["primitive_uvs"].numpy().astype(np.float64)
    weights = np.column_stack([1.0 - uv[:, 0] - uv[:, 1], uv[:, 0], uv[:, 1]])
    return triangle, np.clip(weights, 0.0, 1.0)


def boundary_source(tet_mesh: TetMesh, points: NDArray[np.float64], power: NDArray[np.float64]) -> NDArray[np.float64]:
    """The load vector ∫ q v_i dS of point sources of ``power`` (k, C) at ``points`` snapped onto the boundary."""
    faces = tet_mesh.boundary_faces()
    load = np.zeros((tet_mesh.n_vertices, power.shape[1]))
    if len(points) == 0:
        return load
    triangle, weights = _closest_on_surface(tet_mesh.vertices, faces, points)
    corners = faces[triangle]
    for corner in range(3):
        for channel in range(power.shape[1]):
            load[:, channel] += np.bincount(corners[:, corner], weights=weights[:, corner] * power[:, channel],
                                            minlength=tet_mesh.n_vertices)
    return load


class TetDiffusionMethod:
    """Steady diffusion on a tetrahedral mesh of the object (see :mod:`plugins.tet_diffusion`).

    Options: :class:`~plugins.tet_diffusion.options.TetDiffusionOptions`
    (passed as ``options={...}`` to :meth:`estimate`).
    """

    name = "tet-diffusion"
    label = "Diffusion, P1 FEM on tetrahedra"
    options_type = TetDiffusionOptions

    def estimate(
        self,
        scene: SceneResult,
        *,
        camera: Camera | None = None,
        options: Mapping[str, Any] | None = None,
        progress: ProgressCallback | None = None,
    ) -> MethodEstimate:
        """Outgoing radiance per scene-mesh vertex (the path tracer's unit) and mean radiance φ/4π on the voxels."""
        opts = validate_options("tet-diffusion", TetDiffusionOptions, options)
        report = progress or no_progress
        eta = opts.eta  # its range (1 to 3, the optics' ETA_RANGE) is checked by validate_options
        coefficient_a = boundary_coefficient_a(eta)
        tet_settings = TetSettings(target_faces=opts.target_faces, edge_length_fac=opts.edge_length_fac,
                                   stop_energy=opts.stop_energy, epsilon=opts.epsilon)
        timings: dict[str, float] = {}

        def mesher_progress(fraction: float, message: str) -> None:
            report(0.6 * fraction, message)

        start = time.perf_counter()
        tet_mesh, mesh_info = tetrahedralize(scene.mesh, tet_settings, use_cache=opts.use_cache,
                                             progress=mesher_progress)
        timings["tet_mesh"] = (time.perf_counter() - start) * 1000.0
        timings.update({f"tet_mesh_{k}": v for k, v in mesh_info.pop("timings_ms").items()})

        report(0.62, "sampling the material at the tetrahedra")
        start = time.perf_counter()
        sigma_s_prime, sigma_a = material_at_tets(scene, tet_mesh)
        timings["coefficients"] = (time.perf_counter() - start) * 1000.0

        report(0.66, "putting the shadow-map light on the boundary")
        start = time.perf_counter()
        samples, power = entering_power(scene, eta)
        points = samples.positions
        load = boundary_source(tet_mesh, points, power)
        boundary_faces = tet_mesh.boundary_faces()
        area = lumped_boundary_area(tet_mesh, boundary_faces)
        on_boundary = area > 0
        incident_flux = np.zeros_like(load)
        incident_flux[on_boundary] = load[on_boundary] / area[on_boundary, None]
        timings["source"] = (time.perf_counter() - start) * 1000.0

        report(0.7, f"solving diffusion on {tet_mesh.n_vertices} vertices, {tet_mesh.n_tets} tetrahedra")
        start = time.perf_counter()
        phi = solve_diffusion(tet_mesh, sigma_s_prime, sigma_a, load, eta=eta, solver=opts.solver)
        timings["solve"] = (time.perf_counter() - start) * 1000.0

        report(0.9, "radiant exitance at the surface")
        start = time.perf_counter()
        exitance = radiant_exitance(phi, incident_flux, eta=eta)
        triangle, weights = _closest_on_surface(tet_mesh.vertices, boundary_faces, scene.mesh.vertices)
        vertex_exitance = np.einsum("vk,vkc->vc", weights, exitance[boundary_faces[triangle]])
        timings["exitance"] = (time.perf_counter() - start) * 1000.0
        report(0.92, "outgoing radiance" + (" and single scattering" if opts.single_scattering else ""))
        start = time.perf_counter()
        vertex_radiance, unit_info = method_radiance(scene, camera, vertex_exitance, eta=eta,
                                                     with_single_scattering=opts.single_scattering)
        timings["radiance"] = (time.perf_counter() - start) * 1000.0

        volume: NDArray[np.float64] | None = None
        if opts.volume:
            report(0.94, "sampling the fluence on the voxel grid")
            start = time.perf_counter()
            volume = sample_on_grid(tet_mesh, phi / (4.0 * np.pi), origin=scene.grid.origin,
                                    spacing=scene.grid.voxel_size, mask=scene.grid.occupancy)
            timings["volume"] = (time.perf_counter() - start) * 1000.0
        report(1.0, "diffusion done")
        diagonal = float(np.linalg.norm(np.subtract(*scene.mesh.bounds[::-1])))
        info = {
            **mesh_info,
            "tet_vertices": tet_mesh.n_vertices,
            "tets": tet_mesh.n_tets,
            "boundary_faces": int(len(boundary_faces)),
            "edge_length_mm": tet_settings.edge_length_fac * diagonal,
            "eta": eta,
            "boundary_A": coefficient_a,
            "incident_power_w": samples.flux.sum(axis=0).tolist(),
            "entering_power_w": power.sum(axis=0).tolist(),
            "lit_hits": int(len(points)),
            "exitance": "M = (phi/2 - q)/A per scene vertex (W mm^-2); volume is phi/(4 pi)",
            **unit_info,
        }
        return MethodEstimate(vertex_radiance=vertex_radiance, volume_radiance=volume, timings_ms=timings, info=info)
