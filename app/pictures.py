"""The picture files the app writes (the window's screenshots, the headless picture): which names are usable."""

from __future__ import annotations

import os
from pathlib import Path

from sss_core.errors import SSSInputError

#: The formats a PyVista screenshot can be written in, chosen by the file's suffix.
PICTURE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff")


def picture_path(path: str | os.PathLike[str]) -> Path:
    """``path`` as a :class:`~pathlib.Path` when its suffix names a picture format; else one sentence.

    Examples
    --------
    >>> from app.pictures import picture_path
    >>> picture_path("out/bunny.png").name
    'bunny.png'
    >>> picture_path("out/bunny.gif")
    Traceback (most recent call last):
    ...
    sss_core.errors.SSSInputError: The picture 'out/bunny.gif' must end in .png, .jpg, .jpeg, .bmp, .tif or .tiff; ...
    """
    path = Path(path)
    if path.suffix.lower() not in PICTURE_SUFFIXES:
        listed = ", ".join(PICTURE_SUFFIXES[:-1]) + f" or {PICTURE_SUFFIXES[-1]}"
        raise SSSInputError(f"The picture '{path}' must end in {listed}; give a name such as '{path.stem or 'view'}.png'.")
    return path
