"""The picked voxel's path density (the ``soft`` model) as translucent isosurfaces around the drawn best path.

Drawn on the picked path's overlay layer (:class:`~app.render.visuals.picked_path.OverlayLayer`), like the
path's ghost, so it shows through the surface: the inner surface holds the voxels carrying half of the visits
of all the paths to the picked voxel, the outer one nine tenths (:mod:`app.state.path_density`). At T = 0 the
density is the best path itself and its surface is the tube around the path's voxels.
"""

from __future__ import annotations

from typing import Any

import pyvista as pv

from app.render.style import PATH_COLOUR
from app.state import AppState
from app.state.path_density import PathDensity

#: Opacity of the inner and the outer isosurface.
DENSITY_OPACITY = (0.35, 0.12)


def density_surfaces(density: PathDensity) -> list[pv.PolyData]:
    """The isosurfaces of ``density`` at its levels, in mm, inner first (an empty list when there are none)."""
    grid = density.result.grid
    image = pv.ImageData(dimensions=density.values.shape, spacing=(grid.voxel_size,) * 3,
                         origin=tuple(float(c) for c in grid.origin))
    image.point_data["path_density"] = density.values.ravel(order="F")
    return [image.contour([level], scalars="path_density") for level in density.levels]


class DensityVisual:
    """The density's isosurfaces, on the path's overlay layer (``overlay()`` makes it on first use)."""

    def __init__(self, plotter: Any, state: AppState, overlay: Any) -> None:
        self.plotter = plotter
        self.state = state
        self._overlay = overlay
        #: The isosurface actors, inner first; hidden when there is nothing to draw.
        self.actors: list[pv.Actor] = []
        #: The surfaces drawn now (for tests and screenshots).
        self.surfaces: list[pv.PolyData] = []

    def update(self, density: PathDensity | None) -> None:
        surfaces = [] if density is None else [s for s in density_surfaces(density) if s.n_points]
        self.surfaces = surfaces
        layer = self._overlay() if surfaces else None
        for index, opacity in enumerate(DENSITY_OPACITY):
            if index >= len(self.actors):
                if layer is None or index >= len(surfaces):
                    continue
                actor = layer.add(surfaces[index], color=PATH_COLOUR, opacity=opacity)
                actor.prop.lighting = True
                actor.prop.render_lines_as_tubes = False
                self.actors.append(actor)
            actor = self.actors[index]
            if index < len(surfaces):
                actor.mapper.dataset = surfaces[index]
                actor.visibility = True
            else:
                actor.visibility = False
