"""The method end to end, recomputing only the stages whose inputs changed.

The stages are one table, :data:`STAGE_GRAPH`: each :class:`StageSpec` names the
stages it comes after, what else it reads and how it is computed (the
backend's stage functions, :mod:`sss_core.backends`). The pipeline runs them in
order and keys each by its inputs and the keys of the stages before it:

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
see :mod:`sss_core.scenes.animation`): every registration is a new mesh, so every
stage from ``mesh`` on runs again for the frame.
"""

from __future__ import annotations

import functools
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from sss_core.backends import stages_for
from sss_core.backends.gpu.device import resolve_backend
from sss_core.errors import Cancelled, SSSInputError
from sss_core.geometry.mesh import Mesh, check_and_repair, scale_to_mm
from sss_core.geometry.models import load_model
from sss_core.geometry.voxelize import VoxelGrid, grid_for_mesh
from sss_core.lighting.light import Light, ShadowMap, bounding_sphere, embedded_shadow_map
from sss_core.lighting.seeds import Seeds, light_voxel, seeds_at_light
from sss_core.medium.material import (
    attenuation_of,
    build_material,
)
from sss_core.medium.optics import check_eta
from sss_core.result import SceneResult
from sss_core.settings import SceneSettings
from sss_core.shading.radiance import VertexSampler, vertex_radiance, vertex_sampler
from sss_core.shading.spreading import (
    seed_flux,
    spreading_depth,
    surface_shell,
)
from sss_core.solver.paths import OpticalPaths
from sss_core.solver.soft_solve import SoftRows
from sss_core.solver.soft_voxels import VoxelAdjacency, soft_optical_depth, voxel_adjacency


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
    >>> from sss_core.lighting.light import Light
    >>> from sss_core.pipeline import Pipeline
    >>> from sss_core.settings import SceneSettings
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
        # The soft solve's rows without T, for the last solve: a change of T alone fills them and iterates.
        self._soft_rows = SoftRows()

    @property
    def mesh_loader(self) -> Callable[[str], Mesh]:
        """How this pipeline loads a model by name (a second pipeline for the same scenes takes the same one)."""
        return self._load

    def _vertex_sampler(self, grid_key: Any, grid: VoxelGrid, mesh: Mesh) -> VertexSampler:
        if self._sampler is None or self._sampler[0] != grid_key:
            self._sampler = (grid_key, vertex_sampler(grid, mesh.vertices))
        return self._sampler[1]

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
            (:func:`~sss_core.medium.material.build_material`).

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
        frame = _Frame(self, settings)
        for stage in STAGE_GRAPH:
            stage.check(frame)
            key = (stage.inputs(frame), *(frame.keys[name] for name in stage.after))
            frame.keys[stage.name] = key
            frame.values[stage.name] = self._stage(stage.name, key, functools.partial(stage.compute, frame), timings, ran)
        timings["total"] = sum(timings.values())
        values = frame.values
        light = settings.light
        # The cached seeds depend on the light's geometry only; their irradiance follows its current intensity.
        seeds: Seeds = values["seeds"]
        seeds = Seeds(seeds.voxel_index, seeds.factor, seeds.factor[:, None] * light.rgb_intensity, seeds.hits)
        mesh, _ = values["mesh"]
        radiance_depth, per_vertex = values["shade"]
        return SceneResult(
            settings, mesh, values["grid"], values["material"], values["kappa"], values["shadow"], seeds,
            values["solve"], per_vertex, timings, tuple(ran), radiance_depth, frame.backend,
            frame.pipeline._adjacency[1] if frame.pipeline._adjacency is not None
            and frame.pipeline._adjacency[0] == frame.keys["medium"] else None,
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
                                                  seeds.initial_depth, temperature=settings.temperature, guess=guess,
                                                  rows=self._soft_rows))
        return self._soft[1]


class _Frame:
    """What one update knows: the settings, the backend and its stage functions, the registered mesh, and each
    stage's key and value so far (a stage reads the values of the stages it comes after)."""

    def __init__(self, pipeline: Pipeline, settings: SceneSettings) -> None:
        self.pipeline = pipeline
        self.settings = settings
        self.backend = resolve_backend(settings.backend)
        self.stages = stages_for(self.backend)
        self.registered = pipeline._meshes.get(settings.model)
        self.keys: dict[str, Any] = {}
        self.values: dict[str, Any] = {}

    @property
    def voxel_size(self) -> float | None:
        """The grid's voxel size when a registration fixes it (an animation's rest pose), else None."""
        return self.registered.voxel_size if self.registered else None

    @functools.cached_property
    def map_side(self) -> int:
        mesh, radius = self.values["mesh"]
        return self.settings.shadow_map_side(self.values["grid"].voxel_size, radius)

    @functools.cached_property
    def inside(self) -> int | None:
        """The voxel of a point light inside the object (a source in the medium, its own seed), else None."""
        return light_voxel(self.values["grid"], self.settings.light)


@dataclass(frozen=True)
class StageSpec:
    """One stage of the pipeline: the stages it comes after, what else it reads, how it is computed.

    A stage's key is ``(inputs(frame), *keys of the stages it comes after)``:
    it runs again exactly when one of those changed. ``check`` refuses a scene
    the stage cannot compute, before anything runs for it.
    """

    name: str
    after: tuple[str, ...]
    inputs: Callable[[_Frame], tuple[Any, ...]]
    compute: Callable[[_Frame], Any]
    check: Callable[[_Frame], None] = lambda frame: None


def _make_mesh(frame: _Frame) -> tuple[Mesh, float]:
    registered, settings = frame.registered, frame.settings
    raw = registered.mesh if registered else frame.pipeline.mesh_loader(settings.model)
    mesh = check_and_repair(raw)
    if not (registered and registered.in_mm):
        mesh = scale_to_mm(mesh, size_mm=settings.size_mm, mm_per_unit=settings.mm_per_unit)
    return mesh, bounding_sphere(mesh)[1]


def _make_grid(frame: _Frame) -> VoxelGrid:
    settings, stages = frame.settings, frame.stages
    mesh, radius = frame.values["mesh"]
    # The shape is known before any array is: a grid that will not fit is refused here, not by a MemoryError later.
    _, h, shape = grid_for_mesh(mesh, settings.resolution, voxel_size=frame.voxel_size)
    stages.check_memory(shape, settings.resolution, settings.material.kind != "preset", settings.shadow_map_side(h, radius),
                        settings.neighbourhood, len(mesh.faces))
    return stages.voxelize(mesh, settings.resolution, settings.voxelize_method, frame.voxel_size)


def _material_inputs(frame: _Frame) -> tuple[Any, ...]:
    # η is for methods with a refracting boundary; the voxels' coefficients do not depend on it.
    spec = frame.settings.material
    return (spec.kind, spec.primary, spec.secondary, spec.scale_mm, spec.seed)


def _check_light(frame: _Frame) -> None:
    if frame.inside is None:
        return
    if frame.backend != "cpu":
        raise SSSInputError("A point light inside the object needs the cpu backend for now; "
                            "choose --backend cpu or move the light outside.")
    if frame.settings.radiance_model == "spreading":
        raise SSSInputError("The spreading radiance model spreads light that enters through the surface; "
                            "a point light inside the object needs the paper model (--radiance-model paper).")


def _make_shadow(frame: _Frame) -> ShadowMap:
    mesh, _ = frame.values["mesh"]
    light = frame.settings.light
    return frame.stages.shadow(mesh, light, frame.map_side) if frame.inside is None else embedded_shadow_map(light, mesh)


def _make_seeds(frame: _Frame) -> Seeds:
    grid, light = frame.values["grid"], frame.settings.light
    return frame.stages.seeds(grid, frame.values["shadow"], light) if frame.inside is None else seeds_at_light(grid, light)


def _shade_inputs(frame: _Frame) -> tuple[Any, ...]:
    settings = frame.settings
    spreading = settings.radiance_model == "spreading"
    return (tuple(settings.light.rgb_intensity), settings.radiance_model,
            (frame.keys["material"], settings.material.eta, settings.coefficient_mode) if spreading else None,
            settings.temperature if settings.radiance_model == "soft" else None)


def _shade(frame: _Frame) -> tuple[NDArray[np.float64] | None, NDArray[np.float64]]:
    pipeline, settings, values = frame.pipeline, frame.settings, frame.values
    mesh, _ = values["mesh"]
    grid, paths, seeds, light = values["grid"], values["solve"], values["seeds"], settings.light
    grid_key = frame.keys["grid"]
    depth = None
    if settings.radiance_model == "spreading":
        depth = spreading_depth(paths, seeds.voxel_index, seeds.initial_depth, values["material"],
                                eta=check_eta(settings.material.eta), seed_flux=seed_flux(values["shadow"], light, seeds.hits),
                                voxel_size=grid.voxel_size, voxels=pipeline._surface_shell(grid_key, grid),
                                neighbourhood=settings.neighbourhood)
    elif settings.radiance_model == "soft":
        depth = pipeline._soft_depth(frame.keys["solve"], frame.keys["medium"], grid, values["kappa"], paths, seeds,
                                     settings)
    sampler = pipeline._vertex_sampler(grid_key, grid, mesh)
    if depth is None:
        return depth, frame.stages.vertex_radiance(grid, paths, light.rgb_intensity, sampler)
    return depth, vertex_radiance(grid, depth, light.rgb_intensity, mesh.vertices, sampler=sampler)


#: The stages in the order they run, each with what it comes after and what else it reads (the module docstring's
#: table). A registration's number stands for an in-memory mesh, not id(): a replaced mesh may be freed and its id
#: reused by the next frame.
STAGE_GRAPH: tuple[StageSpec, ...] = (
    StageSpec("mesh", (), lambda f: (f.settings.model, f.registered.number if f.registered else None, f.settings.size_mm,
                                     f.settings.mm_per_unit), _make_mesh),
    StageSpec("grid", ("mesh",), lambda f: (f.settings.resolution, f.settings.voxelize_method, f.voxel_size, f.backend),
              _make_grid),
    StageSpec("material", ("grid",), _material_inputs,
              lambda f: build_material(f.values["grid"], f.settings.material,
                                       rest_position=f.registered.rest_position if f.registered else None)),
    StageSpec("kappa", ("material",), lambda f: (f.settings.coefficient_mode,),
              lambda f: attenuation_of(f.values["material"], f.settings.coefficient_mode)),
    StageSpec("medium", ("kappa",), lambda f: (f.settings.neighbourhood,),
              lambda f: f.stages.medium(f.values["grid"], f.values["kappa"], f.settings.neighbourhood)),
    StageSpec("shadow", ("mesh",), lambda f: (_light_geometry(f.settings.light, f.map_side), f.backend, f.inside),
              _make_shadow, check=_check_light),
    StageSpec("seeds", ("grid", "shadow"), lambda f: (), _make_seeds),
    StageSpec("solve", ("medium", "seeds"), lambda f: (), lambda f: f.stages.solve(f.values["medium"], f.values["seeds"])),
    StageSpec("shade", ("solve",), _shade_inputs, _shade),
)
#: The stages' names in the order they run.
STAGES: tuple[str, ...] = tuple(stage.name for stage in STAGE_GRAPH)


def run_scene(settings: SceneSettings) -> SceneResult:
    """One-shot: the result for ``settings`` with a fresh pipeline.

    Examples
    --------
    >>> from sss_core.pipeline import run_scene
    >>> from sss_core.settings import SceneSettings
    >>> result = run_scene(SceneSettings(model="box", resolution=8, shadow_map_resolution=32))
    >>> result.grid.shape, result.recomputed[0], result.recomputed[-1]
    ((10, 10, 10), 'mesh', 'shade')
    """
    return Pipeline().update(settings)
