"""The menus for the classroom: Scenes (ready presets), View → Presentation mode, and Help.

Kept out of :mod:`app.main_window` so that the window only calls
:func:`install_teaching_menus`. A preset is applied through the state as one
edit (:meth:`app.state.AppState.apply_preset`); once its first result is on
screen the view takes the preset's camera.
"""

from __future__ import annotations

from typing import Any

from qtpy import QtCore, QtGui, QtWidgets

from app.qt.help import HelpDialog, show_about
from app.qt.presentation import Presentation
from sss_core.scenes.presets import PRESETS, ScenePreset


class TeachingMenus(QtCore.QObject):
    """Scenes, presentation mode and Help on a main window."""

    def __init__(self, window: Any) -> None:
        super().__init__(window)
        self.window = window
        self.presentation = Presentation(window)
        self.help_dialog: HelpDialog | None = None
        self.about_box: QtWidgets.QMessageBox | None = None
        #: The preset whose camera waits for its first result.
        self._camera_for: ScenePreset | None = None
        bar = window.menuBar()
        scenes = QtWidgets.QMenu("S&cenes", bar)
        bar.insertMenu(self._menu_after(bar, "&View"), scenes)
        self.scenes_menu = scenes
        for chosen in PRESETS.values():
            action = scenes.addAction(chosen.title)
            action.setToolTip(chosen.caption)
            action.setData(chosen.name)
            action.triggered.connect(lambda _checked=False, name=chosen.name: self.apply_preset(name))
        scenes.setToolTipsVisible(True)
        view_menu: QtWidgets.QMenu = window._view_menu
        view_menu.addSeparator()
        self.presentation_action = view_menu.addAction("&Presentation mode")
        self.presentation_action.setCheckable(True)
        self.presentation_action.setShortcuts([QtGui.QKeySequence(QtCore.Qt.Key.Key_F5),
                                               QtGui.QKeySequence(QtCore.Qt.Key.Key_F11)])
        self.presentation_action.triggered.connect(lambda _checked=False: self.presentation.toggle())
        self.presentation.toggled.connect(self.presentation_action.setChecked)
        window.addAction(self.presentation_action)  # its shortcuts work while the menu bar is hidden
        help_menu = bar.addMenu("&Help")
        self.help_action = help_menu.addAction("How the &method works")
        self.help_action.setShortcut(QtGui.QKeySequence(QtGui.QKeySequence.StandardKey.HelpContents))
        self.help_action.triggered.connect(lambda _checked=False: self.show_help())
        window.addAction(self.help_action)
        help_menu.addAction("&About SSS Explorer").triggered.connect(lambda _checked=False: self.show_about())
        window.state.result_changed.connect(self._apply_waiting_camera)

    @staticmethod
    def _menu_after(bar: QtWidgets.QMenuBar, title: str) -> QtGui.QAction | None:
        """The menu-bar action after the menu called ``title`` (None: the end), to insert a menu there."""
        actions = bar.actions()
        for index, action in enumerate(actions):
            if action.text() == title:
                return actions[index + 1] if index + 1 < len(actions) else None
        return None

    def apply_preset(self, name: str, *, resolution: int | None = None) -> bool:
        """Show a preset (an unknown one is a message and nothing changes); its camera follows its first result."""
        state = self.window.state
        if not state.apply_preset(name, resolution=resolution):
            return False
        self._camera_for = state.preset
        self.window.state.pick_point(None)  # a voxel of the old scene means nothing in the new one
        return True

    def _apply_waiting_camera(self, result: Any) -> None:
        chosen = self._camera_for
        state = self.window.state
        if chosen is None or result is None or state.preset is not chosen or result.settings != state.settings:
            return
        self._camera_for = None
        self.window.renderer.apply_camera(chosen.camera(result.mesh))

    def show_help(self) -> HelpDialog:
        if self.help_dialog is None:
            self.help_dialog = HelpDialog(self.window)
        self.help_dialog.show()
        self.help_dialog.raise_()
        return self.help_dialog

    def show_about(self) -> QtWidgets.QMessageBox:
        self.about_box = show_about(self.window)
        return self.about_box


def install_teaching_menus(window: Any) -> TeachingMenus:
    """Add Scenes, View → Presentation mode and Help to ``window`` (a :class:`app.main_window.MainWindow`)."""
    return TeachingMenus(window)
