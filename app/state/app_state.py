"""The whole state of the explorer: scene settings in, the latest result out, the view, the pick and the front.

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

from dataclasses import replace
from typing import Any

import numpy as np
from numpy.typing import NDArray
from psygnal import Signal

from app.state.comparison import ComparisonState
from app.state.front import FRONT_PLAY_S, FrontSettings, finite_max
from app.state.history import SettingsHistory
from app.state.layout import PanelLayout
from app.state.light_path import LightPath, light_path, nearest_occupied_voxel
from app.state.path_density import PathDensity
from app.state.probe import ProbeState
from app.state.readout import readout_at
from app.state.view import SEE_THROUGH_OPACITY, ViewState, validate_view
from sss_core.errors import SSSInputError
from sss_core.result import SceneResult
from sss_core.scenes.defaults import default_scene
from sss_core.scenes.presets import ScenePreset, preset, scene_caption
from sss_core.settings import SceneSettings

#: The view values a preset sets when it does not name them: the layers go back to showing the surface alone.
PRESET_VIEW_DEFAULTS: dict[str, Any] = {"show_slices": False, "slice_field": "optical_depth", "slice_channel": 0,
                                        "slice_position": (0.5, 0.5, 0.5), "show_seeds": False}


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
    #: The fields under the mouse (a :class:`app.state.readout.Readout`), or None when it is over nothing.
    hover_changed = Signal(object)
    #: The scene preset shown now (a :class:`sss_core.scenes.presets.ScenePreset`), or None after another edit.
    preset_changed = Signal(object)
    #: The picked voxel's path density changed (a :class:`app.state.path_density.PathDensity`, or None), or one
    #: is being computed (then :attr:`AppState.density_pending` is True).
    density_changed = Signal(object)

    def __init__(self, settings: SceneSettings | None = None) -> None:
        self._settings = settings if settings is not None else default_settings()
        self._result: SceneResult | None = None
        self._picked_voxel: int | None = None
        #: Where the pick is, in mm: a new grid (a coarser preview while dragging, another resolution) picks its
        #: occupied voxel nearest to it, so the pick survives the preview and comes back to the same voxel.
        self._picked_point: NDArray[np.float64] | None = None
        #: The full resolution asked for when the result on screen is a coarser preview of it, else None.
        self._preview_of: int | None = None
        self._path: LightPath | None = None
        self._density: PathDensity | None = None
        self._density_pending = False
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
        self.view.events.show_slices.connect(self._see_through)
        # A typed range belongs to one field and channel: another one starts from its own span.
        self.view.events.slice_field.connect(lambda _: setattr(self.view, "slice_range", None))
        self.view.events.slice_channel.connect(lambda _: setattr(self.view, "slice_range", None))
        self.front.events.enabled.connect(self._see_through)
        #: The line probe (two picked points and the fields along them).
        self.probe = ProbeState()
        self.result_changed.connect(lambda result: self.probe.resample(result, self.comparison.comparison))
        self.comparison.comparison_changed.connect(lambda comparison: self.probe.resample(self._result, comparison))
        # A preset or another model: the line's ends were picked on the object that was there.
        self.probe.follow_model(self._settings)
        self.settings_changed.connect(self.probe.follow_model)
        self.preset_changed.connect(lambda chosen: self.probe.clear() if chosen is not None else None)
        self._preset: ScenePreset | None = None
        self._preset_settings: SceneSettings | None = None
        #: (preset, result, caption): the metrication figure of a caption is measured once per result.
        self._caption_of: tuple[ScenePreset | None, SceneResult | None, str] | None = None
        self.settings_changed.connect(self._forget_preset)
        #: Undo and redo of the settings (Ctrl+Z).
        self.history = SettingsHistory(self)
        #: The side panel's open section and whether it is folded (kept in session files).
        self.layout = PanelLayout()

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
        """Replace some settings (``resolution=64``); an automatic shadow map follows the grid by itself.

        Settings that :class:`SceneSettings` refuses are an ``error`` message and change nothing.
        """
        try:
            settings = replace(self._settings, **changes)
        except SSSInputError as err:
            self.error.emit(str(err))
            return
        self.settings = settings

    def update_light(self, **changes: Any) -> None:
        """Replace some fields of the light (``direction=(0, 0, 1)``, ``intensity=2``)."""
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
        self._show(value, None)

    def _show(self, value: SceneResult | None, preview_of: int | None) -> None:
        if value is self._result:
            return
        self._preview_of = preview_of
        old = self._result
        self._result = value
        if value is not None and old is not None and value.grid is not old.grid and self._picked_voxel is not None:
            # The same pick on another grid: ``picked_changed`` is for a person's picks (it opens the Path section),
            # the path that follows is ``path_changed``.
            if _same_object(value.settings, old.settings) and self._picked_point is not None:
                self._picked_voxel = nearest_occupied_voxel(value.grid, self._picked_point)
            else:
                self._picked_voxel = self._picked_point = None  # another object: the point means nothing there
        self.result_changed.emit(value)
        self._retrace()
        if preview_of is None:
            # Keep t where it was, within the new result's range (a preview's coarser range would lower it for good).
            self.clamp_front()

    def accept(self, result: SceneResult, requested: SceneSettings | None = None) -> None:
        """Take a new result; ``requested`` is what was asked for when the engine computed a reduced variant."""
        self._good_settings = requested if requested is not None else result.settings
        coarser = requested is not None and requested.resolution > result.settings.resolution
        self._show(result, requested.resolution if requested is not None and coarser else None)

    @property
    def preview_of(self) -> int | None:
        """The resolution asked for when the result on screen is a coarser preview of it (while dragging), else None.

        The status line says so; the full-resolution result replaces the preview when the drag ends.
        """
        return self._preview_of

    def reject(self, message: str) -> None:
        """The core refused the requested settings: say why and go back to the last good ones."""
        self.restore_good_settings()
        self.error.emit(message)

    def restore_good_settings(self) -> None:
        """Go back to the settings of the result on screen (after a refusal or a cancelled computation)."""
        good = self._good_settings or (self._result.settings if self._result is not None else None)
        if good is not None and good != self._settings:
            self._settings = good
            self.settings_changed.emit(good)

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
        """Pick the occupied voxel nearest to a point in mm (None clears the pick).

        While the line probe waits for its ends, a point goes to the probe instead.
        """
        if point is not None and self.probe.waiting_for is not None:
            self.probe.take_point(point, self._result, self.comparison.comparison)
            return
        if point is None or self._result is None:
            self._picked_voxel = self._picked_point = None
        else:
            self._picked_point = np.asarray(point, dtype=np.float64).reshape(3).copy()
            self._picked_voxel = nearest_occupied_voxel(self._result.grid, self._picked_point)
        self.picked_changed.emit(self._picked_voxel)
        self._retrace()

    def hover(self, point: tuple[float, float, float] | NDArray[np.floating] | None) -> None:
        """The mouse is over ``point`` (mm) of the object or a slice, or over nothing (None): say what is there."""
        if point is None or self._result is None:
            self.hover_changed.emit(None)
            return
        self.hover_changed.emit(readout_at(self._result, point))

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

    # -- the picked voxel's path density (soft model) ------------------------------------------------------------
    @property
    def path_density(self) -> PathDensity | None:
        """The path density drawn around the picked path (the ``soft`` model), or None."""
        return self._density

    @property
    def density_pending(self) -> bool:
        """True while a path density for the pick on screen is being computed (the drawn one may be older)."""
        return self._density_pending

    def set_path_density(self, density: PathDensity | None, *, pending: bool = False) -> None:
        """Show ``density`` (None: nothing), and whether a newer one is on its way; set from the GUI thread."""
        if density is self._density and pending == self._density_pending:
            return
        self._density, self._density_pending = density, bool(pending)
        self.density_changed.emit(density)

    # -- scene presets -------------------------------------------------------------------------------------------
    @property
    def preset(self) -> ScenePreset | None:
        """The preset whose scene is shown (or asked for), or None."""
        return self._preset

    def apply_preset(self, name: str, *, resolution: int | None = None) -> bool:
        """Show a scene preset: its settings and view, as one edit; an unknown name is an ``error``, nothing changes.

        ``resolution`` replaces the preset's own. The settings go through the engine like any edit, so a scene
        the core refuses keeps the last good one.
        """
        try:
            chosen = preset(name)
            view = validate_view({**PRESET_VIEW_DEFAULTS, **chosen.view})
        except SSSInputError as err:
            self.error.emit(str(err))
            return False
        self._preset_settings = chosen.settings_at(resolution)
        self.settings = self._preset_settings
        for field_name, value in view.items():
            setattr(self.view, field_name, value)
        self._preset = chosen
        self.preset_changed.emit(chosen)
        return True

    def _forget_preset(self, settings: SceneSettings) -> None:
        if self._preset is not None and settings != self._preset_settings:
            self._preset = None
            self.preset_changed.emit(None)

    def caption(self) -> str:
        """What is shown, in words: the preset's caption, else a description of the scene on screen."""
        key = (self._preset, self._result)
        if self._caption_of is None or self._caption_of[0] is not key[0] or self._caption_of[1] is not key[1]:
            self._caption_of = (self._preset, self._result, scene_caption(self._preset, self._result))
        return self._caption_of[2]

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

    # -- the surface over what lies inside it ------------------------------------------------------------------
    def _see_through(self, *_: Any) -> None:
        """Slices and the front lie inside the object: the surface turns see-through while one shows, opaque after.

        An opaque surface becomes :data:`~app.state.view.SEE_THROUGH_OPACITY` when slices or the front appear, and
        that opacity becomes 1 again when neither shows; an opacity the person chose otherwise stays as it is.
        """
        inside = self.view.show_slices or self.front.enabled
        if inside and self.view.surface_opacity >= 1.0:
            self.view.surface_opacity = SEE_THROUGH_OPACITY
        elif not inside and self.view.surface_opacity == SEE_THROUGH_OPACITY:
            self.view.surface_opacity = 1.0


def _same_object(a: SceneSettings, b: SceneSettings) -> bool:
    """Both settings place the same object in mm (a pick's point in mm means the same spot on either grid)."""
    return (a.model, a.size_mm, a.mm_per_unit) == (b.model, b.size_mm, b.mm_per_unit)


def default_settings(resolution: int = 64) -> SceneSettings:
    """The scene the explorer opens on: :func:`sss_core.scenes.defaults.default_scene` (the back-lit marble bunny of
    ``sss render`` too) at a resolution low enough to open quickly."""
    return default_scene(resolution=resolution)


