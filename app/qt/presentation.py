"""Presentation mode: the 3D view full screen with larger fonts, the docks (and bars) hidden, a caption on top.

The bars hidden are the menu and status bars and the views' tab bar ("3D view | Side by side"): the view shown
when presentation mode starts fills the screen.

Toggled from View → Presentation mode (F5 or F11); Esc leaves it (while a
recompute runs, Esc cancels it first, as outside presentation mode). The
caption says what is shown: the scene preset's caption, or a description of
the scene on screen (:meth:`app.state.AppState.caption`). Leaving restores the
docks that were shown, the menu and status bars, the fonts and the window's size.
"""

from __future__ import annotations

from typing import Any

from qtpy import QtCore, QtGui, QtWidgets

#: Fonts grow by this factor in presentation mode.
FONT_SCALE = 1.5
#: The caption's font, points (at a 1280 x 720 screen: two lines of about 90 characters).
CAPTION_POINTS = 17
CAPTION_BACKGROUND = "#15161b"


class Presentation(QtCore.QObject):
    """Enters and leaves presentation mode on a main window; the caption is a title-less dock on top."""

    toggled = QtCore.Signal(bool)

    def __init__(self, window: Any) -> None:
        super().__init__(window)
        self.window = window
        self.active = False
        self.caption = QtWidgets.QLabel("")
        self.caption.setWordWrap(True)
        self.caption.setAlignment(QtCore.Qt.AlignmentFlag.AlignCenter)
        self.caption.setStyleSheet(f"QLabel {{ background: {CAPTION_BACKGROUND}; color: #f0f0f0; padding: 8px 16px; "
                                   f"font-size: {CAPTION_POINTS}pt; }}")
        # As tall as its lines, no taller: the rest of the screen is the 3D view's.
        self.caption.setSizePolicy(QtWidgets.QSizePolicy.Policy.Preferred, QtWidgets.QSizePolicy.Policy.Maximum)
        self.caption_dock = QtWidgets.QDockWidget("Caption", window)
        self.caption_dock.setObjectName("presentation-caption")
        self.caption_dock.setTitleBarWidget(QtWidgets.QWidget())  # no title bar, no close button
        self.caption_dock.setFeatures(QtWidgets.QDockWidget.DockWidgetFeature.NoDockWidgetFeatures)
        self.caption_dock.setWidget(self.caption)
        self.caption_dock.setStyleSheet(f"QDockWidget {{ background: {CAPTION_BACKGROUND}; }}")
        window.addDockWidget(QtCore.Qt.DockWidgetArea.TopDockWidgetArea, self.caption_dock)
        self.caption_dock.hide()
        self._escape = QtGui.QShortcut(QtGui.QKeySequence(QtCore.Qt.Key.Key_Escape), window)
        self._escape.setContext(QtCore.Qt.ShortcutContext.WindowShortcut)
        self._escape.activated.connect(self._on_escape)
        self._escape.setEnabled(False)
        self._shown_docks: list[QtWidgets.QDockWidget] = []
        self._font: QtGui.QFont | None = None
        self._geometry: QtCore.QByteArray | None = None
        self._style = ""
        #: The views' tab bar auto-hid itself (with one tab) before presentation mode: restored on leaving.
        self._tabs_auto_hide: bool | None = None
        state = window.state
        for signal in (state.result_changed, state.preset_changed):
            signal.connect(lambda *_: self._show_caption())
        window.installEventFilter(self)
        # After the window's own slot, which enables its Esc (Cancel) while busy: one Esc shortcut at a time.
        state.busy_changed.connect(lambda _: self._share_escape())

    def toggle(self) -> None:
        """Enter presentation mode, or leave it."""
        if self.active:
            self.leave()
        else:
            self.enter()

    def enter(self, *, full_screen: bool = True) -> None:
        """Full screen (``full_screen=False`` keeps the window's size: screenshots), large fonts, docks hidden."""
        if self.active:
            return
        window = self.window
        self.active = True
        self._geometry = window.saveGeometry()
        self._shown_docks = [dock for dock in window.docks() if dock.isVisible()]
        for dock in self._shown_docks:
            dock.hide()
        self._font = QtGui.QFont(window.font())
        larger = QtGui.QFont(self._font)
        larger.setPointSizeF(self._font.pointSizeF() * FONT_SCALE)
        window.setFont(larger)
        window.menuBar().hide()
        window.statusBar().hide()
        self._hide_view_tabs()
        self._style = window.styleSheet()
        # The separator under the caption in the view's colour, not a bright line across the screen.
        window.setStyleSheet(self._style + f" QMainWindow {{ background: {CAPTION_BACKGROUND}; }} "
                             f"QMainWindow::separator {{ background: {CAPTION_BACKGROUND}; height: 1px; }}")
        self._show_caption()
        self.caption_dock.show()
        if full_screen:
            window.showFullScreen()
        self._share_escape()
        self.toggled.emit(True)

    def leave(self) -> None:
        """Back to the window as it was: its docks, fonts, menu bar and size."""
        if not self.active:
            return
        window = self.window
        self.active = False
        self.caption_dock.hide()
        if self._font is not None:
            window.setFont(self._font)
        window.menuBar().show()
        window.statusBar().show()
        self._restore_view_tabs()
        window.setStyleSheet(self._style)
        if window.isFullScreen():
            window.showNormal()
        if self._geometry is not None:
            window.restoreGeometry(self._geometry)
        for dock in self._shown_docks:
            dock.show()
        self._shown_docks = []
        self._share_escape()
        self.toggled.emit(False)

    def _view_tabs(self) -> QtWidgets.QTabBar | None:
        views = getattr(self.window, "views", None)
        return views.tabBar() if isinstance(views, QtWidgets.QTabWidget) else None

    def _hide_view_tabs(self) -> None:
        tabs = self._view_tabs()
        if tabs is None:
            return
        # Auto-hide would show the bar again when a tab is added (a comparison arriving): off while presenting.
        self._tabs_auto_hide = tabs.autoHide()
        tabs.setAutoHide(False)
        tabs.hide()

    def _restore_view_tabs(self) -> None:
        tabs = self._view_tabs()
        if tabs is None or self._tabs_auto_hide is None:
            return
        tabs.show()
        tabs.setAutoHide(self._tabs_auto_hide)  # hides it again where there is one tab
        self._tabs_auto_hide = None

    def _show_caption(self) -> None:
        if self.active:
            self.caption.setText(self.window.state.caption() or "SSS Explorer")
            self._fit_caption()

    def _fit_caption(self) -> None:
        """The caption dock as tall as its wrapped lines at the window's width (a dock takes a share otherwise)."""
        width = max(self.window.width(), 320)
        self.caption_dock.setFixedHeight(self.caption.heightForWidth(width))

    def eventFilter(self, watched: QtCore.QObject, event: QtCore.QEvent) -> bool:  # noqa: N802 - Qt's name
        if watched is self.window and event.type() == QtCore.QEvent.Type.Resize and self.active:
            self._fit_caption()
        return False

    def caption_text(self) -> str:
        """The caption shown (for tests)."""
        return str(self.caption.text())

    def _share_escape(self) -> None:
        # While busy the window's Esc cancels the recompute; otherwise, in presentation mode, Esc leaves it.
        busy = bool(self.window.state.busy)
        self._escape.setEnabled(self.active and not busy)

    def _on_escape(self) -> None:
        self.leave()
