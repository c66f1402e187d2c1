"""The tetrahedral diffusion's options, validated by :func:`sss_core.plugins.validate_options`."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from sss_core.plugins import ETA_RANGE, option


@dataclass(frozen=True)
class TetDiffusionOptions:
    """Options of the ``tet-diffusion`` comparison method.

    Parameters
    ----------
    target_faces : int, default: 5000
        Faces to decimate the surface to before tetrahedralizing (0: none; else at least 100).
    edge_length_fac : float, default: 0.03
        Ideal tetrahedron edge as a fraction of the bounding-box diagonal.
    stop_energy : float, default: 100.0
        fTetWild's stopping AMIPS energy (above 3).
    epsilon : float, default: 1e-3
        fTetWild's envelope as a fraction of the bounding-box diagonal.
    eta : float, default: 1.0
        Relative index of refraction of the boundary (1: index matched).
    solver : {"auto", "direct", "amg"}, default: "auto"
    use_cache : bool, default: True
        Read and write the tetrahedral mesh cache (:mod:`sss_core.cache`).
    volume : bool, default: True
        Also sample the fluence on the voxel grid.
    single_scattering : bool, default: True
        Add the single-scattering term (:mod:`sss_core.shading.single_scattering`) to diffusion's radiance.

    Examples
    --------
    >>> from sss_core.plugins import validate_options
    >>> from plugins.tet_diffusion.options import TetDiffusionOptions
    >>> validate_options("tet-diffusion", TetDiffusionOptions, {"solver": "amg"}).solver
    'amg'
    """

    target_faces: int = option(5000, minimum=0, maximum=10_000_000, help="surface faces before tetrahedralizing")
    edge_length_fac: float = option(0.03, minimum=1e-3, maximum=0.5, help="edge length / bounding-box diagonal")
    stop_energy: float = option(100.0, above=3.0, maximum=1e6, help="fTetWild's stopping energy")
    epsilon: float = option(1e-3, minimum=1e-5, maximum=0.1, help="fTetWild's envelope / diagonal")
    eta: float = option(1.0, minimum=ETA_RANGE[0], maximum=ETA_RANGE[1], help="index of refraction of the boundary")
    solver: Literal["auto", "direct", "amg"] = "auto"
    use_cache: bool = option(True, help="use the tetrahedral mesh cache")
    volume: bool = option(True, help="also sample the fluence on the voxel grid")
    single_scattering: bool = option(True, help="add the single-scattering term")
