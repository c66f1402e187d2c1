"""The voxel diffusion's options, validated by :func:`sss_core.plugins.validate_options`."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from sss_core.plugins import ETA_RANGE, option

SourcePlacement = Literal["surface", "depth"]


@dataclass(frozen=True)
class VoxelDiffusionOptions:
    """Options of the ``voxel-diffusion`` comparison method.

    Parameters
    ----------
    eta : float, default: 1.0
        Relative index of refraction of the boundary (1: index matched, as ``tet-diffusion``'s default).
    solver : {"multigrid", "amg", "cg"}, default: "multigrid"
        "multigrid": CG preconditioned by the voxels' own geometric multigrid, cheap to set up on every new
        grid (see :mod:`plugins.voxel_diffusion.solver`); "amg": CG preconditioned by pyamg's classical
        multigrid (seconds of set-up at R = 128); "cg": Jacobi-preconditioned CG. The last two are kept for
        checking: all three reach the same φ to the tolerance.
    source : {"surface", "depth"}, default: "surface"
        Where each lit sample's entering power goes: into the voxels at its hit point, or one reduced mean
        free path 1/σt' along its ray (see :mod:`plugins.voxel_diffusion` for why "surface" is the default).
    tolerance : float, default: 1e-3
        Relative residual of each channel's solve. On the R = 64 bunny, 1e-3 (3 iterations) moved the vertex
        exitance by at most 0.13 % (median 4e-5) from a 1e-9 solve, far below the method's own error.
    area_correction : bool, default: True
        Count each open voxel face at 1/‖n‖₁ of its area, so the staircase leaks through the surface's true area.
    warm_start : bool, default: True
        Start each solve from the previous frame's fluence when the matrices are the same.
    volume : bool, default: True
        Also return the mean radiance φ/(4π) on the voxel grid.
    single_scattering : bool, default: True
        Add the single-scattering term (:mod:`sss_core.shading.single_scattering`) to diffusion's radiance.

    Examples
    --------
    >>> from sss_core.plugins import validate_options
    >>> from plugins.voxel_diffusion.options import VoxelDiffusionOptions
    >>> validate_options("voxel-diffusion", VoxelDiffusionOptions, {"solver": "cg"}).solver
    'cg'
    """

    eta: float = option(1.0, minimum=ETA_RANGE[0], maximum=ETA_RANGE[1], help="index of refraction of the boundary")
    solver: Literal["multigrid", "amg", "cg"] = "multigrid"
    source: SourcePlacement = "surface"
    tolerance: float = option(1e-3, minimum=1e-12, maximum=1e-2, help="relative residual of each channel's solve")
    area_correction: bool = option(True, help="count open faces at the surface's true area")
    warm_start: bool = option(True, help="start from the previous frame's fluence")
    volume: bool = option(True, help="also return phi/(4 pi) on the voxel grid")
    single_scattering: bool = option(True, help="add the single-scattering term")
