"""The shortest-path front: the isosurface D = t of the slice channel's optical depth."""

from __future__ import annotations

from typing import Any

import pyvista as pv

from app.render import layers
from app.render.style import FRONT_COLOUR, FRONT_OPACITY
from app.state import AppState
from sss_core.result import SceneResult


class FrontVisual:
    """The front's surface, contoured again when t, the channel or the result changes."""

    def __init__(self, plotter: Any, state: AppState) -> None:
        self.plotter = plotter
        self.state = state
        #: The front's contour source, for (result, channel, subsample); rebuilt only when one of them changes.
        self._image: tuple[SceneResult, int, int, pv.ImageData] | None = None
        self._key: tuple[Any, ...] | None = None
        self.actor: Any = None
        self._surface: pv.PolyData | None = None

    def surface(self) -> pv.PolyData | None:
        """The isosurface D = t shown now (None while the front is off)."""
        return self._surface if self.actor is not None else None

    def update(self, result: SceneResult) -> None:
        front = self.state.front
        if not front.enabled:
            self.clear()
            return
        channel = self.state.front_channel
        # Play redraws many times a second: on a big grid it contours every second voxel until it stops.
        step = 2 if front.playing and result.grid.occupancy.size > layers.FRONT_SUBSAMPLE_VOXELS else 1
        key = (id(result), channel, step, float(front.depth))
        if key == self._key and self.actor is not None:
            return
        cached = self._image
        if cached is None or cached[0] is not result or cached[1] != channel or cached[2] != step:
            cached = (result, channel, step, layers.front_image(result, channel, subsample=step))
            self._image = cached
        surface = layers.front_surface(cached[3], front.depth)
        self._key = key
        self._surface = surface
        if self.actor is None:
            # An actor of its own rather than add_mesh, which refuses the empty surface of t = 0.
            mapper = pv.DataSetMapper(surface)
            mapper.scalar_visibility = False
            actor = pv.Actor(mapper=mapper)
            actor.prop.color = FRONT_COLOUR
            actor.prop.opacity = FRONT_OPACITY
            actor.prop.specular = 0.3
            actor.prop.interpolation = "gouraud"
            actor.SetPickable(False)
            self.plotter.add_actor(actor, name="front", reset_camera=False, render=False, pickable=False)
            self.actor = actor
        else:
            self.actor.mapper.dataset = surface
        self.actor.SetVisibility(surface.n_points > 0)

    def clear(self) -> None:
        if self.actor is not None:
            self.plotter.remove_actor(self.actor, render=False)
        self.actor = None
        self._surface = None
        self._key = None
        self._image = None

