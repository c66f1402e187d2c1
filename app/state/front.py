"""The shortest-path front's settings: a threshold t on the slice channel's D, and Play."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from psygnal import evented

#: Seconds Play takes to sweep the front from t = 0 to the largest finite D.
FRONT_PLAY_S = 5.0


@evented
@dataclass
class FrontSettings:
    """The shortest-path front: the voxels the solve had settled when its queue reached optical depth ``depth``.

    The front uses the slice channel's D; ``depth`` is in that channel's optical-depth units. It is a view of the
    finished solve (Dijkstra settles voxels in order of D, so ``D <= t`` is the settled set at t), so it is never
    saved in a session and changing it computes nothing.
    """

    enabled: bool = False
    #: The threshold t, from 0 to the largest finite D of the current result (:meth:`AppState.front_limit`).
    depth: float = 0.0
    #: True while Play sweeps t towards the largest D.
    playing: bool = False


def finite_max(values: NDArray[np.floating]) -> float:
    """The largest finite value of an array, 0 when it has none.

    Examples
    --------
    >>> import numpy as np
    >>> from app.state.front import finite_max
    >>> finite_max(np.array([0.5, np.inf, 2.0])), finite_max(np.full(3, np.inf))
    (2.0, 0.0)
    """
    finite = values[np.isfinite(values)]
    return float(finite.max()) if finite.size else 0.0
