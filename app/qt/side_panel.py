"""The one side panel: the window's controls as sections behind a column of tabs, folding to the tabs alone.

Like the side bars of napari, Blender and code editors, the panel keeps the 3D
view the largest thing on screen: one section is open at a time, in a column
as wide as its controls, and a click on the open section's tab (or Ctrl+B)
folds the panel to its tabs so the view takes the whole window. Each section
scrolls only when the window is shorter than the controls of that section; at
1280 x 720 none needs to.
"""

from __future__ import annotations

from qtpy import QtCore, QtWidgets

from app.qt.layout import scrolling

#: Qt's "no maximum" for a widget's size (QWIDGETSIZE_MAX, which PySide6 does not export).
QWIDGETSIZE_MAX = (1 << 24) - 1


class SidePanel(QtWidgets.QWidget):
    """Sections of controls behind a vertical tab bar; see the module's docstring.

    ``section_changed`` carries the key of the section shown (``""`` when the panel is folded).

    Examples
    --------
    >>> from qtpy import QtWidgets
    >>> from app.qt.side_panel import SidePanel
    >>> app = QtWidgets.QApplication.instance() or QtWidgets.QApplication([])
    >>> panel = SidePanel()
    >>> _ = panel.add_section("scene", "Scene", QtWidgets.QLabel("controls"), tip="The object and its material")
    >>> _ = panel.add_section("light", "Light", QtWidgets.QLabel("more"))
    >>> panel.show_section("light"); panel.current()
    'light'
    >>> panel.fold(); panel.folded, panel.current()
    (True, '')
    """

    section_changed = QtCore.Signal(str)

    def __init__(self, parent: QtWidgets.QWidget | None = None) -> None:
        super().__init__(parent)
        self.tabs = QtWidgets.QTabBar()
        self.tabs.setShape(QtWidgets.QTabBar.Shape.RoundedWest)
        self.tabs.setDrawBase(False)
        self.tabs.setExpanding(False)
        self.tabs.setUsesScrollButtons(True)
        self.stack = QtWidgets.QStackedWidget()
        row = QtWidgets.QHBoxLayout(self)
        row.setContentsMargins(0, 0, 0, 0)
        row.setSpacing(0)
        row.addWidget(self.tabs, 0, QtCore.Qt.AlignmentFlag.AlignTop)
        row.addWidget(self.stack, 1)
        self._keys: list[str] = []
        self._scrolls: dict[str, QtWidgets.QScrollArea] = {}
        self.folded = False
        # tabBarClicked comes before currentChanged: a click on the open tab folds, on another one opens it.
        self.tabs.tabBarClicked.connect(self._clicked)
        self.tabs.currentChanged.connect(self._changed)

    def add_section(self, key: str, title: str, widget: QtWidgets.QWidget, *, tip: str = "",
                    fill: bool = False) -> QtWidgets.QScrollArea:
        """Add a section; ``fill`` gives its widget the section's whole height (a plot, a table)."""
        if not fill:  # controls keep their height at the top; the space below them stays empty
            holder = QtWidgets.QWidget()
            column = QtWidgets.QVBoxLayout(holder)
            column.setContentsMargins(0, 0, 0, 0)
            column.addWidget(widget)
            column.addStretch(1)
            widget = holder
        area = scrolling(widget, fill=True)
        area.setObjectName(f"section-{key}")
        self._keys.append(key)
        self._scrolls[key] = area
        self.stack.addWidget(area)
        index = self.tabs.addTab(title)
        self.tabs.setTabToolTip(index, tip or title)
        self.tabs.setTabData(index, key)
        return area

    def keys(self) -> list[str]:
        """The sections' keys, in tab order."""
        return list(self._keys)

    def section(self, key: str) -> QtWidgets.QScrollArea:
        """The scroll area holding a section."""
        return self._scrolls[key]

    def current(self) -> str:
        """The key of the section shown, or ``""`` when the panel is folded."""
        return "" if self.folded or not self._keys else self._keys[self.tabs.currentIndex()]

    def show_section(self, key: str) -> None:
        """Open the panel on a section."""
        self.tabs.setCurrentIndex(self._keys.index(key))
        self.unfold()

    def fold(self) -> None:
        """Show the tabs alone: the view gets the window's width."""
        if not self.folded:
            self.folded = True
            self.stack.hide()
            self._fit_width()
            self.section_changed.emit("")

    def unfold(self) -> None:
        if self.folded:
            self.folded = False
            self.stack.show()
            self._fit_width()
            self.section_changed.emit(self.current())

    def toggle_folded(self) -> None:
        if self.folded:
            self.unfold()
        else:
            self.fold()

    def _clicked(self, index: int) -> None:
        if index < 0:
            return
        if index == self.tabs.currentIndex():
            self.toggle_folded()
        else:
            self.unfold()

    def _changed(self, index: int) -> None:
        self.stack.setCurrentIndex(index)
        if not self.folded:
            self.section_changed.emit(self.current())

    def _fit_width(self) -> None:
        # A folded panel is as wide as its tabs, so the dock holding it gives the rest to the view.
        if self.folded:
            self.setMaximumWidth(self.tabs.sizeHint().width())
        else:
            self.setMaximumWidth(QWIDGETSIZE_MAX)
        self.updateGeometry()
