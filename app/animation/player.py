"""The animation's playback: :class:`AnimationPlayer` turns the settings into frame requests for the engine.

It asks for one frame at a time, always the frame of *now* on the animation's clock, and falls back to the last
good frame (or the still model) when the core refuses one; see :mod:`app.animation`.
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Callable
from typing import Any

from app.animation.state import SPEC_FIELDS, AnimationState, FrameInfo, FrameRequest, fields_of
from app.state import AppState
from sss_core.errors import SSSInputError
from sss_core.scenes.animation import AnimationSpec
from sss_core.settings import SceneSettings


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
        spec = self._fresh_spec_or_stop()
        if spec is None:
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
        spec = self._fresh_spec_or_stop()
        if spec is None:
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

    def _fresh_spec_or_stop(self) -> AnimationSpec | None:
        """For Play and the time slider: the last refusal is old news; a spec the core refuses stops playback."""
        self._clear_message()
        spec = self._spec()
        if spec is None:
            self._stop()
        return spec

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
