"""The explorer's main window: the 3D view, one side panel of sections, menus for files.

The window wires the three tiers together (state, render layer, widgets) and
owns the engine bridge; it holds no scene logic of its own.

The view is the largest thing on screen: at 1280 x 720 it takes over two
thirds of the window, beside one side panel (:class:`app.qt.side_panel.SidePanel`)
whose sections (Scene, Light, View & slices, Path, Probe, Compare, Animate) each
fit without scrolling and which folds to its tabs (Ctrl+B). The side-by-side
comparison view is a tab of the central area.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from pyvistaqt import QtInteractor
from qtpy import QtCore, QtGui, QtWidgets

from app.animation import AnimationPlayer, AnimationState
from app.pictures import picture_path
from app.qt.animation_panel import AnimationPanel, MovieProgressDialog
from app.qt.bridge import ComparisonBridge, DensityBridge, EngineBridge, FrontPlayer, MovieExportBridge
from app.qt.camera_controls import CameraControls
from app.qt.compare import ComparisonPanel
from app.qt.graph_lab import GraphLabWindow
from app.qt.menus import install_teaching_menus
from app.qt.panels import FrontPanel, LightPanel, ScenePanel, ViewPanel
from app.qt.probe_panel import ProbePanel
from app.qt.side_panel import SidePanel
from app.qt.status import ComputeProgress, stage_text
from app.qt.views import PathPanel, ShadowMapView
from app.render.compare_view import ComparisonRenderer
from app.render.scene import SceneRenderer
from app.render.visuals.hint import HintVisual
from app.state import DEFAULT_EXPOSURE, AppState, default_settings
from app.state.layout import SECTIONS
from app.state.preferences import Preferences
from app.state.session import apply_session, read_session, write_session
from sss_core.atomic import atomic_path
from sss_core.errors import SSSInputError
from sss_core.geometry.camera import Camera
from sss_core.geometry.mesh import MESH_SUFFIXES
from sss_core.geometry.models import BUILTIN_MODELS
from sss_core.pipeline import Pipeline
from sss_core.settings import SceneSettings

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
        #: The preset's caption above the view (presentation mode shows its own, larger).
        self.caption = QtWidgets.QLabel()
        self.caption.setWordWrap(True)
        self.caption.setObjectName("preset-caption")
        self.caption.setContentsMargins(8, 4, 8, 4)
        self.caption.hide()
        central = QtWidgets.QWidget()
        column = QtWidgets.QVBoxLayout(central)
        column.setContentsMargins(0, 0, 0, 0)
        column.setSpacing(0)
        column.addWidget(self.caption)
        column.addWidget(self.views, 1)
        self.setCentralWidget(central)
        #: Recent files and whether the first-start hint was used (kept between starts).
        self.preferences = Preferences.load()
        self.renderer = SceneRenderer(
            self.plotter, self.state, defer=lambda draw: QtCore.QTimer.singleShot(0, draw),
            # Qt posts a window's repaint with low priority, after every other waiting event: compose a new frame
            # (with the panels refreshed with it) as soon as they are done.
            present=lambda: QtCore.QCoreApplication.sendPostedEvents(self, QtCore.QEvent.Type.UpdateRequest),
        )
        # A result is on screen once Qt has composed the window and swapped its buffers (on software OpenGL that
        # costs as much as VTK's render): the frame clock counts and times it then.
        self.renderer.clock.reports_swaps = True
        self.hint = HintVisual(self.plotter, self.state, show=not self.preferences.hint_seen,
                               used=self.preferences.mark_hint_seen)
        self.plotter.frameSwapped.connect(self.renderer.frame_shown)
        self.bridge = EngineBridge(self.state, pipeline=pipeline, parent=self,
                                   fallback=default_settings() if fallback is None else fallback)
        #: The picked voxel's path density (the soft model), computed beside the engine.
        self.density_bridge = DensityBridge(self.state, parent=self)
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
        # Objects that move: the player asks the engine for one frame at a time, through the same bridge.
        self.animation = AnimationState()
        self.animation_player = AnimationPlayer(self.state, self.animation, lambda frame: self.bridge.submit(frame=frame),
                                                shown_rate=self.renderer.clock.rate)
        self.bridge.player = self.animation_player
        self.animation_panel = AnimationPanel(self.state, self.animation)
        self.movie_bridge = MovieExportBridge(self.state, self.animation, camera=self._movie_camera, parent=self)
        self.movie_progress = MovieProgressDialog(self.animation, self)
        self.animation.error.connect(self.show_error)
        # The comparison with plugin methods (diffusion, path tracing) and the line probe.
        self.compare_bridge = ComparisonBridge(self.state, parent=self)
        self.comparison_panel = ComparisonPanel(self.state)
        self.probe_panel = ProbePanel(self.state)
        #: Every control in one side panel of sections (the view stays the largest thing on screen).
        self.side_panel = SidePanel()
        self._add_sections()
        self.side_dock = QtWidgets.QDockWidget("Panels", self)
        self.side_dock.setObjectName("side-panel")
        self.side_dock.setTitleBarWidget(QtWidgets.QWidget())  # the tabs say what it holds
        self.side_dock.setFeatures(QtWidgets.QDockWidget.DockWidgetFeature.NoDockWidgetFeatures)
        self.side_dock.setWidget(self.side_panel)
        self.addDockWidget(QtCore.Qt.DockWidgetArea.LeftDockWidgetArea, self.side_dock)
        self.state.comparison.comparison_changed.connect(
            lambda comparison: self.side_panel.show_section("compare") if comparison is not None else None)
        # The panel mirrors the layout state both ways (a session file sets the state).
        self.side_panel.section_changed.connect(self._layout_from_panel)
        self.state.layout.events.section.connect(lambda key: self._panel_from_layout())
        self.state.layout.events.folded.connect(lambda folded: self._panel_from_layout())
        self._panel_from_layout()
        # A pick shows its path's details (and the plot of D along it), unless the panel is folded.
        self.state.picked_changed.connect(
            lambda voxel: self.side_panel.show_section("path") if voxel is not None and not self.side_panel.folded
            else None)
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
        #: The fields under the mouse (voxel, D, L, κ, E_s), as the mouse moves over the object or a slice.
        self.readout = QtWidgets.QLabel("")
        self.readout.setSizePolicy(QtWidgets.QSizePolicy.Policy.Ignored, QtWidgets.QSizePolicy.Policy.Preferred)
        self.readout.setToolTip("The voxel under the mouse: optical depth D, radiance L, attenuation κ and seed "
                                "irradiance E_s, red / green / blue")
        self.state.hover_changed.connect(lambda found: self.readout.setText("" if found is None else found.text()))
        self.statusBar().addWidget(self.status, 1)
        self.statusBar().addWidget(self.readout, 1)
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
        result = self.state.result
        self.status.setToolTip(self.renderer.status_details(result) if result is not None else "")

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

    #: What each section of the side panel holds (its tooltip), and whether its widget takes the section's height.
    SECTION_TIPS = {
        "scene": ("The model, its material and the voxel grid", False),
        "light": ("The light, and the reflective shadow map it makes", False),
        "view": ("Exposure, layers, colour maps, slices through the fields, the shortest-path front", False),
        "path": ("The picked voxel's light path, with D and the radiance along it", True),
        "probe": ("The fields along a line through two picked points", True),
        "compare": ("The method against diffusion, the dipole or a path-traced reference", True),
        "animate": ("Objects that move: deformers, blobs, mesh sequences; movies", False),
    }

    def _layout_from_panel(self, key: str) -> None:
        layout = self.state.layout
        layout.folded = self.side_panel.folded
        if key:
            layout.section = key

    def _panel_from_layout(self) -> None:
        layout = self.state.layout
        if self.side_panel.current() != layout.section and not layout.folded:
            self.side_panel.show_section(layout.section)
        if layout.folded != self.side_panel.folded:
            self.side_panel.fold() if layout.folded else self.side_panel.show_section(layout.section)

    def _show_caption(self) -> None:
        """The preset's caption above the view while its scene is shown (not in presentation mode: it has its own)."""
        preset = self.state.preset
        if preset is None or self.teaching.presentation.active:
            self.caption.hide()
            return
        self.caption.setText(f"<b>{preset.title}.</b> {self.state.caption()}")
        self.caption.show()

    def _add_sections(self) -> None:
        light = QtWidgets.QWidget()
        column = QtWidgets.QVBoxLayout(light)
        column.setContentsMargins(0, 0, 0, 0)
        column.addWidget(self.light_panel)
        shadow = QtWidgets.QGroupBox("Reflective shadow map")
        box = QtWidgets.QVBoxLayout(shadow)
        box.addWidget(self.shadow_view)
        self.shadow_view.setMinimumHeight(110)
        column.addWidget(shadow)
        view = QtWidgets.QWidget()
        column = QtWidgets.QVBoxLayout(view)
        column.setContentsMargins(0, 0, 0, 0)
        column.addWidget(self.view_panel)
        column.addWidget(self.front_panel)
        widgets = {"scene": self.scene_panel, "light": light, "view": view, "path": self.path_panel,
                   "probe": self.probe_panel, "compare": self.comparison_panel, "animate": self.animation_panel}
        for key, title in SECTIONS.items():
            tip, fill = self.SECTION_TIPS[key]
            self.side_panel.add_section(key, title.replace("&", "&&"), widgets[key], tip=tip, fill=fill)

    def _build_menus(self) -> None:
        bar = self.menuBar()
        file_menu = bar.addMenu("&File")
        self._action(file_menu, "&Open mesh…", lambda: self.open_mesh(), QtGui.QKeySequence.StandardKey.Open)
        models = file_menu.addMenu("Built-in models")
        for name in BUILTIN_MODELS:
            self._action(models, name, lambda name=name: self.state.update_settings(model=name))
        file_menu.addSeparator()
        #: File → Open recent: meshes and sessions opened before (kept between starts).
        self.recent_menu = file_menu.addMenu("Open &recent")
        self.recent_menu.aboutToShow.connect(self._fill_recent)
        self._action(file_menu, "Open &session…", lambda: self.load_session())
        self._action(file_menu, "&Save session…", lambda: self.save_session(), QtGui.QKeySequence.StandardKey.Save)
        file_menu.addSeparator()
        self._action(file_menu, "Export screen&shot…", lambda: self.export_screenshot())
        self._action(file_menu, "Export &fields (.vti)…", lambda: self.export_fields())
        self._action(file_menu, "Export s&urface (.vtp)…", lambda: self.export_surface())
        self._action(file_menu, "Export animation as &movie…", lambda: self.animation_panel.export_movie())
        file_menu.addSeparator()
        self._action(file_menu, "&Quit", self.close, QtGui.QKeySequence.StandardKey.Quit)
        edit_menu = bar.addMenu("&Edit")
        self.undo_action = self._action(edit_menu, "&Undo", self.state.history.undo, QtGui.QKeySequence.StandardKey.Undo)
        self.redo_action = self._action(edit_menu, "&Redo", self.state.history.redo, QtGui.QKeySequence.StandardKey.Redo)
        self.state.history.changed.connect(self._enable_history)
        self._enable_history()
        view_menu = bar.addMenu("&View")
        self._view_menu = view_menu
        #: Reset, the standard views and the projection (View menu, and a toolbar in the menu bar's corner).
        self.camera_controls = CameraControls(self, view_menu)
        self.camera_toolbar, self.parallel_action = self.camera_controls.toolbar, self.camera_controls.parallel
        view_menu.addSeparator()
        sections = view_menu.addMenu("&Panel")
        for number, (key, title) in enumerate(SECTIONS.items(), start=1):
            self.addAction(self._action(sections, title.replace("&", "&&"),
                                        lambda key=key: self.side_panel.show_section(key),
                                        QtGui.QKeySequence(f"Alt+{number}")))
        fold = self._action(view_menu, "&Fold the side panel", self.side_panel.toggle_folded,
                            QtGui.QKeySequence("Ctrl+B"))
        self.addAction(fold)
        view_menu.addSeparator()
        self._action(view_menu, "&Graph lab…", self.open_graph_lab)
        #: Scenes, View → Presentation mode and Help (:mod:`app.qt.menus`).
        self.teaching = install_teaching_menus(self)
        # Presentation mode shows the view alone, with its own caption.
        self.teaching.presentation.toggled.connect(lambda on: self.camera_toolbar.setVisible(not on))
        self.teaching.presentation.toggled.connect(lambda _on: self._show_caption())
        self.state.preset_changed.connect(lambda _preset: self._show_caption())
        self.state.result_changed.connect(lambda _result: self._show_caption())

    def _enable_history(self) -> None:
        self.undo_action.setEnabled(self.state.history.can_undo())
        self.redo_action.setEnabled(self.state.history.can_redo())

    def _fill_recent(self) -> None:
        self.recent_menu.clear()
        files = self.preferences.existing_recent()
        if not files:
            self.recent_menu.addAction("(no recent files)").setEnabled(False)
        for path in files:
            opener = self.load_session if path.suffix.lower() == ".json" else self.open_mesh
            self._action(self.recent_menu, f"{path.name}  ({path.parent})", lambda path=path, opener=opener: opener(path))

    def open_graph_lab(self) -> GraphLabWindow:
        """Show the Graph lab (the search step by step on the paper graph or a slice of this scene), made once."""
        if self.graph_lab is None:
            self.graph_lab = GraphLabWindow(self.state, parent=self)
        self.graph_lab.show()
        self.graph_lab.raise_()
        return self.graph_lab

    def docks(self) -> list[QtWidgets.QDockWidget]:
        """Every dock: the side panel (presentation mode hides them)."""
        return [self.side_dock]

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
        if Path(path).is_file():
            self.preferences.add_recent(path)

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
        self.preferences.add_recent(path)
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
        self.preferences.add_recent(path)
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
        from sss_core.outputs import io as core_io  # on first export only: it imports the VTK writers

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
        self.density_bridge.close()
        self.compare_bridge.close()
        self.plotter.close()
        if self.compare_plotter is not None:
            self.compare_plotter.close()
        super().closeEvent(event)
