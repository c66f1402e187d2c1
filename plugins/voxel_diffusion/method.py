"""The voxel diffusion comparison method: scene in, outgoing radiance per scene-mesh vertex and fluence per voxel out."""

from __future__ import annotations

import threading
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from plugins.voxel_diffusion.fvm import VoxelSystem, assemble, check_occupancy, exitance
from plugins.voxel_diffusion.options import SourcePlacement, VoxelDiffusionOptions
from plugins.voxel_diffusion.solver import solve
from plugins.voxel_diffusion.sources import cell_index, deposit, nearest_cells, trilinear_weights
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
    from sss_core.plugins import Camera, MaterialField, Mesh, SceneResult, VoxelGrid


def material_per_voxel(material: MaterialField, occupancy: NDArray[np.bool_]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """σs' and σa ``(n, 3)`` per occupied voxel (C order); a uniform material is not expanded to the grid."""
    n = int(np.count_nonzero(occupancy))
    if material.values is not None:
        scattering, absorption = material.values
        return np.broadcast_to(scattering, (n, 3)), np.broadcast_to(absorption, (n, 3))
    return material.sigma_s_prime[occupancy], material.sigma_a[occupancy]


def extinction_at(scene: SceneResult, points: NDArray[np.float64]) -> NDArray[np.float64]:
    """σt' = σs' + σa ``(k, 3)`` at points, from the occupied voxels around them."""
    material = scene.material
    if material.values is not None:
        return np.broadcast_to(material.values[0] + material.values[1], (len(points), 3))
    return sample_at_points(scene.grid, material.sigma_s_prime, points) + sample_at_points(
        scene.grid, material.sigma_a, points)


def volume_source(scene: SceneResult, eta: float, placement: SourcePlacement = "surface", *,
                  index: NDArray[np.int64] | None = None, nearest: tuple[Any, NDArray[np.int64]] | None = None,
                  ) -> tuple[LitSamples, NDArray[np.float64], NDArray[np.float64]]:
    """The lit samples, the power each brings in ``(k, 3)`` (flux × F_t), and P per occupied voxel ``(n, 3)``.

    ``placement`` "surface" puts each sample's entering power at its hit
    point; "depth" one reduced mean free path 1/σt' (per channel) further
    along its ray. Either way the power is shared among the occupied voxels
    around that point (:func:`plugins.voxel_diffusion.sources.deposit`), so every
    watt that enters is in the source. ``index`` and ``nearest`` are the
    grid's :func:`~plugins.voxel_diffusion.sources.cell_index` and
    :func:`~plugins.voxel_diffusion.sources.nearest_cells`, when the caller keeps them.
    """
    samples = lit_samples(scene.shadow_map, scene.settings.light)
    power = samples.flux * fresnel_transmittance(samples.cos_theta, eta)[:, None]
    grid = scene.grid
    index = cell_index(grid.occupancy) if index is None else index
    if len(samples) == 0:
        return samples, power, np.zeros((grid.n_occupied, 3))
    if placement == "surface":
        return samples, power, deposit(grid.occupancy, origin=grid.origin, voxel_size=grid.voxel_size,
                                      points=samples.positions, power=power, index=index, nearest=nearest)
    source = np.zeros((grid.n_occupied, 3))
    free_path = 1.0 / extinction_at(scene, samples.positions)
    for channel in range(3):
        points = samples.positions - samples.towards_light * free_path[:, channel, None]
        source[:, channel] = deposit(grid.occupancy, origin=grid.origin, voxel_size=grid.voxel_size, points=points,
                                     power=power[:, channel], index=index, nearest=nearest)[:, 0]
    return samples, power, source


@dataclass(eq=False)
class _Prepared:
    """What only changes with the voxels, the material or the boundary: the matrices and their multigrid hierarchies.

    The grid and material are held (and compared by identity): the pipeline
    hands out the same objects while only the light changes.
    """

    grid: VoxelGrid
    material: MaterialField
    mesh: Mesh
    eta: float
    area_correction: bool
    solver: str
    system: VoxelSystem
    index: NDArray[np.int64]
    nearest: tuple[Any, NDArray[np.int64]]
    vertex_weights: sp.csr_matrix
    hierarchies: list[object] = field(default_factory=list)
    phi: NDArray[np.float64] | None = None

    def fits(self, scene: SceneResult, opts: VoxelDiffusionOptions, eta: float) -> bool:
        return (self.grid is scene.grid and self.material is scene.material and self.mesh is scene.mesh
                and self.eta == eta
                and self.area_correction == opts.area_correction and self.solver == opts.solver)


class VoxelDiffusionMethod:
    """Steady diffusion by finite volumes on the scene's own occupied voxels (see :mod:`plugins.voxel_diffusion`).

    Options: :class:`~plugins.voxel_diffusion.options.VoxelDiffusionOptions`.
    An instance keeps the last scene's matrices and multigrid hierarchies, so
    a frame in which only the light moved solves at once; a new grid or
    material (a deforming object, a new resolution) assembles afresh.
    """

    name = "voxel-diffusion"
    label = "Diffusion, finite volumes on the voxels"
    options_type = VoxelDiffusionOptions

    def __init__(self) -> None:
        self._prepared: _Prepared | None = None
        self._lock = threading.Lock()

    def estimate(
        self,
        scene: SceneResult,
        *,
        camera: Camera | None = None,
        options: Mapping[str, Any] | None = None,
        progress: ProgressCallback | None = None,
    ) -> MethodEstimate:
        """Outgoing radiance per scene-mesh vertex (the path tracer's unit) and mean radiance φ/4π on the voxels."""
        opts = validate_options("voxel-diffusion", VoxelDiffusionOptions, options)
        report = progress or no_progress
        eta = opts.eta  # its range (1 to 3, the optics' ETA_RANGE) is checked by validate_options
        grid = scene.grid
        check_occupancy(grid.occupancy)
        timings: dict[str, float] = {}
        with self._lock:
            report(0.0, f"finite volumes on {grid.n_occupied} voxels")
            start = time.perf_counter()
            prepared = self._prepared
            reused = prepared is not None and prepared.fits(scene, opts, eta)
            if prepared is None or not reused:
                sigma_s_prime, sigma_a = material_per_voxel(scene.material, grid.occupancy)
                system = assemble(grid.occupancy, sigma_s_prime, sigma_a, voxel_size=grid.voxel_size, eta=eta,
                                  area_correction=opts.area_correction)
                index = cell_index(grid.occupancy)
                # The exitance lives on the open cells; the scene's vertices read it with fixed weights.
                open_index = np.full(grid.shape, -1, dtype=np.int64)
                open_index.reshape(-1)[np.flatnonzero(grid.occupancy)[system.open_cells]] = np.arange(
                    len(system.open_cells))
                # One k-d tree over the open cells serves both numberings: the vertices' (open cells) and the sources'.
                tree, open_numbers = nearest_cells(open_index)
                weights = trilinear_weights(open_index, origin=grid.origin, voxel_size=grid.voxel_size,
                                            points=scene.mesh.vertices, nearest=(tree, open_numbers))
                nearest = (tree, system.open_cells[open_numbers])
                prepared = _Prepared(grid, scene.material, scene.mesh, eta, opts.area_correction, opts.solver, system,
                                     index, nearest, weights)
                self._prepared = prepared
            system = prepared.system
            timings["assemble"] = (time.perf_counter() - start) * 1000.0

            report(0.2, f"putting the shadow-map light into the voxels ({opts.source})")
            start = time.perf_counter()
            samples, power, source = volume_source(scene, eta, opts.source, index=prepared.index,
                                                  nearest=prepared.nearest)
            timings["source"] = (time.perf_counter() - start) * 1000.0

            report(0.3, "solving diffusion" + (" (matrices kept from the last frame)" if reused else ""))
            start = time.perf_counter()
            initial = prepared.phi if (opts.warm_start and reused) else None
            phi, iterations = solve(system, source, solver=opts.solver, tolerance=opts.tolerance,
                                    hierarchies=prepared.hierarchies, initial=initial)
            prepared.phi = phi
            timings["solve"] = (time.perf_counter() - start) * 1000.0

        report(0.85, "radiant exitance at the surface")
        start = time.perf_counter()
        leaving = exitance(system, phi)
        vertex_exitance = np.asarray(prepared.vertex_weights @ leaving, dtype=np.float64)
        timings["exitance"] = (time.perf_counter() - start) * 1000.0
        report(0.9, "outgoing radiance" + (" and single scattering" if opts.single_scattering else ""))
        start = time.perf_counter()
        vertex_radiance, unit_info = method_radiance(scene, camera, vertex_exitance, eta=eta,
                                                     with_single_scattering=opts.single_scattering)
        timings["radiance"] = (time.perf_counter() - start) * 1000.0

        volume: NDArray[np.float64] | None = None
        if opts.volume:
            start = time.perf_counter()
            volume = np.zeros((*grid.shape, 3))
            volume[grid.occupancy] = phi / (4.0 * np.pi)
            timings["volume"] = (time.perf_counter() - start) * 1000.0
        report(1.0, "voxel diffusion done")

        cell_volume = grid.voxel_size**3
        sigma_a_cells = material_per_voxel(scene.material, grid.occupancy)[1]
        info = {
            "voxels": system.n_cells,
            "open_voxels": int(len(system.open_cells)),
            "surface_area_mm2": float(system.open_area.sum()),
            "eta": eta,
            "boundary_A": boundary_coefficient_a(eta),
            "solver": opts.solver,
            "iterations": iterations,
            "matrix_reused": bool(reused),
            "lit_hits": int(len(samples)),
            "incident_power_w": samples.flux.sum(axis=0).tolist(),
            "entering_power_w": power.sum(axis=0).tolist(),
            "exitant_power_w": (leaving * system.open_area[:, None]).sum(axis=0).tolist(),
            # einsum: numpy's sum over axis 0 of an (n, 3) product took 12 ms a frame at R = 128, this 3 ms.
            "absorbed_power_w": (np.einsum("ij,ij->j", sigma_a_cells, phi) * cell_volume).tolist(),
            "source": ("entering power (flux x F_t) of each shadow-map hit, " + (
                "at the hit" if opts.source == "surface" else "one reduced mean free path 1/sigma_t' along its ray")),
            "exitance": "M = phi/(h/(2D) + 2A) at the open voxels, per scene vertex (W mm^-2); volume is phi/(4 pi)",
            **unit_info,
        }
        return MethodEstimate(vertex_radiance=vertex_radiance, volume_radiance=volume, timings_ms=timings, info=info)
