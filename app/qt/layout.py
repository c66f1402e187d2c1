"""Layout helpers that keep the window within a small screen."""

from __future__ import annotations

from qtpy import QtCore, QtWidgets


class PanelScroll(QtWidgets.QScrollArea):
    """A dock's panel in a vertical scroll area: a dock shorter than its panel scrolls instead of growing the window.

    The area is as wide as the panel needs (no horizontal scrolling) and no taller than a few lines at least, so
    docks stacked in a column share any screen height. A panel of controls (``fill=False``) is given at most the
    height it asks for, so the space left over goes to the docks that show something that grows (a plot, images,
    a table: ``fill=True``). The cap follows the panel when its contents change.
    """

    def __init__(self, panel: QtWidgets.QWidget, *, fill: bool = False) -> None:
        super().__init__()
        self.fill = fill
        self.setWidget(panel)
        self.setWidgetResizable(True)
        self.setFrameShape(QtWidgets.QFrame.Shape.NoFrame)
        self.setHorizontalScrollBarPolicy(QtCore.Qt.ScrollBarPolicy.ScrollBarAlwaysOff)
        self.setMinimumWidth(panel.minimumSizeHint().width() + self.verticalScrollBar().sizeHint().width())
        panel.installEventFilter(self)
        self._cap()

    def _cap(self) -> None:
        panel = self.widget()
        if not self.fill and panel is not None:
            self.setMaximumHeight(max(panel.sizeHint().height(), self.minimumSizeHint().height()))

    def eventFilter(self, watched: QtCore.QObject, event: QtCore.QEvent) -> bool:  # noqa: N802 - Qt's name
        if watched is self.widget() and event.type() == QtCore.QEvent.Type.LayoutRequest:
            self._cap()  # no relayout when the cap is unchanged (Qt ignores an equal maximum)
        return super().eventFilter(watched, event)


def scrolling(panel: QtWidgets.QWidget, *, fill: bool = False) -> PanelScroll:
    """``panel`` in a :class:`PanelScroll`, for :meth:`QtWidgets.QDockWidget.setWidget`."""
    return PanelScroll(panel, fill=fill)
