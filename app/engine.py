"""Runs the core pipeline off the GUI thread: one worker, the newest request wins.

The engine owns one :class:`sss_core.pipeline.Pipeline`, so a light move only
re-runs shadow, seeds, solve and shade, and a second one for the coarser
previews shown while the light is dragged (``submit(..., preview=True)``): each
keeps its own grid, graph and shadow map, so going from the preview grid to
the full one and back never voxelizes again. Requests are kept in a single slot:
while a computation runs, newer requests overwrite older waiting ones, which
are dropped unseen, so a fast light drag never builds a queue. The numba
solver and Open3D ray casting release the GIL, so the GUI thread keeps
drawing while the worker computes.

Qt-free: results and errors are handed to plain callbacks *on the worker
thread*; the Qt bridge (:mod:`app.qt.bridge`) moves them to the GUI thread.

Examples
--------
>>> import threading
>>> from app.engine import Engine
>>> from sss_core.settings import SceneSettings
>>> done = threading.Event()
>>> got = []
>>> engine = Engine(on_result=lambda result, ticket: (got.append(result), done.set()))
>>> engine.submit(SceneSettings(model="sphere", resolution=12, shadow_map_resolution=32))
1
>>> done.wait(120)
True
>>> got[0].grid.shape
(14, 14, 14)
>>> engine.close()
"""

from __future__ import annotations

import contextlib
import threading
import time
import traceback
from collections import Counter
from collections.abc import Callable
from typing import Any

from app.animation import FrameInfo, FrameMaker, FrameRequest
from app.workers import OneSlotWorker
from sss_core.errors import Cancelled, SSSInputError
from sss_core.pipeline import Pipeline
from sss_core.result import SceneResult
from sss_core.settings import SceneSettings

#: Stages that can take seconds at high resolution (a new mesh, grid or material); a request that a newer one
#: has made stale is abandoned before them. Light stages (shadow, seeds, solve, shade) always finish, so
#: the image keeps following a continuous light drag.
HEAVY_STAGES = frozenset({"mesh", "grid", "material", "kappa", "medium"})

ResultCallback = Callable[[SceneResult, int], None]
FrameCallback = Callable[[SceneResult, FrameInfo, int], None]
ErrorCallback = Callable[[str, SceneSettings, int], None]
BusyCallback = Callable[[bool], None]
StageCallback = Callable[[str, int], None]


class Engine(OneSlotWorker):
    """A single background worker around one pipeline.

    Parameters
    ----------
    on_result : callable
        ``on_result(result, ticket)`` after each finished computation.
    on_error : callable, optional
        ``on_error(message, settings, ticket)`` when the core refuses the settings
        (:class:`~sss_core.errors.SSSInputError`) or fails unexpectedly.
    on_busy : callable, optional
        ``on_busy(True)`` when the worker starts on a request, ``on_busy(False)`` when it has nothing left.
    pipeline : Pipeline, optional
    on_frame : callable, optional
        ``on_frame(result, frame_info, ticket)`` instead of ``on_result`` for a request with a frame of a
        moving object (:class:`app.animation.FrameRequest`).
    on_stage : callable, optional
        ``on_stage(stage, ticket)`` just before each pipeline stage that must run (a name of
        :data:`sss_core.pipeline.STAGES`, in that order), for progress. Animation frames report none.
    on_cancelled : callable, optional
        ``on_cancelled(ticket)`` when :meth:`cancel` has stopped a computation (or dropped a waiting one).
    """

    def __init__(
        self,
        on_result: ResultCallback,
        *,
        on_error: ErrorCallback | None = None,
        on_busy: BusyCallback | None = None,
        pipeline: Pipeline | None = None,
        on_frame: FrameCallback | None = None,
        on_stage: StageCallback | None = None,
        on_cancelled: Callable[[int], None] | None = None,
    ) -> None:
        self.pipeline = pipeline if pipeline is not None else Pipeline()
        #: The pipeline of the coarser previews (made on first use, with the main pipeline's mesh loader).
        self.preview_pipeline: Pipeline | None = None
        #: Animation frames are made on this worker, the only thread that touches them.
        self.frames = FrameMaker()
        self._on_result = on_result
        self._on_frame = on_frame
        self._on_error = on_error
        self._on_busy = on_busy
        self._on_stage = on_stage
        self._on_cancelled = on_cancelled
        #: Requests up to this ticket were cancelled (:meth:`cancel`).
        self._cancelled_upto = 0
        self._condition = threading.Condition()
        self._pending: tuple[tuple[SceneSettings, FrameRequest | None, bool], int] | None = None
        self._ticket = 0
        self._closed = False
        self._running = False
        #: Requests overwritten before the worker reached them.
        self.dropped = 0
        #: Finished computations.
        self.completed = 0
        #: Computations given up between stages because a newer request made them stale.
        self.abandoned = 0
        #: Computations stopped between stages by :meth:`cancel`.
        self.cancelled = 0
        #: How many times each stage has started, on either pipeline (``stages_started["grid"]``: voxelizations).
        self.stages_started: Counter[str] = Counter()
        self._thread = threading.Thread(target=self._loop, name="sss-engine", daemon=True)
        self._thread.start()

    def submit(self, settings: SceneSettings, *, frame: FrameRequest | None = None, preview: bool = False) -> int:
        """Ask for the result of ``settings`` (on one frame of a moving object); returns the ticket (increasing).

        ``preview``: a coarser variant shown while the light is dragged; it runs on :attr:`preview_pipeline`,
        so that the main pipeline keeps the full grid's stages for the result asked for when the drag ends.
        """
        if preview and frame is not None:
            raise ValueError("An animation frame cannot be a preview; submit it with preview=False.")
        with self._condition:
            if self._closed:
                raise RuntimeError("The engine is closed.")
            self._ticket += 1
            if self._pending is not None:
                self.dropped += 1
            self._pending = ((settings, frame, preview), self._ticket)
            self._condition.notify()
            return self._ticket

    def cancel(self) -> None:
        """Stop the running computation before its next stage and drop a waiting one; frames are left alone.

        The pipeline keeps the stages it finished, so asking again later resumes there. ``on_cancelled``
        follows for a request that is dropped or stopped; one that was past its last stage finishes.
        """
        dropped = None
        with self._condition:
            self._cancelled_upto = self._ticket
            if self._pending is not None and self._pending[0][1] is None:
                dropped = self._pending[1]
                self._pending = None
                self._condition.notify_all()
        if dropped is not None and self._on_cancelled is not None:
            self._on_cancelled(dropped)

    def close(self) -> None:
        """Stop taking requests, stop the current computation before its next stage, and wait for it."""
        with self._condition:
            self._closed = True
            self._cancelled_upto = self._ticket  # a window closed during a long recompute need not wait for it all
            self._pending = None
            self._condition.notify_all()
        with self._condition:
            while self._running:
                self._condition.wait(30)

    def _pipeline_for(self, preview: bool) -> Pipeline:
        if not preview:
            return self.pipeline
        if self.preview_pipeline is None:
            self.preview_pipeline = Pipeline(mesh_loader=self.pipeline.mesh_loader)
        return self.preview_pipeline

    def _superseded(self, stage: str) -> bool:
        """Give up a stale request before a heavy stage; finish light ones, so a drag keeps showing images."""
        return stage in HEAVY_STAGES and self._pending is not None

    def _should_stop_for(self, ticket: int) -> Callable[[str], bool]:
        """The pipeline's stage hook for one request: stop when cancelled or stale, else report the stage."""

        def should_stop(stage: str) -> bool:
            if ticket <= self._cancelled_upto or self._superseded(stage):
                return True
            self.stages_started[stage] += 1
            if self._on_stage is not None:
                self._on_stage(stage, ticket)
            return False

        return should_stop

    def _loop(self) -> None:
        while True:
            with self._condition:
                while self._pending is None and not self._closed:
                    if self._running:
                        self._running = False
                        self._condition.notify_all()
                        if self._on_busy is not None:
                            self._on_busy(False)
                    self._condition.wait()
                if self._closed:
                    self._running = False
                    self._condition.notify_all()
                    break
                (settings, frame, preview), ticket = self._pending  # type: ignore[misc]
                self._pending = None
                if not self._running and self._on_busy is not None:
                    self._on_busy(True)
                self._running = True
            info = None
            try:
                if frame is None:
                    result = self._pipeline_for(preview).update(settings, should_stop=self._should_stop_for(ticket))
                else:
                    # A frame always finishes: the player asks for the next one only when this one is back, so
                    # frames never queue, and an abandoned one would leave it waiting.
                    result, info = self.frames.compute(self.pipeline, settings, frame)
            except Cancelled:
                if ticket <= self._cancelled_upto:
                    self.cancelled += 1
                    if self._on_cancelled is not None:
                        with contextlib.suppress(RuntimeError):  # the receiver may be gone (the window closed)
                            self._on_cancelled(ticket)
                else:
                    self.abandoned += 1
                continue
            except SSSInputError as err:
                if self._on_error is not None:
                    self._on_error(str(err), settings, ticket)
                continue
            except MemoryError:
                if self._on_error is not None:
                    self._on_error(f"There was not enough memory to compute the scene at resolution "
                                   f"{settings.resolution}; choose a lower resolution.", settings, ticket)
                continue
            except Exception as err:  # noqa: BLE001 - an unexpected failure must not kill the worker
                if self._on_error is not None:
                    detail = traceback.format_exception_only(type(err), err)[-1].strip()
                    self._on_error(f"The computation failed unexpectedly ({detail}).", settings, ticket)
                continue
            self.completed += 1
            try:
                if info is not None and self._on_frame is not None:
                    self._on_frame(result, info, ticket)
                else:
                    self._on_result(result, ticket)
            except RuntimeError:
                pass  # the receiver was deleted while this computation ran (a window closed mid-update)
        # The thread parks instead of ending: a thread that ran pymeshlab and then exits makes the process abort
        # at interpreter exit (glibc "malloc_consolidate(): unaligned fastbin chunk"). A parked daemon thread
        # costs nothing and is dropped when the process ends.
        threading.Event().wait()


class ComparisonRunner(OneSlotWorker):
    """Runs :func:`sss_core.compare.compare` on one background thread, one request at a time.

    Qt-free, like :class:`Engine`: every callback runs *on the worker thread*
    and gets the request's ticket. Progress reports are passed on at most every
    ``progress_interval_s`` (and whenever the message changes), so a method
    that reports thousands of times a second cannot flood the GUI.

    :meth:`cancel` uses the core's one mechanism: :func:`~sss_core.compare.compare`
    asks ``should_stop(method)`` at each progress report of a method and raises
    :class:`~sss_core.errors.Cancelled` (a ``BaseException``, so a plugin's own
    ``except Exception`` cannot swallow it).

    Parameters
    ----------
    on_done : callable
        ``on_done(comparison, ticket)``.
    on_error : callable
        ``on_error(message, ticket)``: one sentence, never a traceback.
    on_progress : callable
        ``on_progress(fraction, message, ticket)``.
    on_cancelled : callable
        ``on_cancelled(ticket)`` when a cancelled comparison has stopped.

    Examples
    --------
    >>> import threading
    >>> from app.engine import ComparisonRunner
    >>> from app.state import ComparisonRequest
    >>> from sss_core.pipeline import run_scene
    >>> from sss_core.settings import SceneSettings
    >>> scene = run_scene(SceneSettings(model="sphere", resolution=12, shadow_map_resolution=32))
    >>> done, got = threading.Event(), []
    >>> runner = ComparisonRunner(lambda c, t: (got.append(c), done.set()), on_error=print,
    ...                           on_progress=lambda f, m, t: None, on_cancelled=print)
    >>> runner.submit(ComparisonRequest(scene, ("dijkstra",), "dijkstra"))
    1
    >>> done.wait(60), got[0].reference
    (True, 'dijkstra')
    >>> runner.close()
    """

    def __init__(
        self,
        on_done: Callable[[Any, int], None],
        *,
        on_error: Callable[[str, int], None],
        on_progress: Callable[[float, str, int], None],
        on_cancelled: Callable[[int], None],
        progress_interval_s: float = 0.05,
    ) -> None:
        self._on_done = on_done
        self._on_error = on_error
        self._on_progress = on_progress
        self._on_cancelled = on_cancelled
        self.progress_interval_s = progress_interval_s
        self._condition = threading.Condition()
        self._pending: tuple[Any, int] | None = None
        self._ticket = 0
        self._cancel_ticket = 0
        self._running = False
        self._closed = False
        # One long-lived thread, parked at the end like the engine's (see Engine._loop).
        self._thread = threading.Thread(target=self._loop, name="sss-compare", daemon=True)
        self._thread.start()

    def submit(self, request: Any) -> int:
        """Queue a :class:`app.state.ComparisonRequest`; it replaces one still waiting. Returns its ticket."""
        with self._condition:
            if self._closed:
                raise RuntimeError("The comparison runner is closed.")
            self._ticket += 1
            self._pending = (request, self._ticket)
            self._condition.notify_all()
            return self._ticket

    def cancel(self) -> None:
        """Stop the running (and any waiting) comparison at its next progress report."""
        dropped = None
        with self._condition:
            self._cancel_ticket = self._ticket
            if self._pending is not None:
                _, dropped = self._pending
                self._pending = None
            self._condition.notify_all()
        if dropped is not None:
            self._on_cancelled(dropped)

    def close(self) -> None:
        """Cancel what runs, take no more requests; does not wait for a method that never reports progress."""
        self.cancel()
        with self._condition:
            self._closed = True
            self._condition.notify_all()

    def _cancelled(self, ticket: int) -> bool:
        return ticket <= self._cancel_ticket

    def _progress_for(self, ticket: int) -> Callable[[float, str], None]:
        last = [0.0, ""]

        def progress(fraction: float, message: str) -> None:
            now = time.monotonic()
            if message != last[1] or now - last[0] >= self.progress_interval_s or fraction >= 1.0:
                last[0], last[1] = now, message
                self._on_progress(float(fraction), str(message), ticket)

        return progress

    def _loop(self) -> None:
        while True:
            with self._condition:
                while self._pending is None and not self._closed:
                    self._condition.wait()
                if self._closed:
                    break
                request, ticket = self._pending  # type: ignore[misc]
                self._pending = None
                self._running = True
            try:
                self._run(request, ticket)
            except RuntimeError:
                pass  # the receiver was deleted while the comparison ran (the window closed)
            finally:
                with self._condition:
                    self._running = False
                    self._condition.notify_all()
        threading.Event().wait()

    def _run(self, request: Any, ticket: int) -> None:
        try:
            from sss_core.compare import compare  # on first use: plugins are imported only when compared

            comparison = compare(request.scene, list(request.methods), reference=request.reference,
                                 progress=self._progress_for(ticket), should_stop=lambda _method: self._cancelled(ticket))
        except Cancelled:
            self._on_cancelled(ticket)
            return
        except SSSInputError as err:
            self._on_error(str(err), ticket)
            return
        except Exception as err:  # noqa: BLE001 - a plugin's bug must not kill the worker or show a traceback
            detail = traceback.format_exception_only(type(err), err)[-1].strip()
            self._on_error(f"The comparison failed ({detail}); the previous results stay.", ticket)
            return
        if self._cancelled(ticket):
            self._on_cancelled(ticket)  # finished after Cancel without reporting progress again: drop it
        else:
            self._on_done(comparison, ticket)
