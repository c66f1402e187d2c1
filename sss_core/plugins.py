"""Comparison methods as plugins: the typed interface and the entry-point registry.

A method (tetrahedral diffusion, a path-traced reference, the dipole, ...)
takes a finished :class:`~sss_core.pipeline.SceneResult` and returns its own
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
paths with the ``spreading`` radiance model (:class:`SpreadingPathMethod`); scripts can add one without installing
anything through :func:`register_method`.
"""

from __future__ import annotations

import dataclasses
import functools
import importlib.metadata
import inspect
import types
import typing
import warnings
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from importlib.metadata import EntryPoint
from typing import TYPE_CHECKING, Any, Literal, NoReturn, Protocol, TypeVar, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from sss_core.errors import SSSInputError, unknown_name
from sss_core.warnings import SSSWarning

if TYPE_CHECKING:
    from sss_core.camera import Camera
    from sss_core.pipeline import SceneResult

ENTRY_POINT_GROUP = "sss_explorer.methods"

#: progress(fraction in [0, 1], message)
ProgressCallback = Callable[[float, str], None]


def no_progress(fraction: float, message: str) -> None:
    """The progress callback of nobody listening: plugins may always call the one they are given."""


# --- Typed plugin options: declared once per plugin as a dataclass, validated here for the CLI and the app ---

OptionsT = TypeVar("OptionsT")


def option(default: Any, *, minimum: float | None = None, maximum: float | None = None,
           above: float | None = None, help: str = "") -> Any:
    """A field of a plugin's options dataclass, with its valid range.

    ``minimum``/``maximum`` are inclusive bounds, ``above`` an exclusive lower
    bound. Choices are written in the type, as ``Literal["a", "b"]``; ``X | None``
    allows None (a default the plugin derives, e.g. from the material).

    Examples
    --------
    >>> from dataclasses import dataclass
    >>> from sss_core.plugins import option, validate_options
    >>> @dataclass(frozen=True)
    ... class Options:
    ...     samples: int = option(16, minimum=1, help="samples per pixel")
    >>> validate_options("demo", Options, {"samples": 4})
    Options(samples=4)
    """
    return field(default=default, metadata={"minimum": minimum, "maximum": maximum, "above": above, "help": help})


def _range_text(meta: Mapping[str, Any]) -> str:
    low, high, above = meta.get("minimum"), meta.get("maximum"), meta.get("above")
    if above is not None:
        return f" above {above:g}" + (f" and at most {high:g}" if high is not None else "")
    if low is not None and high is not None:
        return f" from {low:g} to {high:g}"
    if low is not None:
        return f" of at least {low:g}"
    if high is not None:
        return f" of at most {high:g}"
    return ""


def _option_value(method: str, name: str, kind: Any, meta: Mapping[str, Any], value: Any) -> Any:
    """One option's value checked against its declared type and range; one sentence when it does not fit."""
    what = f"The {method} option {name}"
    arguments = typing.get_args(kind)
    if typing.get_origin(kind) in (typing.Union, types.UnionType) and type(None) in arguments:
        if value is None:
            return None
        (kind,) = [a for a in arguments if a is not type(None)]
        arguments = typing.get_args(kind)
    if typing.get_origin(kind) is Literal:
        if value not in arguments:
            raise SSSInputError(f"{what} must be one of {', '.join(map(str, arguments))}; got {value!r}.")
        return value
    if kind is bool:
        if not isinstance(value, (bool, np.bool_)):
            raise SSSInputError(f"{what} must be true or false; got {value!r}.")
        return bool(value)
    if kind is str:
        if not isinstance(value, str):
            raise SSSInputError(f"{what} must be text; got {value!r}.")
        return value
    if kind not in (int, float):
        raise TypeError(f"{method} option {name} has a type the options model does not handle: {kind!r}")
    whole = kind is int
    number_ok = isinstance(value, (int, np.integer)) if whole else isinstance(value, (int, float, np.integer, np.floating))
    if isinstance(value, (bool, np.bool_)) or not number_ok:
        noun = "a whole number" if whole else "a number"
        raise SSSInputError(f"{what} must be {noun}{_range_text(meta)}; got {value!r}.")
    number = int(value) if whole else float(value)
    low, high, above = meta.get("minimum"), meta.get("maximum"), meta.get("above")
    if (not np.isfinite(number) or (low is not None and number < low) or (high is not None and number > high)
            or (above is not None and number <= above)):
        noun = "a whole number" if whole else "a finite number"
        raise SSSInputError(f"{what} must be {noun}{_range_text(meta)}; got {value!r}.")
    return number


def validate_options(method: str, schema: type[OptionsT], options: Mapping[str, Any] | OptionsT | None) -> OptionsT:
    """A plugin's options as its validated dataclass: the one place every option is checked.

    ``options`` may be None (all defaults), a mapping (from ``--method-option``,
    the app or a script) or already an instance of ``schema`` (returned as it
    is). Unknown names, wrong types, NaN or infinite numbers and values out of
    the declared range are refused with one sentence.

    Examples
    --------
    >>> from dataclasses import dataclass
    >>> from typing import Literal
    >>> from sss_core.plugins import option, validate_options
    >>> @dataclass(frozen=True)
    ... class Options:
    ...     eta: float = option(1.3, minimum=1.0, maximum=3.0)
    ...     boundary: Literal["index-matched", "dielectric"] = "index-matched"
    >>> validate_options("demo", Options, {"eta": 1.5}).eta
    1.5
    >>> validate_options("demo", Options, {"eta": -1})
    Traceback (most recent call last):
    ...
    sss_core.errors.SSSInputError: The demo option eta must be a finite number from 1 to 3; got -1.
    """
    if isinstance(options, schema):
        return options
    if options is not None and not isinstance(options, Mapping):
        raise SSSInputError(f"The {method} options must be a table of names and values; got {options!r}.")
    values = dict(options or {})
    fields = {f.name: f for f in dataclasses.fields(schema)}  # type: ignore[arg-type]
    unknown = sorted(set(values) - set(fields))
    if unknown:
        raise SSSInputError(f"Unknown {method} options {unknown}; the known ones are {sorted(fields)}.")
    hints = typing.get_type_hints(schema)
    checked = {name: _option_value(method, name, hints[name], fields[name].metadata, value)
               for name, value in values.items()}
    return schema(**checked)


def option_help(schema: type) -> list[str]:
    """One line per option of a plugin's options dataclass: name, type or choices, default, range, help.

    Examples
    --------
    >>> from dataclasses import dataclass
    >>> from sss_core.plugins import option, option_help
    >>> @dataclass(frozen=True)
    ... class Options:
    ...     samples: int = option(16, minimum=1, help="samples per pixel")
    >>> option_help(Options)
    ['samples (int, default 16, at least 1): samples per pixel']
    """
    hints = typing.get_type_hints(schema)
    lines = []
    for item in dataclasses.fields(schema):
        kind = hints[item.name]
        arguments = [a for a in typing.get_args(kind) if a is not type(None)]
        if typing.get_origin(kind) is Literal:
            shown = "|".join(map(str, arguments))
        elif arguments and typing.get_origin(arguments[0]) is Literal:
            shown = "|".join(map(str, typing.get_args(arguments[0])))
        else:
            shown = getattr(arguments[0] if arguments else kind, "__name__", str(kind))
        default = "derived" if item.default is None else repr(item.default).strip("'")
        limits = _range_text(item.metadata).strip().removeprefix("of ")
        help_text = item.metadata.get("help", "")
        lines.append(f"{item.name} ({shown}, default {default}{', ' + limits if limits else ''})"
                     + (f": {help_text}" if help_text else ""))
    return lines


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
        outgoing radiance towards the camera in the path tracer's unit (:mod:`sss_core.single_scattering`).
    volume_radiance : numpy.ndarray, optional
        ``(nx, ny, nz, 3)`` on the scene's voxel grid, where the method has a volume solution.
    image : numpy.ndarray, optional
        ``(height, width, 3)`` linear radiance image seen by the given camera.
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
    >>> from sss_core.pipeline import Pipeline, SceneSettings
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

        from sss_core.radiance import radiance_field, vertex_radiance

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
                "neighbourhood": scene.settings.neighbourhood,
                "coefficient_mode": scene.settings.coefficient_mode,
                "radiance_model": self.radiance_model,
                "stages_recomputed": list(scene.recomputed),
            },
        )


class SpreadingPathMethod(ShortestPathMethod):
    """The same shortest paths shaded with the ``spreading`` radiance model (:mod:`sss_core.spreading`).

    Examples
    --------
    >>> from sss_core.pipeline import Pipeline, SceneSettings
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

        The pipeline's field is the Lambertian (F_t/π) M of :mod:`sss_core.spreading`, the same from every
        side; here its M leaves as diffusion's P1 radiance and the single-scattering term is added
        (:func:`sss_core.single_scattering.method_radiance`), as for the dipole and both diffusions.
        """
        import time

        from sss_core.optics import check_eta, fresnel_transmittance
        from sss_core.single_scattering import method_radiance

        estimate = super().estimate(scene, camera=camera, options=options, progress=progress)
        start = time.perf_counter()
        eta = check_eta(scene.settings.material.eta)
        exitance = estimate.vertex_radiance * (np.pi / float(fresnel_transmittance(1.0, eta)))
        radiance, unit_info = method_radiance(scene, camera, exitance, eta=eta)
        timings = {**estimate.timings_ms, "radiance_ms": (time.perf_counter() - start) * 1000.0}
        return MethodEstimate(vertex_radiance=radiance, volume_radiance=estimate.volume_radiance,
                              timings_ms=timings, info={**estimate.info, **unit_info})


#: Methods that come with the core itself and need no entry point. The core may
#: not import ``plugins/`` (see the import-linter contracts), so the method the
#: whole project is about lives here.
BUILTIN_METHODS: dict[str, Callable[[], ComparisonMethod]] = {
    "dijkstra": ShortestPathMethod, "dijkstra-spreading": SpreadingPathMethod,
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
