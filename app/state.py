"""Observable state of the explorer: what the person asked for and what the core last computed.

This is the model tier (like napari's ``components``): plain Python with
psygnal signals, no Qt and no VTK. Widgets set fields; the render layer and
the engine listen. Every field is a value with a meaningful ``==`` so that
setting an unchanged value emits nothing.

Examples
--------
>>> from app.state import AppState
>>> state = AppState()
>>> seen = []
>>> _ = state.view.events.exposure.connect(seen.append)
>>> state.view.exposure = 1.5
>>> state.view.exposure = 1.5
>>> seen
[1.5]
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray
from psygnal import Signal, evented

from sss_core.light import Light
from sss_core.pipeline import SceneResult, SceneSettings
from sss_core.voxelize import VoxelGrid

#: The fields a slice can show, in menu order, with the label people read.
SLICE_FIELDS: dict[str, str] = {
    "optical_depth": "Optical depth D (path length)",
    "radiance": "Radiance L = I exp(-D)",
    "seed_irradiance": "Seed irradiance E_s",
    "kappa": "Attenuation coefficient kappa (1/mm)",
}
CHANNEL_NAMES = ("red", "green", "blue")
#: Half a stop down from 1:1: the thin, back-lit ears of the default bunny glow near white while its thick body
#: stays visibly darker (at 0 EV the brightest ears clip and the contrast reads flatter).
DEFAULT_EXPOSURE = -0.5


def direction_from_angles(azimuth_deg: float, elevation_deg: float) -> tuple[float, float, float]:
    """Unit vector towards the light from azimuth (in the xy plane, from +x towards +y) and elevation (towards +z).

    Examples
    --------
    >>> from app.state import direction_from_angles
    >>> [round(c, 6) + 0.0 for c in direction_from_angles(180.0, 0.0)]
    [-1.0, 0.0, 0.0]
    """
    az, el = math.radians(azimuth_deg), math.radians(elevation_deg)
    return (math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el))


def angles_from_direction(direction: tuple[float, float, float] | NDArray[np.floating]) -> tuple[float, float]:
    """The inverse of :func:`direction_from_angles`, degrees (azimuth in (-180, 180]).

    Examples
    --------
    >>> from app.state import angles_from_direction
    >>> angles_from_direction((0.0, 0.0, 1.0))
    (0.0, 90.0)
    """
    x, y, z = (float(c) for c in direction)
    length = math.sqrt(x * x + y * y + z * z)
    if length == 0.0:
        raise ValueError("The light direction must be non-zero; got (0, 0, 0).")
    elevation = math.degrees(math.asin(max(-1.0, min(1.0, z / length))))
    azimuth = math.degrees(math.atan2(y, x)) if abs(x) + abs(y) > 1e-12 else 0.0
    return azimuth, elevation


def nearest_occupied_voxel(grid: VoxelGrid, point: tuple[float, float, float] | NDArray[np.floating]) -> int:
    """C-order linear index of the occupied voxel whose centre is nearest to a point in mm.

    Examples
    --------
    >>> import numpy as np
    >>> from sss_core.voxelize import VoxelGrid
    >>> from app.state import nearest_occupied_voxel
    >>> occupancy = np.zeros((4, 4, 4), bool)
    >>> occupancy[1, 1, 1] = occupancy[2, 2, 2] = True
    >>> grid = VoxelGrid(occupancy, np.zeros(3), 1.0)
    >>> int(np.ravel_multi_index((2, 2, 2), grid.shape)) == nearest_occupied_voxel(grid, (3.0, 3.0, 2.5))
    True
    """
    p = np.asarray(point, dtype=np.float64).reshape(3)
    ijk = grid.voxel_of(p[None])[0]
    shape = np.asarray(grid.shape)
    # Search growing blocks around the containing voxel: a picked surface point is within a voxel or two of
    # an occupied centre, so this almost always ends at radius 1 without touching the whole grid.
    for radius in (1, 2, 4):
        lo = np.maximum(ijk - radius, 0)
        hi = np.minimum(ijk + radius + 1, shape)
        block = grid.occupancy[lo[0] : hi[0], lo[1] : hi[1], lo[2] : hi[2]]
        if block.any():
            local = np.argwhere(block) + lo
            centres = grid.origin + local * grid.voxel_size
            best = local[np.argmin(np.sum((centres - p) ** 2, axis=1))]
            # A voxel outside the block can only be nearer when the best one is further than the block's margin.
            if np.sqrt(np.sum((grid.origin + best * grid.voxel_size - p) ** 2)) <= radius * grid.voxel_size:
                return int(np.ravel_multi_index(tuple(best), grid.shape))
    index = np.flatnonzero(grid.occupancy)
    if len(index) == 0:
        raise ValueError("The grid has no occupied voxel to pick.")
    return int(index[np.argmin(np.sum((grid.centres(index) - p) ** 2, axis=1))])


@dataclass(frozen=True)
class LightPath:
    """One traced light path, from the picked voxel back to its seed.

    Parameters
    ----------
    voxels : numpy.ndarray
        ``(k,)`` linear voxel indices, the picked voxel first and the seed last.
    points : numpy.ndarray
        ``(k, 3)`` voxel centres in mm.
    optical_depth : numpy.ndarray
        ``(k,)`` D along the path for its channel.
    channel : int
    """

    voxels: NDArray[np.int64] = field(compare=False)
    points: NDArray[np.float64] = field(compare=False)
    optical_depth: NDArray[np.float64] = field(compare=False)
    channel: int

    @property
    def seed(self) -> int:
        """Linear index of the seed the path starts from."""
        return int(self.voxels[-1])

    @property
    def length_mm(self) -> float:
        """Geometric length of the polyline in mm."""
        return float(np.sum(np.linalg.norm(np.diff(self.points, axis=0), axis=1)))


def light_path(result: SceneResult, voxel: int, channel: int) -> LightPath | None:
    """Trace the light path of a voxel in a result, or None when no light reaches it."""
    from sss_core.paths import trace_path

    voxels = trace_path(result.paths, int(voxel), channel=int(channel))
    if len(voxels) == 0:
        return None
    # The channel-first array: reshaping the channel-last view would copy the whole field (90 ms at resolution 128).
    depth = result.paths.depth_by_channel[int(channel)].reshape(-1)[voxels]
    return LightPath(voxels, result.grid.centres(voxels), depth, int(channel))


@evented
@dataclass
class ViewState:
    """How the result is shown; never changes what is computed."""

    exposure: float = DEFAULT_EXPOSURE
    reflection: float = 0.0
    show_surface: bool = True
    surface_opacity: float = 1.0
    show_slices: bool = False
    slice_handles: bool = True
    slice_field: str = "optical_depth"
    slice_channel: int = 0
    #: Slice positions as fractions (0 to 1) of the grid along x, y and z.
    slice_position: tuple[float, float, float] = (0.5, 0.5, 0.5)
    show_seeds: bool = False
    show_light_widget: bool = True
    path_channel: int = 0


#: Seconds Play takes to sweep the front from t = 0 to the largest finite D.
FRONT_PLAY_S = 5.0


@evented
@dataclass
class FrontSettings:
    """The shortest-path front: the voxels the solve had settled when its queue reached optical depth ``depth``.

    The front uses the slice channel's D; ``depth`` is in that channel's optical-depth units. It is a view of the
    finished solve (Dijkstra settles voxels in order of D, so ``D <= t`` is the settled set at t), so it is never
    saved in a session and changing it computes nothing.
    """

    enabled: bool = False
    #: The threshold t, from 0 to the largest finite D of the current result (:meth:`AppState.front_limit`).
    depth: float = 0.0
    #: True while Play sweeps t towards the largest D.
    playing: bool = False


def finite_max(values: NDArray[np.floating]) -> float:
    """The largest finite value of an array, 0 when it has none.

    Examples
    --------
    >>> import numpy as np
    >>> from app.state import finite_max
    >>> finite_max(np.array([0.5, np.inf, 2.0])), finite_max(np.full(3, np.inf))
    (2.0, 0.0)
    """
    finite = values[np.isfinite(values)]
    return float(finite.max()) if finite.size else 0.0


class AppState:
    """The whole state: scene settings in, latest result out, plus the view.

    Attribute writes go through properties so that every change is one signal.
    ``settings`` and ``result`` are set from the GUI thread only (the engine's
    results are handed over by the Qt bridge).
    """

    settings_changed = Signal(object)
    result_changed = Signal(object)
    picked_changed = Signal(object)
    path_changed = Signal(object)
    busy_changed = Signal(bool)
    #: True while the person drags the light handle; the engine bridge favours speed then.
    dragging_changed = Signal(bool)
    error = Signal(str)
    #: A human-readable line for the status bar (fps and stage timings).
    status_changed = Signal(str)

    def __init__(self, settings: SceneSettings | None = None) -> None:
        self._settings = settings if settings is not None else default_settings()
        self._result: SceneResult | None = None
        self._picked_voxel: int | None = None
        self._path: LightPath | None = None
        self._busy = False
        self.view = ViewState()
        #: The comparison with other methods (its own settings, result and progress).
        self.comparison = ComparisonState()
        self.view.events.path_channel.connect(lambda _: self._retrace())
        #: The shortest-path front (a threshold on the slice channel's D, and Play).
        self.front = FrontSettings()
        self._front_limit_of: tuple[SceneResult, int] | None = None
        self._front_limit = 0.0
        self.front.events.playing.connect(self._on_front_playing)
        self.front.events.enabled.connect(self._on_front_enabled)
        self.view.events.slice_channel.connect(lambda _: self.clamp_front())
        self._dragging = False
        #: The settings of the newest result as they were asked for (before any drag-time reduction).
        self._good_settings: SceneSettings | None = None

    # -- scene settings ------------------------------------------------------------------------------------------
    @property
    def settings(self) -> SceneSettings:
        return self._settings

    @settings.setter
    def settings(self, value: SceneSettings) -> None:
        if value != self._settings:
            self._settings = value
            self.settings_changed.emit(value)

    def update_settings(self, **changes: Any) -> None:
        """Replace some settings (``resolution=64``); an automatic shadow map follows the grid by itself."""
        self.settings = replace(self._settings, **changes)

    def update_light(self, **changes: Any) -> None:
        """Replace some fields of the light (``direction=(0, 0, 1)``, ``intensity=2``)."""
        from sss_core.errors import SSSInputError

        try:
            light = replace(self._settings.light, **changes)
        except SSSInputError as err:
            self.error.emit(str(err))
            return
        self.settings = replace(self._settings, light=light)

    # -- results -------------------------------------------------------------------------------------------------
    @property
    def result(self) -> SceneResult | None:
        return self._result

    @result.setter
    def result(self, value: SceneResult | None) -> None:
        if value is self._result:
            return
        old = self._result
        self._result = value
        if value is not None and old is not None and value.grid is not old.grid:
            self._picked_voxel = None  # a new grid has other voxels
        self.result_changed.emit(value)
        self._retrace()
        self.clamp_front()  # keep t where it was, within the new result's range

    def accept(self, result: SceneResult, requested: SceneSettings | None = None) -> None:
        """Take a new result; ``requested`` is what was asked for when the engine computed a reduced variant."""
        self._good_settings = requested if requested is not None else result.settings
        self.result = result

    def reject(self, message: str) -> None:
        """The core refused the requested settings: say why and go back to the last good ones."""
        good = self._good_settings or (self._result.settings if self._result is not None else None)
        if good is not None and good != self._settings:
            self._settings = good
            self.settings_changed.emit(good)
        self.error.emit(message)

    @property
    def dragging(self) -> bool:
        return self._dragging

    @dragging.setter
    def dragging(self, value: bool) -> None:
        if bool(value) != self._dragging:
            self._dragging = bool(value)
            self.dragging_changed.emit(self._dragging)

    @property
    def busy(self) -> bool:
        return self._busy

    @busy.setter
    def busy(self, value: bool) -> None:
        if value != self._busy:
            self._busy = value
            self.busy_changed.emit(value)

    # -- light-path explorer -------------------------------------------------------------------------------------
    @property
    def picked_voxel(self) -> int | None:
        return self._picked_voxel

    def pick_point(self, point: tuple[float, float, float] | NDArray[np.floating] | None) -> None:
        """Pick the occupied voxel nearest to a point in mm (None clears the pick)."""
        if point is None or self._result is None:
            self._picked_voxel = None
        else:
            self._picked_voxel = nearest_occupied_voxel(self._result.grid, point)
        self.picked_changed.emit(self._picked_voxel)
        self._retrace()

    @property
    def path(self) -> LightPath | None:
        """The light path of the picked voxel in the current result, for the chosen channel."""
        return self._path

    def _retrace(self) -> None:
        new = None
        if self._picked_voxel is not None and self._result is not None:
            new = light_path(self._result, self._picked_voxel, self.view.path_channel)
        if new is None and self._path is None:
            return
        self._path = new
        self.path_changed.emit(new)

    # -- shortest-path front -------------------------------------------------------------------------------------
    @property
    def front_channel(self) -> int:
        """The channel the front follows: the slice channel."""
        return int(self.view.slice_channel)

    def front_depth_field(self) -> NDArray[np.float64] | None:
        """D ``(nx, ny, nz)`` of the front's channel in the current result (a view; inf where unreached), or None."""
        if self._result is None:
            return None
        return self._result.paths.depth_by_channel[self.front_channel]

    def front_limit(self) -> float:
        """The largest finite D of the front's channel in the current result (0 without one): t's upper end."""
        if self._result is None:
            return 0.0
        cached = self._front_limit_of
        if cached is None or cached[0] is not self._result or cached[1] != self.front_channel:
            depth = self.front_depth_field()
            assert depth is not None
            self._front_limit = finite_max(depth[self._result.grid.occupancy])
            self._front_limit_of = (self._result, self.front_channel)
        return self._front_limit

    def front_fraction(self, depth: float | None = None) -> float:
        """The fraction of occupied voxels the front has reached, ``mean(D[occupied] <= t)`` (0 without a result)."""
        field = self.front_depth_field()
        if field is None or self._result is None:
            return 0.0
        t = self.front.depth if depth is None else float(depth)
        reached = field[self._result.grid.occupancy]
        return float(np.count_nonzero(reached <= t)) / max(reached.size, 1)

    def clamp_front(self) -> None:
        """Keep t within ``[0, front_limit()]`` (after a new result or another channel)."""
        if self._result is None or self.front.depth == 0.0:
            return  # t = 0 is in every range; finding the largest D costs a pass over the grid at every result
        t = min(max(float(self.front.depth), 0.0), self.front_limit())
        if t != self.front.depth:
            self.front.depth = t

    def advance_front(self, seconds: float, duration_s: float = FRONT_PLAY_S) -> None:
        """Move t on by ``seconds`` of a Play that sweeps 0 to the largest D in ``duration_s``; stops at the end."""
        if not self.front.playing:
            return
        limit = self.front_limit()
        t = min(self.front.depth + limit * max(float(seconds), 0.0) / duration_s, limit)
        self.front.depth = t
        if t >= limit:
            self.front.playing = False

    def _on_front_playing(self, playing: bool) -> None:
        if not playing:
            return
        if not self.front.enabled:
            self.front.enabled = True
        if self.front.depth >= self.front_limit():
            self.front.depth = 0.0  # Play at the end starts again from the seeds

    def _on_front_enabled(self, enabled: bool) -> None:
        if not enabled and self.front.playing:
            self.front.playing = False

    # -- sessions ------------------------------------------------------------------------------------------------
    def session(self, camera: dict[str, Any] | None = None) -> dict[str, Any]:
        """A JSON-ready description of the session: scene settings, view and camera."""
        view = {name: getattr(self.view, name) for name in ViewState.__dataclass_fields__}
        view["slice_position"] = list(view["slice_position"])
        return {
            "format": "sss-explorer-session",
            "version": 1,
            "settings": self._settings.to_dict(),
            "view": view,
            "camera": camera,
        }

    def apply_session(self, data: dict[str, Any]) -> dict[str, Any] | None:
        """Take settings and view from :meth:`session` output; returns its camera. Raises SSSInputError."""
        from sss_core.errors import SSSInputError

        if not isinstance(data, dict) or data.get("format") != "sss-explorer-session":
            raise SSSInputError("The file is not an SSS Explorer session; save one with File > Save session.")
        settings = SceneSettings.from_dict(data.get("settings", {}))
        view = data.get("view", {}) or {}
        unknown = set(view) - set(ViewState.__dataclass_fields__)
        if unknown:
            raise SSSInputError(f"Unknown view settings {sorted(unknown)} in the session file.")
        self.settings = settings
        for name, value in view.items():
            setattr(self.view, name, tuple(value) if isinstance(value, list) else value)
        return data.get("camera")


def default_settings(resolution: int = 64) -> SceneSettings:
    """The scene the explorer opens on: the marble bunny, lit from behind and a little above.

    The default camera looks along +y (from -y), so a light at azimuth 75°,
    elevation 25° sits behind the bunny: its thin ears glow and its thick body
    stays darker, the look of translucency.
    """
    return SceneSettings(
        model="bunny",
        resolution=resolution,
        light=Light(direction=direction_from_angles(75.0, 25.0)),
    )


# -- comparison with other methods ---------------------------------------------------------------------------------
#: The method the explorer computes; the one measured against a reference.
UNDER_TEST = "dijkstra"
#: The reference chosen when it is installed (the tetrahedral diffusion solver).
PREFERRED_REFERENCE = "tet-diffusion"


@dataclass(frozen=True, eq=False)
class ComparisonRequest:
    """One comparison to run: the scene as it was when Run was pressed, the methods and the reference.

    ``methods`` holds every method to run, the reference included.
    """

    scene: SceneResult
    methods: tuple[str, ...]
    reference: str


@evented
@dataclass
class ComparisonSettings:
    """What the person asked the comparison for and how its result is shown."""

    #: Methods measured against the reference (ticked in the panel).
    methods: tuple[str, ...] = (UNDER_TEST,)
    #: The method the others are measured against ("" until the available methods are known).
    reference: str = ""
    #: The method the side-by-side view shows next to the reference.
    shown: str = ""
    #: Colour the shown method's surface (and slices) by log2 of its radiance over the reference's.
    show_difference: bool = False
    #: The difference before the best single scale factor instead of after it.
    raw_difference: bool = False
    #: Slices through both methods' volume fields (where they have one), at the main view's slice positions.
    show_slices: bool = False


def metric_rows(comparison: Any) -> list[tuple[str, str, str, str, str]]:
    """Table rows for a :class:`sss_core.compare.Comparison`: method, scale, relative RMSE, corr. log L, time (s).

    Examples
    --------
    >>> from sss_core.compare import compare
    >>> from sss_core.pipeline import Pipeline, SceneSettings
    >>> scene = Pipeline().update(SceneSettings(model="sphere", resolution=12, shadow_map_resolution=32))
    >>> metric_rows(compare(scene, ["dijkstra"]))[0][:2]
    ('dijkstra', 'reference')
    """
    rows = []
    for name, result in comparison.results.items():
        seconds = f"{result.wall_ms / 1000.0:.2f}"
        m = result.metrics
        if m is None:
            rows.append((name, "reference", "", "", seconds))
        else:
            rows.append((name, f"{m['scale']:.4g}", f"{m['relative_rmse']:.3f}",
                         f"{m['correlation_log_luminance']:.3f}", seconds))
    return rows


class ComparisonState:
    """The comparison with plugin methods: settings, the last good result, progress and messages.

    The panel sets ``settings`` and calls :meth:`request_run` / :meth:`request_cancel`; the Qt bridge runs the
    comparison off the GUI thread and reports back through :meth:`begin`, :meth:`set_progress`, :meth:`accept`,
    :meth:`fail` and :meth:`cancelled`, all on the GUI thread. A failure never replaces the last good comparison.

    Examples
    --------
    >>> from app.state import ComparisonState
    >>> state = ComparisonState()
    >>> state.refresh_available(["dijkstra", "tet-diffusion"])
    >>> state.settings.reference, state.settings.methods
    ('tet-diffusion', ('dijkstra',))
    >>> state.request_run(None)
    False
    >>> state.note
    'There is no result to compare yet; wait for the first computation to finish.'
    """

    comparison_changed = Signal(object)
    available_changed = Signal(object)
    running_changed = Signal(bool)
    #: (fraction 0..1, message) from the running comparison.
    progress_changed = Signal(float, str)
    #: A line for the panel: skipped methods, a failure, a cancellation ("" clears it).
    note_changed = Signal(str)
    #: A failure worth telling the person about beyond the panel.
    error = Signal(str)
    run_requested = Signal(object)
    cancel_requested = Signal()

    def __init__(self) -> None:
        self.settings = ComparisonSettings()
        self._available: tuple[str, ...] = ()
        self._comparison: Any = None
        self._running = False
        self._cancelling = False
        self._progress: tuple[float, str] = (0.0, "")
        self._note = ""

    # -- methods -------------------------------------------------------------------------------------------------
    @property
    def available(self) -> tuple[str, ...]:
        """Names of the comparison methods, read from the entry points (none is imported)."""
        return self._available

    def refresh_available(self, names: list[str] | tuple[str, ...] | None = None) -> None:
        """Read the method names again (``names`` overrides, for tests); keeps choices that still exist."""
        if names is None:
            from sss_core.plugins import available_methods

            names = available_methods()
        names = tuple(names)
        changed = names != self._available
        self._available = names
        settings = self.settings
        if settings.reference not in names:
            others = [n for n in names if n != UNDER_TEST]
            settings.reference = PREFERRED_REFERENCE if PREFERRED_REFERENCE in names else (
                others[0] if others else (names[0] if names else ""))
        kept = tuple(n for n in settings.methods if n in names)
        if kept != settings.methods:
            settings.methods = kept
        if changed:
            self.available_changed.emit(names)

    def set_method(self, name: str, ticked: bool) -> None:
        """Tick or untick one method to be measured against the reference."""
        methods = [n for n in self.settings.methods if n != name]
        if ticked:
            methods.append(name)
        self.settings.methods = tuple(n for n in self._available if n in methods) or tuple(methods)

    # -- running -------------------------------------------------------------------------------------------------
    @property
    def running(self) -> bool:
        return self._running

    @property
    def cancelling(self) -> bool:
        """True from Cancel until the worker has stopped."""
        return self._cancelling

    @property
    def progress(self) -> tuple[float, str]:
        return self._progress

    @property
    def note(self) -> str:
        return self._note

    def _set_note(self, text: str) -> None:
        if text != self._note:
            self._note = text
            self.note_changed.emit(text)

    def request_run(self, scene: SceneResult | None) -> bool:
        """Ask for a comparison of ``scene`` with the ticked methods; False (and a note) when it cannot start."""
        settings = self.settings
        problem = None
        if self._running:
            problem = "A comparison is already running; wait for it or cancel it."
        elif scene is None:
            problem = "There is no result to compare yet; wait for the first computation to finish."
        elif not settings.reference:
            problem = "No comparison method is available; install a plugin that provides one."
        elif not [n for n in settings.methods if n != settings.reference]:
            problem = f"Tick at least one method to measure against the reference '{settings.reference}'."
        if problem is not None:
            self._set_note(problem)
            return False
        assert scene is not None
        methods = (settings.reference, *[n for n in settings.methods if n != settings.reference])
        self.run_requested.emit(ComparisonRequest(scene, methods, settings.reference))
        return True

    def request_cancel(self) -> None:
        """Ask the running comparison to stop at its next progress report."""
        if self._running and not self._cancelling:
            self._cancelling = True
            self._set_note("Cancelling… (the method stops at its next progress report)")
            self.cancel_requested.emit()

    def begin(self) -> None:
        self._cancelling = False
        self._set_note("")
        self.set_progress(0.0, "starting")
        self._set_running(True)

    def set_progress(self, fraction: float, message: str) -> None:
        self._progress = (float(min(max(fraction, 0.0), 1.0)), str(message))
        self.progress_changed.emit(*self._progress)

    def _set_running(self, value: bool) -> None:
        if value != self._running:
            self._running = value
            self.running_changed.emit(value)

    # -- results -------------------------------------------------------------------------------------------------
    @property
    def comparison(self) -> Any:
        """The last good :class:`sss_core.compare.Comparison`, or None."""
        return self._comparison

    def accept(self, comparison: Any) -> None:
        """Take a finished comparison; one where every measured method failed is a failure instead."""
        measured = [n for n in comparison.results if n != comparison.reference]
        skipped = "; ".join(f"{name}: {reason}" for name, reason in comparison.skipped.items())
        if not measured:
            self.fail(f"No method could be compared with '{comparison.reference}' ({skipped or 'none ran'}); "
                      "the previous results stay.")
            return
        self._comparison = comparison
        if self.settings.shown not in measured:
            self.settings.shown = measured[0]
        self._set_running(False)
        self._set_note(f"Left out: {skipped}" if skipped else "")
        self.set_progress(1.0, "comparison done")
        self.comparison_changed.emit(comparison)

    def fail(self, message: str) -> None:
        """The comparison failed: say so and keep the previous result."""
        self._cancelling = False
        self._set_running(False)
        self._set_note(message)
        self.set_progress(0.0, "failed")
        self.error.emit(message)

    def cancelled(self) -> None:
        self._cancelling = False
        self._set_running(False)
        self._set_note("Cancelled; the previous results stay.")
        self.set_progress(0.0, "cancelled")
