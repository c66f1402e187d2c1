"""Counting the new results put on screen: updates per second and what drawing each one cost."""

from __future__ import annotations

import time
from collections import deque
from dataclasses import dataclass


@dataclass(frozen=True)
class ShownImage:
    """One new result on screen, and what it cost on the GUI thread (milliseconds).

    ``prepare_ms``: updating the actors' data; ``render_ms``: VTK's render; ``compose_ms``: from the end of the
    render until the window has put the frame on screen (Qt's composition and buffer swap), 0 where nothing
    reports the swap (offscreen plotters). ``compute_ms`` is the result's own total from the pipeline.
    """

    shown_at: float
    prepare_ms: float
    render_ms: float
    compose_ms: float
    compute_ms: float

    @property
    def draw_ms(self) -> float:
        return self.prepare_ms + self.render_ms + self.compose_ms


class FrameClock:
    """Counts the new results put on screen, for updates per second and the cost of drawing each one.

    A result's image is drawn (:meth:`drawn`) and then shown: at once, or, where the view reports its buffer
    swaps (``reports_swaps``, set by the window that connects them), at the next :meth:`swapped`.
    """

    def __init__(self, window_s: float = 2.0) -> None:
        self.window_s = window_s
        self.stamps: deque[float] = deque(maxlen=120)
        #: The most recent images shown (for benchmarks), oldest first.
        self.images: deque[ShownImage] = deque(maxlen=2000)
        self.frames = 0
        self.last_draw_ms = 0.0
        self.reports_swaps = False
        self._drawn: tuple[float, float, float, float] | None = None

    def drawn(self, prepare_ms: float, render_ms: float, compute_ms: float = 0.0) -> None:
        """A new result has been rendered; it counts as shown now, or at the next swap."""
        self._drawn = (time.perf_counter(), prepare_ms, render_ms, compute_ms)
        if not self.reports_swaps:
            self.swapped()

    def swapped(self) -> None:
        """The view put a frame on screen; the first one after :meth:`drawn` shows that result."""
        if self._drawn is None:
            return
        now = time.perf_counter()
        rendered_at, prepare_ms, render_ms, compute_ms = self._drawn
        self._drawn = None
        compose_ms = (now - rendered_at) * 1000.0 if self.reports_swaps else 0.0
        image = ShownImage(now, prepare_ms, render_ms, compose_ms, compute_ms)
        self.images.append(image)
        self.last_draw_ms = image.draw_ms
        self.tick(now)

    def tick(self, now: float | None = None) -> None:
        self.frames += 1
        self.stamps.append(time.perf_counter() if now is None else now)

    def rate(self) -> float:
        """Displayed updates per second over the last ``window_s`` seconds (0 when idle)."""
        now = time.perf_counter()
        recent = [t for t in self.stamps if now - t <= self.window_s]
        if len(recent) < 2:
            return 0.0
        return (len(recent) - 1) / max(recent[-1] - recent[0], 1e-9)
