"""The value under the cursor: the fields of the occupied voxel nearest a point of the 3D view.

What ParaView's and napari's status bars do: as the mouse passes over the
surface or a slice, the status bar names the voxel and its optical depth D,
radiance L, attenuation κ and seed irradiance E_s in the three channels, read
from the result's own arrays (the same numbers the exports hold).

Examples
--------
>>> import numpy as np
>>> from sss_core.pipeline import run_scene
>>> from sss_core.settings import SceneSettings
>>> from app.state.readout import readout_at
>>> result = run_scene(SceneSettings(model="sphere", resolution=12, shadow_map_resolution=32))
>>> found = readout_at(result, (0.0, 0.0, 0.0))
>>> found.ijk, bool(np.allclose(found.optical_depth, result.paths.optical_depth[found.ijk]))
((7, 7, 7), True)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from app.state.light_path import nearest_occupied_voxel
from sss_core.result import SceneResult


@dataclass(frozen=True)
class Readout:
    """The fields of one voxel, per channel (red, green, blue)."""

    ijk: tuple[int, int, int]
    centre_mm: tuple[float, float, float]
    optical_depth: tuple[float, float, float]
    radiance: tuple[float, float, float]
    kappa: tuple[float, float, float]
    seed_irradiance: tuple[float, float, float]

    def text(self) -> str:
        """One line for the status bar."""

        def three(values: tuple[float, float, float]) -> str:
            return "/".join(f"{v:.3g}" for v in values)

        seed = three(self.seed_irradiance) if any(v > 0 for v in self.seed_irradiance) else "–"
        i, j, k = self.ijk
        return (f"({i}, {j}, {k})  D {three(self.optical_depth)}  L {three(self.radiance)}  "
                f"κ {three(self.kappa)}  E_s {seed}")


def _channels(values: NDArray[np.floating]) -> tuple[float, float, float]:
    red, green, blue = (float(v) for v in np.asarray(values, dtype=np.float64).reshape(3))
    return (red, green, blue)


def readout_at(result: SceneResult, point: tuple[float, float, float] | NDArray[np.floating]) -> Readout:
    """The fields of the occupied voxel nearest ``point`` (mm)."""
    index = nearest_occupied_voxel(result.grid, point)
    i, j, k = (int(v) for v in np.unravel_index(index, result.grid.shape))
    centre = result.grid.centres(np.array([index]))[0]
    return Readout(
        ijk=(i, j, k),
        centre_mm=_channels(centre),
        optical_depth=_channels(result.paths.optical_depth[i, j, k]),
        radiance=_channels(result.radiance[i, j, k]),
        kappa=_channels(result.kappa[i, j, k]),
        seed_irradiance=_channels(result.seed_irradiance[i, j, k]),
    )
