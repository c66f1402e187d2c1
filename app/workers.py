"""The request slot the app's background workers share (:class:`OneSlotWorker`).

The engine and the comparison runner (:mod:`app.engine`) and the movie exporter
(:mod:`app.animation.movie_export`) each run one long-lived thread around this
slot. Qt-free, like them.
"""

from __future__ import annotations

import threading
import time


class OneSlotWorker:
    """What the workers share: one waiting request at most, one running, and a condition guarding both.

    Subclasses set ``_condition``, ``_pending`` (None when nothing waits) and ``_running``.
    """

    _condition: threading.Condition
    _pending: object | None
    _running: bool

    @property
    def idle(self) -> bool:
        """True when nothing is running or waiting."""
        with self._condition:
            return self._pending is None and not self._running

    def wait_idle(self, timeout: float | None = None) -> bool:
        """Block until nothing runs or waits (for scripts and tests); False on timeout."""
        deadline = None if timeout is None else time.monotonic() + timeout
        with self._condition:
            while self._pending is not None or self._running:
                left = None if deadline is None else deadline - time.monotonic()
                if left is not None and left <= 0:
                    return False
                self._condition.wait(left)
            return True
