"""The method end to end, recomputing only the stages whose inputs changed.

Stages and what each depends on::

    mesh      model, size_mm, mm_per_unit
    grid      mesh, resolution, voxelize_method
    material  grid, material
    kappa     material, coefficient_mode
    medium    kappa, neighbourhood (the solver's prepared graph)
    shadow    mesh, light geometry (kind, direction or position), map size (set, or sized to the grid)
    seeds     grid, shadow
    solve     kappa, seeds, neighbourhood
    shade     solve, light intensity and colour, radiance model (the
              ``spreading`` model also reads the material, η and the shadow map;
              ``soft`` the temperature, and its solve is kept apart from the
              light's intensity and colour)

Moving the light re-runs shadow, seeds, solve and shade; changing the material
re-runs material, kappa, medium, solve and shade; light colour or the radiance
model only shade.

An object that moves registers each frame with :meth:`Pipeline.set_mesh`
(``in_mm=True``, the rest pose's voxel size and the map back to the rest pose,
see :mod:`sss_core.animation`): every registration is a new mesh, so every
stage from ``mesh`` on runs again for the frame.
"""

from __future__ import annotations

import functools
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from sss_core.backends import stages_for
from sss_core.data import load_model
from sss_core.errors import Cancelled, SSSInputError
from sss_core.gpu.device import Backend, check_backend, resolve_backend
from sss_core.graph import check_neighbourhood
from sss_core.light import Light, ShadowMap, bounding_sphere, embedded_shadow_map, shadow_map_resolution_for
from sss_core.material import (
    CoefficientMode,
    MaterialField,
    MaterialSpec,
    attenuation_field,
    attenuation_of,
    build_material,
)
from sss_core.mesh import Mesh, check_and_repair, scale_to_mm
from sss_core.optics import check_eta
from sss_core.paths import OpticalPaths
from sss_core.radiance import VertexSampler, radiance_field, vertex_radiance, vertex_sampler
from sss_core.seeds import Seeds, light_voxel, seeds_at_light
from sss_core.soft_paths import (
    VoxelAdjacency,
    check_temperature,
    path_density,
    soft_optical_depth,
    voxel_adjacency,
)
from sss_core.spreading import (
    RadianceModel,
    check_radiance_model,
    seed_flux,
    spreading_depth,
    surface_shell,
)
from sss_core.voxelize import VoxelGrid, VoxelizeMethod, grid_for_mesh

STAGES = ("mesh", "grid", "material", "kappa", "medium", "shadow", "seeds", "solve", "shade")


@dataclass(frozen=True)
class SceneSettings:
    """Everything that determines a result. All lengths in mm.

    Parameters
    ----------
    model : str, default: "bunny"
        A built-in model name or a mesh file path.
    size_mm : float, default: 50.0
    mm_per_unit : float, optional
    resolution : int, default: 128
    voxelize_method : {"scan", "parity", "occupancy"}, default: "scan"
    material : MaterialSpec, default: MaterialSpec() (marble)
        What the object is made of. Its text form (``"marble"``,
        ``"veined:marble+ketchup"``, see :class:`~sss_core.material.MaterialSpec`)
        is accepted too and parsed once, here; :meth:`to_dict` writes it back.
    coefficient_mode : {"transport", "extinction"}, default: "transport"
    light : Light, default: Light()
    shadow_map_resolution : int, optional
        Shadow-map pixels per side; by default sized to the grid, with
        ``shadow_map_pixels_per_voxel`` pixels across a voxel
        (:func:`~sss_core.light.shadow_map_resolution_for`).
    shadow_map_pixels_per_voxel : float, default: 3.0
        Used when ``shadow_map_resolution`` is not given.
    neighbourhood : {6, 18, 26, 98, 290}, default: 26
        The solver's stencil (:mod:`sss_core.graph`); 98 and 290 overestimate
        straight optical lengths by at most 4.9 % and 2.5 % instead of 12.8 %.
    radiance_model : {"paper", "spreading", "soft"}, default: "paper"
        What is made of the shortest paths: the paper's L = I·exp(−D),
        diffusion's level, depth law and lateral spreading on the same
        paths (:mod:`sss_core.spreading`), or I·exp(−D_T), the sum over every
        path of the same graph at ``temperature`` (:mod:`sss_core.soft_paths`).
    backend : {"cpu", "gpu", "auto"}, default: "cpu"
        What computes the stages: numba on the CPU, NVIDIA Warp on a GPU
        (the ``gpu`` extra), or the GPU when one is usable and the CPU
        otherwise (:mod:`sss_core.gpu.device`).
    temperature : float, default: 0.0
        T of the ``soft`` model, 0 to 100: 0 is the paper's D exactly, 1 the
        absorbing random walk on the voxels; the other models ignore it.
    """

    model: str = "bunny"
    size_mm: float = 50.0
    mm_per_unit: float | None = None
    resolution: int = 128
    voxelize_method: VoxelizeMethod = "scan"
    material: MaterialSpec = field(default_factory=MaterialSpec)
    coefficient_mode: CoefficientMode = "transport"
    light: Light = field(default_factory=Light)
    shadow_map_resolution: int | None = None
    shadow_map_pixels_per_voxel: float = 3.0
    neighbourhood: int = 26
    radiance_model: RadianceModel = "paper"
    backend: Backend = "cpu"
    temperature: float = 0.0

    def __post_init__(self) -> None:
        check_backend(self.backend)
        object.__setattr__(self, "temperature", check_temperature(self.temperature))
        object.__setattr__(self, "material", MaterialSpec.coerce(self.material))
        check_radiance_model(self.radiance_model)
        object.__setattr__(self, "neighbourhood", check_neighbourhood(self.neighbourhood))
        ppv = self.shadow_map_pixels_per_voxel
        if not isinstance(ppv, (int, float)) or not np.isfinite(ppv) or not 0.25 <= ppv <= 64:
            from sss_core.errors import SSSInputError

            raise SSSInputError(f"The shadow map's pixels per voxel must be a number from 0.25 to 64; got {ppv!r}.")

    def shadow_map_side(self, voxel_size: float, radius: float) -> int:
        """The shadow map's pixels per side for a grid of ``voxel_size`` around a bounding sphere of ``radius`` mm."""
        if self.shadow_map_resolution is not None:
            return int(self.shadow_map_resolution)
        return shadow_map_resolution_for(voxel_size, radius, pixels_per_voxel=self.shadow_map_pixels_per_voxel)

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-ready values; the material as its canonical text."""
        values = asdict(self)
        values["material"] = str(self.material)
        return values

    @staticmethod
    def from_dict(values: dict[str, Any]) -> SceneSettings:
        """The inverse of :meth:`to_dict`; unknown keys are refused.

        Examples
        --------
        >>> from sss_core.pipeline import SceneSettings
        >>> settings = SceneSettings(model="torus", resolution=48, material="veined:marble+ketchup")
        >>> SceneSettings.from_dict(settings.to_dict()) == settings
        True
        """
        values = dict(values)
        light = values.pop("light", None)
        known = set(SceneSettings.__dataclass_fields__)
        unknown = set(values) - known
        if unknown:
            from sss_core.errors import SSSInputError

            raise SSSInputError(f"Unknown scene settings {sorted(unknown)}; known ones are {sorted(known)}.")
        settings = SceneSettings(**values)
        if light is not None:
            light = {k: tuple(v) if isinstance(v, list) else v for k, v in light.items()}
            settings = replace(settings, light=Light(**light))
        return settings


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
        """``(C, nx, ny, nz)`` D_T of the ``soft`` model (:mod:`sss_core.soft_paths`) in every voxel.

        At the settings' temperature by default (then kept: the shade stage's own when the model is ``soft``).
        """
        if temperature is None or check_temperature(temperature) == self.settings.temperature:
            return self._soft_depth
        return soft_optical_depth(self.adjacency, self.attenuation, self.paths, self.seeds.voxel_index,
                                  self.seeds.initial_depth, temperature=temperature)

    def path_density(self, voxel: int, temperature: float | None = None) -> NDArray[np.float64]:
        """``(C, nx, ny, nz)`` how often the paths that bring ``voxel`` its light cross each voxel, at T.

        ``voxel`` is a C-order linear index of an occupied voxel (for a point in mm:
        :func:`~sss_core.soft_paths.nearest_occupied_voxel`); T is the settings' temperature by default, and at 0 the
        density is 1 on the solver's best path and 0 elsewhere (:func:`~sss_core.soft_paths.path_density`).
        """
        chosen = self.settings.temperature if temperature is None else check_temperature(temperature)
        return path_density(self.adjacency, self.attenuation, self.paths, self.seeds.voxel_index,
                            self.seeds.initial_depth, int(voxel), temperature=chosen)

    @functools.cached_property
    def adjacency(self) -> VoxelAdjacency:
        """The solver's voxel graph as CSR rows (:func:`~sss_core.soft_paths.voxel_adjacency`), made on first use."""
        if self.soft_graph is not None:
            return self.soft_graph
        return voxel_adjacency(self.grid.occupancy, self.grid.voxel_size, neighbourhood=self.settings.neighbourhood)

    @functools.cached_property
    def _soft_depth(self) -> NDArray[np.float64]:
        if self.settings.radiance_model == "soft" and self.radiance_depth is not None:
            return self.radiance_depth
        return soft_optical_depth(self.adjacency, self.attenuation, self.paths, self.seeds.voxel_index,
                                  self.seeds.initial_depth, temperature=self.settings.temperature)

    def spreading_depth(self) -> NDArray[np.float64]:
        """``(C, nx, ny, nz)`` −ln(L/I) of the ``spreading`` model in every voxel, whatever the settings' model."""
        return self._spreading_depth

    @functools.cached_property
    def _spreading_depth(self) -> NDArray[np.float64]:
        return spreading_depth(
            self.paths, self.seeds.voxel_index, self.seeds.initial_depth, self.material,
            eta=check_eta(self.settings.material.eta),
            seed_flux=seed_flux(self.shadow_map, self.settings.light, self.seeds.hits), voxel_size=self.grid.voxel_size,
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
            "backend": self.backend,
            "radiance_model": self.settings.radiance_model,
            **({"temperature": self.settings.temperature} if self.settings.radiance_model == "soft" else {}),
            "timings_ms": dict(self.timings_ms),
            "mesh_notes": list(self.mesh.notes),
        }


@dataclass(frozen=True, eq=False)
class _RegisteredMesh:
    """An in-memory mesh given to :meth:`Pipeline.set_mesh`, with how to use it."""

    mesh: Mesh
    number: int
    in_mm: bool
    voxel_size: float | None
    rest_position: Callable[[NDArray[np.float64]], NDArray[np.float64]] | None


def _light_geometry(light: Light, map_resolution: int) -> tuple[Any, ...]:
    where = tuple(light.direction) if light.kind == "directional" else tuple(light.position)
    return (light.kind, where, map_resolution)


class Pipeline:
    """Runs the method and keeps each stage's result keyed by its inputs.

    Examples
    --------
    >>> from dataclasses import replace
    >>> from sss_core.light import Light
    >>> from sss_core.pipeline import Pipeline, SceneSettings
    >>> pipeline = Pipeline()
    >>> first = pipeline.update(SceneSettings(model="sphere", resolution=16, shadow_map_resolution=64))
    >>> moved = pipeline.update(replace(first.settings, light=Light(direction=(0, 0, 1))))
    >>> moved.recomputed
    ('shadow', 'seeds', 'solve', 'shade')
    """

    def __init__(self, *, mesh_loader: Callable[[str], Mesh] = load_model) -> None:
        self._load = mesh_loader
        self._keys: dict[str, Any] = {}
        self._values: dict[str, Any] = {}
        self._meshes: dict[str, _RegisteredMesh] = {}
        self._registrations = 0
        self._should_stop: Callable[[str], bool] | None = None
        # Where the vertices read the grid: made by the first shading of a grid and mesh, kept across light changes.
        self._sampler: tuple[Any, VertexSampler] | None = None
        # The voxels the spreading model shades on a frame (the surface shell), kept per grid likewise.
        self._shell: tuple[Any, NDArray[np.int64]] | None = None
        # The soft model's graph (per grid and stencil) and its last D_T (per solve and temperature): a change of
        # the light's colour or intensity shades again without solving again.
        self._adjacency: tuple[Any, VoxelAdjacency] | None = None
        self._soft: tuple[Any, NDArray[np.float64]] | None = None

    @property
    def mesh_loader(self) -> Callable[[str], Mesh]:
        """How this pipeline loads a model by name (a second pipeline for the same scenes takes the same one)."""
        return self._load

    def _surface_shell(self, grid_key: Any, grid: VoxelGrid) -> NDArray[np.int64]:
        if self._shell is None or self._shell[0] != grid_key:
            self._shell = (grid_key, surface_shell(grid.occupancy))
        return self._shell[1]

    def set_mesh(
        self,
        name: str,
        mesh: Mesh,
        *,
        in_mm: bool = False,
        voxel_size: float | None = None,
        rest_position: Callable[[NDArray[np.float64]], NDArray[np.float64]] | None = None,
    ) -> None:
        """Register an in-memory mesh (a deformed or edited one) to use as ``model=name``.

        Parameters
        ----------
        name : str
            The model name that selects it in :class:`SceneSettings`.
        mesh : Mesh
            The surface. It is checked (and repaired) like a loaded one.
        in_mm : bool, default: False
            The mesh is already in millimetres where it should be: it is
            neither scaled nor moved, and ``size_mm`` / ``mm_per_unit`` do
            not apply to it (an animation frame, deformed around its rest
            pose).
        voxel_size : float, optional
            The grid's voxel size in mm instead of longest side /
            ``resolution`` (an animation keeps its rest pose's on every frame).
        rest_position : callable, optional
            Maps ``(k, 3)`` points of this mesh's space (mm) to the rest pose,
            where heterogeneous materials are evaluated
            (:func:`~sss_core.material.build_material`).

        Every call counts as a new mesh: the stages from ``mesh`` on run
        again at the next update that uses ``name``.
        """
        self._registrations += 1
        self._meshes[name] = _RegisteredMesh(mesh, self._registrations, in_mm, voxel_size, rest_position)
        self._keys.pop("mesh", None)

    def _stage(self, name: str, key: Any, compute: Callable[[], Any], timings: dict[str, float], ran: list[str]) -> Any:
        if self._keys.get(name) != key or name not in self._values:
            if self._should_stop is not None and self._should_stop(name):
                raise Cancelled(f"stopped before the {name} stage")
            start = time.perf_counter()
            try:
                self._values[name] = compute()
            except MemoryError:
                raise SSSInputError(
                    f"The {name} stage ran out of memory; choose a lower resolution or a smaller shadow map."
                ) from None
            timings[name] = (time.perf_counter() - start) * 1000.0
            self._keys[name] = key
            ran.append(name)
        return self._values[name]

    def update(self, settings: SceneSettings, *, should_stop: Callable[[str], bool] | None = None) -> SceneResult:
        """Bring every stage up to date with ``settings`` and return the result.

        ``should_stop(stage)`` is asked before each stage that must run, with
        the stage's name; when it answers True, :class:`~sss_core.errors.Cancelled`
        is raised. The stages finished so far stay cached, so a later update
        resumes where this one stopped.
        """
        self._should_stop = should_stop
        try:
            return self._update(settings)
        finally:
            self._should_stop = None

    def _update(self, settings: SceneSettings) -> SceneResult:
        timings: dict[str, float] = {}
        ran: list[str] = []
        backend = resolve_backend(settings.backend)
        stages = stages_for(backend)
        registered = self._meshes.get(settings.model)
        # A registration's number, not id(): a replaced mesh may be freed and its id reused by the next frame.
        mesh_key = (settings.model, registered.number if registered else None, settings.size_mm, settings.mm_per_unit)

        def make_mesh() -> tuple[Mesh, float]:
            raw = registered.mesh if registered else self._load(settings.model)
            mesh = check_and_repair(raw)
            if not (registered and registered.in_mm):
                mesh = scale_to_mm(mesh, size_mm=settings.size_mm, mm_per_unit=settings.mm_per_unit)
            return mesh, bounding_sphere(mesh)[1]

        mesh, radius = self._stage("mesh", mesh_key, make_mesh, timings, ran)
        voxel_size = registered.voxel_size if registered else None
        grid_key = (mesh_key, settings.resolution, settings.voxelize_method, voxel_size, backend)
        spec = settings.material

        def make_grid() -> VoxelGrid:
            # The shape is known before any array is: a grid that will not fit is refused here, not by a
            # MemoryError minutes later.
            _, h, shape = grid_for_mesh(mesh, settings.resolution, voxel_size=voxel_size)
            stages.check_memory(shape, settings.resolution, spec.kind != "preset", settings.shadow_map_side(h, radius),
                                settings.neighbourhood, len(mesh.faces))
            return stages.voxelize(mesh, settings.resolution, settings.voxelize_method, voxel_size)

        grid: VoxelGrid = self._stage("grid", grid_key, make_grid, timings, ran)
        # η is for methods with a refracting boundary; the voxels' coefficients do not depend on it.
        material_key = (grid_key, spec.kind, spec.primary, spec.secondary, spec.scale_mm, spec.seed)
        rest_position = registered.rest_position if registered else None
        material: MaterialField = self._stage(
            "material", material_key, lambda: build_material(grid, spec, rest_position=rest_position), timings, ran
        )
        kappa_key = (material_key, settings.coefficient_mode)
        kappa = self._stage("kappa", kappa_key, lambda: attenuation_of(material, settings.coefficient_mode), timings, ran)
        medium_key = (kappa_key, settings.neighbourhood)
        medium = self._stage("medium", medium_key, lambda: stages.medium(grid, kappa, settings.neighbourhood),
                             timings, ran)
        light = settings.light
        map_side = settings.shadow_map_side(grid.voxel_size, radius)
        # A point light in an occupied voxel is a source inside the medium: its own seed, no map traced.
        inside = light_voxel(grid, light)
        if inside is not None and backend != "cpu":
            raise SSSInputError("A point light inside the object needs the cpu backend for now; "
                                "choose --backend cpu or move the light outside.")
        shadow_key = (mesh_key, _light_geometry(light, map_side), backend, inside)
        shadow_map: ShadowMap = self._stage(
            "shadow", shadow_key,
            lambda: stages.shadow(mesh, light, map_side) if inside is None else embedded_shadow_map(light, mesh),
            timings, ran)
        if inside is not None and settings.radiance_model == "spreading":
            raise SSSInputError("The spreading radiance model spreads light that enters through the surface; "
                                "a point light inside the object needs the paper model (--radiance-model paper).")
        seeds_key = (grid_key, shadow_key)
        seeds: Seeds = self._stage(
            "seeds", seeds_key,
            lambda: stages.seeds(grid, shadow_map, light) if inside is None else seeds_at_light(grid, light),
            timings, ran)
        solve_key = (medium_key, seeds_key)
        paths: OpticalPaths = self._stage(
            "solve", solve_key, lambda: stages.solve(medium, seeds), timings, ran
        )
        model = settings.radiance_model
        shade_key = (solve_key, tuple(light.rgb_intensity), model,
                     (material_key, spec.eta, settings.coefficient_mode) if model == "spreading" else None,
                     settings.temperature if model == "soft" else None)

        def shade() -> tuple[NDArray[np.float64] | None, NDArray[np.float64]]:
            depth = None
            if model == "spreading":
                depth = spreading_depth(paths, seeds.voxel_index, seeds.initial_depth, material, eta=check_eta(spec.eta),
                                        seed_flux=seed_flux(shadow_map, light, seeds.hits), voxel_size=grid.voxel_size,
                                        voxels=self._surface_shell(grid_key, grid))
            elif model == "soft":
                depth = self._soft_depth(solve_key, medium_key, grid, kappa, paths, seeds, settings)
            if self._sampler is None or self._sampler[0] != grid_key:
                self._sampler = (grid_key, vertex_sampler(grid, mesh.vertices))
            if depth is None:
                return depth, stages.vertex_radiance(grid, paths, light.rgb_intensity, self._sampler[1])
            return depth, vertex_radiance(grid, depth, light.rgb_intensity, mesh.vertices, sampler=self._sampler[1])

        radiance_depth, per_vertex = self._stage("shade", shade_key, shade, timings, ran)
        timings["total"] = sum(timings.values())
        # The cached seeds depend on the light's geometry only; their irradiance follows its current intensity.
        seeds = Seeds(seeds.voxel_index, seeds.factor, seeds.factor[:, None] * light.rgb_intensity, seeds.hits)
        return SceneResult(
            settings, mesh, grid, material, kappa, shadow_map, seeds, paths, per_vertex, timings, tuple(ran),
            radiance_depth, backend,
            self._adjacency[1] if self._adjacency is not None and self._adjacency[0] == medium_key else None,
        )

    def _soft_depth(self, solve_key: Any, medium_key: Any, grid: VoxelGrid, kappa: NDArray[np.float64], paths: OpticalPaths,
                    seeds: Seeds, settings: SceneSettings) -> NDArray[np.float64]:
        """D_T of the soft model, its graph kept per grid and stencil and the result per solve and temperature."""
        if self._adjacency is None or self._adjacency[0] != medium_key:
            self._adjacency = (medium_key, voxel_adjacency(grid.occupancy, grid.voxel_size,
                                                           neighbourhood=settings.neighbourhood))
        key = (solve_key, settings.temperature)
        if self._soft is None or self._soft[0] != key:
            # The same solve at another T (a slider's step) is a close start: fewer sweeps, the same answer.
            guess = self._soft[1] if self._soft is not None and self._soft[0][0] == solve_key and self._soft[0][1] > 0 \
                else None
            self._soft = (key, soft_optical_depth(self._adjacency[1], kappa, paths, seeds.voxel_index,
                                                  seeds.initial_depth, temperature=settings.temperature, guess=guess))
        return self._soft[1]


def run_scene(settings: SceneSettings) -> SceneResult:
    """One-shot: the result for ``settings`` with a fresh pipeline.

    Examples
    --------
    >>> from sss_core.pipeline import SceneSettings, run_scene
    >>> result = run_scene(SceneSettings(model="box", resolution=8, shadow_map_resolution=32))
    >>> result.grid.shape, result.recomputed[0], result.recomputed[-1]
    ((10, 10, 10), 'mesh', 'shade')
    """
    return Pipeline().update(settings)
