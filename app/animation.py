"""Objects that move, in the explorer: what the person asked for, the player, frames on the worker, movies.

Model tier (like :mod:`app.state`): plain Python with psygnal signals, no Qt
and no VTK. The Animation panel sets :class:`AnimationSettings`; the
:class:`AnimationPlayer` turns them into frame requests for the engine; the
engine computes each one on its worker thread with a :class:`FrameMaker`
(every stage, through :func:`sss_core.animation.update_frame`); the newest
frame comes back as a :class:`FrameInfo` beside the scene's result.

Playing drops what cannot be shown in time: the player asks for one frame, the
frame of *now* on the animation's clock, and asks for the next only when that
one is back. A slow frame therefore never builds a queue; the frames that fell
due meanwhile are never computed. While it plays, the scene's own requests (a
light drag, a new material) are not sent: the next frame is computed with the
newest scene settings. Paused, the scene is interactive on the shown frame: a
light move re-runs only the light stages of that frame.

Examples
--------
>>> from app.animation import AnimationState
>>> animation = AnimationState()
>>> animation.choose_source("bend")
>>> animation.settings.kind, animation.settings.deformer, animation.settings.amplitude
('deform', 'bend', 0.5)
>>> animation.spec("bunny").description
'bunny bend'
>>> animation.spec("dragon")
Traceback (most recent call last):
...
sss_core.errors.SSSInputError: The Stanford Dragon ('dragon') may not be animated, deformed or morphed (its licence asks this); animate the bunny, the armadillo or a procedural shape instead.
"""

from __future__ import annotations

import threading
import time
import traceback
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from psygnal import Signal, evented

from app.state import AppState
from sss_core.animation import FRAME_MODEL, Animation, AnimationSpec, occupancy_components, update_frame
from sss_core.camera import Camera
from sss_core.deform import DEFORMERS
from sss_core.errors import Cancelled, SSSInputError
from sss_core.pipeline import Pipeline, SceneResult, SceneSettings

#: What the source list offers, in order: the four deformers (on the current model), the blobs, mesh files.
SOURCES: tuple[str, ...] = (*DEFORMERS, "blobs", "sequence")
#: The settings that change what is computed (``loop``, ``playing``, ``time_s`` and the movie size do not).
SPEC_FIELDS: tuple[str, ...] = ("kind", "deformer", "amplitude", "speed", "path", "n_frames", "fps")
#: Movie sizes the panel offers (width, height).
MOVIE_SIZES: tuple[tuple[int, int], ...] = ((320, 240), (640, 480), (1280, 720), (1920, 1080))


@evented
@dataclass
class AnimationSettings:
    """What moves and how it plays, as the person set it in the Animation panel."""

    #: ``deform`` (a deformer on the scene's model), ``blobs`` or ``sequence``.
    kind: str = "deform"
    deformer: str = "twist"
    #: The deformer's amplitude, within ± its maximum (:data:`sss_core.deform.DEFORMERS`).
    amplitude: float = DEFORMERS["twist"].default_amplitude
    #: Cycles per second of a deformer or the blobs; 0 means one cycle over the animation, so it loops seamlessly.
    speed: float = 0.0
    #: A folder of mesh frames or a ParaView ``.pvd`` file (``kind="sequence"``).
    path: str = ""
    #: Frames of a deformer or the blobs (a sequence has one per file).
    n_frames: int = 48
    #: Frames per second of the animation's clock (and of a movie).
    fps: float = 24.0
    loop: bool = True
    playing: bool = False
    #: True while the scene shows the moving object instead of the still model.
    active: bool = False
    #: The animation time shown or asked for, seconds from 0 to its duration.
    time_s: float = 0.0
    movie_size: tuple[int, int] = (640, 480)


@dataclass(frozen=True)
class FrameRequest:
    """One frame to compute: the animation and the time on its clock (seconds)."""

    spec: AnimationSpec
    time_s: float


@dataclass(frozen=True)
class FrameInfo:
    """What the worker says about a computed frame, beside its result."""

    request: FrameRequest
    index: int
    label: str
    n_frames: int
    fps: float
    #: Connected parts of the frame's occupied voxels (26-connected).
    components: int

    @property
    def duration_s(self) -> float:
        return self.n_frames / self.fps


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


def fields_of(spec: AnimationSpec) -> dict[str, Any]:
    """The :class:`AnimationSettings` values that describe a spec (the inverse of :meth:`AnimationState.spec`).

    Examples
    --------
    >>> from app.animation import fields_of
    >>> from sss_core.animation import AnimationSpec
    >>> fields_of(AnimationSpec(kind="blobs", n_frames=12))["n_frames"]
    12
    """
    fields: dict[str, Any] = {"kind": spec.kind, "speed": float(spec.speed or 0.0), "fps": float(spec.fps)}
    if spec.kind == "deform":
        deformer = DEFORMERS[spec.deformer]
        fields.update(deformer=spec.deformer, amplitude=float(
            spec.amplitude if spec.amplitude is not None else deformer.default_amplitude))
    if spec.kind == "sequence":
        fields["path"] = spec.path or ""
    elif spec.n_frames is not None:
        fields["n_frames"] = int(spec.n_frames)
    return fields


class AnimationState:
    """The Animation panel's state: its settings, the frame shown, the rate it shows at, messages and the movie.

    The panel sets ``settings`` and calls :meth:`choose_source`, :meth:`request_export` and
    :meth:`request_cancel_export`; the player and the movie exporter report back through :meth:`show_frame`,
    :meth:`set_rate`, :meth:`say` and the ``export_*`` methods, all on the GUI thread.
    """

    frame_changed = Signal(object)
    #: Images of the animation put on screen per second while it plays (0 when paused).
    rate_changed = Signal(float)
    #: A line for the panel: why a frame or a source was refused ("" clears it).
    message_changed = Signal(str)
    export_requested = Signal(str)
    cancel_export_requested = Signal()
    export_running_changed = Signal(bool)
    #: (frames written, frames in all; 0 until known).
    export_progress_changed = Signal(int, int)
    #: A line about the last movie: where it was written, a failure, a cancellation.
    export_note_changed = Signal(str)
    #: A failure worth telling the person about beyond the panel.
    error = Signal(str)

    def __init__(self) -> None:
        self.settings = AnimationSettings()
        self._frame: FrameInfo | None = None
        self._rate = 0.0
        self._message = ""
        self._export_running = False
        self._export_progress = (0, 0)
        self._export_note = ""
        #: The last movie written.
        self.last_movie: Path | None = None

    # -- what moves ----------------------------------------------------------------------------------------------
    def choose_source(self, source: str) -> None:
        """Pick a deformer (its default amplitude with it), ``blobs`` or ``sequence``."""
        if source in DEFORMERS:
            if self.settings.kind != "deform" or self.settings.deformer != source:
                self.update(kind="deform", deformer=source, amplitude=DEFORMERS[source].default_amplitude)
        elif source in ("blobs", "sequence"):
            self.settings.kind = source
        else:
            raise ValueError(f"Unknown animation source '{source}'; use one of {', '.join(SOURCES)}.")

    def update(self, **changes: Any) -> None:
        """Change several settings at once: listeners hear of each change only when all are made.

        A deformer and its amplitude go together (each deformer has its own range), so no one reads the new
        deformer with the old amplitude.
        """
        settings, events = self.settings, self.settings.events
        old = {name: getattr(settings, name) for name in changes}
        with events.blocked():
            for name, value in changes.items():
                setattr(settings, name, value)
        for name, before in old.items():
            now = getattr(settings, name)
            if now != before:
                getattr(events, name).emit(now, before)

    @property
    def source(self) -> str:
        """The deformer's name, ``blobs`` or ``sequence``."""
        return self.settings.deformer if self.settings.kind == "deform" else self.settings.kind

    def spec(self, model: str) -> AnimationSpec:
        """The core's description of what the settings ask for, deforming ``model``; raises SSSInputError."""
        s = self.settings
        speed = float(s.speed) if s.speed > 0 else None
        if s.kind == "deform":
            return AnimationSpec(kind="deform", model=model, deformer=s.deformer, amplitude=float(s.amplitude),
                                 speed=speed, n_frames=int(s.n_frames), fps=float(s.fps))
        if s.kind == "blobs":
            return AnimationSpec(kind="blobs", speed=speed, n_frames=int(s.n_frames), fps=float(s.fps))
        if s.kind == "sequence":
            return AnimationSpec(kind="sequence", path=s.path or None, fps=float(s.fps))
        return AnimationSpec(kind=s.kind)  # type: ignore[arg-type]  # refused there, in one sentence

    def n_frames(self) -> int | None:
        """Frames in one pass: the settings' for a deformer or the blobs, a shown sequence's files, else None."""
        s = self.settings
        if s.kind != "sequence":
            return int(s.n_frames)
        frame = self._frame
        if frame is not None and frame.request.spec.kind == "sequence" and frame.request.spec.path == (s.path or None):
            return frame.n_frames
        return None

    def duration_s(self) -> float | None:
        """Seconds in one pass (None while a sequence's length is not known yet)."""
        frames = self.n_frames()
        return None if frames is None else frames / float(self.settings.fps)

    # -- what is shown -------------------------------------------------------------------------------------------
    @property
    def frame(self) -> FrameInfo | None:
        """The frame on screen (None before the first)."""
        return self._frame

    def show_frame(self, frame: FrameInfo | None) -> None:
        self._frame = frame
        self.frame_changed.emit(frame)

    @property
    def rate(self) -> float:
        return self._rate

    def set_rate(self, rate: float) -> None:
        if rate != self._rate:
            self._rate = float(rate)
            self.rate_changed.emit(self._rate)

    @property
    def message(self) -> str:
        return self._message

    def say(self, message: str, *, error: bool = True) -> None:
        """Show a line in the panel (and, for an error, tell the window)."""
        if message != self._message:
            self._message = message
            self.message_changed.emit(message)
        if message and error:
            self.error.emit(message)

    # -- movies --------------------------------------------------------------------------------------------------
    @property
    def export_running(self) -> bool:
        return self._export_running

    @property
    def export_progress(self) -> tuple[int, int]:
        return self._export_progress

    @property
    def export_note(self) -> str:
        return self._export_note

    def request_export(self, path: str | Path) -> bool:
        """Ask for a movie of the animation at ``path`` (.mp4, .gif, or a folder for PNGs); False when busy."""
        if self._export_running:
            self._set_export_note("A movie is being written already; wait for it or cancel it.")
            return False
        self.export_requested.emit(str(path))
        return True

    def request_cancel_export(self) -> None:
        if self._export_running:
            self._set_export_note("Cancelling… (after the frame being computed)")
            self.cancel_export_requested.emit()

    def export_started(self) -> None:
        self._set_export_note("")
        self.export_progress_update(0, 0)
        self._set_export_running(True)

    def export_progress_update(self, done: int, total: int) -> None:
        self._export_progress = (int(done), int(total))
        self.export_progress_changed.emit(*self._export_progress)

    def export_done(self, path: str | Path) -> None:
        self.last_movie = Path(path)
        self._set_export_running(False)
        self._set_export_note(f"Wrote {path}.")

    def export_failed(self, message: str) -> None:
        self._set_export_running(False)
        self._set_export_note(message)
        self.error.emit(message)

    def export_cancelled(self) -> None:
        self._set_export_running(False)
        self._set_export_note("Cancelled; no movie was written.")

    def _set_export_running(self, value: bool) -> None:
        if value != self._export_running:
            self._export_running = value
            self.export_running_changed.emit(value)

    def _set_export_note(self, text: str) -> None:
        if text != self._export_note:
            self._export_note = text
            self.export_note_changed.emit(text)


# -- the worker's side ---------------------------------------------------------------------------------------------
class FrameMaker:
    """Computes requested frames on the engine's worker thread, and only there.

    It keeps the :class:`~sss_core.animation.Animation` of the last spec (making
    one reads the model or the sequence's first file, and its frame cache is
    not thread-safe) and remembers which frame the pipeline holds as
    :data:`~sss_core.animation.FRAME_MODEL`: asking again for the frame on
    screen (a light move while paused) re-runs only the stages that changed.
    """

    def __init__(self) -> None:
        self._animation: Animation | None = None
        self._animation_key: tuple[Any, ...] | None = None
        self._registered: tuple[Any, ...] | None = None
        self._registered_frame: tuple[int, str] = (0, "")
        self._components: tuple[Any, int] | None = None

    def animation(self, spec: AnimationSpec, settings: SceneSettings) -> Animation:
        """The animation of ``spec`` at the scene's size, made once per spec and size."""
        key = (spec, settings.size_mm, settings.mm_per_unit)
        if key != self._animation_key or self._animation is None:
            self._animation, self._animation_key = None, None
            self._animation = Animation.from_settings(spec, settings)
            self._animation_key = key
        return self._animation

    def compute(self, pipeline: Pipeline, settings: SceneSettings, request: FrameRequest) -> tuple[SceneResult, FrameInfo]:
        """The scene on one frame: every stage for a new frame, only the changed ones for the frame held."""
        animation = self.animation(request.spec, settings)
        key = (self._animation_key, float(request.time_s), settings.resolution)
        if key == self._registered:
            result = pipeline.update(replace(settings, model=FRAME_MODEL))
        else:
            frame = animation.frame(time_s=float(request.time_s))  # a bad file fails here: the frame held stays
            self._registered = None  # update_frame replaces the frame held, even if its stages then fail
            result = update_frame(pipeline, settings, frame)
            self._registered, self._registered_frame = key, (frame.index, frame.label)
        if self._components is None or self._components[0] is not result.grid:
            self._components = (result.grid, occupancy_components(result.grid))
        index, label = self._registered_frame
        return result, FrameInfo(request, index, label, animation.n_frames, animation.fps, self._components[1])


# -- the player ----------------------------------------------------------------------------------------------------
class AnimationPlayer:
    """Plays the animation through the engine, one frame in flight, always the frame of the current time.

    Parameters
    ----------
    scene : AppState
        The scene whose settings every frame is computed with.
    animation : AnimationState
    submit : callable
        ``submit(request)`` sends a :class:`FrameRequest` to the engine (None: the scene as it is) and returns
        its ticket. The window passes its engine bridge's ``submit``.
    clock : callable, default: time.perf_counter
        Wall-clock seconds.
    shown_rate : callable, optional
        Images put on screen per second (the render layer's frame clock); without it, frames applied per second.

    The engine bridge asks :attr:`holds_requests` and :meth:`frame_request` before it sends the scene's own
    requests, and reports frames back with :meth:`frame_done` and :meth:`frame_failed`.
    """

    def __init__(
        self, scene: AppState, animation: AnimationState, submit: Callable[[FrameRequest | None], int], *,
        clock: Callable[[], float] = time.perf_counter, shown_rate: Callable[[], float] | None = None,
    ) -> None:
        self.scene = scene
        self.animation = animation
        self._submit = submit
        self._clock = clock
        self._shown_rate = shown_rate
        #: The ticket of the frame the player waits for while playing (None when it waits for none).
        self._in_flight: int | None = None
        #: (animation time, wall clock) when playing started or the time was last set.
        self._anchor = (0.0, 0.0)
        #: The request of the last frame shown, since the animation was switched on.
        self._good: FrameRequest | None = None
        self._quiet = False
        self._applied: deque[float] = deque(maxlen=48)
        #: Frame requests the player has sent (for tests and benchmarks).
        self.requests = 0
        #: Frames shown while playing.
        self.frames_played = 0
        self._model = scene.settings.model
        scene.settings_changed.connect(self._on_scene)
        events = animation.settings.events
        events.playing.connect(self._on_playing)
        events.time_s.connect(self._on_time)
        events.active.connect(self._on_active)
        for name in SPEC_FIELDS:
            getattr(events, name).connect(self._on_spec)

    # -- asked by the engine bridge ------------------------------------------------------------------------------
    @property
    def holds_requests(self) -> bool:
        """True while playing: a change of the scene is not sent, the next frame is computed with it."""
        return bool(self.animation.settings.playing)

    def frame_request(self) -> FrameRequest | None:
        """What a change of the scene asks for: the frame on screen while the animation is on, else None."""
        if not self.animation.settings.active:
            return None
        spec = self._spec(announce=False)
        if spec is not None:
            return FrameRequest(spec, self._time_within(float(self.animation.settings.time_s)))
        good = self._good
        if good is not None and (good.spec.kind != "deform" or good.spec.model == self.scene.settings.model):
            return good  # the panel's settings are mid-edit (a sequence without a path): the frame shown stays
        self._switch_off(submit=False)  # the model cannot be animated (the Stanford Dragon): show it still
        return None

    def frame_done(self, frame: FrameInfo, ticket: int) -> None:
        """A frame's result is now the scene's: show its figures, and while playing ask for the next frame."""
        if not self.animation.settings.active:
            return  # asked for before the animation was switched off: the still scene, asked for since, follows
        self._good = frame.request
        self.animation.show_frame(frame)
        self._set(time_s=frame.request.time_s)
        if self.animation.settings.playing and self._in_flight is not None and ticket >= self._in_flight:
            self.frames_played += 1
            self._applied.append(self._clock())
            self.animation.set_rate(self._rate())
            self._request_now()

    def frame_failed(self, message: str, request: FrameRequest, ticket: int) -> None:
        """The core refused a frame (a bad file in a sequence, an empty folder): say so and keep the last good one.

        The window hears of it from the scene (the bridge rejects the request there), so only the panel is told.
        """
        self.animation.say(message, error=False)
        self._fall_back()

    # -- the person's changes ------------------------------------------------------------------------------------
    def _on_playing(self, playing: bool) -> None:
        if self._quiet:
            return
        if not playing:
            self._stop()  # the frame being computed still shows; nothing more is asked for
            return
        self._clear_message()
        spec = self._spec()
        if spec is None:
            self._stop()
            return
        settings = self.animation.settings
        if not settings.active:
            self._set(active=True)
        duration = self.animation.duration_s()
        if duration is not None and not settings.loop and settings.time_s >= self._last_frame_time(duration):
            self._set(time_s=0.0)  # Play at the end starts again
        self._applied.clear()
        self._anchor = (float(settings.time_s), self._clock())
        self._request_now(spec)

    def _on_time(self, time_s: float) -> None:
        if self._quiet:
            return
        self._clear_message()
        spec = self._spec()
        if spec is None:
            self._stop()
            return
        settings = self.animation.settings
        if settings.playing:
            self._anchor = (float(time_s), self._clock())  # scrubbing while it plays: play on from there
            self._request_now(spec)
            return
        if not settings.active:
            self._set(active=True)
        self._send(FrameRequest(spec, self._time_within(float(time_s))))

    def _on_active(self, active: bool) -> None:
        if self._quiet:
            return
        if not active:
            self._switch_off(submit=True)
            return
        spec = self._spec()
        if spec is None:
            self._set(active=False)
            return
        self._send(FrameRequest(spec, self._time_within(float(self.animation.settings.time_s))))

    def _on_spec(self, *_: Any) -> None:
        settings = self.animation.settings
        if self._quiet or not settings.active or settings.playing:
            return  # playing: the next frame takes the change; off: nothing is shown of it
        self._clear_message()
        spec = self._spec(announce=False)  # an edit may be half made (a sequence without its path yet)
        if spec is not None:
            self._send(FrameRequest(spec, self._time_within(float(settings.time_s))))

    def _on_scene(self, settings: SceneSettings) -> None:
        model, self._model = self._model, settings.model
        if model != settings.model and self.animation.settings.active and self.animation.settings.kind != "deform":
            self._switch_off(submit=True)  # a new model was opened: show it (a deformer would move it instead)

    # -- requests ------------------------------------------------------------------------------------------------
    def _spec(self, *, announce: bool = True) -> AnimationSpec | None:
        """The spec of the settings now, or None after saying why the core refuses it (``announce``: the window too)."""
        try:
            return self.animation.spec(self.scene.settings.model)
        except SSSInputError as err:
            self.animation.say(str(err), error=announce)
            return None

    def _clear_message(self) -> None:
        """The person changed the animation: the last refusal is old news."""
        if self.animation.message:
            self.animation.say("", error=False)

    def _last_frame_time(self, duration: float) -> float:
        frames = self.animation.n_frames() or 1
        return (frames - 1) * duration / frames

    def _time_within(self, time_s: float) -> float:
        duration = self.animation.duration_s()
        if duration is None or time_s < duration:
            return max(time_s, 0.0)
        return time_s % duration if self.animation.settings.loop else self._last_frame_time(duration)

    def _send(self, request: FrameRequest) -> int:
        self.requests += 1
        return self._submit(request)

    def _request_now(self, spec: AnimationSpec | None = None) -> None:
        """Ask for the frame of the current wall-clock time on the animation's clock (playing)."""
        spec = spec if spec is not None else self._spec()
        if spec is None:
            self._stop()
            return
        start, wall = self._anchor
        time_s = start + (self._clock() - wall)
        duration = self.animation.duration_s()
        last = False
        if duration is not None and time_s >= duration:
            if self.animation.settings.loop:
                time_s %= duration
                self._anchor = (time_s, self._clock())
            else:
                time_s, last = self._last_frame_time(duration), True
        self._in_flight = self._send(FrameRequest(spec, time_s))
        if last:
            self._stop()  # the end without loop: this was the last frame

    def _rate(self) -> float:
        if self._shown_rate is not None:
            return float(self._shown_rate())
        stamps = self._applied
        if len(stamps) < 2:
            return 0.0
        return (len(stamps) - 1) / max(stamps[-1] - stamps[0], 1e-9)

    # -- falling back --------------------------------------------------------------------------------------------
    def _set(self, **changes: Any) -> None:
        """Change the settings without reacting to it (the player's own bookkeeping)."""
        self._quiet = True
        try:
            for name, value in changes.items():
                setattr(self.animation.settings, name, value)
        finally:
            self._quiet = False

    def _stop(self) -> None:
        """Pause: no frame is waited for, none is asked for."""
        self._set(playing=False)
        self._in_flight = None
        self.animation.set_rate(0.0)

    def _fall_back(self) -> None:
        """Keep the last good state: pause on the last good frame and its settings, or show the still model."""
        self._stop()
        good = self._good
        if good is None:
            self._switch_off(submit=True)
            return
        self._set(**fields_of(good.spec), time_s=good.time_s)

    def _switch_off(self, *, submit: bool) -> None:
        self._set(playing=False, active=False)
        self._in_flight = None
        self._good = None
        self.animation.set_rate(0.0)
        self.animation.show_frame(None)
        if submit:
            # The still model, with the scene as it is now; also when it is on screen already, since a frame
            # asked for before may still arrive (this newer request then replaces it).
            self._submit(None)


# -- movies --------------------------------------------------------------------------------------------------------
class ExportCancelled(Exception):
    """A movie export was cancelled."""


def export_movie(
    request: ExportRequest, *, progress: Callable[[int, int], None] | None = None,
    cancelled: Callable[[], bool] | None = None,
) -> Path:
    """Compute and render every frame of an animation into a movie, as ``sss animate --out`` does.

    Each frame runs the whole pipeline on its own :class:`~sss_core.pipeline.Pipeline` and is rendered
    offscreen by :func:`sss_core.render.render_image`. The movie appears only when complete; a failure or a
    cancellation (``cancelled()`` true between stages) leaves no partial file and raises
    :class:`ExportCancelled` or the core's :class:`~sss_core.errors.SSSInputError`.
    """
    from sss_core.movie import MovieWriter
    from sss_core.render import render_image

    stop = cancelled or (lambda: False)
    with MovieWriter(request.path, fps=request.spec.fps) as movie:  # refuses a bad output before any frame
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
            movie.append(render_image(result, camera=request.camera, width=request.width, height=request.height,
                                      exposure=request.exposure))
            if progress is not None:
                progress(index + 1, total)
    return movie.path


class MovieExportRunner:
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
        with self._condition:
            return self._running or self._pending is not None

    def submit(self, request: ExportRequest) -> None:
        with self._condition:
            self._cancel.clear()
            self._pending = request
            self._condition.notify_all()

    def cancel(self) -> None:
        """Stop the movie being written at its next stage or frame."""
        self._cancel.set()

    def wait_idle(self, timeout: float | None = None) -> bool:
        deadline = None if timeout is None else time.monotonic() + timeout
        with self._condition:
            while self._pending is not None or self._running:
                left = None if deadline is None else deadline - time.monotonic()
                if left is not None and left <= 0:
                    return False
                self._condition.wait(left)
            return True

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
