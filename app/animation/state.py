"""What the person asked of the animation and what it shows: the Animation panel's observable state.

:class:`AnimationSettings` (an evented dataclass the panel sets), :class:`AnimationState` around it (the frame
shown, the rate, messages and the movie's progress), and the two records that travel between the player and
the engine's worker, :class:`FrameRequest` and :class:`FrameInfo`. Plain Python with psygnal, no Qt and no VTK.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from psygnal import Signal, evented

from sss_core.geometry.deform import DEFORMERS
from sss_core.outputs.render import MOVIE_ANTIALIAS
from sss_core.scenes.animation import AnimationSpec

#: What the source list offers, in order: the four deformers (on the current model), the blobs, mesh files.
SOURCES: tuple[str, ...] = (*DEFORMERS, "blobs", "sequence")
#: The settings that change what is computed (``loop``, ``playing``, ``time_s`` and the movie's size and
#: anti-aliasing do not).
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
    #: The deformer's amplitude, within ± its maximum (:data:`sss_core.geometry.deform.DEFORMERS`).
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
    #: How a movie's edges are smoothed: a name of :data:`sss_core.outputs.render.ANTIALIAS` (``sss animate
    #: --antialias``); ``msaa`` gives the pictures of earlier versions, slower.
    movie_antialias: str = MOVIE_ANTIALIAS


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


def fields_of(spec: AnimationSpec) -> dict[str, Any]:
    """The :class:`AnimationSettings` values that describe a spec (the inverse of :meth:`AnimationState.spec`).

    Examples
    --------
    >>> from app.animation import fields_of
    >>> from sss_core.scenes.animation import AnimationSpec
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
