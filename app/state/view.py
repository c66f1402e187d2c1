"""How the result is shown: the view's settings, validated once for the panels and for session files.

Nothing here changes what is computed (``drag_preview`` only chooses what is
shown while the light is dragged: the result after the drag is the same). :func:`validate_view` is the one place
that says what a view value may be; a session file's ``view`` table goes
through it before any of it is applied.

Examples
--------
>>> from app.state.view import ViewState, validate_view
>>> view = ViewState()
>>> validate_view({"exposure": 1, "slice_position": [0, 0.5, 1]})
{'exposure': 1.0, 'slice_position': (0.0, 0.5, 1.0)}
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from psygnal import evented

from sss_core.errors import SSSInputError
from sss_core.scenes.defaults import EXPOSURE_STOPS

#: The fields a slice can show, in menu order, with the label people read.
SLICE_FIELDS: dict[str, str] = {
    "optical_depth": "Optical depth D (path length)",
    "radiance": "Radiance L = I exp(-D)",
    "seed_irradiance": "Seed irradiance E_s",
    "kappa": "Attenuation coefficient kappa (1/mm)",
}
CHANNEL_NAMES = ("red", "green", "blue")
#: The slices' colour maps: ``auto`` is each field's own (:data:`app.render.slice_fields.FIELD_STYLES`); the rest
#: are matplotlib's perceptually uniform maps, grey, and a diverging one.
COLOUR_MAPS = ("auto", "viridis", "cividis", "magma", "inferno", "plasma", "turbo", "gray", "coolwarm")
#: How the surface is coloured: ``radiance`` is true colour (tone mapped by the exposure); a colour map's name colours
#: its luminance on a log scale.
SURFACE_COLOURINGS = ("radiance", *COLOUR_MAPS[1:])
#: The exposure the view opens with, in stops: the core's default (:data:`sss_core.scenes.defaults.EXPOSURE_STOPS`).
DEFAULT_EXPOSURE = EXPOSURE_STOPS
#: The exposure range the view accepts, in stops (the panel's spin box has the same).
EXPOSURE_RANGE = (-20.0, 40.0)
#: The surface's opacity while something inside it is shown (slices, the front) and the person left it opaque.
SEE_THROUGH_OPACITY = 0.25


@evented
@dataclass
class ViewState:
    """How the result is shown; never changes what is computed."""

    exposure: float = DEFAULT_EXPOSURE
    reflection: float = 0.0
    show_surface: bool = True
    surface_opacity: float = 1.0
    #: ``radiance`` (true colour) or a colour map for the surface's luminance, with its range (None: the data's span).
    surface_colours: str = "radiance"
    surface_range: tuple[float, float] | None = None
    show_slices: bool = False
    slice_handles: bool = True
    slice_field: str = "optical_depth"
    slice_channel: int = 0
    #: Slice positions as fractions (0 to 1) of the grid along x, y and z.
    slice_position: tuple[float, float, float] = (0.5, 0.5, 0.5)
    #: The slices' colour map (``auto``: the field's own) and data range (None: the whole field's span).
    slice_cmap: str = "auto"
    slice_range: tuple[float, float] | None = None
    show_seeds: bool = False
    show_light_widget: bool = True
    path_channel: int = 0
    #: While the light is dragged, show results on a grid half as fine (faster), and the full one when it stops.
    drag_preview: bool = True


def view_values(view: ViewState) -> dict[str, Any]:
    """The view as JSON-ready values (the ``view`` table of a session file).

    Examples
    --------
    >>> from app.state.view import ViewState, view_values
    >>> view_values(ViewState())["slice_position"]
    [0.5, 0.5, 0.5]
    """
    values = {name: getattr(view, name) for name in ViewState.__dataclass_fields__}
    values["slice_position"] = [float(v) for v in values["slice_position"]]
    for name in ("slice_range", "surface_range"):
        chosen = getattr(view, name)
        values[name] = None if chosen is None else [float(v) for v in chosen]
    return values


def _number(name: str, low: float, high: float) -> Callable[[object], float]:
    def check(value: object) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise SSSInputError(f"The view's {name} must be a number from {low:g} to {high:g}; got {value!r}.")
        if not low <= value <= high:
            raise SSSInputError(f"The view's {name} must be from {low:g} to {high:g}; got {value!r}.")
        return float(value)

    return check


def _flag(name: str) -> Callable[[object], bool]:
    def check(value: object) -> bool:
        if not isinstance(value, bool):
            raise SSSInputError(f"The view's {name} must be true or false; got {value!r}.")
        return value

    return check


def _channel(name: str) -> Callable[[object], int]:
    def check(value: object) -> int:
        if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value < len(CHANNEL_NAMES):
            raise SSSInputError(f"The view's {name} must be 0, 1 or 2 (red, green, blue); got {value!r}.")
        return value

    return check


def _slice_field(value: object) -> str:
    if not isinstance(value, str) or value not in SLICE_FIELDS:
        raise SSSInputError(f"The view's slice_field must be one of {', '.join(SLICE_FIELDS)}; got {value!r}.")
    return value


def _slice_position(value: object) -> tuple[float, float, float]:
    if not isinstance(value, (list, tuple)) or len(value) != 3:
        raise SSSInputError(f"The view's slice_position must be three fractions from 0 to 1; got {value!r}.")
    fraction = _number("slice_position", 0.0, 1.0)
    x, y, z = (fraction(v) for v in value)
    return (x, y, z)


def _choice(name: str, choices: tuple[str, ...]) -> Callable[[object], str]:
    def check(value: object) -> str:
        if not isinstance(value, str) or value not in choices:
            raise SSSInputError(f"The view's {name} must be one of {', '.join(choices)}; got {value!r}.")
        return value

    return check


def _value_range(name: str, *, positive: bool = False) -> Callable[[object], tuple[float, float] | None]:
    def check(value: object) -> tuple[float, float] | None:
        if value is None:
            return None
        kind = "positive" if positive else "finite"
        message = (f"The view's {name} must be null (automatic) or two {kind} numbers, low before high; "
                   f"got {value!r}.")
        if not isinstance(value, (list, tuple)) or len(value) != 2:
            raise SSSInputError(message)
        low, high = value
        if any(isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) for v in (low, high)):
            raise SSSInputError(message)
        if not low < high or (positive and low <= 0):
            raise SSSInputError(message)
        return (float(low), float(high))

    return check


#: One check per view field: each takes the raw value and returns the value to set, or raises one sentence.
VIEW_CHECKS: dict[str, Callable[[object], Any]] = {
    "exposure": _number("exposure", *EXPOSURE_RANGE),
    "reflection": _number("reflection", 0.0, 1.0),
    "show_surface": _flag("show_surface"),
    "surface_opacity": _number("surface_opacity", 0.0, 1.0),
    "show_slices": _flag("show_slices"),
    "slice_handles": _flag("slice_handles"),
    "slice_field": _slice_field,
    "slice_channel": _channel("slice_channel"),
    "slice_position": _slice_position,
    "slice_cmap": _choice("slice_cmap", COLOUR_MAPS),
    "slice_range": _value_range("slice_range"),
    "surface_colours": _choice("surface_colours", SURFACE_COLOURINGS),
    "surface_range": _value_range("surface_range", positive=True),
    "show_seeds": _flag("show_seeds"),
    "show_light_widget": _flag("show_light_widget"),
    "path_channel": _channel("path_channel"),
    "drag_preview": _flag("drag_preview"),
}
assert set(VIEW_CHECKS) == set(ViewState.__dataclass_fields__), "every view field has its check"


def validate_view(values: object) -> dict[str, Any]:
    """Check a table of view values (some or all fields); returns them ready to set. Raises SSSInputError.

    Examples
    --------
    >>> from app.state.view import validate_view
    >>> validate_view({"slice_channel": 7})
    Traceback (most recent call last):
    ...
    sss_core.errors.SSSInputError: The view's slice_channel must be 0, 1 or 2 (red, green, blue); got 7.
    """
    if not isinstance(values, Mapping):
        raise SSSInputError(f"The view must be a table of view settings; got {type(values).__name__}.")
    unknown = sorted(str(name) for name in values if name not in VIEW_CHECKS)
    if unknown:
        raise SSSInputError(f"Unknown view settings {unknown}; known ones are {sorted(VIEW_CHECKS)}.")
    return {name: VIEW_CHECKS[name](value) for name, value in values.items()}
