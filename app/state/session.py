"""Session files: the scene settings, the view and the camera, as readable JSON.

A session is read and checked whole (:func:`read_session`, :func:`parse_session`)
before any of it is applied (:func:`apply_session`): a file that is missing, a
folder, not UTF-8, not JSON, or wrong anywhere (a light given as a list, a
camera without a focal point, an exposure as text, a slice channel of 7, an
unknown key, a resolution out of range, a material that does not parse) is one
sentence (:class:`~sss_core.errors.SSSInputError`) and the state stays as it
was. Saving (:func:`write_session`) goes through :mod:`sss_core.atomic`, so a
failed save leaves the old file as it was.

Examples
--------
>>> import json
>>> from app.state import AppState
>>> from app.state.session import parse_session, session_data
>>> state = AppState()
>>> data = json.loads(json.dumps(session_data(state, None)))
>>> parse_session(data).settings == state.settings
True
>>> parse_session({**data, "view": {"exposure": "bright"}})
Traceback (most recent call last):
...
sss_core.errors.SSSInputError: The view's exposure must be a number from -20 to 40; got 'bright'.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from app.state.app_state import AppState
from app.state.layout import layout_values, validate_layout
from app.state.view import validate_view, view_values
from sss_core.atomic import write_text
from sss_core.errors import SSSInputError
from sss_core.geometry.camera import Camera
from sss_core.geometry.models import BUILTIN_MODELS, LARGE_MODELS
from sss_core.settings import SceneSettings

SESSION_FORMAT = "sss-explorer-session"
SESSION_VERSION = 1
SESSION_KEYS = ("format", "version", "settings", "view", "camera", "layout")
#: Session files are small (a few kB); anything much larger is not one, and is not read into memory.
MAX_SESSION_BYTES = 1 << 20


@dataclass(frozen=True)
class Session:
    """A checked session: everything in it is valid and ready to apply.

    Parameters
    ----------
    settings : SceneSettings
    view : dict
        View values (some or all of :class:`~app.state.view.ViewState`'s fields), already checked.
    camera : Camera or None
    layout : dict
        Layout values (the side panel's section, folded), already checked.
    """

    settings: SceneSettings
    view: dict[str, Any] = field(default_factory=dict)
    camera: Camera | None = None
    #: The side panel's section and folding (:mod:`app.state.layout`), already checked.
    layout: dict[str, Any] = field(default_factory=dict)


def session_data(state: AppState, camera: Camera | None) -> dict[str, Any]:
    """A JSON-ready description of the session: scene settings, view and camera."""
    return {
        "format": SESSION_FORMAT,
        "version": SESSION_VERSION,
        "settings": state.settings.to_dict(),
        "view": view_values(state.view),
        "camera": None if camera is None else camera.to_dict(),
        "layout": layout_values(state.layout),
    }


def write_session(path: str | os.PathLike[str], state: AppState, camera: Camera | None) -> Path:
    """Save the session atomically: a failure is one sentence and leaves any earlier file at ``path`` as it was."""
    return write_text(path, json.dumps(session_data(state, camera), indent=2) + "\n")


def read_session(path: str | os.PathLike[str]) -> Session:
    """Read and check a session file; every problem is one sentence naming the file. Nothing is applied here."""
    path = Path(path)
    try:
        if path.is_dir():
            raise SSSInputError(f"'{path}' is a folder, not a session file; choose a .json file saved by the explorer.")
        if not path.exists():
            raise SSSInputError(f"The session file '{path}' does not exist; check the name or save a session first.")
        if path.stat().st_size > MAX_SESSION_BYTES:
            raise SSSInputError(f"'{path}' is too large to be a session file (over {MAX_SESSION_BYTES >> 20} MB).")
        raw = path.read_bytes()
    except OSError as error:
        raise SSSInputError(f"The session file '{path}' could not be read ({error.strerror or error}).") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as error:
        raise SSSInputError(f"The session file '{path}' could not be read: it is not UTF-8 text (byte "
                            f"{error.start}); choose a .json file saved by the explorer.") from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as error:
        raise SSSInputError(f"The session file '{path}' could not be read: it is not JSON ({error.msg} at line "
                            f"{error.lineno}, column {error.colno}).") from None
    except RecursionError:
        raise SSSInputError(f"The session file '{path}' could not be read: it nests too deeply to be JSON "
                            "saved by the explorer.") from None
    try:
        return parse_session(data)
    except SSSInputError as error:
        raise SSSInputError(f"The session file '{path}' is not usable: {error}") from None


def parse_session(data: object) -> Session:
    """Check session data (from JSON) whole; returns a :class:`Session` or raises one sentence.

    ``view``, ``camera`` and ``layout`` may be absent (the view and layout stay, the camera is not moved).
    """
    if not isinstance(data, Mapping) or data.get("format") != SESSION_FORMAT:
        raise SSSInputError("The file is not an SSS Explorer session; save one with File > Save session.")
    unknown = sorted(str(key) for key in data if key not in SESSION_KEYS)
    if unknown:
        raise SSSInputError(f"Unknown session entries {unknown}; a session holds {', '.join(SESSION_KEYS)}.")
    version = data.get("version", SESSION_VERSION)
    if version != SESSION_VERSION or isinstance(version, bool):
        raise SSSInputError(f"Session format version {version!r} is not supported; this explorer reads version "
                            f"{SESSION_VERSION}.")
    settings = validate_settings(data.get("settings", {}))
    view = validate_view(data.get("view") or {})
    camera_data = data.get("camera")
    camera = None if camera_data is None else Camera.from_dict(camera_data, what="session's camera")
    layout = validate_layout(data.get("layout") or {})
    return Session(settings, view, camera, layout)


def apply_session(state: AppState, session: Session) -> None:
    """Put a checked session into the state (settings first, then the view); it cannot fail half-way."""
    state.settings = session.settings
    # The opacity last: showing slices turns an opaque surface see-through, and the file's opacity is what was saved.
    for name, value in sorted(session.view.items(), key=lambda item: item[0] == "surface_opacity"):
        setattr(state.view, name, value)
    for name, value in session.layout.items():
        setattr(state.layout, name, value)


# -- the scene settings of a session -------------------------------------------------------------------------------
def validate_settings(data: object) -> SceneSettings:
    """Scene settings from a session's ``settings`` table, each value checked; raises one sentence.

    The values are checked against the settings' own declarations
    (:meth:`SceneSettings.from_dict <sss_core.settings.SceneSettings.from_dict>`: the same defaults, ranges and
    choices as the ``sss`` command and the window); missing ones take the defaults. A session adds one check of its
    own: its model must still exist.

    Examples
    --------
    >>> from app.state.session import validate_settings
    >>> validate_settings({"model": "sphere", "resolution": 24}).resolution
    24
    >>> validate_settings({"resolution": 4096})
    Traceback (most recent call last):
    ...
    sss_core.errors.SSSInputError: The setting resolution must be a whole number from 8 to 512; got 4096.
    """
    if not isinstance(data, Mapping):
        raise SSSInputError(f"The session's settings must be a table of scene settings; got {type(data).__name__}.")
    settings = SceneSettings.from_dict(data)
    model = settings.model
    if model not in BUILTIN_MODELS + LARGE_MODELS and not Path(model).is_file():
        raise SSSInputError(f"The session's model '{model}' is neither a built-in model ({', '.join(BUILTIN_MODELS)})"
                            " nor an existing mesh file; put the mesh back or edit the session's model.")
    return settings
