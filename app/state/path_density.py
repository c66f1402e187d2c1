"""The picked voxel's path density (the ``soft`` model): what is drawn around the best path, and its two levels.

:meth:`sss_core.result.SceneResult.path_density` gives, for a picked voxel t
and a temperature T, how many times on average the paths that bring t its
light cross each voxel (1 on the best path and 0 elsewhere at T = 0; wider as
T grows). The window draws it as two translucent isosurfaces around the drawn
best path: the inner one holds the voxels that carry half of all the visits,
the outer one nine tenths, each level capped at 0.5 visits so that at T = 0
(a field of ones on the path) both are the tube around the path's voxels.

Qt-free: the computation runs on a worker (:mod:`app.density`), the result is
put into :class:`~app.state.app_state.AppState` on the GUI thread.

Examples
--------
>>> import numpy as np
>>> from app.state.path_density import density_levels
>>> path = np.zeros(100); path[:10] = 1.0  # T = 0: ones on the best path
>>> density_levels(path)
(0.5,)
>>> spread = np.concatenate([np.full(5, 0.8), np.full(50, 0.05), np.zeros(45)])
>>> density_levels(spread)
(0.5, 0.05)
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from sss_core.result import SceneResult

#: The shares of all the visits the inner and the outer isosurface enclose.
ENCLOSED_SHARES = (0.5, 0.9)
#: No level is above this many visits: at T = 0 the field is 1 on the path, and its 0.5 level is the path's tube.
LEVEL_CAP = 0.5


def density_levels(values: NDArray[np.floating]) -> tuple[float, ...]:
    """The isosurface levels of a density field: those enclosing :data:`ENCLOSED_SHARES` of its sum, capped.

    Returns one level when both coincide (a field of ones on the path at T = 0), none for an empty field.
    """
    flat = np.sort(np.asarray(values, dtype=np.float64).ravel())[::-1]
    flat = flat[flat > 0]
    if flat.size == 0:
        return ()
    cumulative = np.cumsum(flat)
    levels = []
    for share in ENCLOSED_SHARES:
        index = min(int(np.searchsorted(cumulative, share * cumulative[-1])), flat.size - 1)
        levels.append(min(float(flat[index]), LEVEL_CAP))
    return tuple(sorted(set(levels), reverse=True))

def wants_density(result: SceneResult | None, voxel: int | None) -> bool:
    """True when the picked voxel of ``result`` has a path density to draw: a pick and the ``soft`` model."""
    return result is not None and voxel is not None and result.settings.radiance_model == "soft"


@dataclass(frozen=True)
class PathDensity:
    """A computed path density: one channel's field on the result's grid, and where it was computed.

    Parameters
    ----------
    result : SceneResult
        The result it was computed on (its grid places the field in mm).
    voxel : int
        The picked voxel (C-order linear index).
    channel : int
    temperature : float
    values : numpy.ndarray
        ``(nx, ny, nz)`` expected visits per path (0 in empty voxels).
    levels : tuple of float
        The isosurface levels (:func:`density_levels`).
    """

    result: SceneResult = field(compare=False)
    voxel: int
    channel: int
    temperature: float
    values: NDArray[np.float64] = field(compare=False)
    levels: tuple[float, ...]

    def legend(self) -> str:
        """What the drawing is, in words."""
        shares = " and ".join(f"{share:.0%}" for share in ENCLOSED_SHARES[:len(self.levels)])
        return (f"<b>Path density</b> at T = {self.temperature:g}: the translucent surfaces around the path enclose "
                f"the voxels that carry {shares} of the visits of all the paths that bring the picked voxel its "
                f"light (levels {', '.join(f'{level:.2g}' for level in self.levels)} visits per path).")


def compute_density(result: SceneResult, voxel: int, channel: int) -> PathDensity:
    """The path density of ``voxel`` in ``result`` at its own temperature, for one channel (seconds at R = 64)."""
    temperature = float(result.settings.temperature)
    values = np.ascontiguousarray(result.path_density(int(voxel), temperature)[int(channel)])
    return PathDensity(result, int(voxel), int(channel), temperature, values, density_levels(values))


# -- the "one path ↔ all paths" slider: T on a log scale, 0 at its left end ----------------------------------------
#: The slider's first temperature after 0 and its steps per decade up to the declared maximum.
LOWEST_TEMPERATURE, STEPS_PER_DECADE = 0.01, 10


def temperature_steps(maximum: float) -> int:
    """The slider's last position for temperatures up to ``maximum`` (position 0 is T = 0).

    >>> temperature_steps(100.0)
    41
    """
    return 1 + round(STEPS_PER_DECADE * np.log10(maximum / LOWEST_TEMPERATURE))


def temperature_at(position: int, maximum: float) -> float:
    """The temperature at a slider position: 0 at 0, then log-spaced from 0.01 to ``maximum``, two digits.

    >>> [temperature_at(p, 100.0) for p in (0, 1, 6, 11, 16, 21, 41, 99)]
    [0.0, 0.01, 0.032, 0.1, 0.32, 1.0, 100.0, 100.0]
    """
    position = min(max(int(position), 0), temperature_steps(maximum))
    if position == 0:
        return 0.0
    value = LOWEST_TEMPERATURE * 10.0 ** ((position - 1) / STEPS_PER_DECADE)
    return min(float(f"{value:.2g}"), float(maximum))


def temperature_position(temperature: float, maximum: float) -> int:
    """The slider position nearest to a temperature (any T of a session or the command line).

    >>> [temperature_position(t, 100.0) for t in (0.0, 0.001, 0.01, 0.3, 1.0, 100.0)]
    [0, 1, 1, 16, 21, 41]
    """
    if temperature <= 0.0:
        return 0
    steps = temperature_steps(maximum)
    position = 1 + round(STEPS_PER_DECADE * np.log10(max(temperature, LOWEST_TEMPERATURE) / LOWEST_TEMPERATURE))
    return int(min(max(position, 1), steps))
