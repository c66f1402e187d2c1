"""The dipole's options: names, types, defaults and valid ranges, validated by :func:`sss_core.plugins.validate_options`."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from sss_core.plugins import ETA_RANGE, option


@dataclass(frozen=True)
class DipoleOptions:
    """Options of the ``dipole`` comparison method.

    Parameters
    ----------
    boundary : {"index-matched", "dielectric"}, default: "index-matched"
    eta : float, optional
        Relative index of refraction of a dielectric boundary, 1 to 3; by default the material's.
    cluster_mm : float, default: 1.0
        Size of the clusters far samples are merged into, mm.
    near_clusters : float, default: 3.0
        Clusters closer than this many cluster sizes are summed sample by sample.
    heterogeneous : {"refuse", "mean"}, default: "refuse"
        What to do with a heterogeneous material: refuse it, or use its mean coefficients.
    single_scattering : bool, default: True
        Add the single-scattering term (:mod:`sss_core.shading.single_scattering`) to the dipole's multiple scattering.

    Examples
    --------
    >>> from sss_core.plugins import validate_options
    >>> from plugins.dipole.options import DipoleOptions
    >>> validate_options("dipole", DipoleOptions, {"eta": 1.4}).eta
    1.4
    """

    boundary: Literal["index-matched", "dielectric"] = "index-matched"
    eta: float | None = option(None, minimum=ETA_RANGE[0], maximum=ETA_RANGE[1], help="index of refraction (default: the material's)")
    cluster_mm: float = option(1.0, above=0.0, maximum=1000.0, help="cluster size for far samples, mm")
    near_clusters: float = option(3.0, above=0.0, maximum=1000.0, help="cluster sizes summed sample by sample")
    heterogeneous: Literal["refuse", "mean"] = "refuse"
    single_scattering: bool = option(True, help="add the single-scattering term")
