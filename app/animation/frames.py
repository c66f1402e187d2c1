"""The worker's side of the animation: frames computed on the engine's thread (:class:`FrameMaker`)."""

from __future__ import annotations

from dataclasses import replace
from typing import Any

from app.animation.state import FrameInfo, FrameRequest
from sss_core.pipeline import Pipeline
from sss_core.result import SceneResult
from sss_core.scenes.animation import FRAME_MODEL, Animation, AnimationSpec, occupancy_components, update_frame
from sss_core.settings import SceneSettings


class FrameMaker:
    """Computes requested frames on the engine's worker thread, and only there.

    It keeps the :class:`~sss_core.scenes.animation.Animation` of the last spec (making
    one reads the model or the sequence's first file, and its frame cache is
    not thread-safe) and remembers which frame the pipeline holds as
    :data:`~sss_core.scenes.animation.FRAME_MODEL`: asking again for the frame on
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
