"""The window's layout as state: which section of the side panel is open, and whether it is folded.

Kept with the session (a session file's ``layout`` table), so a saved session
opens as it was left. :data:`SECTIONS` is the one list of the side panel's
sections; the window builds its tabs from it.

Examples
--------
>>> from app.state.layout import PanelLayout, validate_layout
>>> validate_layout({"section": "path", "folded": False})
{'section': 'path', 'folded': False}
>>> validate_layout({"section": "settings"})
Traceback (most recent call last):
...
sss_core.errors.SSSInputError: The layout's section must be one of scene, light, view, path, probe, compare, animate; got 'settings'.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from psygnal import evented

from sss_core.errors import SSSInputError

#: The side panel's sections: key and tab title, in tab order.
SECTIONS: dict[str, str] = {
    "scene": "Scene",
    "light": "Light",
    "view": "View & slices",
    "path": "Path",
    "probe": "Probe",
    "compare": "Compare",
    "animate": "Animate",
}


@evented
@dataclass
class PanelLayout:
    """The side panel: the open section and whether the panel is folded to its tabs."""

    section: str = "scene"
    folded: bool = False


def layout_values(layout: PanelLayout) -> dict[str, Any]:
    """The layout as JSON-ready values (the ``layout`` table of a session file)."""
    return {"section": layout.section, "folded": layout.folded}


def validate_layout(values: object) -> dict[str, Any]:
    """Check a table of layout values; returns them ready to set, or raises one sentence."""
    if not isinstance(values, Mapping):
        raise SSSInputError(f"The layout must be a table with section and folded; got {type(values).__name__}.")
    unknown = sorted(str(name) for name in values if name not in ("section", "folded"))
    if unknown:
        raise SSSInputError(f"Unknown layout settings {unknown}; known ones are ['folded', 'section'].")
    checked: dict[str, Any] = {}
    if "section" in values:
        if values["section"] not in SECTIONS:
            raise SSSInputError(f"The layout's section must be one of {', '.join(SECTIONS)}; "
                                f"got {values['section']!r}.")
        checked["section"] = values["section"]
    if "folded" in values:
        if not isinstance(values["folded"], bool):
            raise SSSInputError(f"The layout's folded must be true or false; got {values['folded']!r}.")
        checked["folded"] = values["folded"]
    return checked
