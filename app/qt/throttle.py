"""Keeping the panels beside the 3D view from redrawing faster than anyone can read them.

During a light drag new results arrive 5 to 30 times a second. The 3D view
shows every one; a panel that redraws for each (a matplotlib plot, the shadow
map's images, a label that changes length) costs the GUI thread time the 3D
view needs. And on software OpenGL every repaint of any widget makes Qt compose
the whole window again (about 15 ms at 1280 x 800): a panel repainted between
two images costs a composition of its own, one repainted just before an image
shares that image's (counted on a drag at resolution 64: about one composition
in eight is a panel's alone this way, one in three when panels repaint as the
result arrives). So while the light is dragged, panels refresh with a new result
at most every :data:`DRAG_REDRAW_MS` (:meth:`Coalescer.request_with_result`), and
otherwise after a burst, at most every :data:`REDRAW_MS`.
"""

from __future__ import annotations

import time
from collections.abc import Callable

from qtpy import QtCore

#: Panels redraw at most this often (ms) when results come quickly.
REDRAW_MS = 150
#: ... and at most this often while the light is being dragged (a few times a second).
DRAG_REDRAW_MS = 300


class Coalescer(QtCore.QObject):
    """Runs a function once after a burst of requests, or with a request once an interval has passed."""

    def __init__(self, function: Callable[[], None], interval: int, parent: QtCore.QObject | None = None, *,
                 clock: Callable[[], float] = time.monotonic) -> None:
        super().__init__(parent)
        self.interval = interval
        self._function = function
        #: Seconds, for "how long since the last run": a test passes a clock it advances by hand.
        self._clock = clock
        self._last = float("-inf")
        self._timer = QtCore.QTimer(self)
        self._timer.setSingleShot(True)
        self._timer.timeout.connect(self._run)

    @property
    def pending(self) -> bool:
        """True while a run is scheduled."""
        return self._timer.isActive()

    @property
    def pending_delay_ms(self) -> int | None:
        """The delay (ms) the pending run was scheduled with (0: with the current result's image), or None."""
        return self._timer.interval() if self._timer.isActive() else None

    def request(self, interval: int | None = None) -> None:
        """Run the function after ``interval`` ms (the default interval when None), unless a run is pending."""
        if not self._timer.isActive():
            self._timer.start(self.interval if interval is None else interval)

    def request_with_result(self, interval: int = DRAG_REDRAW_MS) -> None:
        """For a new result: run with its image if the last run is ``interval`` ms old, else at the latest later.

        "With its image" is a zero-delay timer: it fires in the same pass of timers as the render layer's draw of
        the result (scheduled the same way, before it), so the panel's repaint and the image are composed
        together. Otherwise the run comes twice the interval from now (so the last state of a burst is always
        shown), or sooner, with a later result once the interval has passed.
        """
        if (self._clock() - self._last) * 1000.0 >= interval:
            self._timer.start(0)  # with the render layer's zero-delay draw of this result, after it
        elif not self._timer.isActive():
            self._timer.start(2 * interval)

    def _run(self) -> None:
        self._timer.stop()
        self._last = self._clock()
        self._function()
