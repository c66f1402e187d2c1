"""The three axis-aligned slices through the voxel fields, with their drag handles."""

from __future__ import annotations

from typing import Any

import numpy as np
import pyvista as pv

from app.render import layers
from app.render.colour_bars import colour_bar_args, keep_colour_bars_fitted
from app.render.style import NOT_REACHED_COLOUR, NOT_REACHED_OPACITY
from app.state import CHANNEL_NAMES, AppState
from sss_core.result import SceneResult


class SliceVisual:
    """Slices of the chosen field and channel at the view's positions; grey where the front has not arrived."""

    def __init__(self, plotter: Any, state: AppState, *, interactive: bool) -> None:
        self.plotter = plotter
        self.state = state
        self.interactive = interactive
        keep_colour_bars_fitted(plotter)  # the field's bar: title, labels and bar apart at any view size
        self._key: tuple[Any, ...] | None = None
        self._actors: list[Any] = []
        self._data: list[pv.UnstructuredGrid] = []
        #: The voxel index along its axis of each slice shown.
        self._indices: list[int] = []
        self._handles: list[Any] = []

    def datasets(self) -> list[pv.UnstructuredGrid]:
        """The three slice planes shown now (empty when slices are hidden)."""
        return list(self._data)

    @property
    def actors(self) -> list[Any]:
        """The slice actors shown now (for picking)."""
        return list(self._actors)

    def restyle(self) -> None:
        """The field, channel, handles or front changed: the actors are made again at the next update."""
        self._key = None

    def update(self, result: SceneResult) -> None:
        """Show the slices of the result: actors made once per grid and field, their values refilled in place.

        A new result of the same grid (a light move) refills the ``field`` of the three cross-sections kept from
        the previous one; a slice moved to another index gets new cells. The colour range is the whole field's.
        """
        view = self.state.view
        if not view.show_slices:
            self.clear()
            return
        name, channel = view.slice_field, int(view.slice_channel)
        # The colours keep the whole field's range, so a voxel keeps its colour as the front passes it.
        style = layers.FIELD_STYLES[name]
        clim = self.colour_range(result)
        cmap = style.cmap if view.slice_cmap == "auto" else view.slice_cmap
        front = self.state.front
        indices = [layers.slice_index(result, axis, view.slice_position[axis]) for axis in range(3)]
        key = (id(result.grid), name, channel, view.slice_handles, front.enabled, cmap)
        if key != self._key:
            self.clear()
            self._key = key
            title = f"{style.title} ({CHANNEL_NAMES[channel]})"
            # NaN is outside the object or unreached: invisible, or grey "not reached yet" while the front shows.
            nan = {"nan_color": NOT_REACHED_COLOUR, "nan_opacity": NOT_REACHED_OPACITY} if front.enabled else {
                "nan_opacity": 0.0}
            for axis in range(3):
                data = layers.slice_cells(result, axis, indices[axis])
                self._fill(result, data, axis, indices[axis])
                actor = self.plotter.add_mesh(
                    data, scalars="field", cmap=cmap, log_scale=style.log_scale, clim=clim, **nan,
                    name=f"slice-{axis}", render=False, reset_camera=False, pickable=True, lighting=False,
                    scalar_bar_args=colour_bar_args(title, vertical=False),
                    show_scalar_bar=axis == 0,
                )
                self._actors.append(actor)
                self._data.append(actor.mapper.dataset)  # what the actor draws, refilled in place later
                self._indices.append(indices[axis])
            if self.interactive and view.slice_handles:
                self._add_handles(result)
            return
        for axis in range(3):
            mapper = self._actors[axis].mapper
            if indices[axis] != self._indices[axis]:
                self._data[axis] = layers.slice_cells(result, axis, indices[axis])
                self._indices[axis] = indices[axis]
                mapper.dataset = self._data[axis]
            self._fill(result, self._data[axis], axis, indices[axis])
            mapper.scalar_range = clim

    def colour_range(self, result: SceneResult) -> tuple[float, float]:
        """The slices' colour range now (:func:`app.render.slice_fields.slice_colour_range`)."""
        view = self.state.view
        return layers.slice_colour_range(result, view.slice_field, int(view.slice_channel), view.slice_range)

    def _fill(self, result: SceneResult, cells: pv.UnstructuredGrid, axis: int, index: int) -> None:
        view, front = self.state.view, self.state.front
        plane = layers.field_plane(result, view.slice_field, int(view.slice_channel), axis, index)
        if front.enabled:
            depth = self.state.front_depth_field()
            assert depth is not None
            plane = layers.beyond_front(plane, np.take(depth, index, axis=axis), front.depth)
        layers.set_slice_values(cells, plane)

    def clear(self) -> None:
        for actor in self._actors:
            self.plotter.remove_actor(actor, render=False)
        if self._actors:
            self.plotter.remove_scalar_bar()
        for widget in self._handles:
            widget.Off()
        self._handles.clear()
        self._actors.clear()
        self._data.clear()
        self._indices.clear()
        self._key = None

    def _add_handles(self, result: SceneResult) -> None:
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
            self._handles.append(widget)

