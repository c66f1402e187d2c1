"""The render tier of the comparison: a method and the reference side by side, or their difference.

A plotter with two subplots (``shape=(1, 2)``) and one shared camera: on the
left the shown method, on the right the reference. With the difference on, the
left surface (and its slices, where both methods have a volume field) is
coloured by log2 of the method's luminance over the reference's, on a
diverging map with symmetric limits. It listens to
:class:`app.state.ComparisonState` and the view's slice settings; it writes
nothing back.

Each half is narrower than the main view, and a colour bar takes the right
edge of a half: before every render the shared camera is fitted to the part
of a half the bars leave free (:meth:`ComparisonRenderer.fit_view`), so both
objects are whole in their halves and clear of the bars, whatever the
window's size.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pyvista as pv
from numpy.typing import NDArray

from app.render import layers
from app.render.colour_bars import colour_bar_args, keep_colour_bars_fitted, reserved_width
from app.render.style import BACKGROUND
from app.render.view_camera import initial_camera, put_camera
from app.state import AppState
from sss_core.geometry.camera import Camera
from sss_core.shading.radiance import tone_map

TEXT_COLOUR = "white"
#: Surface opacity while slices show: enough of the outline to place them, without hiding them.
SEE_THROUGH = 0.3


class ComparisonRenderer:
    """Keeps a two-subplot plotter in step with the comparison state.

    Parameters
    ----------
    plotter : pyvista.Plotter or pyvistaqt.QtInteractor
        With ``shape=(1, 2)``.
    state : AppState
    """

    def __init__(self, plotter: Any, state: AppState) -> None:
        self.plotter = plotter
        self.state = state
        self.comparison = state.comparison
        plotter.set_background(BACKGROUND)
        plotter.link_views()
        keep_colour_bars_fitted(plotter)
        #: The view angle (degrees) across the shorter side of the free part of a half (see fit_view).
        self.view_angle = float(initial_camera(np.zeros(3), np.ones(3)).view_angle)
        for renderer in plotter.renderers:
            # After the colour bars' own fit (observers run in the order they were added): their width is known.
            renderer.AddObserver("StartEvent", lambda caller, _event: self.fit_view(caller))
        #: The log2 ratio shown on the left surface per display vertex (None when the difference is off).
        self.shown_difference: NDArray[np.float64] | None = None
        #: Its colour limit ±L.
        self.difference_limit: float | None = None
        self._surfaces: list[pv.PolyData] = []
        self._slices: list[pv.UnstructuredGrid] = []
        self._camera_set = False
        self._base: tuple[Any, pv.PolyData] | None = None
        self.comparison.comparison_changed.connect(lambda _: self.update())
        events = self.comparison.settings.events
        for name in ("shown", "show_difference", "raw_difference", "show_slices"):
            getattr(events, name).connect(lambda *_: self.update())
        view = self.state.view.events
        view.slice_position.connect(lambda *_: self.update() if self.comparison.settings.show_slices else None)

    # -- what is shown -------------------------------------------------------------------------------------------
    def surfaces(self) -> list[pv.PolyData]:
        """The left (method) and right (reference) surfaces shown now."""
        return list(self._surfaces)

    def slice_datasets(self) -> list[pv.UnstructuredGrid]:
        """The slices shown now, left ones first (empty when slices are off or there is no volume field)."""
        return list(self._slices)

    def update(self) -> None:
        """Rebuild both subplots from the state (a handful of actors on a small mesh: cheap and always right)."""
        plotter = self.plotter
        plotter.clear_actors()
        plotter.scalar_bars.clear()
        self._surfaces, self._slices = [], []
        self.shown_difference, self.difference_limit = None, None
        comparison = self.comparison.comparison
        settings = self.comparison.settings
        if comparison is None or settings.shown not in comparison.results:
            plotter.render()
            return
        name, reference = settings.shown, comparison.reference
        method, ref = comparison.results[name], comparison.results[reference]
        scene = comparison.scene
        scale = 1.0 if settings.raw_difference or method.metrics is None else float(method.metrics["scale"])
        gain = layers.comparison_gain(ref.estimate.vertex_radiance)
        surface_diff, volume_diff = (None, None)
        if settings.show_difference:
            surface_diff, volume_diff = layers.difference_values(comparison, name, raw=settings.raw_difference)
            limit = layers.symmetric_limit(surface_diff)
            self.difference_limit = limit
        slices_on = bool(settings.show_slices)
        reference_volume = None
        reference_range = None
        if slices_on and ref.estimate.volume_radiance is not None:
            reference_volume = layers.volume_luminance(ref.estimate.volume_radiance * gain, scene.grid.occupancy)
            reference_range = _log_range(reference_volume)
        opacity = SEE_THROUGH if slices_on else 1.0

        # Left: the method, as radiance or as its difference from the reference.
        plotter.subplot(0, 0)
        left = self._display_surface(scene.mesh)
        index = np.asarray(left.point_data["vertex_index"])
        scale_text = "" if method.metrics is None else (
            "unscaled" if settings.raw_difference else f"× {method.metrics['scale']:.3g}")
        if surface_diff is not None:
            assert self.difference_limit is not None
            left.point_data["log2 ratio"] = surface_diff[index]
            self.shown_difference = np.asarray(left.point_data["log2 ratio"])
            plotter.add_mesh(
                left, scalars="log2 ratio", cmap=layers.DIFFERENCE_CMAP, clim=(-self.difference_limit, self.difference_limit),
                lighting=False, name="method-surface", render=False, reset_camera=False, opacity=opacity,
                scalar_bar_args=colour_bar_args("log2 ratio", vertical=True, fmt="%.2g", color=TEXT_COLOUR),
            )
            title = f"{name} {scale_text} vs {reference}: log2 ratio"
        else:
            left.point_data["colour"] = tone_map(method.estimate.vertex_radiance[index] * scale * gain)
            plotter.add_mesh(left, scalars="colour", rgb=True, lighting=False, name="method-surface", render=False,
                             reset_camera=False, opacity=opacity)
            title = f"{name} {scale_text}"
        plotter.add_text(title, position="upper_left", font_size=9, color=TEXT_COLOUR, name="method-title")
        self._surfaces.append(left)
        if slices_on:
            if volume_diff is not None:
                self._add_slices(scene, volume_diff, "log2 ratio", cmap=layers.DIFFERENCE_CMAP,
                                 clim=(-self.difference_limit, self.difference_limit), log_scale=False, bar=None)
            elif surface_diff is None and method.estimate.volume_radiance is not None:
                values = layers.volume_luminance(method.estimate.volume_radiance * scale * gain, scene.grid.occupancy)
                # The reference's range on both sides, so equal colours mean equal luminance.
                self._add_slices(scene, values, "radiance", cmap="inferno", clim=reference_range or _log_range(values),
                                 log_scale=True, bar=None)

        # Right: the reference, tone mapped the same way.
        plotter.subplot(0, 1)
        right = self._display_surface(scene.mesh)
        right.point_data["colour"] = tone_map(ref.estimate.vertex_radiance[right.point_data["vertex_index"]] * gain)
        plotter.add_mesh(right, scalars="colour", rgb=True, lighting=False, name="reference-surface", render=False,
                         reset_camera=False, opacity=opacity)
        plotter.add_text(f"{reference} (reference)", position="upper_left", font_size=9, color=TEXT_COLOUR,
                         name="reference-title")
        self._surfaces.append(right)
        if reference_volume is not None and reference_range is not None:
            self._add_slices(scene, reference_volume, "reference radiance", cmap="inferno", clim=reference_range,
                             log_scale=True,
                             bar=colour_bar_args("luminance (log)", vertical=True, fmt="%.2g", color=TEXT_COLOUR))
        plotter.subplot(0, 0)
        if not self._camera_set:
            self.reset_camera()
        plotter.render()

    def _display_surface(self, mesh: Any) -> pv.PolyData:
        # Decimating a large mesh takes a while: once per mesh, then copies that each subplot colours.
        if self._base is None or self._base[0] is not mesh:
            self._base = (mesh, layers.surface_polydata(mesh))
        return self._base[1].copy(deep=True)

    def _add_slices(self, scene: Any, values: NDArray[np.float64], title: str, *, cmap: str,
                    clim: tuple[float, float], log_scale: bool, bar: dict[str, Any] | None) -> None:
        for axis in range(3):
            index = layers.slice_index(scene, axis, self.state.view.slice_position[axis])
            data = layers.slice_dataset(scene, values, axis, index)
            if data.n_cells == 0:
                continue
            self.plotter.add_mesh(
                data, scalars="field", cmap=cmap, clim=clim, log_scale=log_scale, nan_opacity=0.0, lighting=False,
                render=False, reset_camera=False, name=f"{title}-slice-{axis}", show_scalar_bar=bar is not None,
                scalar_bar_args=bar or {},
            )
            self._slices.append(data)

    # -- camera --------------------------------------------------------------------------------------------------
    def reset_camera(self) -> None:
        """Frame the object as the main view does first (:func:`app.render.view_camera.initial_camera`)."""
        comparison = self.comparison.comparison
        if comparison is None:
            return
        lower, upper = comparison.scene.mesh.bounds
        self._put(initial_camera(lower, upper))

    def apply_camera(self, camera: Camera | None) -> None:
        """Look from a camera's direction (the main view's :meth:`app.render.scene.SceneRenderer.camera`, at first)
        with both subplots sharing it, the object framed whole in each half as :meth:`reset_camera` frames it."""
        if camera is None:
            return
        comparison = self.comparison.comparison
        if comparison is not None:
            # The main view's distance suits the main view: the halves get the framing distance, in its direction.
            lower, upper = comparison.scene.mesh.bounds
            framed = initial_camera(lower, upper)
            centre = np.asarray(framed.focal_point)
            distance = float(np.linalg.norm(np.asarray(framed.position) - centre))
            direction = np.asarray(camera.position, float) - np.asarray(camera.focal_point, float)
            length = float(np.linalg.norm(direction))
            if length > 0:
                eye = centre + distance * direction / length
                camera = Camera(tuple(float(v) for v in eye), framed.focal_point, camera.view_up, framed.view_angle)
        self._put(camera)
        self.plotter.render()

    def _put(self, camera: Camera) -> None:
        self.view_angle = float(camera.view_angle)
        put_camera(self.plotter, camera)
        self._camera_set = True

    def fit_view(self, renderer: Any) -> None:
        """Fit the shared camera to a half's free part: left of its colour bars, the view angle across its shorter side.

        The camera's window centre moves the picture's centre to the middle of the free part, and its (vertical)
        view angle grows where the free part is narrower than it is high, so that :attr:`view_angle` spans the
        free part's shorter side, as it spans the main view's height. Run before every render of either half.
        """
        width, height = renderer.GetSize()
        if width < 2 or height < 2:
            return
        reserved = max(reserved_width(other) for other in self.plotter.renderers)  # one camera for both halves
        reserved = min(reserved, width // 2)
        free = width - reserved
        camera = renderer.GetActiveCamera()
        camera.SetUseHorizontalViewAngle(False)
        # VTK shifts the picture by minus the window centre (normalised coordinates, -1 to 1 across): +r/w moves
        # the object's centre r/2 pixels left, to the middle of the free part.
        camera.SetWindowCenter(reserved / width, 0.0)
        half = math.tan(math.radians(self.view_angle) / 2.0)
        if free < height:
            half *= height / free
        angle = math.degrees(2.0 * math.atan(half))
        if abs(camera.GetViewAngle() - angle) > 1e-9:
            camera.SetViewAngle(angle)


def _log_range(values: NDArray[np.float64]) -> tuple[float, float]:
    return layers.field_range(values, "radiance")
