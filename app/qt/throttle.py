"""Keeping the panels beside the 3D view from redrawing faster than anyone can read them.

During a light drag new results arrive 10 to 30 times a second. The 3D view
shows every one; a panel that redraws for each (a matplotlib plot, the shadow
map's images, a label that changes length) costs the GUI thread time the 3D
view needs, and on software OpenGL every repaint of any widget also makes Qt
compose the whole window again. So panels redraw at most every
:data:`REDRAW_MS`, and every :data:`DRAG_REDRAW_MS` while the light is dragged.
"""

from __future__ import annotations

from collections.abc import Callable

from qtpy import QtCore

#: Panels redraw at most this often (ms) when results come quickly.
REDRAW_MS = 150
#: ... and at most this often while the light is being dragged (a few times a second).
DRAG_REDRAW_MS = 300


class Coalescer(QtCore.QObject):
    """Runs a function once after a burst of requests, at most once per interval.
    """

    def __init__(self, function: Callable[[], None], interval: int, parent: QtCore.QObject | None = None) -> None:
        super().__init__(parent)
        self.interval = interval
        self._timer = QtCore.QTimer(self)
        self._timer.setSingleShot(True)
        self._timer.timeout.connect(function)

    @property
    def pending(self) -> bool:
        """True while a run is scheduled."""
        return self._timer.isActive()

    def request(self, interval: int | None = None) -> None:
        """Run the function after ``interval`` ms (the default interval when None), unless a run is pending."""
        if not self._timer.isActive():
            self._timer.start(self.interval if interval is None else interval)
