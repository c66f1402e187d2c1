"""Metrication: how much longer the graph's optical depth is than the straight-line value, in a scene.

In a homogeneous convex object every straight segment between two voxels
stays inside it, so the exact optical depth of the continuous problem is::

    D*(v) = min over seeds s of [ −ln(E_s / I) + κ · |x_v − x_s| ]

per channel. The voxel graph allows only the stencil's directions, so its
D(v) ≥ D*(v), and (D − D*) / D* is the metrication error. Its bound, the
worst case over directions, is :data:`sss_core.solver.graph.METRICATION_BOUNDS`
(73.2 % with 6 neighbours down to 2.5 % with 290). :func:`metrication_error`
measures it on a result, over a sample of voxels far enough from the seeds that
the path dominates D: a mean and a largest value over the directions that
shape holds, which the caption of a stencil preset gives beside the bound.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numba
import numpy as np
from numpy.typing import NDArray

from sss_core.errors import SSSInputError

if TYPE_CHECKING:
    from sss_core.result import SceneResult

#: Voxels measured at most (evenly spread over the object), so a measure costs milliseconds at any resolution.
MAX_VOXELS = 4096
#: Voxels closer than this many voxel sizes to their nearest straight-line seed are left out: their D is mostly the
#: seed's own −ln(E_s/I), which both values share.
MIN_PATH_VOXELS = 3.0


@numba.njit(cache=True, nogil=True)
def _straight_line_depth(points: NDArray[np.float64], seed_points: NDArray[np.float64],
                         seed_depth: NDArray[np.float64], kappa: NDArray[np.float64]) -> NDArray[np.float64]:
    n_channels = kappa.shape[0]
    out = np.full((n_channels, points.shape[0]), np.inf)
    for p in range(points.shape[0]):
        for s in range(seed_points.shape[0]):
            dx = points[p, 0] - seed_points[s, 0]
            dy = points[p, 1] - seed_points[s, 1]
            dz = points[p, 2] - seed_points[s, 2]
            distance = np.sqrt(dx * dx + dy * dy + dz * dz)
            for c in range(n_channels):
                value = seed_depth[s] + kappa[c] * distance
                if value < out[c, p]:
                    out[c, p] = value
    return out


def straight_line_depth(points: NDArray[np.floating], seed_points: NDArray[np.floating],
                        seed_depth: NDArray[np.floating], kappa: NDArray[np.floating]) -> NDArray[np.float64]:
    """``(C, n)`` D* = min over seeds of [seed depth + κ · straight distance] at ``points`` (mm).

    Examples
    --------
    >>> import numpy as np
    >>> from sss_core.analysis.metrication import straight_line_depth
    >>> straight_line_depth(np.array([[3.0, 4.0, 0.0]]), np.zeros((1, 3)), np.array([0.5]), np.array([1.0, 2.0]))
    array([[ 5.5],
           [10.5]])
    """
    return _straight_line_depth(np.ascontiguousarray(points, dtype=np.float64),
                                np.ascontiguousarray(seed_points, dtype=np.float64),
                                np.ascontiguousarray(seed_depth, dtype=np.float64),
                                np.ascontiguousarray(kappa, dtype=np.float64))


@dataclass(frozen=True)
class MetricationError:
    """The graph's D against the straight-line D* on a sample of voxels (fractions: 0.05 is 5 %).

    Parameters
    ----------
    mean, max : float
        Of (D − D*) / D* over the measured voxels and channels.
    voxels : int
        How many voxels were measured.
    neighbourhood : int
        The stencil of the measured result.
    """

    mean: float
    max: float
    voxels: int
    neighbourhood: int

    def sentence(self) -> str:
        """The measure in words, for captions and the command line, told apart from the stencil's bound.

        Examples
        --------
        >>> from sss_core.analysis.metrication import MetricationError
        >>> MetricationError(0.151, 0.604, 3944, 6).sentence()
        'Measured on this scene, on the 6-neighbour graph, D is on average 15.1 % and at most 60.4 % longer than the exact straight-line value (3944 voxels); the bound over all directions is 73.2 %.'
        """
        from sss_core.solver.graph import metrication_bound_note, metrication_bound_text

        return (f"Measured on this scene, on the {self.neighbourhood}-neighbour graph, D is on average "
                f"{100 * self.mean:.1f} % and at most {100 * self.max:.1f} % longer than the exact straight-line value "
                f"({self.voxels} voxels); the bound over all directions is {metrication_bound_text(self.neighbourhood)}"
                f"{metrication_bound_note(self.neighbourhood)}.")


def metrication_error(result: SceneResult, *, max_voxels: int = MAX_VOXELS) -> MetricationError:
    """The metrication error of a result of a homogeneous material (see the module docstring).

    Raises :class:`~sss_core.errors.SSSInputError` for a heterogeneous material, where the straight line is not
    the exact answer, and for a result with no voxel far enough from its seeds.

    Examples
    --------
    >>> from sss_core.analysis.metrication import metrication_error
    >>> from sss_core.pipeline import run_scene
    >>> from sss_core.settings import SceneSettings
    >>> error = metrication_error(run_scene(SceneSettings(model="sphere", resolution=16, neighbourhood=6)))
    >>> 0.05 < error.mean < error.max < 0.74
    True
    """
    if result.attenuation.ndim != 1:
        raise SSSInputError(f"The metrication error needs a homogeneous material, where a straight line is the exact "
                            f"path; '{result.settings.material}' varies through the object.")
    grid = result.grid
    occupied = np.flatnonzero(grid.occupancy)
    step = max(1, -(-len(occupied) // max(int(max_voxels), 1)))
    voxels = occupied[::step]
    exact = straight_line_depth(grid.centres(voxels), grid.centres(result.seeds.voxel_index),
                                result.seeds.initial_depth, result.attenuation)
    graph = result.paths.depth_by_channel.reshape(len(result.attenuation), -1)[:, voxels]
    path_part = exact - result.seeds.initial_depth.min()
    far = np.isfinite(graph) & (path_part >= MIN_PATH_VOXELS * grid.voxel_size * result.attenuation[:, None])
    if not far.any():
        raise SSSInputError(f"No voxel of '{result.settings.model}' lies {MIN_PATH_VOXELS:g} voxels or more from its "
                            "seeds; raise the resolution to measure the metrication error.")
    excess = (graph[far] - exact[far]) / exact[far]
    return MetricationError(float(np.mean(excess)), float(np.max(excess)), int(np.count_nonzero(far.any(axis=0))),
                            int(result.settings.neighbourhood))
