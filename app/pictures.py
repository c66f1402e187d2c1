"""What the app's pictures may be: the files it writes them to, and their exposure.

Shared by the window (screenshots, the View panel's exposure control) and the
command line (the headless picture, ``--exposure``), which must not import Qt.
"""

from __future__ import annotations

import os
from pathlib import Path

from sss_core.errors import SSSInputError

#: The formats a PyVista screenshot can be written in, chosen by the file's suffix.
PICTURE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff")
#: Exposure in stops, lowest and highest (the image is scaled by 2**exposure).
EXPOSURE_RANGE = (-20.0, 40.0)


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


def checked_exposure(stops: float) -> float:
    """``stops`` when it is a finite exposure within :data:`EXPOSURE_RANGE`; else one sentence.

    Examples
    --------
    >>> from app.pictures import checked_exposure
    >>> checked_exposure(-0.5)
    -0.5
    >>> checked_exposure(float("nan"))
    Traceback (most recent call last):
    ...
    sss_core.errors.SSSInputError: The exposure must be a number of stops from -20 to 40; got nan.
    """
    low, high = EXPOSURE_RANGE
    if not isinstance(stops, (int, float)) or not low <= stops <= high:  # NaN fails both comparisons
        raise SSSInputError(f"The exposure must be a number of stops from {low:g} to {high:g}; got {stops!r}.")
    return float(stops)
