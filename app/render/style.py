"""Colours and timings the 3D views share (one place, so the main and comparison views match)."""

from __future__ import annotations

#: A flat dark background: a gradient costs a full-screen pass, noticeable on software OpenGL.
BACKGROUND = (0.07, 0.075, 0.09)
PATH_COLOUR = (0.2, 0.9, 1.0)
SEED_COLOUR = (1.0, 0.85, 0.1)
#: The line probe's segment: magenta, apart from the path's cyan and the seeds' yellow.
PROBE_COLOUR = (0.95, 0.3, 0.95)
#: The shortest-path front D = t: a warm pink that no slice colour map (viridis, inferno, hot, cividis) uses.
FRONT_COLOUR = (1.0, 0.3, 0.6)
FRONT_OPACITY = 0.35
#: Slice voxels the front has not reached yet, while the front is shown.
NOT_REACHED_COLOUR = (0.55, 0.55, 0.58)
NOT_REACHED_OPACITY = 0.35
#: The ray from the light handle to the object: opaque, in the colour a 60 % pale yellow had over the background.
#: One translucent actor makes VTK add its order-independent transparency passes to every frame (8 ms of a 16 ms
#: render on software OpenGL in a 1280 x 800 window), so the default view has none.
LIGHT_RAY_COLOUR = tuple(0.6 * c + 0.4 * b for c, b in zip((1.0, 0.95, 0.6), BACKGROUND, strict=True))
LIGHT_HANDLE_COLOUR = (1.0, 0.9, 0.4)
#: While dragging, redraw at least this often (s) even when no new result has arrived, so the handle follows a
#: slow computation (resolution 128 and up). Shorter than a typical update it would double the drawing work.
DRAG_REDRAW_S = 0.4
#: While dragging, the status line (updates/s and stage timings) changes at most this often (s).
STATUS_DRAG_S = 0.3
