"""The explorer's main window: a PyVista view in the middle, panels in docks, menus for files.

The window wires the three tiers together (state, render layer, widgets) and
owns the engine bridge; it holds no scene logic of its own.

It fits a 1280 x 720 screen with every dock shown: each dock's panel scrolls
when the dock is shorter than the panel, Animation and Comparison share one
place as tabs, and the side-by-side comparison view is a tab of the central
area rather than a dock below it.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from pyvistaqt import QtInteractor
from qtpy import QtCore, QtGui, QtWidgets

from app.animation import AnimationPlayer, AnimationState
from app.pictures import picture_path
from app.qt.animation_panel import AnimationPanel, MovieProgressDialog
from app.qt.bridge import ComparisonBridge, EngineBridge, FrontPlayer, MovieExportBridge
from app.qt.compare import ComparisonPanel
from app.qt.graph_lab import GraphLabWindow
from app.qt.layout import scrolling
from app.qt.menus import install_teaching_menus
from app.qt.panels import FrontPanel, LightPanel, ScenePanel, ViewPanel
from app.qt.probe_panel import ProbePanel
from app.qt.status import ComputeProgress, stage_text
from app.qt.views import PathPanel, ShadowMapView
from app.render.compare_view import ComparisonRenderer
from app.render.scene import SceneRenderer
from app.state import DEFAULT_EXPOSURE, AppState, default_settings
from app.state.session import apply_session, read_session, write_session
from sss_core.atomic import atomic_path
from sss_core.camera import Camera
from sss_core.data import BUILTIN_MODELS
from sss_core.errors import SSSInputError
from sss_core.mesh import MESH_SUFFIXES
from sss_core.pipeline import Pipeline, SceneSettings

MESH_FILTER = "Meshes (" + " ".join(f"*{s}" for s in MESH_SUFFIXES) + ");;All files (*)"


class MainWindow(QtWidgets.QMainWindow):
    """SSS Explorer.

    Parameters
    ----------
    settings : SceneSettings, optional
        The scene to open; the marble bunny lit from behind by default.
    exposure : float, default: -0.5
        Stops; see :data:`app.state.DEFAULT_EXPOSURE`.
    pipeline : Pipeline, optional
        Share a pipeline (tests use this to keep caches between windows).
    fallback : SceneSettings, optional
        The scene to open instead when ``settings`` cannot be computed at start-up (a missing or corrupt mesh
        file); :func:`app.state.default_settings` by default.
    """

    def __init__(
        self, settings: SceneSettings | None = None, *, exposure: float = DEFAULT_EXPOSURE,
        pipeline: Pipeline | None = None,
        parent: QtWidgets.QWidget | None = None,
        fallback: SceneSettings | None = None,
    ) -> None:
        super().__init__(parent)
        self.setWindowTitle("SSS Explorer")
        self.resize(*self._first_size())
        self.state = AppState(settings)
        self.state.view.exposure = exposure
        # No periodic re-render (pyvistaqt's default is 5 per second): the render layer draws when something changes.
        # off_screen=False: a window's view is on screen even where PYVISTA_OFF_SCREEN is set for offscreen scripts.
        # multi_samples=0: 4x MSAA (PyVista's default) makes software OpenGL (llvmpipe) draw 2.5x slower.
        self.plotter = QtInteractor(self, auto_update=False, off_screen=False, multi_samples=0)
        #: The central area: the 3D view, and the side-by-side comparison view as a second tab once there is one.
        self.views = QtWidgets.QTabWidget()
        self.views.setDocumentMode(True)
        self.views.setTabBarAutoHide(True)
        self.views.addTab(self.plotter.interactor, "3D view")
        self.setCentralWidget(self.views)
        self.renderer = SceneRenderer(
            self.plotter, self.state, defer=lambda draw: QtCore.QTimer.singleShot(0, draw),
            # Qt posts a window's repaint with low priority, after every other waiting event: compose a new frame
            # (with the panels refreshed with it) as soon as they are done.
            present=lambda: QtCore.QCoreApplication.sendPostedEvents(self, QtCore.QEvent.Type.UpdateRequest),
        )
        # A result is on screen once Qt has composed the window and swapped its buffers (on software OpenGL that
        # costs as much as VTK's render): the frame clock counts and times it then.
        self.renderer.clock.reports_swaps = True
        self.plotter.frameSwapped.connect(self.renderer.frame_shown)
        self.bridge = EngineBridge(self.state, pipeline=pipeline, parent=self,
                                   fallback=default_settings() if fallback is None else fallback)
        #: The last error shown to the person (a non-modal message box, so nothing blocks).
        self.last_error: str | None = None
        self.error_box: QtWidgets.QMessageBox | None = None

        self.scene_panel = ScenePanel(self.state)
        self.light_panel = LightPanel(self.state)
        self.view_panel = ViewPanel(self.state)
        self.front_panel = FrontPanel(self.state)
        #: Play for the front: a GUI-thread timer that moves t on (the solve is already done).
        self.front_player = FrontPlayer(self.state, parent=self)
        self.path_panel = PathPanel(self.state)
        self.shadow_view = ShadowMapView(self.state)
        left = QtCore.Qt.DockWidgetArea.LeftDockWidgetArea
        right = QtCore.Qt.DockWidgetArea.RightDockWidgetArea
        self.scene_dock = self._dock("Material and grid", self.scene_panel, left)
        self.light_dock = self._dock("Light", self.light_panel, left)
        view_and_front = QtWidgets.QWidget()
        column = QtWidgets.QVBoxLayout(view_and_front)
        column.setContentsMargins(0, 0, 0, 0)
        column.addWidget(self.view_panel)
        column.addWidget(self.front_panel)
        column.addStretch(1)
        self.view_dock = self._dock("View and slices", view_and_front, left)
        # Docks that show something that grows (a plot, images, a table) get the height the controls leave.
        self.path_dock = self._dock("Light path", self.path_panel, right, fill=True)
        self.shadow_dock = self._dock("Reflective shadow map", self.shadow_view, right, fill=True)
        # Objects that move: the player asks the engine for one frame at a time, through the same bridge.
        self.animation = AnimationState()
        self.animation_player = AnimationPlayer(self.state, self.animation, lambda frame: self.bridge.submit(frame=frame),
                                                shown_rate=self.renderer.clock.rate)
        self.bridge.player = self.animation_player
        self.animation_panel = AnimationPanel(self.state, self.animation)
        self.animation_dock = self._dock("Animation", self.animation_panel, right)
        self.movie_bridge = MovieExportBridge(self.state, self.animation, camera=self._movie_camera, parent=self)
        self.movie_progress = MovieProgressDialog(self.animation, self)
        self.animation.error.connect(self.show_error)
        # The comparison with plugin methods (diffusion, path tracing): hidden until asked for from the View menu,
        # then a tab beside Animation (raised when shown), so the right column does not grow taller.
        self.compare_bridge = ComparisonBridge(self.state, parent=self)
        self.comparison_panel = ComparisonPanel(self.state)
        self.comparison_dock = self._dock("Comparison", self.comparison_panel, right, fill=True)
        self.comparison_dock.setObjectName("comparison")
        self.tabifyDockWidget(self.animation_dock, self.comparison_dock)
        self.comparison_dock.hide()
        #: The line probe: like the comparison, hidden until asked for from the View menu, then a tab beside it.
        self.probe_panel = ProbePanel(self.state)
        self.probe_dock = self._dock("Line probe", self.probe_panel, right, fill=True)
        self.tabifyDockWidget(self.comparison_dock, self.probe_dock)
        self.probe_dock.hide()
        self.probe_dock.toggleViewAction().triggered.connect(lambda shown: self.probe_dock.raise_() if shown else None)
        # After the dock's own slot has shown it (``toggled`` comes before that, when raising does nothing).
        self.comparison_dock.toggleViewAction().triggered.connect(
            lambda shown: self.comparison_dock.raise_() if shown else None)
        #: The side-by-side view (method | reference), made when the first comparison arrives: a second OpenGL
        #: view costs start-up time and memory that most sessions never need. A tab of :attr:`views`.
        self.compare_plotter: QtInteractor | None = None
        self.compare_renderer: ComparisonRenderer | None = None
        self.state.comparison.comparison_changed.connect(self._ensure_comparison_view)
        self.state.comparison.error.connect(self.show_error)
        #: The Graph lab (View menu), made when first opened.
        self.graph_lab: GraphLabWindow | None = None

        self.status = QtWidgets.QLabel("Starting…")
        # A long status line must not set the window's minimum width: it is cut instead.
        self.status.setSizePolicy(QtWidgets.QSizePolicy.Policy.Ignored, QtWidgets.QSizePolicy.Policy.Preferred)
        self.busy = QtWidgets.QLabel("")
        #: The stage and progress of a recompute, with Cancel (Esc does the same).
        self.progress = ComputeProgress()
        self.statusBar().addWidget(self.status, 1)
        self.statusBar().addPermanentWidget(self.progress)
        self.statusBar().addPermanentWidget(self.busy)
        #: The status line of the result on screen, shown again when a recompute ends without a new one.
        self._result_status = ""
        self.state.status_changed.connect(self._show_result_status)
        self.bridge.stage_started.connect(self._show_stage)
        self.bridge.cancel_done.connect(self._show_cancelled)
        self.progress.cancel_requested.connect(self.cancel_recompute)
        self._escape = QtGui.QShortcut(QtGui.QKeySequence(QtCore.Qt.Key.Key_Escape), self)
        self._escape.setContext(QtCore.Qt.ShortcutContext.WindowShortcut)
        self._escape.activated.connect(self.cancel_recompute)
        self._escape.setEnabled(False)
        # During a drag the engine is idle for a few ms between results: clearing "computing…" only after a pause
        # keeps the status bar from repainting (and the window from being composed again) twice per result.
        self._busy_clear = QtCore.QTimer(self)
        self._busy_clear.setSingleShot(True)
        self._busy_clear.setInterval(250)
        self._busy_clear.timeout.connect(lambda: None if self.state.busy else self.busy.setText(""))
        self.state.busy_changed.connect(self._show_busy)
        self.state.error.connect(self.show_error)
        self.state.probe.error.connect(self.show_error)
        self._build_menus()
        self.bridge.submit()

    def _first_size(self) -> tuple[int, int]:
        """1400 x 900, or the screen's free area where that is smaller (a window larger than its screen opens cut)."""
        screen = self.screen() or QtGui.QGuiApplication.primaryScreen()
        if screen is None:
            return 1400, 900
        free = screen.availableGeometry()
        frame = 40  # a title bar and borders the window manager adds
        return min(1400, free.width()), min(900, max(400, free.height() - frame))

    def _show_busy(self, busy: bool) -> None:
        self._escape.setEnabled(busy)
        if busy:
            self._busy_clear.stop()
            if self.busy.text() != "computing…":
                self.busy.setText("computing…")
        else:
            self._busy_clear.start()
            if self.progress.isVisible() and not self.renderer.render_pending:
                # Ended without a new result (a refusal, or a stale request dropped): the shown result's line.
                self.progress.finish()
                self.status.setText(self._result_status or "No scene computed yet.")

    # -- recompute progress ----------------------------------------------------------------------------------------
    def _show_stage(self, stage: str, index: int, total: int) -> None:
        # A light drag or a playing animation gets a result many times a second: a stage line for each would
        # repaint the status bar (and recompose the window) several times per image.
        if self.state.dragging or self.animation.settings.playing or self.bridge.cancelling:
            return
        self.status.setText(stage_text(stage, index, total))
        self.progress.show_stage(index, total)
        self.busy.setText("")  # the stage says it

    def _show_result_status(self, text: str) -> None:
        self._result_status = text
        self.progress.finish()
        self.status.setText(text)

    def cancel_recompute(self) -> bool:
        """Stop the recompute under way (Cancel or Esc); the result on screen and its settings stay.

        Returns False when nothing was being computed.
        """
        if not self.bridge.cancel():
            return False
        if self.bridge.cancelling:
            self.progress.cancelling()
            self.status.setText("Cancelling: the computation stops after the current stage…")
        return True

    def _show_cancelled(self) -> None:
        self.progress.finish()
        shown = "the result on screen stays" if self.state.result is not None else "nothing is computed yet"
        self.status.setText(f"Cancelled; {shown}.")

    def _dock(self, title: str, widget: QtWidgets.QWidget, area: QtCore.Qt.DockWidgetArea, *,
              fill: bool = False) -> QtWidgets.QDockWidget:
        dock = QtWidgets.QDockWidget(title, self)
        dock.setObjectName(title.lower().replace(" ", "-"))
        dock.setWidget(scrolling(widget, fill=fill))
        self.addDockWidget(area, dock)
        return dock

    def _build_menus(self) -> None:
        bar = self.menuBar()
        file_menu = bar.addMenu("&File")
        self._action(file_menu, "&Open mesh…", lambda: self.open_mesh(), QtGui.QKeySequence.StandardKey.Open)
        models = file_menu.addMenu("Built-in models")
        for name in BUILTIN_MODELS:
            self._action(models, name, lambda name=name: self.state.update_settings(model=name))
        file_menu.addSeparator()
        self._action(file_menu, "Open &session…", lambda: self.load_session())
        self._action(file_menu, "&Save session…", lambda: self.save_session(), QtGui.QKeySequence.StandardKey.Save)
        file_menu.addSeparator()
        self._action(file_menu, "Export screen&shot…", lambda: self.export_screenshot())
        self._action(file_menu, "Export &fields (.vti)…", lambda: self.export_fields())
        self._action(file_menu, "Export s&urface (.vtp)…", lambda: self.export_surface())
        self._action(file_menu, "Export animation as &movie…", lambda: self.animation_panel.export_movie())
        file_menu.addSeparator()
        self._action(file_menu, "&Quit", self.close, QtGui.QKeySequence.StandardKey.Quit)
        view_menu = bar.addMenu("&View")
        self._view_menu = view_menu
        self._action(view_menu, "Reset camera", self.renderer.reset_camera)
        view_menu.addSeparator()
        for dock in self.docks():
            view_menu.addAction(dock.toggleViewAction())
        view_menu.addSeparator()
        self._action(view_menu, "&Graph lab…", self.open_graph_lab)
        #: Scenes, View → Presentation mode and Help (:mod:`app.qt.menus`).
        self.teaching = install_teaching_menus(self)

    def open_graph_lab(self) -> GraphLabWindow:
        """Show the Graph lab (the search step by step on the paper graph or a slice of this scene), made once."""
        if self.graph_lab is None:
            self.graph_lab = GraphLabWindow(self.state, parent=self)
        self.graph_lab.show()
        self.graph_lab.raise_()
        return self.graph_lab

    def docks(self) -> list[QtWidgets.QDockWidget]:
        """Every dock, in the View menu's order."""
        return [self.scene_dock, self.light_dock, self.view_dock, self.path_dock, self.probe_dock, self.shadow_dock,
                self.animation_dock, self.comparison_dock]

    def _ensure_comparison_view(self, comparison: object) -> None:
        if comparison is None:
            return
        if self.compare_plotter is None:
            self.compare_plotter = QtInteractor(self, shape=(1, 2), auto_update=False, off_screen=False,
                                                multi_samples=0, border=False)
            self.views.addTab(self.compare_plotter.interactor, "Side by side: method | reference")
            self.compare_renderer = ComparisonRenderer(self.compare_plotter, self.state)
            self.compare_renderer.apply_camera(self.renderer.camera())
            self.compare_renderer.update()  # the comparison that made the view: it arrived before the view listened
        # A new comparison is what the person waited for: show it (the 3D view is one click away).
        self.views.setCurrentWidget(self.compare_plotter.interactor)

    def _action(self, menu: QtWidgets.QMenu, text: str, slot: Any, shortcut: Any = None) -> QtGui.QAction:
        action = menu.addAction(text)
        action.triggered.connect(lambda _checked=False: slot())
        if shortcut is not None:
            action.setShortcut(shortcut)
        return action

    # -- messages ------------------------------------------------------------------------------------------------
    def show_error(self, message: str) -> None:
        """Tell the person what went wrong without blocking; the scene stays as it was."""
        message = " ".join(message.split())  # one line, whatever a library's message held
        self.last_error = message
        self.statusBar().showMessage(message, 10000)
        if self.error_box is None:
            self.error_box = QtWidgets.QMessageBox(
                QtWidgets.QMessageBox.Icon.Warning, "SSS Explorer", message, QtWidgets.QMessageBox.StandardButton.Ok,
                self,
            )
            self.error_box.setModal(False)
        self.error_box.setText(message)
        self.error_box.open()

    def _ask_path(self, title: str, pattern: str, *, save: bool, suffix: str = "") -> Path | None:
        dialog = QtWidgets.QFileDialog.getSaveFileName if save else QtWidgets.QFileDialog.getOpenFileName
        name, _ = dialog(self, title, "", pattern)
        if not name:
            return None
        path = Path(name)
        return path.with_suffix(suffix) if save and suffix and path.suffix == "" else path

    # -- files ---------------------------------------------------------------------------------------------------
    def open_mesh(self, path: str | Path | None = None) -> None:
        """Load any mesh file; a bad one gives a message and the current scene stays."""
        if path is None:
            path = self._ask_path("Open mesh", MESH_FILTER, save=False)
            if path is None:
                return
        self.state.update_settings(model=str(path))

    def save_session(self, path: str | Path | None = None) -> Path | None:
        """Write settings, view and camera as readable JSON; a failed save is a message and the old file stays."""
        if path is None:
            path = self._ask_path("Save session", "Sessions (*.json)", save=True, suffix=".json")
            if path is None:
                return None
        try:
            path = write_session(path, self.state, self.renderer.camera())
        except SSSInputError as err:
            self.show_error(str(err))  # names the file and what went wrong; the old file is unchanged
            return None
        self.statusBar().showMessage(f"Saved the session to {path}.", 5000)
        return path

    def load_session(self, path: str | Path | None = None) -> bool:
        """Read a session file, checked whole first: a bad one gives a message and changes nothing."""
        if path is None:
            path = self._ask_path("Open session", "Sessions (*.json);;All files (*)", save=False)
            if path is None:
                return False
        try:
            session = read_session(path)
        except SSSInputError as err:
            self.show_error(str(err))
            return False
        apply_session(self.state, session)
        self.renderer.apply_camera(session.camera)
        return True

    def export_screenshot(self, path: str | Path | None = None) -> Path | None:
        """Save the 3D view as a PNG; a failed write (no folder, no permission, a full disk) gives a message."""
        if path is None:
            path = self._ask_path("Export screenshot", "PNG images (*.png)", save=True, suffix=".png")
            if path is None:
                return None
        try:
            path = picture_path(path)
            self.plotter.render()
            with atomic_path(path, allow_empty=False) as temporary:
                self.plotter.screenshot(str(temporary))
        except SSSInputError as err:
            self.show_error(str(err))  # the atomic writer's sentence names the file and keeps the old one
            return None
        self.statusBar().showMessage(f"Saved the screenshot to {path}.", 5000)
        return Path(path)

    def _export(self, kind: str, path: str | Path | None, writer_name: str) -> Path | None:
        from sss_core import io as core_io  # on first export only: it imports the VTK writers

        result = self.state.result
        if result is None:
            self.show_error("There is no result to export yet; wait for the first computation to finish.")
            return None
        if path is None:
            path = self._ask_path(f"Export {kind}", f"VTK files (*{kind})", save=True, suffix=kind)
            if path is None:
                return None
        try:
            return getattr(core_io, writer_name)(result, path)
        except (OSError, SSSInputError) as err:
            self.show_error(f"Could not write '{path}' ({err}).")
            return None

    def _movie_camera(self) -> Camera:
        """The 3D view's camera, for a movie that looks like the view."""
        return self.renderer.camera()

    def export_fields(self, path: str | Path | None = None) -> Path | None:
        """Save the voxel fields as ``.vti``."""
        return self._export(".vti", path, "write_fields")

    def export_surface(self, path: str | Path | None = None) -> Path | None:
        """Save the surface with per-vertex radiance as ``.vtp``."""
        return self._export(".vtp", path, "write_surface")

    # -- life cycle ----------------------------------------------------------------------------------------------
    def wait_for_result(self, timeout_s: float = 120.0) -> bool:
        """Process events until the engine is idle and its last result is applied (for scripts and tests)."""
        deadline = QtCore.QDeadlineTimer(int(timeout_s * 1000))
        app = QtWidgets.QApplication.instance()
        while not deadline.hasExpired():
            if self.bridge.engine.idle:
                app.processEvents()  # deliver the queued result
                app.processEvents()  # and run the render it scheduled
                if (self.bridge.engine.idle and self.state.result is not None and not self.state.busy
                        and not self.renderer.render_pending):
                    return True
            app.processEvents(QtCore.QEventLoop.ProcessEventsFlag.AllEvents, 20)
            QtCore.QThread.msleep(5)
        return False

    def closeEvent(self, event: QtGui.QCloseEvent) -> None:  # noqa: N802 - Qt's name
        self.front_player.stop()
        self.animation.settings.playing = False
        self.movie_bridge.close()
        self.bridge.close()
        self.compare_bridge.close()
        self.plotter.close()
        if self.compare_plotter is not None:
            self.compare_plotter.close()
        super().closeEvent(event)
