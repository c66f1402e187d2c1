"""The result of one scene: every stage's output for one set of settings, and what is derived from them on demand.

:class:`SceneResult` is what :meth:`sss_core.pipeline.Pipeline.update` returns and what every client reads: the
window, the exports, the comparison methods (through :mod:`sss_core.plugins`). The fields are the stages' outputs;
the radiance field, κ as a field, the spreading and soft models' depths and a picked voxel's path density are made
from them on first use.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from sss_core.geometry.mesh import Mesh
from sss_core.geometry.voxelize import VoxelGrid
from sss_core.lighting.light import ShadowMap
from sss_core.lighting.seeds import Seeds, light_voxel
from sss_core.medium.material import MaterialField, attenuation_field
from sss_core.medium.optics import check_eta
from sss_core.settings import SceneSettings
from sss_core.shading.radiance import radiance_field
from sss_core.shading.spreading import seed_flux, spreading_depth
from sss_core.solver.paths import OpticalPaths
from sss_core.solver.soft import check_temperature
from sss_core.solver.soft_solve import SoftRows
from sss_core.solver.soft_voxels import VoxelAdjacency, path_density, soft_optical_depth, voxel_adjacency


@dataclass(frozen=True, eq=False)
class SceneResult:
    """Every stage's output for one set of settings, plus the time each stage took this update."""

    settings: SceneSettings
    mesh: Mesh
    grid: VoxelGrid
    material: MaterialField
    attenuation: NDArray[np.float64]
    shadow_map: ShadowMap
    seeds: Seeds
    paths: OpticalPaths
    vertex_radiance: NDArray[np.float64]
    timings_ms: dict[str, float]
    recomputed: tuple[str, ...]
    #: ``(C, nx, ny, nz)`` −ln(L/I) of the radiance model at the surface shell the vertices read (inf elsewhere);
    #: None for ``paper``, where it is D itself; for ``soft``, D_T in every voxel.
    radiance_depth: NDArray[np.float64] | None = None
    #: What ran the stages: "cpu" or "gpu" (``settings.backend`` resolved on this machine).
    backend: str = "cpu"
    #: The voxel graph the ``soft`` model solved on, when it ran (else made on first use by :attr:`adjacency`).
    soft_graph: VoxelAdjacency | None = None

    @property
    def light_inside(self) -> bool:
        """Whether the light is a point light inside the object (a source in the medium, its own seed)."""
        return light_voxel(self.grid, self.settings.light) is not None

    @functools.cached_property
    def kappa(self) -> NDArray[np.float64]:
        """``(nx, ny, nz, 3)`` κ in mm⁻¹, 0 outside the object.

        The kappa stage keeps a uniform material's κ as three values
        (``attenuation``, ``(3,)``), which is all the solver needs; the field
        is made here on first use (slices, exports, the scipy oracle).
        """
        if self.attenuation.ndim == 1:
            return attenuation_field(self.material, mode=self.settings.coefficient_mode)
        return self.attenuation

    @functools.cached_property
    def radiance(self) -> NDArray[np.float64]:
        """``(nx, ny, nz, 3)`` radiance of the settings' model (``paper``: I·exp(−D)), made on first use."""
        model = self.settings.radiance_model
        depth = self.paths.optical_depth if model == "paper" else np.moveaxis(
            self.spreading_depth() if model == "spreading" else self.soft_depth(), 0, -1)
        return radiance_field(depth, self.settings.light.rgb_intensity)

    @property
    def optical_depth(self) -> NDArray[np.float64]:
        """``(nx, ny, nz, 3)`` the optical depth the model shades with: D_T for ``soft``, the solver's D otherwise."""
        if self.settings.radiance_model == "soft":
            return np.moveaxis(self.soft_depth(), 0, -1)
        return self.paths.optical_depth

    def soft_depth(self, temperature: float | None = None) -> NDArray[np.float64]:
        """``(C, nx, ny, nz)`` D_T of the ``soft`` model (:mod:`sss_core.solver.soft`) in every voxel.

        At the settings' temperature by default (then kept: the shade stage's own when the model is ``soft``).
        """
        if temperature is None or check_temperature(temperature) == self.settings.temperature:
            return self._soft_depth
        return soft_optical_depth(self.adjacency, self.attenuation, self.paths, self.seeds.voxel_index,
                                  self.seeds.initial_depth, temperature=temperature, rows=self._soft_rows)

    @functools.cached_property
    def _soft_rows(self) -> SoftRows:
        """The soft solve's rows without T for this result's paths, kept from one temperature to the next."""
        return SoftRows()

    def path_density(self, voxel: int, temperature: float | None = None) -> NDArray[np.float64]:
        """``(C, nx, ny, nz)`` how often the paths that bring ``voxel`` its light cross each voxel, at T.

        ``voxel`` is a C-order linear index of an occupied voxel (for a point in mm:
        :func:`~sss_core.solver.soft_voxels.nearest_occupied_voxel`); T is the settings' temperature by default, and at 0 the
        density is 1 on the solver's best path and 0 elsewhere (:func:`~sss_core.solver.soft_voxels.path_density`).
        """
        chosen = self.settings.temperature if temperature is None else check_temperature(temperature)
        return path_density(self.adjacency, self.attenuation, self.paths, self.seeds.voxel_index,
                            self.seeds.initial_depth, int(voxel), temperature=chosen)

    @functools.cached_property
    def adjacency(self) -> VoxelAdjacency:
        """The solver's voxel graph as CSR rows (:func:`~sss_core.solver.soft_voxels.voxel_adjacency`), made on first use."""
        if self.soft_graph is not None:
            return self.soft_graph
        return voxel_adjacency(self.grid.occupancy, self.grid.voxel_size, neighbourhood=self.settings.neighbourhood)

    @functools.cached_property
    def _soft_depth(self) -> NDArray[np.float64]:
        if self.settings.radiance_model == "soft" and self.radiance_depth is not None:
            return self.radiance_depth
        return soft_optical_depth(self.adjacency, self.attenuation, self.paths, self.seeds.voxel_index,
                                  self.seeds.initial_depth, temperature=self.settings.temperature, rows=self._soft_rows)

    def spreading_depth(self) -> NDArray[np.float64]:
        """``(C, nx, ny, nz)`` −ln(L/I) of the ``spreading`` model in every voxel, whatever the settings' model."""
        return self._spreading_depth

    @functools.cached_property
    def _spreading_depth(self) -> NDArray[np.float64]:
        return spreading_depth(
            self.paths, self.seeds.voxel_index, self.seeds.initial_depth, self.material,
            eta=check_eta(self.settings.material.eta),
            seed_flux=seed_flux(self.shadow_map, self.settings.light, self.seeds.hits), voxel_size=self.grid.voxel_size,
            neighbourhood=self.settings.neighbourhood,
        )

    @property
    def seed_irradiance(self) -> NDArray[np.float64]:
        """``(nx, ny, nz, 3)`` E_s at seed voxels, 0 elsewhere."""
        out = np.zeros((*self.grid.shape, 3))
        out.reshape(-1, 3)[self.seeds.voxel_index] = self.seeds.factor[:, None] * self.settings.light.rgb_intensity
        return out

    def statistics(self) -> dict[str, Any]:
        """Run statistics for the JSON export."""
        return {
            "model": self.mesh.name,
            "grid_shape": list(self.grid.shape),
            "voxel_size_mm": self.grid.voxel_size,
            "occupied_voxels": self.grid.n_occupied,
            "seeds": len(self.seeds),
            "neighbourhood": self.settings.neighbourhood,
            "coefficient_mode": self.settings.coefficient_mode,
            "material": self.material.description,
            "solver": self.paths.algorithm,
            "solver_reason": self.paths.reason,
            "backend": self.backend,
            "radiance_model": self.settings.radiance_model,
            **({"temperature": self.settings.temperature} if self.settings.radiance_model == "soft" else {}),
            "timings_ms": dict(self.timings_ms),
            "mesh_notes": list(self.mesh.notes),
        }
