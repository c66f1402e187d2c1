"""The light's direction as the panel shows it: azimuth and elevation in degrees."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from sss_core.lighting.light import light_direction

#: Unit vector towards the light from azimuth (xy plane, from +x towards +y) and elevation (towards +z), degrees:
#: the core's rule (:func:`sss_core.lighting.light.light_direction`), under the name the panels use.
direction_from_angles = light_direction


def angles_from_direction(direction: tuple[float, float, float] | NDArray[np.floating]) -> tuple[float, float]:
    """The inverse of :func:`sss_core.lighting.light.light_direction`, degrees (azimuth in (-180, 180]).

    Examples
    --------
    >>> from app.state import angles_from_direction
    >>> angles_from_direction((0.0, 0.0, 1.0))
    (0.0, 90.0)
    """
    x, y, z = (float(c) for c in direction)
    length = math.sqrt(x * x + y * y + z * z)
    if length == 0.0:
        raise ValueError("The light direction must be non-zero; got (0, 0, 0).")
    elevation = math.degrees(math.asin(max(-1.0, min(1.0, z / length))))
    azimuth = math.degrees(math.atan2(y, x)) if abs(x) + abs(y) > 1e-12 else 0.0
    return azimuth, elevation
