"""The object's surface, coloured by the method's radiance."""

from __future__ import annotations

from typing import Any

import numpy as np
import pyvista as pv
from numpy.typing import NDArray

from app.render import layers
from app.state import AppState
from sss_core.result import SceneResult


class SurfaceVisual:
    """The surface actor: built once per mesh, moved in place for a deformer's frames, recoloured otherwise."""

    def __init__(self, plotter: Any, state: AppState) -> None:
        self.plotter = plotter
        self.state = state
        self._mesh_id: int | None = None
        self.surface: pv.PolyData | None = None
        #: The triangles of the mesh the surface was built from (an animation's deformer keeps them).
        self._faces: NDArray[np.int64] | None = None
        self.actor: Any = None
        self._outward = False

    def update(self, result: SceneResult) -> bool:
        """Show a new result; True when the surface's geometry changed (the clipping range may need fitting)."""
        if id(result.mesh) != self._mesh_id:
            if self.surface is not None and result.mesh.faces is self._faces:
                self._move(result)  # an animation frame of a deformer: the same triangles, moved
            else:
                self._build(result)
            return True
        self.recolour()
        return False

    def _build(self, result: SceneResult) -> None:
        self._mesh_id = id(result.mesh)
        self._faces = result.mesh.faces
        self.surface = layers.surface_polydata(result.mesh)
        # The core hands over closed meshes oriented outwards (positive signed volume); see apply_style.
        self._outward = result.mesh.volume() > 0.0
        self.surface.point_data["colour"] = self._colours(result)
        if self.actor is not None:
            self.plotter.remove_actor(self.actor, render=False)
        # The colours already are the method's radiance, so VTK's own lighting is switched off.
        self.actor = self.plotter.add_mesh(
            self.surface, scalars="colour", rgb=True, lighting=False, name="surface", render=False,
            reset_camera=False, pickable=True,
        )
        self.apply_style()

    def _move(self, result: SceneResult) -> None:
        """A new mesh with the triangles of the one shown (a deformer moves its vertices): move the display
        vertices in place instead of building the surface again. Decimating a 56k-triangle bunny for display
        costs 100 to 300 ms, every frame of a twist; the display vertices are original ones, so they move exactly.
        A mesh with other triangles (the blobs, a sequence's next file) gets a new surface."""
        assert self.surface is not None
        self._mesh_id = id(result.mesh)
        index = np.asarray(self.surface.point_data["vertex_index"])
        self.surface.points[:] = result.mesh.vertices[index]
        self.surface.point_data["Normals"][:] = result.mesh.vertex_normals()[index]
        self.surface.GetPoints().Modified()
        self.recolour()

    def recolour(self) -> bool:
        """Colour the surface from the current result and view; False when there is nothing to colour."""
        result = self.state.result
        if result is None or self.surface is None:
            return False
        self.surface.point_data["colour"][:] = self._colours(result)
        self.surface.point_data["colour"].Modified()
        self.surface.Modified()
        return True

    def _colours(self, result: SceneResult) -> NDArray[np.uint8]:
        """True colour (the radiance, tone mapped), or the luminance through the view's colour map and range."""
        assert self.surface is not None
        view = self.state.view
        if view.surface_colours == "radiance":
            return layers.surface_colours(result, self.surface, exposure=view.exposure, reflection=view.reflection)
        return layers.mapped_surface_colours(result, self.surface, cmap=view.surface_colours,
                                             value_range=view.surface_range)

    def colours(self) -> NDArray[np.uint8] | None:
        """The colours the surface shows now, ``(n, 3)`` uint8 (for tests and exports)."""
        return None if self.surface is None else np.asarray(self.surface.point_data["colour"])

    @property
    def see_through(self) -> bool:
        """True while the surface is drawn translucent over slices (a click then means the slice behind it)."""
        view = self.state.view
        return bool(view.show_slices and view.surface_opacity < 1.0)

    def apply_style(self) -> bool:
        """Visibility, opacity, culling and picking from the view; False before there is a surface."""
        if self.actor is None:
            return False
        view = self.state.view
        self.actor.SetVisibility(bool(view.show_surface))
        self.actor.prop.opacity = float(view.surface_opacity)
        # An opaque closed surface hides its back faces behind its front ones: not drawing them changes no pixel
        # and halves what software OpenGL rasterises (about 10 ms a frame in a 1280 x 800 window). Seen through, the
        # far side shows, so every face is drawn.
        cull = view.surface_opacity >= 1.0 and self._outward
        self.actor.prop.culling = "back" if cull else "none"
        # Through a see-through surface a click means the slice behind it: the view's picker tries the slices first
        # and falls back on the surface where no slice lies behind (see app.render.visuals.picked_path).
        self.actor.SetPickable(bool(view.show_surface))
        return True
