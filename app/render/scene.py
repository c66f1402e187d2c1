"""The render tier: keeps a PyVista plotter's actors in step with the app state.

Like napari's ``_vispy`` layer, this listens to :class:`app.state.AppState`
and owns every actor; the only thing it writes back into the state is what a
person does in the 3D view itself (dragging the light or a slice, picking a
point).
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import pyvista as pv
from numpy.typing import NDArray

from app.render import layers
from app.state import CHANNEL_NAMES, AppState, LightPath
from sss_core.pipeline import SceneResult

#: A flat dark background: a gradient costs a full-screen pass, noticeable on software OpenGL.
BACKGROUND = (0.07, 0.075, 0.09)
PATH_COLOUR = (0.2, 0.9, 1.0)
SEED_COLOUR = (1.0, 0.85, 0.1)
#: The shortest-path front D = t: a warm pink that no slice colour map (viridis, inferno, hot, cividis) uses.
FRONT_COLOUR = (1.0, 0.3, 0.6)
FRONT_OPACITY = 0.35
#: Slice voxels the front has not reached yet, while the front is shown.
NOT_REACHED_COLOUR = (0.55, 0.55, 0.58)
NOT_REACHED_OPACITY = 0.35
#: While dragging, redraw at least this often (s) even when no new result has arrived, so the handle follows a
#: slow computation (resolution 128 and up). Shorter than a typical update it would double the drawing work.
DRAG_REDRAW_S = 0.4
#: The ray from the light handle to the object: opaque, in the colour a 60 % pale yellow had over the background.
#: One translucent actor makes VTK add its order-independent transparency passes to every frame (8 ms of a 16 ms
#: render on software OpenGL in a 1280 x 800 window), so the default view has none.
LIGHT_RAY_COLOUR = tuple(0.6 * c + 0.4 * b for c, b in zip((1.0, 0.95, 0.6), BACKGROUND, strict=True))
#: While dragging, the status line (updates/s and stage timings) changes at most this often (s).
STATUS_DRAG_S = 0.3


@dataclass(frozen=True)
class ShownImage:
    """One new result on screen, and what it cost on the GUI thread (milliseconds).

    ``prepare_ms``: updating the actors' data; ``render_ms``: VTK's render; ``compose_ms``: from the end of the
    render until the window has put the frame on screen (Qt's composition and buffer swap), 0 where nothing
    reports the swap (offscreen plotters). ``compute_ms`` is the result's own total from the pipeline.
    """

    shown_at: float
    prepare_ms: float
    render_ms: float
    compose_ms: float
    compute_ms: float

    @property
    def draw_ms(self) -> float:
        return self.prepare_ms + self.render_ms + self.compose_ms


class FrameClock:
    """Counts the new results put on screen, for updates per second and the cost of drawing each one.

    A result's image is drawn (:meth:`drawn`) and then shown: at once, or, where the view reports its buffer
    swaps (``reports_swaps``, set by the window that connects them), at the next :meth:`swapped`.
    """

    def __init__(self, window_s: float = 2.0) -> None:
        self.window_s = window_s
        self.stamps: deque[float] = deque(maxlen=120)
        #: The most recent images shown (for benchmarks), oldest first.
        self.images: deque[ShownImage] = deque(maxlen=2000)
        self.frames = 0
        self.last_draw_ms = 0.0
        self.reports_swaps = False
        self._drawn: tuple[float, float, float, float] | None = None

    def drawn(self, prepare_ms: float, render_ms: float, compute_ms: float = 0.0) -> None:
        """A new result has been rendered; it counts as shown now, or at the next swap."""
        self._drawn = (time.perf_counter(), prepare_ms, render_ms, compute_ms)
        if not self.reports_swaps:
            self.swapped()

    def swapped(self) -> None:
        """The view put a frame on screen; the first one after :meth:`drawn` shows that result."""
        if self._drawn is None:
            return
        now = time.perf_counter()
        rendered_at, prepare_ms, render_ms, compute_ms = self._drawn
        self._drawn = None
        compose_ms = (now - rendered_at) * 1000.0 if self.reports_swaps else 0.0
        image = ShownImage(now, prepare_ms, render_ms, compose_ms, compute_ms)
        self.images.append(image)
        self.last_draw_ms = image.draw_ms
        self.tick(now)

    def tick(self, now: float | None = None) -> None:
        self.frames += 1
        self.stamps.append(time.perf_counter() if now is None else now)

    def rate(self) -> float:
        """Displayed updates per second over the last ``window_s`` seconds (0 when idle)."""
        now = time.perf_counter()
        recent = [t for t in self.stamps if now - t <= self.window_s]
        if len(recent) < 2:
            return 0.0
        return (len(recent) - 1) / max(recent[-1] - recent[0], 1e-9)


class SceneRenderer:
    """Builds and updates the actors of the 3D view.

    Parameters
    ----------
    plotter : pyvista.Plotter or pyvistaqt.QtInteractor
    state : AppState
    interactive : bool, default: True
        Add the light widget, slice handles and picking (off for offscreen renders).
    """

    def __init__(
        self, plotter: Any, state: AppState, *, interactive: bool = True,
        defer: Callable[[Callable[[], None]], None] | None = None,
        present: Callable[[], None] | None = None,
    ) -> None:
        self.plotter = plotter
        #: Puts a new result's rendered frame on screen, scheduled right after its render (and after the panels that
        #: refresh with it). The window passes "process the pending paint now": otherwise Qt composes the window
        #: after every other waiting event, and the next result's render can replace a frame never shown.
        self._present = present
        #: How a new result's render is scheduled. The window passes "after the pending events" (a zero-delay Qt
        #: timer), so mouse moves that queued up meanwhile reach the engine first and its next computation
        #: overlaps this render; without it the render runs at once.
        self._defer = defer
        self._render_pending = False
        self.state = state
        self.interactive = interactive
        self.clock = FrameClock()
        self._mesh_id: int | None = None
        self._grid_id: int | None = None
        self._surface: pv.PolyData | None = None
        #: The triangles of the mesh the surface was built from (an animation's deformer keeps them).
        self._surface_faces: NDArray[np.int64] | None = None
        self._surface_actor: Any = None
        self._surface_outward = False
        self._slice_key: tuple[Any, ...] | None = None
        self._slice_actors: list[Any] = []
        self._slice_data: list[pv.UnstructuredGrid] = []
        #: The voxel index along its axis of each slice shown.
        self._slice_indices: list[int] = []
        self._plane_widgets: list[Any] = []
        self._light_widget: Any = None
        self._light_line: pv.PolyData | None = None
        #: The front's contour source, for (result, channel, subsample); rebuilt only when one of them changes.
        self._front_image: tuple[SceneResult, int, int, pv.ImageData] | None = None
        self._front_key: tuple[Any, ...] | None = None
        self._front_actor: Any = None
        self._front_surface: pv.PolyData | None = None
        self._camera_set = False
        self._last_render = 0.0
        self._last_status = 0.0
        self._prepare_ms = 0.0
        plotter.set_background(BACKGROUND)
        if interactive:
            # Smooth edges when still; switched off while the light is dragged (FXAA costs ~30 ms a frame on llvmpipe).
            plotter.enable_anti_aliasing("fxaa")
        state.result_changed.connect(self._on_result)
        state.path_changed.connect(self._on_path)
        state.settings_changed.connect(self._on_settings)
        view = state.view.events
        view.exposure.connect(self._recolour)
        view.reflection.connect(self._recolour)
        view.show_surface.connect(self._on_surface_visibility)
        view.surface_opacity.connect(self._on_surface_visibility)
        for name in ("show_slices", "slice_field", "slice_channel", "slice_handles"):
            getattr(view, name).connect(self._on_slice_style)
        view.slice_position.connect(self._on_slice_position)
        view.show_seeds.connect(lambda _: self._update_seeds(render=True))
        view.show_light_widget.connect(self._on_light_widget_visibility)
        front = state.front.events
        front.enabled.connect(self._on_slice_style)  # the slices' "not reached" colour comes and goes with it
        front.depth.connect(self._on_front_depth)
        front.playing.connect(lambda _: self._on_front_depth())  # full detail again when Play stops
        if interactive:
            plotter.enable_point_picking(
                callback=self._on_pick, use_picker=True, show_message=False, show_point=False,
                left_clicking=False, picker="cell", tolerance=0.005,
            )
            plotter.add_key_event("p", self._pick_under_mouse)

    # -- results -------------------------------------------------------------------------------------------------
    def _on_result(self, result: SceneResult | None) -> None:
        if result is None:
            return
        start = time.perf_counter()
        if id(result.mesh) != self._mesh_id:
            if self._surface is not None and result.mesh.faces is self._surface_faces:
                self._move_surface(result)  # an animation frame of a deformer: the same triangles, moved
            else:
                self._build_surface(result)
        else:
            self._recolour(render=False)
        self._update_slices(result)
        self._update_front(result)
        self._update_seeds(render=False)
        self._update_light(result)
        if not self._camera_set:
            self.reset_camera()
            self._camera_set = True
        self._prepare_ms = (time.perf_counter() - start) * 1000.0
        if self._defer is None:
            self._draw_result()
        elif not self._render_pending:
            self._render_pending = True
            self._defer(self._draw_result)

    @property
    def render_pending(self) -> bool:
        """True between a new result and its deferred render."""
        return self._render_pending

    def _draw_result(self) -> None:
        self._render_pending = False
        result = self.state.result
        if result is None:
            return
        start = time.perf_counter()
        self._render()
        self.clock.drawn(self._prepare_ms, (time.perf_counter() - start) * 1000.0,
                         float(result.timings_ms.get("total", 0.0)))
        # A new status line repaints the status bar, and on software OpenGL any repaint makes Qt compose the whole
        # window again: while dragging, a few lines a second (the last result after the drag always gets one).
        now = time.perf_counter()
        if not self.state.dragging or now - self._last_status >= STATUS_DRAG_S:
            self._last_status = now
            self.state.status_changed.emit(self.status_text(result))
        if self._present is not None:
            # After the panels that refresh with this result (their zero-delay timers come after this one).
            if self._defer is not None:
                self._defer(self._present)
            else:
                self._present()

    def frame_shown(self) -> None:
        """The view has put a frame on screen (the window connects this to its buffer swaps)."""
        self.clock.swapped()

    def _render(self) -> None:
        self._last_render = time.perf_counter()
        self.plotter.render()

    def status_text(self, result: SceneResult) -> str:
        """fps, per-stage timings and sizes, for the status bar."""
        stages = " ".join(
            f"{name} {ms:.0f}" for name, ms in result.timings_ms.items() if name != "total"
        ) or "cached"
        rate = self.clock.rate()
        fps = f"{rate:.1f} updates/s" if rate > 0 else "idle"
        return (
            f"{fps} | stages ms: {stages} | compute {result.timings_ms.get('total', 0.0):.0f} ms, "
            f"draw {self.clock.last_draw_ms:.0f} ms | grid {'x'.join(map(str, result.grid.shape))}, "
            f"{result.grid.n_occupied} voxels, {len(result.seeds)} seeds, {result.paths.algorithm}"
        )

    def reset_camera(self) -> None:
        """Frame the object from the front-left, slightly above (z up), looking along +y."""
        result = self.state.result
        if result is None:
            return
        lower, upper = result.mesh.bounds
        centre = (lower + upper) / 2.0
        radius = float(np.linalg.norm(upper - lower)) / 2.0
        distance = radius / np.sin(np.radians(15.0)) * 0.95
        direction = np.array([-0.25, -1.0, 0.22])
        direction /= np.linalg.norm(direction)
        self.plotter.camera_position = [tuple(centre + distance * direction), tuple(centre), (0.0, 0.0, 1.0)]
        self.plotter.camera.view_angle = 30.0
        self.plotter.reset_camera_clipping_range()

    def _build_surface(self, result: SceneResult) -> None:
        self._mesh_id = id(result.mesh)
        self._surface_faces = result.mesh.faces
        self._surface = layers.surface_polydata(result.mesh)
        # The core hands over closed meshes oriented outwards (positive signed volume); see _apply_surface_style.
        self._surface_outward = result.mesh.volume() > 0.0
        self._surface.point_data["colour"] = layers.surface_colours(
            result, self._surface, exposure=self.state.view.exposure, reflection=self.state.view.reflection
        )
        if self._surface_actor is not None:
            self.plotter.remove_actor(self._surface_actor, render=False)
        # The colours already are the method's radiance, so VTK's own lighting is switched off.
        self._surface_actor = self.plotter.add_mesh(
            self._surface, scalars="colour", rgb=True, lighting=False, name="surface", render=False,
            reset_camera=False, pickable=True,
        )
        self._apply_surface_style()
        if self._camera_set:
            self.plotter.reset_camera_clipping_range()

    def _move_surface(self, result: SceneResult) -> None:
        """A new mesh with the triangles of the one shown (a deformer moves its vertices): move the display
        vertices in place instead of building the surface again. Decimating a 56k-triangle bunny for display
        costs 100 to 300 ms, every frame of a twist; the display vertices are original ones, so they move exactly.
        A mesh with other triangles (the blobs, a sequence's next file) gets a new surface."""
        assert self._surface is not None
        self._mesh_id = id(result.mesh)
        index = np.asarray(self._surface.point_data["vertex_index"])
        self._surface.points[:] = result.mesh.vertices[index]
        self._surface.point_data["Normals"][:] = result.mesh.vertex_normals()[index]
        self._surface.GetPoints().Modified()
        self._recolour(render=False)
        if self._camera_set:
            self.plotter.reset_camera_clipping_range()

    def _recolour(self, *_: Any, render: bool = True) -> None:
        result = self.state.result
        if result is None or self._surface is None:
            return
        colours = layers.surface_colours(
            result, self._surface, exposure=self.state.view.exposure, reflection=self.state.view.reflection
        )
        self._surface.point_data["colour"][:] = colours
        self._surface.point_data["colour"].Modified()
        self._surface.Modified()
        if render:
            self.plotter.render()

    def surface_colours(self) -> NDArray[np.uint8] | None:
        """The colours the surface shows now, ``(n, 3)`` uint8 (for tests and exports)."""
        return None if self._surface is None else np.asarray(self._surface.point_data["colour"])

    def _on_surface_visibility(self, *_: Any) -> None:
        if self._surface_actor is not None:
            self._apply_surface_style()
            self.plotter.render()

    def _apply_surface_style(self) -> None:
        view = self.state.view
        self._surface_actor.SetVisibility(bool(view.show_surface))
        self._surface_actor.prop.opacity = float(view.surface_opacity)
        # An opaque closed surface hides its back faces behind its front ones: not drawing them changes no pixel
        # and halves what software OpenGL rasterises (about 10 ms a frame in a 1280 x 800 window). Seen through, the
        # far side shows, so every face is drawn.
        cull = view.surface_opacity >= 1.0 and self._surface_outward
        self._surface_actor.prop.culling = "back" if cull else "none"
        # Through a see-through surface a click means the slice behind it, so only an opaque surface is picked.
        self._surface_actor.SetPickable(not (view.show_slices and view.surface_opacity < 1.0))

    # -- slices --------------------------------------------------------------------------------------------------
    def _on_slice_style(self, *_: Any) -> None:
        self._slice_key = None
        if self._surface_actor is not None:
            self._apply_surface_style()
        if self.state.result is not None:
            self._update_slices(self.state.result)
            self._update_front(self.state.result)
            self.plotter.render()

    def _on_slice_position(self, *_: Any) -> None:
        result = self.state.result
        if result is None or not self._slice_data:
            return
        self._update_slices(result)
        self.plotter.render()

    def slice_datasets(self) -> list[pv.UnstructuredGrid]:
        """The three slice planes shown now (empty when slices are hidden)."""
        return list(self._slice_data)

    def _update_slices(self, result: SceneResult) -> None:
        """Show the slices of the result: actors made once per grid and field, their values refilled in place.

        A new result of the same grid (a light move) refills the ``field`` of the three cross-sections kept from
        the previous one; a slice moved to another index gets new cells. The colour range is the whole field's.
        """
        view = self.state.view
        if not view.show_slices:
            self._clear_slices()
            return
        name, channel = view.slice_field, int(view.slice_channel)
        # The colours keep the whole field's range, so a voxel keeps its colour as the front passes it.
        clim = layers.result_field_range(result, name, channel)
        front = self.state.front
        indices = [layers.slice_index(result, axis, view.slice_position[axis]) for axis in range(3)]
        key = (id(result.grid), name, channel, view.slice_handles, front.enabled)
        style = layers.FIELD_STYLES[name]
        if key != self._slice_key:
            self._clear_slices()
            self._slice_key = key
            title = f"{style.title} ({CHANNEL_NAMES[channel]})"
            # NaN is outside the object or unreached: invisible, or grey "not reached yet" while the front shows.
            nan = {"nan_color": NOT_REACHED_COLOUR, "nan_opacity": NOT_REACHED_OPACITY} if front.enabled else {
                "nan_opacity": 0.0}
            for axis in range(3):
                data = layers.slice_cells(result, axis, indices[axis])
                self._fill_slice(result, data, axis, indices[axis])
                actor = self.plotter.add_mesh(
                    data, scalars="field", cmap=style.cmap, log_scale=style.log_scale, clim=clim, **nan,
                    name=f"slice-{axis}", render=False, reset_camera=False, pickable=True, lighting=False,
                    scalar_bar_args={"title": title, "vertical": False, "position_x": 0.25, "position_y": 0.03,
                                     "height": 0.06, "width": 0.5, "title_font_size": 14, "label_font_size": 12,
                                     "fmt": "%.3g", "color": "white"},
                    show_scalar_bar=axis == 0,
                )
                self._slice_actors.append(actor)
                self._slice_data.append(actor.mapper.dataset)  # what the actor draws, refilled in place later
                self._slice_indices.append(indices[axis])
            if self.interactive and view.slice_handles:
                self._add_plane_widgets(result)
            return
        for axis in range(3):
            mapper = self._slice_actors[axis].mapper
            if indices[axis] != self._slice_indices[axis]:
                self._slice_data[axis] = layers.slice_cells(result, axis, indices[axis])
                self._slice_indices[axis] = indices[axis]
                mapper.dataset = self._slice_data[axis]
            self._fill_slice(result, self._slice_data[axis], axis, indices[axis])
            mapper.scalar_range = clim

    def _fill_slice(self, result: SceneResult, cells: pv.UnstructuredGrid, axis: int, index: int) -> None:
        view, front = self.state.view, self.state.front
        plane = layers.field_plane(result, view.slice_field, int(view.slice_channel), axis, index)
        if front.enabled:
            depth = self.state.front_depth_field()
            assert depth is not None
            plane = layers.beyond_front(plane, np.take(depth, index, axis=axis), front.depth)
        layers.set_slice_values(cells, plane)

    def _clear_slices(self) -> None:
        for actor in self._slice_actors:
            self.plotter.remove_actor(actor, render=False)
        if self._slice_actors:
            self.plotter.remove_scalar_bar()
        for widget in self._plane_widgets:
            widget.Off()
        self._plane_widgets.clear()
        self._slice_actors.clear()
        self._slice_data.clear()
        self._slice_indices.clear()
        self._slice_key = None

    def _add_plane_widgets(self, result: SceneResult) -> None:
        grid = result.grid
        lower = grid.origin
        upper = grid.origin + (np.asarray(grid.shape) - 1) * grid.voxel_size
        bounds = (lower[0], upper[0], lower[1], upper[1], lower[2], upper[2])
        for axis, normal in enumerate("xyz"):
            origin = (lower + upper) / 2.0
            origin[axis] = lower[axis] + self.state.view.slice_position[axis] * (upper[axis] - lower[axis])

            def moved(_normal: Any, origin_: Any, axis: int = axis) -> None:
                fraction = float(np.clip((origin_[axis] - lower[axis]) / max(upper[axis] - lower[axis], 1e-9), 0, 1))
                position = list(self.state.view.slice_position)
                position[axis] = round(fraction, 4)
                self.state.view.slice_position = tuple(position)

            widget = self.plotter.add_plane_widget(
                moved, normal=normal, origin=origin, bounds=bounds, factor=1.0, normal_rotation=False,
                outline_translation=False, origin_translation=True, implicit=True, test_callback=False,
                interaction_event="always", outline_opacity=0.0,
            )
            # Faint frames: findable without hiding the slices they move (VTK colours these edges by scalars, so
            # only their opacity can be set).
            widget.GetEdgesProperty().SetOpacity(0.3)
            self._plane_widgets.append(widget)

    # -- shortest-path front -------------------------------------------------------------------------------------
    def front_surface(self) -> pv.PolyData | None:
        """The isosurface D = t shown now (None while the front is off)."""
        return self._front_surface if self._front_actor is not None else None

    def _on_front_depth(self, *_: Any) -> None:
        result = self.state.result
        if result is None:
            return
        if self._slice_data:
            self._update_slices(result)
        self._update_front(result)
        if not self._render_pending:  # a new result's render is on its way and will show this too
            self._render()

    def _update_front(self, result: SceneResult) -> None:
        front = self.state.front
        if not front.enabled:
            self._clear_front()
            return
        channel = self.state.front_channel
        # Play redraws many times a second: on a big grid it contours every second voxel until it stops.
        step = 2 if front.playing and result.grid.occupancy.size > layers.FRONT_SUBSAMPLE_VOXELS else 1
        key = (id(result), channel, step, float(front.depth))
        if key == self._front_key and self._front_actor is not None:
            return
        cached = self._front_image
        if cached is None or cached[0] is not result or cached[1] != channel or cached[2] != step:
            cached = (result, channel, step, layers.front_image(result, channel, subsample=step))
            self._front_image = cached
        surface = layers.front_surface(cached[3], front.depth)
        self._front_key = key
        self._front_surface = surface
        if self._front_actor is None:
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
            self._front_actor = actor
        else:
            self._front_actor.mapper.dataset = surface
        self._front_actor.SetVisibility(surface.n_points > 0)

    def _clear_front(self) -> None:
        if self._front_actor is not None:
            self.plotter.remove_actor(self._front_actor, render=False)
        self._front_actor = None
        self._front_surface = None
        self._front_key = None
        self._front_image = None

    # -- seeds, light and path -----------------------------------------------------------------------------------
    def _update_seeds(self, *, render: bool) -> None:
        result = self.state.result
        if result is None or not self.state.view.show_seeds or len(result.seeds) == 0:
            if "seeds" in self.plotter.actors:
                self.plotter.remove_actor("seeds", render=False)
                if render:
                    self._render_unless_pending()
            return
        points = layers.seed_points(result)
        actor = self.plotter.actors.get("seeds")
        if actor is not None:
            # New seeds at every light move: the actor, its colour map and sphere sprites stay, the points change.
            actor.mapper.dataset = points  # through PyVista, which keeps "factor" the active scalars
        else:
            self.plotter.add_mesh(
                points, scalars="factor", cmap="hot", clim=(0.0, 1.0), point_size=6,
                render_points_as_spheres=True, name="seeds", render=False, reset_camera=False, pickable=False,
                show_scalar_bar=False, lighting=False,
            )
        if render:
            self._render_unless_pending()

    def _light_anchor(self, result: SceneResult) -> tuple[NDArray[np.float64], float]:
        lower, upper = result.mesh.bounds
        return (lower + upper) / 2.0, float(np.linalg.norm(upper - lower))

    def _update_light(self, result: SceneResult) -> None:
        position = self._marker_for(result)
        centre, _ = self._light_anchor(result)
        line = pv.Line(position, centre)
        if self._light_line is None:
            self._light_line = line
            self.plotter.add_mesh(
                self._light_line, color=LIGHT_RAY_COLOUR, line_width=2, name="light-ray",
                render=False, reset_camera=False, pickable=False, lighting=False,
            )
            # Offscreen pictures have no handle, so no ray pointing at it either.
            self.plotter.actors["light-ray"].SetVisibility(self.state.view.show_light_widget and self.interactive)
        else:
            self._light_line.points = line.points
        if not self.interactive:
            return
        if self._light_widget is None:
            self._add_light_widget(result, position)
        elif not self.state.dragging:
            self._light_widget.SetCenter(*position)

    def _marker_for(self, result: SceneResult) -> NDArray[np.float64]:
        light = self.state.settings.light
        centre, diagonal = self._light_anchor(result)
        if light.kind == "point":
            return np.asarray(light.position, dtype=np.float64)
        return centre + light.unit_direction * diagonal * 0.9

    def _add_light_widget(self, result: SceneResult, position: NDArray[np.float64]) -> None:
        _, diagonal = self._light_anchor(result)

        def moved(centre: Any) -> None:
            self.drag_light_to(np.asarray(centre, dtype=np.float64))

        widget = self.plotter.add_sphere_widget(
            moved, center=tuple(position), radius=diagonal * 0.035, color=(1.0, 0.9, 0.4), selected_color=(1.0, 1.0, 1.0),
            test_callback=False, interaction_event="always", theta_resolution=16, phi_resolution=12,
        )
        widget.AddObserver("StartInteractionEvent", lambda *_: self._start_drag())
        widget.AddObserver("EndInteractionEvent", lambda *_: self._end_drag())
        widget.SetEnabled(self.state.view.show_light_widget)
        self._light_widget = widget

    def drag_light_to(self, point: NDArray[np.float64]) -> None:
        """What the light widget does when moved to ``point`` (mm): aim or place the light there."""
        result = self.state.result
        if result is None:
            return
        if self.state.settings.light.kind == "point":
            self.state.update_light(position=tuple(float(c) for c in point))
            return
        centre, _ = self._light_anchor(result)
        offset = point - centre
        if np.linalg.norm(offset) > 1e-9:
            direction = offset / np.linalg.norm(offset)
            self.state.update_light(direction=tuple(float(c) for c in np.round(direction, 6)))

    def _start_drag(self) -> None:
        self.state.dragging = True
        # VTK widgets render the whole window on every mouse move; on a software OpenGL that is as costly as a
        # new result, so during a drag the view is drawn when a result arrives (or at least every
        # DRAG_REDRAW_S while the computation lags), not per mouse event.
        self.plotter.iren.interactor.EnableRenderOff()
        self.plotter.disable_anti_aliasing()

    def _end_drag(self) -> None:
        self.plotter.iren.interactor.EnableRenderOn()
        self.plotter.enable_anti_aliasing("fxaa")
        self.state.dragging = False
        result = self.state.result
        if result is not None and self._light_widget is not None:
            # Put the handle back on its sphere around the object, where the next drag expects it.
            self._light_widget.SetCenter(*self._marker_for(result))

    def _on_settings(self, settings: Any) -> None:
        result = self.state.result
        if result is None or self._light_widget is None:
            return
        if self.state.dragging:
            if time.perf_counter() - self._last_render > DRAG_REDRAW_S:
                self._render()
            return
        self._light_widget.SetCenter(*self._marker_for(result))

    def _on_light_widget_visibility(self, visible: bool) -> None:
        if self._light_widget is not None:
            self._light_widget.SetEnabled(bool(visible))
        if "light-ray" in self.plotter.actors:
            self.plotter.actors["light-ray"].SetVisibility(bool(visible))
        self.plotter.render()

    def _pick_under_mouse(self) -> None:
        """The P key: pick what is under the mouse, as a right-click does."""
        iren = self.plotter.iren
        x, y = iren.get_event_position()
        iren.picker.Pick(x, y, 0, iren.get_poked_renderer(x, y))

    def _on_pick(self, point: Any, picker: Any) -> None:
        if point is None or picker is None or picker.GetActor() is None:
            return
        self.state.pick_point(np.asarray(point, dtype=np.float64))

    def _on_path(self, path: LightPath | None) -> None:
        names = ("path", "path-start", "path-seed")
        if path is None:
            for name in names:
                self.plotter.remove_actor(name, render=False)
            self._render_unless_pending()
            return
        # A picked voxel is traced again at every new result (every step of a light drag): the three actors are
        # made once and then only given the new points.
        datasets = (layers.path_polyline(path.points), pv.PolyData(path.points[:1]), pv.PolyData(path.points[-1:]))
        if all(name in self.plotter.actors for name in names):
            for name, data in zip(names, datasets, strict=True):
                self.plotter.actors[name].mapper.dataset = data
        else:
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
        self._render_unless_pending()

    def _render_unless_pending(self) -> None:
        """Render now, unless a new result's render is already scheduled (it will show this change too)."""
        if not self._render_pending:
            self._render()

    # -- camera for sessions -------------------------------------------------------------------------------------
    def camera_dict(self) -> dict[str, Any]:
        """The camera as plain values (mm, degrees)."""
        camera = self.plotter.camera
        return {
            "position": list(camera.position),
            "focal_point": list(camera.focal_point),
            "view_up": list(camera.up),
            "view_angle": float(camera.view_angle),
        }

    def apply_camera(self, camera: dict[str, Any] | None) -> None:
        """Restore a camera from :meth:`camera_dict` output."""
        if not camera:
            return
        self.plotter.camera_position = [tuple(camera["position"]), tuple(camera["focal_point"]), tuple(camera["view_up"])]
        self.plotter.camera.view_angle = float(camera.get("view_angle", 30.0))
        self.plotter.reset_camera_clipping_range()
        self._camera_set = True
        self.plotter.render()
