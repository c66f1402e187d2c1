"""The camera's controls: Reset, the standard views and the orthographic projection, in the View menu and in a
toolbar in the menu bar's free corner (so the 3D view keeps the window's height).

Every control only calls the render tier (:class:`app.render.scene.SceneRenderer`): the camera is the view's,
not the state's.
"""

from __future__ import annotations

from typing import Any

from qtpy import QtCore, QtGui, QtWidgets

from app.render.view_camera import STANDARD_VIEWS


class CameraControls(QtCore.QObject):
    """The camera's actions on a main window: ``toolbar`` (in the menu bar's corner) and ``parallel`` (checkable)."""

    def __init__(self, window: Any, view_menu: QtWidgets.QMenu) -> None:
        super().__init__(window)
        renderer = window.renderer
        reset_menu = view_menu.addAction("Reset camera")
        reset_menu.setShortcut(QtGui.QKeySequence("R"))
        reset_menu.triggered.connect(lambda _checked=False: renderer.reset_camera())
        self.toolbar = QtWidgets.QToolBar("Camera")
        self.toolbar.setObjectName("camera-toolbar")
        self.toolbar.setToolButtonStyle(QtCore.Qt.ToolButtonStyle.ToolButtonTextOnly)
        self.toolbar.setStyleSheet("QToolBar { border: none; spacing: 0px; } QToolButton { padding: 0px 4px; }")
        reset = self.toolbar.addAction("Reset")
        reset.setToolTip("Frame the object as at the start (R)")
        reset.triggered.connect(lambda _checked=False: renderer.reset_camera())
        standard = view_menu.addMenu("Standard &views")
        for name in STANDARD_VIEWS:
            words = "Isometric" if name == "isometric" else f"From {name.replace('-', '−')}"
            action = standard.addAction(words)
            action.triggered.connect(lambda _checked=False, name=name: renderer.view_from(name))
            action.setToolTip(f"Look at the object {'along the diagonal' if name == 'isometric' else 'from ' + name}")
            action.setIconText("Iso" if name == "isometric" else name.replace("-", "−").upper())
            self.toolbar.addAction(action)
        self.parallel = view_menu.addAction("&Orthographic projection")
        self.parallel.setCheckable(True)
        self.parallel.setIconText("Ortho")
        self.parallel.setToolTip("Orthographic (parallel) projection instead of perspective")
        self.parallel.toggled.connect(lambda on: renderer.set_parallel_projection(on))
        self.toolbar.addAction(self.parallel)
        window.menuBar().setCornerWidget(self.toolbar, QtCore.Qt.Corner.TopRightCorner)
