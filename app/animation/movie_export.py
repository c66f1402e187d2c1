"""Movies of the animation: :func:`export_movie` writes one, :class:`MovieExportRunner` does it on its own thread."""

from __future__ import annotations

import threading
import traceback
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from app.workers import OneSlotWorker
from sss_core.errors import Cancelled, SSSInputError
from sss_core.geometry.camera import Camera
from sss_core.outputs.render import MOVIE_ANTIALIAS
from sss_core.pipeline import Pipeline
from sss_core.scenes.animation import Animation, AnimationSpec, update_frame
from sss_core.settings import SceneSettings


@dataclass(frozen=True)
class ExportRequest:
    """A movie to write: every frame of ``spec`` on ``settings``, rendered offscreen from ``camera``."""

    spec: AnimationSpec
    settings: SceneSettings
    path: str
    camera: Camera | None
    width: int
    height: int
    exposure: float
    #: How edges are smoothed (:data:`sss_core.outputs.render.ANTIALIAS`), as ``sss animate --antialias``.
    antialias: str = MOVIE_ANTIALIAS


class ExportCancelled(Exception):
    """A movie export was cancelled."""


def export_movie(
    request: ExportRequest, *, progress: Callable[[int, int], None] | None = None,
    cancelled: Callable[[], bool] | None = None,
) -> Path:
    """Compute and render every frame of an animation into a movie, as ``sss animate --out`` does.

    Each frame runs the whole pipeline on its own :class:`~sss_core.pipeline.Pipeline` and is drawn by one
    offscreen :class:`sss_core.outputs.render.FrameRenderer` kept for the whole movie. The movie appears only when complete; a failure or a
    cancellation (``cancelled()`` true between stages) leaves no partial file and raises
    :class:`ExportCancelled` or the core's :class:`~sss_core.errors.SSSInputError`.
    """
    from sss_core.outputs.movie import MovieWriter
    from sss_core.outputs.render import FrameRenderer

    stop = cancelled or (lambda: False)
    with (MovieWriter(request.path, fps=request.spec.fps) as movie,  # refuses a bad output before any frame
          FrameRenderer(camera=request.camera, width=request.width, height=request.height,
                        exposure=request.exposure, antialias=request.antialias) as renderer):
        animation = Animation.from_settings(request.spec, request.settings)
        pipeline = Pipeline()
        total = animation.n_frames
        if progress is not None:
            progress(0, total)
        for index in range(total):
            if stop():
                raise ExportCancelled
            frame = animation.frame(index)
            try:
                result = update_frame(pipeline, request.settings, frame, should_stop=lambda _stage: stop())
            except Cancelled:
                raise ExportCancelled from None
            movie.append(renderer.render(result))
            if progress is not None:
                progress(index + 1, total)
    return movie.path


class MovieExportRunner(OneSlotWorker):
    """Writes movies on one long-lived background thread; Qt-free, callbacks run on that thread.

    Parameters
    ----------
    on_done : callable
        ``on_done(path)``.
    on_error : callable
        ``on_error(message)``: one sentence, never a traceback.
    on_progress : callable
        ``on_progress(done, total)`` after each frame.
    on_cancelled : callable
        ``on_cancelled()``.
    """

    def __init__(
        self, *, on_done: Callable[[str], None], on_error: Callable[[str], None],
        on_progress: Callable[[int, int], None], on_cancelled: Callable[[], None],
    ) -> None:
        self._on_done = on_done
        self._on_error = on_error
        self._on_progress = on_progress
        self._on_cancelled = on_cancelled
        self._condition = threading.Condition()
        self._pending: ExportRequest | None = None
        self._running = False
        self._cancel = threading.Event()
        # One thread for the session, parked at the end like the engine's: a thread that ran pymeshlab and then
        # exits makes the process abort at interpreter exit (see app.engine.Engine._loop).
        self._thread = threading.Thread(target=self._loop, name="sss-movie", daemon=True)
        self._thread.start()

    @property
    def running(self) -> bool:
        return not self.idle

    def submit(self, request: ExportRequest) -> None:
        with self._condition:
            self._cancel.clear()
            self._pending = request
            self._condition.notify_all()

    def cancel(self) -> None:
        """Stop the movie being written at its next stage or frame."""
        self._cancel.set()

    def _loop(self) -> None:
        while True:
            with self._condition:
                while self._pending is None:
                    self._condition.wait()
                request, self._pending = self._pending, None
                self._running = True
            try:
                self._run(request)
            except RuntimeError:
                pass  # the receiver was deleted while the movie was written (the window closed)
            finally:
                with self._condition:
                    self._running = False
                    self._condition.notify_all()

    def _run(self, request: ExportRequest) -> None:
        try:
            path = export_movie(request, progress=self._on_progress, cancelled=self._cancel.is_set)
        except ExportCancelled:
            self._on_cancelled()
        except SSSInputError as err:
            self._on_error(f"The movie was not written: {err}")
        except Exception as err:  # noqa: BLE001 - an encoder or renderer failure must not kill the worker
            detail = traceback.format_exception_only(type(err), err)[-1].strip()
            self._on_error(f"The movie '{request.path}' could not be written ({detail}).")
        else:
            self._on_done(str(path))
