"""The picked light path (polyline, picked voxel, seed) and the right-click that picks it.

The path runs inside the object, so it is drawn twice: bold where nothing
hides it, and as a thinner ghost on a layer over the whole scene
(:class:`OverlayLayer`), so the part behind the surface still shows through it,
as CAD programs draw hidden lines. The picked point and the seed are drawn the
same way, so a pick always shows its path, whatever the surface's opacity.

A right-click (or the P key) casts a ray through the pixel. While the surface
is see-through over slices, the slices come first: a click means the slice
behind the surface. Where no slice lies behind, the surface point is picked
(the nearest occupied voxel to it); where the ray meets nothing, the status
line says why nothing was picked.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pyvista as pv
import vtk

from app.render import layers
from app.render.style import PATH_COLOUR, SEED_COLOUR
from app.state import AppState, LightPath

#: The status line when a right-click meets nothing to pick.
NOTHING_PICKED = "Nothing picked: right-click on the object (or on a slice) to trace its light path."
#: The status line when a right-click comes before the first result.
NOT_YET = "Nothing picked: the first result is still being computed."
#: The picker's tolerance, as a fraction of the window's diagonal.
PICK_TOLERANCE = 0.005
#: How the hidden part of the path shows through the surface: opacity of the ghost, and its line width (pixels).
GHOST_OPACITY, GHOST_LINE_WIDTH = 0.75, 3.0


class OverlayLayer:
    """A renderer drawn after the scene, over it, with the scene's camera: what must never be hidden.

    It is a second layer of the plotter's render window (VTK's layered renderers): transparent, with its own
    depth buffer, not interactive (mouse events still go to the scene), and its camera is the scene's at
    every render, whatever replaced the scene's camera since.
    """

    def __init__(self, plotter: Any) -> None:
        self.scene = plotter.renderer
        self.renderer = vtk.vtkRenderer()
        self.renderer.SetLayer(1)
        self.renderer.SetInteractive(0)
        self.renderer.SetViewport(self.scene.GetViewport())
        window = plotter.ren_win
        window.SetNumberOfLayers(max(2, window.GetNumberOfLayers()))
        window.AddRenderer(self.renderer)
        self.renderer.SetActiveCamera(self.scene.GetActiveCamera())
        window.AddObserver("StartEvent", lambda *_: self.follow_camera())

    def follow_camera(self) -> None:
        camera = self.scene.GetActiveCamera()
        if self.renderer.GetActiveCamera() is not camera:
            self.renderer.SetActiveCamera(camera)

    def add(self, dataset: pv.DataSet, *, color: tuple[float, float, float], opacity: float, line_width: float = 1.0,
            point_size: float = 1.0) -> pv.Actor:
        mapper = pv.DataSetMapper(dataset)
        mapper.scalar_visibility = False
        actor = pv.Actor(mapper=mapper)
        prop = actor.prop
        prop.color = color
        prop.opacity = opacity
        prop.lighting = False
        prop.line_width = line_width
        prop.render_lines_as_tubes = True
        prop.point_size = point_size
        prop.render_points_as_spheres = True
        self.renderer.AddActor(actor)
        return actor


class PathVisual:
    """The picked path's actors (bold in the scene, a ghost over it), made once and given new points at every result."""

    NAMES = ("path", "path-start", "path-seed")

    def __init__(self, plotter: Any, state: AppState) -> None:
        self.plotter = plotter
        self.state = state
        self._overlay: OverlayLayer | None = None
        #: The ghost's actors over the scene, by the names of the bold ones.
        self.ghosts: dict[str, pv.Actor] = {}

    def update(self, path: LightPath | None) -> None:
        if path is None:
            for name in self.NAMES:
                self.plotter.remove_actor(name, render=False)
            for ghost in self.ghosts.values():
                ghost.visibility = False
            return
        datasets = (layers.path_polyline(path.points), pv.PolyData(path.points[:1]), pv.PolyData(path.points[-1:]))
        self._show_ghosts(datasets)
        if all(name in self.plotter.actors for name in self.NAMES):
            for name, data in zip(self.NAMES, datasets, strict=True):
                self.plotter.actors[name].mapper.dataset = data
            return
        self.plotter.add_mesh(
            datasets[0], color=PATH_COLOUR, line_width=5, render_lines_as_tubes=True,
            name="path", render=False, reset_camera=False, pickable=False, lighting=False, point_size=10,
        )
        self.plotter.add_mesh(
            datasets[1], color=(1.0, 1.0, 1.0), point_size=14, render_points_as_spheres=True,
            name="path-start", render=False, reset_camera=False, pickable=False,
        )
        self.plotter.add_mesh(
            datasets[2], color=SEED_COLOUR, point_size=16, render_points_as_spheres=True,
            name="path-seed", render=False, reset_camera=False, pickable=False,
        )

    def overlay(self) -> OverlayLayer:
        """The layer over the scene the ghost is drawn on (made on first use; the path density draws there too)."""
        if self._overlay is None:
            self._overlay = OverlayLayer(self.plotter)
        return self._overlay

    def _show_ghosts(self, datasets: tuple[pv.PolyData, pv.PolyData, pv.PolyData]) -> None:
        if not self.ghosts:
            overlay = self.overlay()
            styles = {"path": dict(color=PATH_COLOUR, line_width=GHOST_LINE_WIDTH),
                      "path-start": dict(color=(1.0, 1.0, 1.0), point_size=10.0),
                      "path-seed": dict(color=SEED_COLOUR, point_size=12.0)}
            for name, data in zip(self.NAMES, datasets, strict=True):
                self.ghosts[name] = overlay.add(data, opacity=GHOST_OPACITY, **styles[name])  # type: ignore[arg-type]
            return
        for name, data in zip(self.NAMES, datasets, strict=True):
            ghost = self.ghosts[name]
            ghost.mapper.dataset = data
            ghost.visibility = True


class Picker:
    """Turns a click at a display position into a picked point in the state (or a status line saying why not).

    Parameters
    ----------
    plotter : pyvista.Plotter
    state : AppState
    slices : callable
        The slice actors shown now.
    surface : callable
        The surface actor (or None) and whether it is see-through over slices now.
    """

    def __init__(self, plotter: Any, state: AppState, slices: Any, surface: Any) -> None:
        self.plotter = plotter
        self.state = state
        self._slices = slices
        self._surface = surface
        self._picker = vtk.vtkCellPicker()
        self._picker.SetTolerance(PICK_TOLERANCE)

    def _cast(self, x: float, y: float, actors: list[Any]) -> np.ndarray | None:
        """The nearest point of ``actors`` under display position (x, y), or None."""
        actors = [actor for actor in actors if actor is not None and actor.GetVisibility()]
        if not actors:
            return None
        picker = self._picker
        picker.InitializePickList()
        for actor in actors:
            picker.AddPickList(actor)
        picker.PickFromListOn()
        if not picker.Pick(x, y, 0, self.plotter.renderer) or picker.GetActor() is None:
            return None
        return np.array(picker.GetPickPosition(), dtype=np.float64)

    def point_at(self, x: float, y: float) -> np.ndarray | None:
        """The point of the object (or of a slice) under display position (x, y), or None."""
        surface, see_through = self._surface()
        slices = self._slices()
        # Slices before a see-through surface (a click means the slice behind it), the surface where none lies.
        candidates = [slices, [surface]] if see_through else [[surface, *slices]]
        for actors in candidates:
            point = self._cast(x, y, actors)
            if point is not None:
                return point
        return None

    def pick_at(self, x: float, y: float) -> bool:
        """Pick what lies under display position (x, y); True when a point was picked."""
        if self.state.result is None:
            self.state.status_changed.emit(NOT_YET)
            return False
        point = self.point_at(x, y)
        if point is not None:
            self.state.pick_point(point)
            return True
        self.state.status_changed.emit(NOTHING_PICKED)
        return False
