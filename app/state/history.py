"""Undo and redo of the scene settings: the model, material, grid, neighbourhood and light.

Each edit is one step; a light drag is one step (recorded when the drag ends,
not at every mouse move), and so is a slider's move while it is held; a preset is one step. A change that goes straight
back to the settings before the last edit (a refusal restoring the last good
scene) takes that edit off the list rather than adding one. How the result is
shown (exposure, slices) is not part of it.

Examples
--------
>>> from dataclasses import replace
>>> from app.state import AppState
>>> state = AppState()
>>> first = state.settings
>>> state.update_settings(resolution=32)
>>> state.update_settings(material="skin1")
>>> state.history.undo(), state.settings.material.primary
(True, 'marble')
>>> state.history.undo(), state.settings == first
(True, True)
>>> state.history.undo()
False
>>> state.history.redo(), state.settings.resolution
(True, 32)
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from psygnal import Signal

from sss_core.settings import SceneSettings

if TYPE_CHECKING:
    from app.state.app_state import AppState

#: How many steps back are kept.
MAX_STEPS = 100


class SettingsHistory:
    """The undo and redo lists of one state's settings (see the module's docstring)."""

    #: Emitted when what can be undone or redone changes (menus enable their actions by it).
    changed = Signal()

    def __init__(self, state: AppState) -> None:
        self.state = state
        self._undo: list[SceneSettings] = []
        self._redo: list[SceneSettings] = []
        self._current = state.settings
        self._applying = False
        #: True while a slider is held (:meth:`hold`): its moves are one step, taken at :meth:`release`.
        self._held = False
        state.settings_changed.connect(self._on_settings)
        state.dragging_changed.connect(self._on_dragging)

    def can_undo(self) -> bool:
        return bool(self._undo)

    def can_redo(self) -> bool:
        return bool(self._redo)

    def undo(self) -> bool:
        """Go back one step; False when there is none."""
        if not self._undo:
            return False
        self._redo.append(self._current)
        self._apply(self._undo.pop())
        return True

    def redo(self) -> bool:
        """Go forward one step after an undo; False when there is none."""
        if not self._redo:
            return False
        self._undo.append(self._current)
        self._apply(self._redo.pop())
        return True

    def hold(self) -> None:
        """Take the settings changes from now until :meth:`release` as one step (a slider held and moved)."""
        self._held = True

    def release(self) -> None:
        """End a :meth:`hold`: the settings now are its one step."""
        if self._held:
            self._held = False
            self._record(self.state.settings)

    def _apply(self, settings: SceneSettings) -> None:
        self._applying = True
        try:
            self.state.settings = settings
        finally:
            self._applying = False
        self._current = settings
        self.changed.emit()

    def _on_settings(self, settings: SceneSettings) -> None:
        if self._applying or self.state.dragging or self._held:
            return  # an undo's own change; a drag is one step, taken when it ends
        self._record(settings)

    def _on_dragging(self, dragging: bool) -> None:
        if not dragging:
            self._record(self.state.settings)

    def _record(self, settings: SceneSettings) -> None:
        if settings == self._current:
            return
        if self._undo and settings == self._undo[-1]:
            self._undo.pop()  # straight back to before the last edit: that edit is undone, not a new one
        else:
            self._undo.append(self._current)
            del self._undo[:-MAX_STEPS]
            self._redo.clear()
        self._current = settings
        self.changed.emit()
