"""Objects that move, in the explorer: what the person asked for, the player, frames on the worker, movies.

Model tier (like :mod:`app.state`): plain Python with psygnal signals, no Qt
and no VTK. The Animation panel sets :class:`AnimationSettings`; the
:class:`AnimationPlayer` turns them into frame requests for the engine; the
engine computes each one on its worker thread with a :class:`FrameMaker`
(every stage, through :func:`sss_core.scenes.animation.update_frame`); the newest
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

from app.animation.frames import FrameMaker
from app.animation.movie_export import ExportCancelled, ExportRequest, MovieExportRunner, export_movie
from app.animation.player import AnimationPlayer
from app.animation.state import (
    MOVIE_SIZES,
    SOURCES,
    SPEC_FIELDS,
    AnimationSettings,
    AnimationState,
    FrameInfo,
    FrameRequest,
    fields_of,
)

__all__ = [
    "MOVIE_SIZES",
    "SOURCES",
    "SPEC_FIELDS",
    "AnimationPlayer",
    "AnimationSettings",
    "AnimationState",
    "ExportCancelled",
    "ExportRequest",
    "FrameInfo",
    "FrameMaker",
    "FrameRequest",
    "MovieExportRunner",
    "export_movie",
    "fields_of",
]
