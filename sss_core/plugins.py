"""Comparison methods as plugins: the typed interface and the entry-point registry.

A method (tetrahedral diffusion, a path-traced reference, the dipole, ...)
takes a finished :class:`~sss_core.pipeline.SceneResult` and returns its own
radiance estimate. Methods are found through the ``sss_explorer.methods``
entry-point group; the project's built-ins in ``plugins/`` register through the
same group in ``pyproject.toml``. Entry points are read once, a plugin is
imported only when first used, and one that fails to load gives an
:class:`~sss_core.warnings.SSSWarning`, never a crash.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    from sss_core.camera import Camera
    from sss_core.pipeline import SceneResult

ENTRY_POINT_GROUP = "sss_explorer.methods"

#: progress(fraction in [0, 1], message)
ProgressCallback = Callable[[float, str], None]


@dataclass(frozen=True, eq=False)
class MethodEstimate:
    """What a comparison method returns.

    Parameters
    ----------
    vertex_radiance : numpy.ndarray
        ``(n_vertices, 3)`` linear radiance (or radiant exitance) at the scene mesh's vertices.
    volume_radiance : numpy.ndarray, optional
        ``(nx, ny, nz, 3)`` on the scene's voxel grid, where the method has a volume solution.
    image : numpy.ndarray, optional
        ``(height, width, 3)`` linear radiance image seen by the given camera.
    timings_ms : dict
        Wall time of each of the method's stages.
    info : dict
        Anything else worth reporting (mesh sizes, sample counts, cache hits).
    """

    vertex_radiance: NDArray[np.float64]
    volume_radiance: NDArray[np.float64] | None = None
    image: NDArray[np.float64] | None = None
    timings_ms: dict[str, float] = field(default_factory=dict)
    info: dict[str, Any] = field(default_factory=dict)


@runtime_checkable
class ComparisonMethod(Protocol):
    """The interface a comparison plugin implements."""

    name: str
    label: str

    def estimate(
        self,
        scene: SceneResult,
        *,
        camera: Camera | None = None,
        options: Mapping[str, Any] | None = None,
        progress: ProgressCallback | None = None,
    ) -> MethodEstimate:
        """Estimate the radiance of ``scene``; call ``progress`` now and then during long work."""
        ...
