"""The render tier of the main view: a thin coordinator of one visual per layer.

Like napari's ``_vispy`` layers, each visual in :mod:`app.render.visuals`
owns its actors (surface, slices, front, seeds, light handle, picked path, probe line);
:class:`SceneRenderer` listens to :class:`app.state.AppState`, hands each new
result to every visual and decides when to render. The only things written
back into the state are what a person does in the 3D view itself (dragging the
light or a slice, picking a point).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np
import pyvista as pv
from numpy.typing import NDArray

from app.render.frame_clock import FrameClock, ShownImage
from app.render.status_line import status_details, status_summary
from app.render.style import BACKGROUND, DRAG_REDRAW_S, STATUS_DRAG_S
from app.render.view_camera import camera_of, initial_camera, put_camera, standard_camera
from app.render.visuals.front import FrontVisual
from app.render.visuals.light_handle import LightHandleVisual
from app.render.visuals.path_density import DensityVisual
from app.render.visuals.picked_path import PathVisual, Picker
from app.render.visuals.probe_line import ProbeLineVisual
from app.render.visuals.seeds import SeedVisual
from app.render.visuals.slices import SliceVisual
from app.render.visuals.surface import SurfaceVisual
from app.state import AppState, LightPath
from sss_core.geometry.camera import Camera
from sss_core.result import SceneResult

#: The hover readout is refreshed at most this often while the mouse moves (s).
HOVER_S = 0.08
#: The right-click pick's observer priority: above VTK's widgets (0.5) and interactor styles (0).
PICK_PRIORITY = 10.0

__all__ = ["BACKGROUND", "DRAG_REDRAW_S", "STATUS_DRAG_S", "FrameClock", "SceneRenderer", "ShownImage"]


class SceneRenderer:
    """Keeps the main view's visuals in step with the state, and renders.

    Parameters
    ----------
    plotter : pyvista.Plotter or pyvistaqt.QtInteractor
    state : AppState
    interactive : bool, default: True
        Add the light handle, slice handles and picking (off for offscreen renders).
    defer : callable, optional
        How a new result's render is scheduled (the window passes "after the pending events").
    present : callable, optional
        Puts a rendered frame on screen (the window passes "process the pending paint now").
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
        self.surface = SurfaceVisual(plotter, state)
        self.slices = SliceVisual(plotter, state, interactive=interactive)
        self.front = FrontVisual(plotter, state)
        self.seeds = SeedVisual(plotter, state)
        self.light = LightHandleVisual(plotter, state, interactive=interactive)
        self.path = PathVisual(plotter, state)
        self.density = DensityVisual(plotter, state, self.path.overlay)
        self.probe_line = ProbeLineVisual(plotter, state)
        self.picker = Picker(plotter, state, slices=lambda: self.slices.actors,
                             surface=lambda: (self.surface.actor, self.surface.see_through))
        self._camera_set = False
        self._last_render = 0.0
        self._last_status = 0.0
        self._last_hover = 0.0
        self._prepare_ms = 0.0
        plotter.set_background(BACKGROUND)
        if interactive:
            # Smooth edges when still; switched off while the light is dragged (FXAA costs ~30 ms a frame on llvmpipe).
            plotter.enable_anti_aliasing("fxaa")
            # Which way is x, y, z, as in ParaView (a small widget in the lower-right corner, not pickable).
            plotter.add_axes(interactive=False, line_width=2, viewport=(0.86, 0.0, 1.0, 0.2))
        state.result_changed.connect(self._on_result)
        state.path_changed.connect(self._on_path)
        state.density_changed.connect(self._on_density)
        state.probe.probe_changed.connect(self._on_probe)
        state.settings_changed.connect(self._on_settings)
        view = state.view.events
        view.exposure.connect(self._recolour)
        view.reflection.connect(self._recolour)
        view.surface_colours.connect(self._recolour)
        view.surface_range.connect(self._recolour)
        view.show_surface.connect(self._on_surface_style)
        view.surface_opacity.connect(self._on_surface_style)
        for name in ("show_slices", "slice_field", "slice_channel", "slice_handles", "slice_cmap", "slice_range"):
            getattr(view, name).connect(self._on_slice_style)
        view.slice_position.connect(self._on_slice_position)
        view.show_seeds.connect(lambda _: self._update_seeds())
        view.show_light_widget.connect(self._on_light_widget_visibility)
        front = state.front.events
        front.enabled.connect(self._on_slice_style)  # the slices' "not reached" colour comes and goes with it
        front.depth.connect(self._on_front_depth)
        front.playing.connect(lambda _: self._on_front_depth())  # full detail again when Play stops
        if interactive:
            # Before the slice handles (VTK plane widgets take the right button wherever their plane lies, which is
            # across the whole object) and the camera: a right-click always picks.
            plotter.iren.interactor.AddObserver("RightButtonPressEvent", lambda *_: self._pick_under_mouse(),
                                                PICK_PRIORITY)
            plotter.add_key_event("p", self._pick_under_mouse)
            # The value under the cursor, a few times a second while the mouse moves with no button held.
            plotter.iren.interactor.AddObserver("MouseMoveEvent", lambda *_: self._hover_under_mouse())
            # The handle stays reachable when the camera turns, zooms or pans and when the view is resized: before
            # each render it is placed again if the light, camera or view size changed (a few dot products if so).
            plotter.renderer.AddObserver("StartEvent", lambda *_: self.light.place())

    # -- what is shown (for tests, exports and the window) ------------------------------------------------------
    def surface_colours(self) -> NDArray[np.uint8] | None:
        """The colours the surface shows now, ``(n, 3)`` uint8 (for tests and exports)."""
        return self.surface.colours()

    def slice_datasets(self) -> list[pv.UnstructuredGrid]:
        """The three slice planes shown now (empty when slices are hidden)."""
        return self.slices.datasets()

    def front_surface(self) -> pv.PolyData | None:
        """The isosurface D = t shown now (None while the front is off)."""
        return self.front.surface()

    @property
    def light_widget(self) -> Any:
        """The light handle's VTK sphere widget (None before the first result, and offscreen)."""
        return self.light.widget

    # The name the window's tests have used for the handle.
    _light_widget = light_widget

    def drag_light_to(self, point: NDArray[np.float64]) -> None:
        """What the light handle does when moved to ``point`` (mm): aim or place the light there."""
        self.light.drag_to(point)

    # -- results -------------------------------------------------------------------------------------------------
    def _on_result(self, result: SceneResult | None) -> None:
        if result is None:
            return
        start = time.perf_counter()
        if self.surface.update(result) and self._camera_set:
            self.plotter.reset_camera_clipping_range()
        self.slices.update(result)
        self.front.update(result)
        self.seeds.update(result)
        if not self._camera_set:
            self.reset_camera(render=False)
        self.light.update(result)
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
        """The status bar's line for a result (:func:`app.render.status_line.status_summary`)."""
        return status_summary(result, self.clock.rate(), preview_of=self.state.preview_of)

    def status_details(self, result: SceneResult) -> str:
        """The figures behind the status line, for its tooltip."""
        return status_details(result, self.clock.last_draw_ms)

    # -- camera --------------------------------------------------------------------------------------------------
    def camera(self) -> Camera:
        """The view's camera (for sessions, the comparison view and movies)."""
        return camera_of(self.plotter)

    def apply_camera(self, camera: Camera | None, *, render: bool = True) -> None:
        """Put a camera on the view (None leaves it as it is); the light handle follows into the new view."""
        if camera is None:
            return
        put_camera(self.plotter, camera)
        self._camera_set = True
        self.light.place()
        if render:
            self._render()

    def reset_camera(self, *, render: bool = True) -> None:
        """Frame the object as the view first does (:func:`app.render.view_camera.initial_camera`)."""
        result = self.state.result
        if result is None:
            return
        lower, upper = result.mesh.bounds
        self.apply_camera(initial_camera(lower, upper), render=render)

    def _hover_under_mouse(self) -> None:
        now = time.perf_counter()
        interactor = self.plotter.iren.interactor
        if (now - self._last_hover < HOVER_S or self.state.dragging or self.state.result is None
                or interactor.GetShiftKey() or self._buttons_down()):
            return
        self._last_hover = now
        x, y = interactor.GetEventPosition()
        self.hover_at(x, y)

    def _buttons_down(self) -> bool:
        style = self.plotter.iren.interactor.GetInteractorStyle()
        return style is not None and getattr(style, "GetState", lambda: 0)() != 0  # rotating, panning, zooming

    def hover_at(self, x: float, y: float) -> None:
        """Say what lies under display position (x, y) (the status bar's readout)."""
        self.state.hover(self.picker.point_at(x, y))

    def view_from(self, name: str, *, render: bool = True) -> None:
        """One of the standard views (:data:`app.render.view_camera.STANDARD_VIEWS`: +x … -z, isometric)."""
        result = self.state.result
        if result is None:
            return
        lower, upper = result.mesh.bounds
        self.apply_camera(standard_camera(lower, upper, name), render=render)

    def set_parallel_projection(self, parallel: bool, *, render: bool = True) -> None:
        """Orthographic (True) or perspective projection, keeping what the view frames."""
        if parallel:
            self.plotter.enable_parallel_projection()
        else:
            self.plotter.disable_parallel_projection()
        if render:
            self._render()

    # -- layers --------------------------------------------------------------------------------------------------
    def _recolour(self, *_: Any) -> None:
        if self.surface.recolour():
            self._render()

    def _on_surface_style(self, *_: Any) -> None:
        if self.surface.apply_style():
            self._render()

    def _on_slice_style(self, *_: Any) -> None:
        self.slices.restyle()
        self.surface.apply_style()
        result = self.state.result
        if result is not None:
            self.slices.update(result)
            self.front.update(result)
            self._render()

    def _on_slice_position(self, *_: Any) -> None:
        result = self.state.result
        if result is None or not self.slices.datasets():
            return
        self.slices.update(result)
        self._render()

    def _on_front_depth(self, *_: Any) -> None:
        result = self.state.result
        if result is None:
            return
        if self.slices.datasets():
            self.slices.update(result)
        self.front.update(result)
        self._render_unless_pending()  # a new result's render is on its way and will show this too

    def _update_seeds(self) -> None:
        if self.seeds.update(self.state.result):
            self._render_unless_pending()

    def _on_settings(self, _settings: Any) -> None:
        if self.light.follow_settings(self._last_render):
            self._render()

    def _on_light_widget_visibility(self, visible: bool) -> None:
        self.light.set_visible(visible)
        self._render()

    def _pick_under_mouse(self) -> None:
        """A right-click or the P key: pick what is under the mouse."""
        x, y = self.plotter.iren.get_event_position()
        self.picker.pick_at(x, y)

    def _on_path(self, path: LightPath | None) -> None:
        self.path.update(path)
        self._render_unless_pending()

    def _on_density(self, density: Any) -> None:
        self.density.update(density)
        self._render_unless_pending()

    def _on_probe(self, probe: Any) -> None:
        self.probe_line.update(probe)
        self._render_unless_pending()

    def _render_unless_pending(self) -> None:
        """Render now, unless a new result's render is already scheduled (it will show this change too)."""
        if not self._render_pending:
            self._render()
