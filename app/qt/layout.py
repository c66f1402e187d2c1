"""Layout helpers that keep the window within a small screen."""

from __future__ import annotations

from qtpy import QtCore, QtWidgets


def scrolling(widget: QtWidgets.QWidget) -> QtWidgets.QScrollArea:
    """``widget`` in a vertical scroll area: a dock shorter than its panel scrolls instead of growing the window.

    The area is as wide as the panel needs (no horizontal scrolling), and no taller than a few lines, so docks
    stacked in a column can share any screen height; with room to spare the panel fills the area.
    """
    area = QtWidgets.QScrollArea()
    area.setWidget(widget)
    area.setWidgetResizable(True)
    area.setFrameShape(QtWidgets.QFrame.Shape.NoFrame)
    area.setHorizontalScrollBarPolicy(QtCore.Qt.ScrollBarPolicy.ScrollBarAlwaysOff)
    area.setMinimumWidth(widget.minimumSizeHint().width() + area.verticalScrollBar().sizeHint().width())
    return area
