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
The project's own method, ``dijkstra``, is built in
(:class:`ShortestPathMethod`); scripts can add one without installing
anything through :func:`register_method`.
"""

from __future__ import annotations

import functools
import importlib.metadata
import inspect
import warnings
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from importlib.metadata import EntryPoint
from typing import TYPE_CHECKING, Any, NoReturn, Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from sss_core.errors import SSSInputError
from sss_core.warnings import SSSWarning

if TYPE_CHECKING:
    from sss_core.camera import Camera
    from sss_core.pipeline import SceneResult

ENTRY_POINT_GROUP = "sss_explorer.methods"

#: progress(fraction in [0, 1], message)
ProgressCallback = Callable[[float, str], None]


def checked_options(method: str, options: Mapping[str, Any] | None, known: Iterable[str]) -> dict[str, Any]:
    """A method's options as a new dict, refusing names it does not know in one sentence.

    Examples
    --------
    >>> from sss_core.plugins import checked_options
    >>> checked_options("dipole", {"eta": 1.3}, ["eta", "boundary"])
    {'eta': 1.3}
    """
    from sss_core.errors import SSSInputError

    values = dict(options or {})
    allowed = sorted(known)
    unknown = sorted(set(values) - set(allowed))
    if unknown:
        raise SSSInputError(f"Unknown {method} options {unknown}; the known ones are {allowed}.")
    return values


@dataclass(frozen=True, eq=False)
class MethodEstimate:
    """What a comparison method returns.

    Parameters
    ----------
    vertex_radiance : numpy.ndarray
        ``(n_vertices, 3)`` linear radiance (or radiant exitance) at the scene mesh's vertices.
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
    """The interface a comparison plugin implements."""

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

    def estimate(
        self,
        scene: SceneResult,
        *,
        camera: Camera | None = None,
        options: Mapping[str, Any] | None = None,
        progress: ProgressCallback | None = None,
    ) -> MethodEstimate:
        """Wrap ``scene.vertex_radiance`` and ``scene.radiance``."""
        if options:
            raise SSSInputError(f"The method 'dijkstra' takes no options; got {sorted(options)}.")
        if progress is not None:
            progress(1.0, "shortest paths: taken from the pipeline")
        timings = {f"pipeline_{stage}": value for stage, value in scene.timings_ms.items() if stage != "total"}
        return MethodEstimate(
            vertex_radiance=np.asarray(scene.vertex_radiance, dtype=np.float64),
            volume_radiance=np.asarray(scene.radiance, dtype=np.float64),
            timings_ms=timings,
            info={
                "solver": scene.paths.algorithm,
                "neighbourhood": scene.settings.neighbourhood,
                "coefficient_mode": scene.settings.coefficient_mode,
                "stages_recomputed": list(scene.recomputed),
            },
        )


#: Methods that come with the core itself and need no entry point. The core may
#: not import ``plugins/`` (see the import-linter contracts), so the method the
#: whole project is about lives here.
BUILTIN_METHODS: dict[str, Callable[[], ComparisonMethod]] = {"dijkstra": ShortestPathMethod}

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
        known = ", ".join(available_methods())
        raise SSSInputError(f"Unknown comparison method '{name}'; the known ones are {known}.")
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
