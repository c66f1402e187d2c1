"""Glue between the state and the background engine: requests out, results back on the GUI thread."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace
from typing import Protocol

from qtpy import QtCore

from app.animation import AnimationState, ExportRequest, FrameInfo, FrameRequest, MovieExportRunner
from app.engine import Engine
from app.state import AppState
from sss_core.errors import SSSInputError
from sss_core.geometry.camera import Camera
from sss_core.pipeline import STAGES, Pipeline
from sss_core.result import SceneResult
from sss_core.settings import SceneSettings


def drag_settings(settings: SceneSettings) -> SceneSettings:
    """Settings used while the light is being dragged: half the shadow-map pixels per side.

    The reflective shadow map and its seeds are the stages that grow with map
    size; halving the map during the drag keeps the image following the hand,
    and the full map is traced again when the drag ends. An automatic map
    halves its pixels per voxel (to no fewer than 1.5); a fixed one its side
    (to no fewer than 128).
    """
    if settings.shadow_map_resolution is None:
        per_voxel = settings.shadow_map_pixels_per_voxel
        return replace(settings, shadow_map_pixels_per_voxel=min(per_voxel, max(1.5, per_voxel / 2)))
    reduced = max(128, settings.shadow_map_resolution // 2)
    return replace(settings, shadow_map_resolution=min(reduced, settings.shadow_map_resolution))


#: The coarsest grid a preview may have: at 48 voxels along the longest side the bunny still has its ears and the
#: light's gradient across it reads the same; at 32 the ears are a few voxels thick and the preview misleads.
PREVIEW_MIN_RESOLUTION = 48
#: The finest grid a preview may have: a light drag on the bunny at R=64 computes an image in 22-35 ms, at R=128 in
#: 100-170 ms (2 shared cores, bench_drag): a preview finer than 96 cannot follow the hand ten times a second.
PREVIEW_MAX_RESOLUTION = 96


def preview_resolution(resolution: int, *, floor: int = PREVIEW_MIN_RESOLUTION,
                       ceiling: int = PREVIEW_MAX_RESOLUTION) -> int | None:
    """The grid of the coarser preview shown while the light is dragged, or None for no preview.

    Half the resolution along each side (an eighth of the voxels), halved
    again while it is finer than ``ceiling`` (:data:`PREVIEW_MAX_RESOLUTION`):
    the light stages (shadow map, seeds, shortest paths, shading) grow with
    the voxel count, and a preview is there to follow the hand, which a grid
    finer than about 96 cannot do ten times a second (R=256 gives 128 after one
    halving, whose relight alone takes 140-180 ms). Halving by whole steps keeps
    the preview's voxels aligned with the full grid's, so the image changes
    little when the full result replaces it. A preview coarser than ``floor``
    (:data:`PREVIEW_MIN_RESOLUTION`) gives none: the full grid is then small
    enough to relight as fast as the view draws (at R=64 drawing, not the
    method, limits a drag), and a coarser one would mislead.

    Examples
    --------
    >>> from app.qt.bridge import preview_resolution
    >>> [preview_resolution(r) for r in (512, 256, 192, 128, 96, 64)]
    [64, 64, 96, 64, 48, None]
    """
    preview = int(resolution) // 2
    while preview > ceiling and preview // 2 >= floor:
        preview //= 2
    return preview if preview >= floor else None


class FramePlayer(Protocol):
    """What the bridge asks of an animation player (:class:`app.animation.AnimationPlayer`)."""

    @property
    def holds_requests(self) -> bool: ...
    def frame_request(self) -> FrameRequest | None: ...
    def frame_done(self, frame: FrameInfo, ticket: int) -> None: ...
    def frame_failed(self, message: str, request: FrameRequest, ticket: int) -> None: ...


class EngineBridge(QtCore.QObject):
    """Submits every settings change to the engine and applies the newest result to the state.

    With an animation ``player`` set, a settings change asks for the frame on screen while the animation is on,
    and sends nothing while it plays (the player's next frame is computed with the new settings).

    Settings equal to those of the result on screen ask for nothing: whatever still runs for other settings is
    cancelled, and its result would be dropped. :meth:`cancel` stops the computation on the person's request and
    goes back to the settings of the result on screen. When the first scene cannot be computed (a missing or
    corrupt mesh file), the bridge opens ``fallback`` instead and says why.
    """

    _result_ready = QtCore.Signal(object, int)
    _frame_ready = QtCore.Signal(object, object, int)
    _failed = QtCore.Signal(str, object, int)
    _busy = QtCore.Signal(bool)
    _stage = QtCore.Signal(str, int)
    #: ``(stage, index, total)`` when the newest computation starts a stage of :data:`sss_core.pipeline.STAGES`.
    stage_started = QtCore.Signal(str, int, int)
    #: The computation the person cancelled has stopped (the engine is idle again).
    cancel_done = QtCore.Signal()

    def __init__(self, state: AppState, *, pipeline: Pipeline | None = None, parent: QtCore.QObject | None = None,
                 fallback: SceneSettings | None = None) -> None:
        super().__init__(parent)
        self.state = state
        self.fallback = fallback
        self._latest = 0
        self._applied = 0
        #: Results of requests up to this ticket are not wanted any more (cancelled, or back to the shown result).
        self._discard_upto = 0
        #: True from :meth:`cancel` until the engine is idle.
        self.cancelling = False
        #: Reduce the shadow map while the light is dragged (see :func:`drag_settings`).
        self.drag_quality = True
        #: The coarsest preview grid (see :func:`preview_resolution`); tests lower it to keep their scenes tiny.
        self.preview_floor = PREVIEW_MIN_RESOLUTION
        self._result_ready.connect(self._apply_result)
        self._frame_ready.connect(self._apply_frame)
        self._failed.connect(self._apply_error)
        self._busy.connect(self._apply_busy)
        self._stage.connect(self._apply_stage)
        # Engine callbacks run on the worker thread; emitting a Qt signal from there queues the slot onto ours.
        self.engine = Engine(
            lambda result, ticket: self._result_ready.emit(result, ticket),
            on_error=lambda message, settings, ticket: self._failed.emit(message, settings, ticket),
            on_busy=lambda busy: self._busy.emit(busy),
            pipeline=pipeline,
            on_frame=lambda result, frame, ticket: self._frame_ready.emit(result, frame, ticket),
            on_stage=lambda stage, ticket: self._stage.emit(stage, ticket),
        )
        #: What was asked for, by ticket, when the engine was given a reduced variant (during a drag, or a frame).
        self._requested: dict[int, SceneSettings] = {}
        #: The animation player, once the window has one.
        self.player: FramePlayer | None = None
        #: The frame each waiting frame request asked for, by ticket.
        self._frames: dict[int, FrameRequest] = {}
        state.settings_changed.connect(self.submit)
        # When a drag ends, its last request may have had the drag-time shadow map: ask again at full quality.
        state.dragging_changed.connect(lambda dragging: None if dragging else self.submit())

    def submit(self, settings: SceneSettings | None = None, *, frame: FrameRequest | None = None) -> int:
        """Send settings (the state's by default) to the engine, on a frame of a moving object; returns the ticket."""
        settings = self.state.settings if settings is None else settings
        if frame is None and self.player is not None:
            if self.player.holds_requests:
                return self._latest
            frame = self.player.frame_request()
        shown = self.state.result
        if (frame is None and not self.state.dragging and not self._frames and shown is not None
                and settings == shown.settings):
            # Back to what is on screen (a refusal, a cancel, or a change undone): nothing to compute, and
            # anything still running for other settings is stale. (A frame on its way is always shown, so the
            # still scene must then be asked for again after it.)
            self._discard_upto = self._latest
            self.engine.cancel()
            return self._latest
        sent, preview = self.drag_request(settings, frame)
        self._latest = self.engine.submit(sent, frame=frame, preview=preview)
        if sent is not settings or frame is not None:
            self._requested[self._latest] = settings  # a frame's result names the frame as its model
        if frame is not None:
            self._frames[self._latest] = frame
        return self._latest

    def drag_request(self, settings: SceneSettings, frame: FrameRequest | None = None) -> tuple[SceneSettings, bool]:
        """What the engine is given for ``settings``, and whether it is a coarser preview.

        While the light is dragged: the drag-time shadow map (:func:`drag_settings`) and, when the view's
        ``drag_preview`` is on and the grid is fine enough, half the resolution (:func:`preview_resolution`).
        Animation frames keep their grid (their meshes live in the main pipeline). Otherwise ``settings``.
        """
        if not self.state.dragging:
            return settings, False
        sent = drag_settings(settings) if self.drag_quality else settings
        coarse = preview_resolution(settings.resolution, floor=self.preview_floor)
        if frame is not None or coarse is None or not self.state.view.drag_preview:
            return sent, False
        return replace(sent, resolution=coarse), True

    def cancel(self) -> bool:
        """Stop the computation under way (before its next stage) and keep the result on screen.

        Returns False when there is nothing to cancel. Animation frames are not stopped (Stop the animation).
        """
        if self.state.dragging or self._frames or (self.player is not None and self.player.holds_requests):
            return False  # the drag's and the animation's own requests (frames always finish): they end by themselves
        if self.engine.idle or not self._latest > self._discard_upto:
            return False
        self.cancelling = True
        self._discard_upto = self._latest
        self.engine.cancel()
        self.state.restore_good_settings()
        if self.engine.idle:
            self._finish_cancel()
        return True

    def _finish_cancel(self) -> None:
        if self.cancelling:
            self.cancelling = False
            self.cancel_done.emit()

    def _apply_stage(self, stage: str, ticket: int) -> None:
        if ticket == self._latest and ticket > self._discard_upto:
            self.stage_started.emit(stage, STAGES.index(stage), len(STAGES))

    def _apply_result(self, result: SceneResult, ticket: int) -> bool:
        if ticket <= self._discard_upto and ticket not in self._frames:
            self._requested.pop(ticket, None)
            return False
        if ticket < self._applied:
            return False  # an older request finished after a newer one (cannot happen with one worker, kept for safety)
        self._applied = ticket
        requested = self._requested.pop(ticket, None)
        for old in [t for t in self._requested if t < ticket]:
            del self._requested[old]
        for old in [t for t in self._frames if t <= ticket]:
            del self._frames[old]
        self.state.accept(result, requested)
        return True

    def _apply_frame(self, result: SceneResult, frame: FrameInfo, ticket: int) -> None:
        if self._apply_result(result, ticket) and self.player is not None:
            self.player.frame_done(frame, ticket)

    def _apply_error(self, message: str, settings: SceneSettings, ticket: int) -> None:
        frame = self._frames.pop(ticket, None)
        if ticket == self._latest and ticket > self._discard_upto:
            fallback = self.fallback
            if frame is None and self.state.result is None and fallback is not None and self.state.settings != fallback:
                # Nothing on screen yet (the file given at start-up is missing or corrupt): open the default scene.
                self.fallback = None
                self.state.settings = fallback
                self.state.error.emit(f"{message.rstrip('.')} (the explorer opened the default scene, the "
                                      f"{fallback.model} model, instead).")
            else:
                self.state.reject(message)
        if frame is not None and self.player is not None:
            self.player.frame_failed(message, frame, ticket)

    def _apply_busy(self, busy: bool) -> None:
        self.state.busy = busy
        if not busy:
            self._finish_cancel()

    def close(self) -> None:
        self.engine.close()


class ComparisonBridge(QtCore.QObject):
    """Runs the comparisons the state asks for on a :class:`app.engine.ComparisonRunner`; results back on our thread."""

    _done = QtCore.Signal(object, int)
    _failed = QtCore.Signal(str, int)
    _progress = QtCore.Signal(float, str, int)
    _cancelled = QtCore.Signal(int)

    def __init__(self, state: AppState, *, parent: QtCore.QObject | None = None) -> None:
        super().__init__(parent)
        from app.engine import ComparisonRunner

        self.comparison = state.comparison
        self._ticket = 0
        self._done.connect(self._apply_done)
        self._failed.connect(self._apply_failed)
        self._progress.connect(self._apply_progress)
        self._cancelled.connect(self._apply_cancelled)
        # The runner's callbacks run on its thread; emitting from there queues the slots onto the GUI thread.
        self.runner = ComparisonRunner(
            lambda comparison, ticket: self._done.emit(comparison, ticket),
            on_error=lambda message, ticket: self._failed.emit(message, ticket),
            on_progress=lambda fraction, message, ticket: self._progress.emit(fraction, message, ticket),
            on_cancelled=lambda ticket: self._cancelled.emit(ticket),
        )
        self.comparison.run_requested.connect(self._run)
        self.comparison.cancel_requested.connect(self.runner.cancel)

    def _run(self, request: object) -> None:
        self.comparison.begin()
        self._ticket = self.runner.submit(request)

    def _apply_done(self, comparison: object, ticket: int) -> None:
        if ticket == self._ticket:
            self.comparison.accept(comparison)

    def _apply_failed(self, message: str, ticket: int) -> None:
        if ticket == self._ticket:
            self.comparison.fail(message)

    def _apply_progress(self, fraction: float, message: str, ticket: int) -> None:
        if ticket == self._ticket and self.comparison.running:
            self.comparison.set_progress(fraction, message)

    def _apply_cancelled(self, ticket: int) -> None:
        if ticket == self._ticket:
            self.comparison.cancelled()

    def close(self) -> None:
        self.runner.close()


class FrontPlayer(QtCore.QObject):
    """Play for the shortest-path front: a GUI-thread timer that moves t on by the time since its last tick.

    Nothing is computed: the solve is done, and each tick only sets ``state.front.depth``, which the render
    layer and the panel follow. Steps follow the clock, not the tick count, so a sweep takes
    :data:`app.state.FRONT_PLAY_S` however long each frame takes to draw.
    """

    #: Milliseconds between ticks (about 30 per second where drawing keeps up).
    INTERVAL_MS = 33

    def __init__(self, state: AppState, parent: QtCore.QObject | None = None) -> None:
        super().__init__(parent)
        self.state = state
        self.timer = QtCore.QTimer(self)
        self.timer.setInterval(self.INTERVAL_MS)
        self.timer.timeout.connect(self._tick)
        self._clock = QtCore.QElapsedTimer()
        state.front.events.playing.connect(self._on_playing)

    def _on_playing(self, playing: bool) -> None:
        if playing:
            self._clock.start()
            self.timer.start()
        else:
            self.timer.stop()

    def _tick(self) -> None:
        seconds = self._clock.restart() / 1000.0
        self.state.advance_front(seconds)

    def stop(self) -> None:
        self.timer.stop()


class MovieExportBridge(QtCore.QObject):
    """Writes the movies the animation state asks for on a :class:`app.animation.MovieExportRunner`.

    The movie is of the animation as the panel describes it, on the scene's settings, from ``camera()`` (the
    3D view's camera, so the movie looks like the view) at the panel's movie size and the view's exposure.
    """

    _done = QtCore.Signal(str)
    _failed = QtCore.Signal(str)
    _progress = QtCore.Signal(int, int)
    _cancelled = QtCore.Signal()

    def __init__(self, state: AppState, animation: AnimationState, *, camera: Callable[[], Camera | None],
                 parent: QtCore.QObject | None = None) -> None:
        super().__init__(parent)
        self.state = state
        self.animation = animation
        self._camera = camera
        self._done.connect(animation.export_done)
        self._failed.connect(animation.export_failed)
        self._progress.connect(animation.export_progress_update)
        self._cancelled.connect(animation.export_cancelled)
        # The runner's callbacks run on its thread; emitting from there queues the slots onto the GUI thread.
        self.runner = MovieExportRunner(
            on_done=lambda path: self._done.emit(path),
            on_error=lambda message: self._failed.emit(message),
            on_progress=lambda done, total: self._progress.emit(done, total),
            on_cancelled=lambda: self._cancelled.emit(),
        )
        animation.export_requested.connect(self._start)
        animation.cancel_export_requested.connect(self.runner.cancel)

    def _start(self, path: str) -> None:
        settings = self.state.settings
        try:
            spec = self.animation.spec(settings.model)
            width, height = self.animation.settings.movie_size
            request = ExportRequest(spec, settings, path, self._camera(), int(width), int(height),
                                    float(self.state.view.exposure), self.animation.settings.movie_antialias)
        except SSSInputError as err:
            self.animation.export_failed(f"The movie was not written: {err}")
            return
        self.animation.export_started()
        self.runner.submit(request)

    def close(self) -> None:
        self.runner.cancel()


class DensityBridge(QtCore.QObject):
    """Asks for the picked voxel's path density whenever the path on screen changes, and shows the newest answer.

    The path changes with every new result (a temperature or light change), every pick and the path's
    channel; under the ``soft`` model each of these asks :class:`app.density.DensityRunner` for the density
    of the result on screen. Until it comes, the density drawn stays (marked pending); another model or no
    pick clears it.
    """

    _done = QtCore.Signal(object, int)
    _failed = QtCore.Signal(str, int)

    def __init__(self, state: AppState, parent: QtCore.QObject | None = None) -> None:
        super().__init__(parent)
        from app.density import DensityRunner

        self.state = state
        self._latest = 0
        self._done.connect(self._apply)
        self._failed.connect(self._apply_error)
        self.runner = DensityRunner(lambda density, ticket: self._done.emit(density, ticket),
                                    on_error=lambda message, ticket: self._failed.emit(message, ticket))
        state.path_changed.connect(lambda _path: self.request())

    def request(self) -> None:
        """Ask for the density of the pick on screen (or clear it when there is none to draw)."""
        from app.state.path_density import wants_density

        state = self.state
        result, voxel = state.result, state.picked_voxel
        if state.path is None or not wants_density(result, voxel):
            self._latest = -1  # whatever still runs is stale
            state.set_path_density(None)
            return
        assert result is not None and voxel is not None
        self._latest = self.runner.submit(result, voxel, state.view.path_channel)
        state.set_path_density(state.path_density, pending=True)

    @property
    def idle(self) -> bool:
        """True when no density is being computed or waits (for tests and scripts)."""
        return self.runner.idle and not self.state.density_pending

    def _apply(self, density: object, ticket: int) -> None:
        if ticket == self._latest:
            self.state.set_path_density(density)  # type: ignore[arg-type]

    def _apply_error(self, message: str, ticket: int) -> None:
        if ticket == self._latest:
            self.state.set_path_density(None)
            self.state.error.emit(message)

    def close(self) -> None:
        self.runner.close()
