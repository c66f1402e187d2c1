"""Observable state of the explorer (the model tier, like napari's ``components``): no Qt, no VTK.

One module per concern: :mod:`~app.state.view` (how the result is shown),
:mod:`~app.state.front` (the shortest-path front), :mod:`~app.state.light_path`
(the picked voxel's path), :mod:`~app.state.light_angles` (the light as
azimuth and elevation), :mod:`~app.state.comparison` (the comparison with
other methods), :mod:`~app.state.probe` (the line probe), :mod:`~app.state.app_state` (the whole state) and
:mod:`~app.state.session` (session files, validated before they are applied).
Every name is importable from ``app.state`` itself.

Examples
--------
>>> from app.state import AppState
>>> state = AppState()
>>> state.view.show_slices = True
>>> state.view.surface_opacity
0.25
>>> state.view.show_slices = False
>>> state.view.surface_opacity
1.0
"""

from __future__ import annotations

from app.state.app_state import AppState, default_settings
from app.state.comparison import (
    PREFERRED_REFERENCE,
    UNDER_TEST,
    ComparisonRequest,
    ComparisonSettings,
    ComparisonState,
    metric_rows,
)
from app.state.front import FRONT_PLAY_S, FrontSettings, finite_max
from app.state.light_angles import angles_from_direction, direction_from_angles
from app.state.light_path import LightPath, light_path, nearest_occupied_voxel
from app.state.probe import ProbeState
from app.state.view import (
    CHANNEL_NAMES,
    COLOUR_MAPS,
    DEFAULT_EXPOSURE,
    SEE_THROUGH_OPACITY,
    SLICE_FIELDS,
    SURFACE_COLOURINGS,
    ViewState,
    validate_view,
    view_values,
)

__all__ = [
    "AppState", "default_settings", "PREFERRED_REFERENCE", "UNDER_TEST", "ComparisonRequest", "ComparisonSettings",
    "ComparisonState", "metric_rows", "FRONT_PLAY_S", "FrontSettings", "finite_max", "angles_from_direction",
    "direction_from_angles", "LightPath", "light_path", "nearest_occupied_voxel", "CHANNEL_NAMES", "COLOUR_MAPS", "DEFAULT_EXPOSURE",
    "SEE_THROUGH_OPACITY", "SLICE_FIELDS", "SURFACE_COLOURINGS", "ViewState", "validate_view", "view_values", "ProbeState",
]
