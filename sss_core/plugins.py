"""Comparison methods as plugins: the typed interface and the entry-point registry.

A method (tetrahedral diffusion, a path-traced reference, the dipole, ...)
takes a finished :class:`~sss_core.result.SceneResult` and returns its own
radiance estimate. Methods are found through the ``sss_explorer.methods``
entry-point group; the project's built-ins in ``plugins/`` register through the
same group in ``pyproject.toml``. Entry points are read once, a plugin is
imported only when first used, and one that fails to load gives an
:class:`~sss_core.warnings.SSSWarning`, never a crash.

A plugin registers a class (or a factory) in its ``pyproject.toml``::

    [project.entry-points."sss_explorer.methods"]
    my-method = "my_package.module:MyMethod"

and :func:`get_method("my-method") <get_method>` returns an instance of it.

Options are typed: a method declares ``options_type``, a frozen dataclass
whose fields are made with :func:`option` (type, default, valid range;
``Literal`` for choices), and :func:`validate_options` checks what the CLI's
``--method-option``, the app or a script gives, in one sentence per fault.
The project's own method, ``dijkstra``, is built in
(:class:`ShortestPathMethod`), and so is ``dijkstra-spreading``, the same
paths with the ``spreading`` radiance model (:class:`SpreadingPathMethod`), and ``dijkstra-soft``, the sum over
every path of the same graph at a temperature (:class:`SoftPathMethod`); scripts can add one without installing
anything through :func:`register_method`.
"""

from __future__ import annotations

import dataclasses
import functools
import importlib.metadata
import inspect
import warnings
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from importlib.metadata import EntryPoint
from typing import Any, Literal, NoReturn, Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

# --- What a comparison method may use: the plugin-facing API, in one place ------------------------------------------
# A method imports everything it needs of the core from here (``from sss_core.plugins import SceneResult, lit_samples``);
# tests/core/test_architecture.py checks that the methods in plugins/ import nothing else of the core. What is here:
# the scene a method is given (SceneResult, SceneSettings, its VoxelGrid, Mesh, Light, material), the shadow map's lit
# samples, optics (coefficients, Fresnel, the dipole), the camera and its projection (render_linear_image,
# ray_hit_distances), progress and cancellation (ProgressCallback, no_progress, Cancelled), typed options, the disk
# cache, worker threads, the metrics' relative noise of a Monte Carlo image, and method_radiance (one unit for every
# method: the exit radiance of an exitance plus single scattering along the ray to the light).
from sss_core import cache as cache
from sss_core.analysis.metrics import relative_noise as relative_noise
from sss_core.errors import Cancelled as Cancelled
from sss_core.errors import SSSInputError as SSSInputError
from sss_core.errors import unknown_name
from sss_core.geometry.camera import Camera as Camera
from sss_core.geometry.camera import default_camera as default_camera
from sss_core.geometry.mesh import Mesh as Mesh
from sss_core.geometry.raster import render_linear_image as render_linear_image
from sss_core.geometry.voxelize import VoxelGrid as VoxelGrid
from sss_core.geometry.voxelize import ray_hit_distances as ray_hit_distances
from sss_core.lighting.light import Light as Light
from sss_core.lighting.lit_samples import LitSamples as LitSamples
from sss_core.lighting.lit_samples import lit_samples as lit_samples
from sss_core.medium.material import MaterialField as MaterialField
from sss_core.medium.material import MaterialSpec as MaterialSpec
from sss_core.medium.optics import ETA_RANGE as ETA_RANGE
from sss_core.medium.optics import LUMINANCE_WEIGHTS as LUMINANCE_WEIGHTS
from sss_core.medium.optics import boundary_coefficient_a as boundary_coefficient_a
from sss_core.medium.optics import check_eta as check_eta
from sss_core.medium.optics import diffuse_fresnel_reflectance as diffuse_fresnel_reflectance
from sss_core.medium.optics import dipole_profile as dipole_profile
from sss_core.medium.optics import fresnel_transmittance as fresnel_transmittance
from sss_core.medium.optics import total_diffuse_reflectance as total_diffuse_reflectance
from sss_core.medium.optics import transport_coefficient as transport_coefficient
from sss_core.options import option as option
from sss_core.options import option_help as option_help
from sss_core.options import validate_options as validate_options
from sss_core.pipeline import Pipeline as Pipeline
from sss_core.result import SceneResult as SceneResult
from sss_core.settings import SceneSettings as SceneSettings
from sss_core.shading.radiance import sample_at_points as sample_at_points
from sss_core.shading.single_scattering import method_radiance as method_radiance
from sss_core.solver.soft import MAX_TEMPERATURE
from sss_core.solver.threads import default_workers as default_workers
from sss_core.solver.threads import worker_pool as worker_pool
from sss_core.warnings import SSSWarning

ENTRY_POINT_GROUP = "sss_explorer.methods"

#: progress(fraction in [0, 1], message)
ProgressCallback = Callable[[float, str], None]


def no_progress(fraction: float, message: str) -> None:
    """The progress callback of nobody listening: plugins may always call the one they are given."""


# --- Typed plugin options: declared once per plugin as a dataclass (sss_core.options), validated there ---


def method_options(method: ComparisonMethod, options: Mapping[str, Any] | None) -> Any:
    """``options`` validated by the method's declared ``options_type``; passed on as a plain dict when it has none.

    A third-party method without an options dataclass gets its mapping as
    before and checks it itself.
    """
    schema = getattr(method, "options_type", None)
    if not isinstance(schema, type) or not dataclasses.is_dataclass(schema):
        return dict(options or {})
    return validate_options(str(getattr(method, "name", "?")), schema, options)


@dataclass(frozen=True, eq=False)
class MethodEstimate:
    """What a comparison method returns.

    Parameters
    ----------
    vertex_radiance : numpy.ndarray
        ``(n_vertices, 3)`` linear radiance at the scene mesh's vertices: for every physical method the
        outgoing radiance towards the camera in the path tracer's unit (:mod:`sss_core.shading.single_scattering`).
    volume_radiance : numpy.ndarray, optional
        ``(nx, ny, nz, 3)`` on the scene's voxel grid, where the method has a volume solution.
    image : numpy.ndarray, optional
        ``(height, width, 3)`` linear radiance image seen by the given camera.
    image_variance : numpy.ndarray, optional
        ``(height, width, 3)``: the variance of each value of ``image``, for a Monte Carlo method (the path
        tracer's, from the spread of its independent passes); None where the method gives no noise
        estimate (a deterministic one has no noise). The comparison removes it from
        ``relative_rmse_debiased`` (:mod:`sss_core.analysis.metrics`).
    image_halves : numpy.ndarray, optional
        ``(2, height, width, 3)``: two independent estimates of ``image`` whose noise is independent (the path
        tracer's even and odd passes), of which ``image`` is the sample-weighted mean; None where the method
        gives none. The comparison takes the noise-aware contrast from them
        (:func:`sss_core.analysis.metrics.noise_aware_contrast_stops`).
    timings_ms : dict
        Wall time of each of the method's stages.
    info : dict
        Anything else worth reporting (mesh sizes, sample counts, cache hits).
    """

    vertex_radiance: NDArray[np.float64]
    volume_radiance: NDArray[np.float64] | None = None
    image: NDArray[np.float64] | None = None
    timings_ms: dict[str, float] = field(default_factory=dict)
    info: dict[str, Any] = field(default_factory=dict)
    image_variance: NDArray[np.float64] | None = None
    image_halves: NDArray[np.float64] | None = None


@runtime_checkable
class ComparisonMethod(Protocol):
    """The interface a comparison plugin implements.

    A method may also declare ``options_type``, a frozen dataclass of its
    options made with :func:`option` fields; :func:`sss_core.compare.compare`
    then validates the options with :func:`validate_options` before any method
    runs and passes the dataclass instance as ``options``. ``progress`` is
    always given by :func:`~sss_core.compare.compare` (a no-op when nobody
    listens); calling it is also where a cancelled comparison stops, with
    :class:`~sss_core.errors.Cancelled`.
    """

    name: str
    label: str

    def estimate(
        self,
        scene: SceneResult,
        *,
        camera: Camera | None = None,
        options: Mapping[str, Any] | None = None,
        progress: ProgressCallback | None = None,
    ) -> MethodEstimate:
        """Estimate the radiance of ``scene``; call ``progress`` now and then during long work."""
        ...


class ShortestPathMethod:
    """The project's own method as a comparison method: the pipeline's result, unchanged.

    It does no work of its own: the shortest optical paths and the radiance
    they give were computed by :class:`~sss_core.pipeline.Pipeline` when the
    scene was made, so its timings are the pipeline's stage times.

    Examples
    --------
    >>> from sss_core.pipeline import Pipeline
    >>> from sss_core.settings import SceneSettings
    >>> from sss_core.plugins import ShortestPathMethod
    >>> scene = Pipeline().update(SceneSettings(model="sphere", resolution=16, shadow_map_resolution=64))
    >>> estimate = ShortestPathMethod().estimate(scene)
    >>> estimate.vertex_radiance.shape == scene.vertex_radiance.shape
    True
    """

    name = "dijkstra"
    label = "Shortest optical path (voxel graph)"
    radiance_model = "paper"

    def estimate(
        self,
        scene: SceneResult,
        *,
        camera: Camera | None = None,
        options: Mapping[str, Any] | None = None,
        progress: ProgressCallback | None = None,
    ) -> MethodEstimate:
        """Wrap ``scene.vertex_radiance`` and ``scene.radiance`` when the scene uses this method's radiance model.

        Otherwise the same paths are shaded with this method's model here (and that time is ``shade_ms``).
        """
        import time

        from sss_core.shading.radiance import radiance_field, vertex_radiance

        if options:
            raise SSSInputError(f"The method '{self.name}' takes no options; got {sorted(options)}.")
        (progress or no_progress)(1.0, "shortest paths: taken from the pipeline")
        timings = {f"pipeline_{stage}": value for stage, value in scene.timings_ms.items() if stage != "total"}
        vertex, volume = scene.vertex_radiance, scene.radiance
        if scene.settings.radiance_model != self.radiance_model:
            start = time.perf_counter()
            rgb = scene.settings.light.rgb_intensity
            depth = scene.spreading_depth() if self.radiance_model == "spreading" else scene.paths.depth_by_channel
            vertex = vertex_radiance(scene.grid, depth, rgb, scene.mesh.vertices)
            volume = radiance_field(np.moveaxis(depth, 0, -1), rgb)
            timings["shade_ms"] = (time.perf_counter() - start) * 1000.0
        return MethodEstimate(
            vertex_radiance=np.asarray(vertex, dtype=np.float64),
            volume_radiance=np.asarray(volume, dtype=np.float64),
            timings_ms=timings,
            info={
                "solver": scene.paths.algorithm,
                "solver_reason": scene.paths.reason,
                "neighbourhood": scene.settings.neighbourhood,
                "coefficient_mode": scene.settings.coefficient_mode,
                "radiance_model": self.radiance_model,
                "stages_recomputed": list(scene.recomputed),
            },
        )


class SpreadingPathMethod(ShortestPathMethod):
    """The same shortest paths shaded with the ``spreading`` radiance model (:mod:`sss_core.shading.spreading`).

    Examples
    --------
    >>> from sss_core.pipeline import Pipeline
    >>> from sss_core.settings import SceneSettings
    >>> from sss_core.plugins import SpreadingPathMethod
    >>> scene = Pipeline().update(SceneSettings(model="sphere", resolution=16, shadow_map_resolution=64))
    >>> estimate = SpreadingPathMethod().estimate(scene)
    >>> bool((estimate.vertex_radiance < scene.vertex_radiance).all())  # diffusion's level is below E
    True
    """

    name = "dijkstra-spreading"
    label = "Shortest optical path with diffusion's level and spreading (voxel graph)"
    radiance_model = "spreading"

    def estimate(
        self,
        scene: SceneResult,
        *,
        camera: Camera | None = None,
        options: Mapping[str, Any] | None = None,
        progress: ProgressCallback | None = None,
    ) -> MethodEstimate:
        """The spreading model's vertex radiance in the path tracer's unit, towards ``camera``.

        The pipeline's field is the Lambertian (F_t/π) M of :mod:`sss_core.shading.spreading`, the same from every
        side; here its M leaves as diffusion's P1 radiance and the single-scattering term is added
        (:func:`sss_core.shading.single_scattering.method_radiance`), as for the dipole and both diffusions.
        """
        import time

        from sss_core.medium.optics import check_eta, fresnel_transmittance
        from sss_core.shading.single_scattering import method_radiance

        estimate = super().estimate(scene, camera=camera, options=options, progress=progress)
        start = time.perf_counter()
        eta = check_eta(scene.settings.material.eta)
        exitance = estimate.vertex_radiance * (np.pi / float(fresnel_transmittance(1.0, eta)))
        radiance, unit_info = method_radiance(scene, camera, exitance, eta=eta)
        timings = {**estimate.timings_ms, "radiance_ms": (time.perf_counter() - start) * 1000.0}
        return MethodEstimate(vertex_radiance=radiance, volume_radiance=estimate.volume_radiance,
                              timings_ms=timings, info={**estimate.info, **unit_info})


@dataclass(frozen=True)
class SoftOptions:
    """Options of the ``dijkstra-soft`` comparison method.

    Parameters
    ----------
    temperature : float, optional
        T of the soft model (:mod:`sss_core.solver.soft`), 0 to 100; by default the scene's.
    level : {"paper", "spreading"}, default: "paper"
        The radiance per unit of the paths' light: the paper's (I·exp(−D_T), a lit face shows E), or the
        ``spreading`` model's lit-face level F_t²·R_d/π of the seeds' material (:func:`~sss_core.shading.spreading.lit_face_level`).

    Examples
    --------
    >>> from sss_core.plugins import SoftOptions, validate_options
    >>> validate_options("dijkstra-soft", SoftOptions, {"temperature": 0.5}).temperature
    0.5
    """

    temperature: float | None = option(None, minimum=0.0, maximum=MAX_TEMPERATURE,
                                       help="T of the soft model (default: the scene's --temperature)")
    level: Literal["paper", "spreading"] = "paper"


class SoftPathMethod(ShortestPathMethod):
    """The sum over every path of the solver's graph at a temperature T (:mod:`sss_core.solver.soft`).

    T = 0 is ``dijkstra`` exactly; the scene's own D_T is reused when the scene is ``soft`` at the same T.

    Examples
    --------
    >>> import numpy as np
    >>> from sss_core.pipeline import Pipeline
    >>> from sss_core.settings import SceneSettings
    >>> from sss_core.plugins import SoftPathMethod
    >>> scene = Pipeline().update(SceneSettings(model="sphere", resolution=12, shadow_map_resolution=48))
    >>> cold = SoftPathMethod().estimate(scene, options={"temperature": 0.0})
    >>> bool(np.array_equal(cold.vertex_radiance, scene.vertex_radiance))
    True
    """

    name = "dijkstra-soft"
    label = "Soft shortest paths: every path at a temperature (voxel graph)"
    radiance_model = "soft"
    options_type = SoftOptions

    def estimate(
        self,
        scene: SceneResult,
        *,
        camera: Camera | None = None,
        options: Mapping[str, Any] | None = None,
        progress: ProgressCallback | None = None,
    ) -> MethodEstimate:
        """D_T of the scene's paths at the options' temperature, shaded at the options' level."""
        import time

        from sss_core.medium.optics import check_eta
        from sss_core.shading.radiance import radiance_field, vertex_radiance
        from sss_core.shading.spreading import lit_face_level

        chosen = validate_options(self.name, SoftOptions, options)
        temperature = scene.settings.temperature if chosen.temperature is None else chosen.temperature
        (progress or no_progress)(0.0, f"soft paths at T = {temperature:g}")
        timings = {f"pipeline_{stage}": value for stage, value in scene.timings_ms.items() if stage != "total"}
        start = time.perf_counter()
        depth = scene.soft_depth(temperature)
        timings["soft_ms"] = (time.perf_counter() - start) * 1000.0
        if chosen.level == "spreading":
            seeds = scene.seeds.voxel_index
            material = scene.material
            if material.values is not None:
                sigma_s_prime, sigma_a = material.values[0], material.values[1]
            else:  # the seeds' mean medium, as the spreading model's profile takes
                sigma_s_prime = material.sigma_s_prime.reshape(-1, 3)[seeds].mean(axis=0)
                sigma_a = material.sigma_a.reshape(-1, 3)[seeds].mean(axis=0)
            level = lit_face_level(np.asarray(sigma_s_prime), np.asarray(sigma_a), eta=check_eta(scene.settings.material.eta))
            depth = depth - np.log(level).reshape(-1, 1, 1, 1)
        start = time.perf_counter()
        rgb = scene.settings.light.rgb_intensity
        vertex = vertex_radiance(scene.grid, depth, rgb, scene.mesh.vertices)
        volume = radiance_field(np.moveaxis(depth, 0, -1), rgb)
        timings["shade_ms"] = (time.perf_counter() - start) * 1000.0
        (progress or no_progress)(1.0, f"soft paths at T = {temperature:g}: done")
        return MethodEstimate(
            vertex_radiance=np.asarray(vertex, dtype=np.float64),
            volume_radiance=np.asarray(volume, dtype=np.float64),
            timings_ms=timings,
            info={
                "solver": scene.paths.algorithm,
                "neighbourhood": scene.settings.neighbourhood,
                "coefficient_mode": scene.settings.coefficient_mode,
                "radiance_model": self.radiance_model,
                "temperature": temperature,
                "level": chosen.level,
                "stages_recomputed": list(scene.recomputed),
            },
        )


def method_for_radiance_model(model: str) -> str:
    """The built-in comparison method that is the project's own under a radiance model.

    Examples
    --------
    >>> from sss_core.plugins import method_for_radiance_model
    >>> [method_for_radiance_model(m) for m in ("paper", "spreading", "soft")]
    ['dijkstra', 'dijkstra-spreading', 'dijkstra-soft']
    """
    return {"spreading": "dijkstra-spreading", "soft": "dijkstra-soft"}.get(model, "dijkstra")


#: Methods that come with the core itself and need no entry point. The core may
#: not import ``plugins/`` (see the import-linter contracts), so the method the
#: whole project is about lives here.
BUILTIN_METHODS: dict[str, Callable[[], ComparisonMethod]] = {
    "dijkstra": ShortestPathMethod, "dijkstra-spreading": SpreadingPathMethod, "dijkstra-soft": SoftPathMethod,
}

_registered: dict[str, Callable[[], ComparisonMethod]] = {}
_instances: dict[str, ComparisonMethod] = {}


@functools.lru_cache(maxsize=1)
def method_entry_points() -> dict[str, EntryPoint]:
    """The ``sss_explorer.methods`` entry points of every installed distribution, read once.

    Nothing is imported here; :func:`get_method` loads a plugin the first time
    it is asked for. Call ``method_entry_points.cache_clear()`` to read the
    metadata again (after installing a plugin in a running session).
    """
    found: dict[str, EntryPoint] = {}
    for entry_point in importlib.metadata.entry_points(group=ENTRY_POINT_GROUP):
        if entry_point.name in BUILTIN_METHODS or entry_point.name in found:
            warnings.warn(
                f"The comparison method '{entry_point.name}' is registered more than once "
                f"(again by '{entry_point.value}'); the first one is used.",
                SSSWarning,
                stacklevel=2,
            )
            continue
        found[entry_point.name] = entry_point
    return found


def unregister_method(name: str) -> None:
    """Forget a method added with :func:`register_method` (entry points are not affected)."""
    _registered.pop(name, None)
    _instances.pop(name, None)


def register_method(name: str, factory: Callable[[], ComparisonMethod]) -> None:
    """Make a method available by name in this process, without an entry point.

    Handy in scripts and notebooks; an installed plugin should use the entry
    point instead. ``factory`` is a class or any callable returning a method.
    """
    if not name or not isinstance(name, str):
        raise SSSInputError(f"A comparison method needs a non-empty name; got {name!r}.")
    _registered[name] = factory
    _instances.pop(name, None)


def available_methods() -> list[str]:
    """Names of every comparison method: built-in, installed and registered, sorted.

    Listing a method does not import it, so a broken plugin is listed too and
    only fails (with a warning) when it is used.

    Examples
    --------
    >>> from sss_core.plugins import available_methods
    >>> "dijkstra" in available_methods()
    True
    """
    return sorted(set(BUILTIN_METHODS) | set(method_entry_points()) | set(_registered))


def check_method_name(name: str) -> str:
    """``name`` if a comparison method has it (without importing it); one sentence, with "did you mean", otherwise.

    Examples
    --------
    >>> from sss_core.plugins import check_method_name
    >>> check_method_name("dipol")
    Traceback (most recent call last):
    ...
    sss_core.errors.SSSInputError: Unknown comparison method 'dipol'; did you mean 'dipole'? (the known ones are ...).
    """
    if name not in available_methods():
        raise SSSInputError(_unknown_method(name))
    return name


def _unknown_method(name: str) -> str:
    known = available_methods()
    return unknown_name(f"Unknown comparison method '{name}'", name, known, f"the known ones are {', '.join(known)}")


def _instantiate(name: str, loaded: Any) -> ComparisonMethod:
    if inspect.isclass(loaded) or (callable(loaded) and not isinstance(loaded, ComparisonMethod)):
        loaded = loaded()
    if not isinstance(loaded, ComparisonMethod) or not callable(getattr(loaded, "estimate", None)):
        raise TypeError(
            f"{type(loaded).__name__} does not satisfy the ComparisonMethod protocol "
            "(it needs 'name', 'label' and an 'estimate' method)"
        )
    return loaded


def get_method(name: str) -> ComparisonMethod:
    """The comparison method called ``name``, imported and instantiated on first use.

    Raises
    ------
    SSSInputError
        When no method has that name, or when its plugin fails to load (which
        also gives an :class:`~sss_core.warnings.SSSWarning` with the cause).

    Examples
    --------
    >>> from sss_core.plugins import get_method
    >>> get_method("dijkstra").name
    'dijkstra'
    """
    if name in _instances:
        return _instances[name]
    factory: Any
    if name in BUILTIN_METHODS:
        factory, origin = BUILTIN_METHODS[name], "sss_core"
    elif name in _registered:
        factory, origin = _registered[name], "register_method"
    elif name in method_entry_points():
        entry_point = method_entry_points()[name]
        origin = entry_point.value
        try:
            factory = entry_point.load()
        except Exception as error:  # a broken plugin must not take the tool down
            return _failed(name, origin, error)
    else:
        raise SSSInputError(_unknown_method(name))
    try:
        method = _instantiate(name, factory)
    except Exception as error:
        return _failed(name, origin, error)
    _instances[name] = method
    return method


def _failed(name: str, origin: str, error: BaseException) -> NoReturn:
    detail = f"{type(error).__name__}: {error}"
    warnings.warn(f"The comparison method '{name}' ({origin}) failed to load: {detail}", SSSWarning, stacklevel=3)
    raise SSSInputError(
        f"The comparison method '{name}' could not be loaded ({detail}); reinstall its plugin or choose another method."
    ) from None


def clear_method_cache() -> None:
    """Forget loaded methods and re-read entry points next time (for tests and after installs)."""
    _instances.clear()
    method_entry_points.cache_clear()
