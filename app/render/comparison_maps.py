"""The comparison view's maps: the log2 ratio of a method over the reference, its limits and the tone-map gain."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

#: Diverging map for log2 ratios: blue where a method is darker than the reference, red where brighter.
DIFFERENCE_CMAP = "RdBu_r"


def difference_values(comparison: Any, name: str, *, raw: bool = False) -> tuple[NDArray[np.float64], NDArray[np.float64] | None]:
    """log2 of a method's luminance over the reference's per vertex and per voxel (None without volumes).

    After the method's best scale factors, as
    :func:`sss_core.compare.difference_maps` gives it, or of the raw values (``raw``).
    """
    from sss_core.compare import difference_maps

    return difference_maps(comparison, name, scaled=not raw)


def symmetric_limit(values: NDArray[np.floating], *, quantile: float = 0.9, step: float = 0.25,
                    largest: float = 4.0) -> float:
    """Colour limit ±L for a log ratio: the ``quantile`` of ``|values|`` rounded up to ``step``, at most ``largest``.

    The quantile and the cap keep the few vertices where one method is nearly
    black (ratios of many stops) from washing out the rest of the map.

    Examples
    --------
    >>> import numpy as np
    >>> from app.render.comparison_maps import symmetric_limit
    >>> symmetric_limit(np.array([-0.1, 0.3, 1.0, 1.0, np.nan])), symmetric_limit(np.zeros(3))
    (1.0, 0.25)
    >>> symmetric_limit(np.full(5, -12.0))
    4.0
    """
    finite = np.abs(np.asarray(values, dtype=np.float64))
    finite = finite[np.isfinite(finite)]
    if len(finite) == 0:
        return step
    level = float(np.quantile(finite, quantile))
    return float(min(largest, max(step, step * np.ceil(level / step - 1e-9))))


def comparison_gain(reference_radiance: NDArray[np.floating]) -> float:
    """The factor that maps the reference's 99th-percentile vertex luminance to 0.9 (as ``sss compare`` panels do)."""
    from sss_core.analysis.metrics import luminance

    lum = luminance(np.asarray(reference_radiance, dtype=np.float64))
    lum = lum[np.isfinite(lum) & (lum > 0)]
    level = float(np.quantile(lum, 0.99)) if len(lum) else 0.0
    return 0.9 / level if level > 0 else 1.0


def volume_luminance(volume: NDArray[np.floating], occupancy: NDArray[np.bool_]) -> NDArray[np.float64]:
    """Luminance of a ``(nx, ny, nz, 3)`` volume field, NaN outside the object and where it is not positive."""
    from sss_core.analysis.metrics import luminance

    values = np.asarray(luminance(np.asarray(volume, dtype=np.float64)), dtype=np.float64)
    values[~occupancy | ~np.isfinite(values) | (values <= 0)] = np.nan
    return values
