"""The result model of a comparison: one :class:`MethodResult` per method, gathered in a :class:`Comparison`."""

from __future__ import annotations

import os
import platform
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Literal

import numpy as np

from sss_core.plugins import MethodEstimate

if TYPE_CHECKING:
    from sss_core.geometry.camera import Camera
    from sss_core.result import SceneResult

Space = Literal["vertex", "image"]


@dataclass(frozen=True, eq=False)
class MethodResult:
    """One method's estimate in a comparison.

    Parameters
    ----------
    name, label : str
    estimate : MethodEstimate
    wall_ms : float
        Wall time of its ``estimate`` call (loading the plugin included).
    metrics : dict, optional
        Against the reference (None for the reference itself).
    contrast_stops : float, default: NaN
        Its own contrast on the compared samples (:func:`sss_core.analysis.metrics.contrast_stops`),
        the reference's included; NaN where there was nothing to measure.
    contrast_noise : float, optional
        Where the method gives its noise (a path tracer), the relative noise of the samples at its
        contrast's percentiles (:func:`sss_core.analysis.metrics.contrast_noise`); None otherwise.
    contrast_stops_noise_aware : float, optional
        Where the method gives two independent halves of its image (a path tracer), its contrast taken so
        that its noise does not inflate it (:func:`sss_core.analysis.metrics.noise_aware_contrast_stops`);
        None otherwise.
    contrast_noise_halves : tuple of float, optional
        With it, each half's relative noise among the samples it picks at the low and the high percentile
        (:func:`sss_core.analysis.metrics.noise_aware_contrast_noise`; 1 where unlit pixels set a percentile).
    """

    name: str
    label: str
    estimate: MethodEstimate
    wall_ms: float
    metrics: dict[str, float] | None = None
    contrast_stops: float = float("nan")
    contrast_noise: float | None = None
    contrast_stops_noise_aware: float | None = None
    contrast_noise_halves: tuple[float, float] | None = None

    @property
    def compared_contrast_stops(self) -> float:
        """The contrast that contrast gaps use: the noise-aware one where there is one, else the plain one."""
        if self.contrast_stops_noise_aware is not None:
            return self.contrast_stops_noise_aware
        return self.contrast_stops

    @property
    def contrast_trusted(self) -> bool:
        """Whether :attr:`compared_contrast_stops` is to be trusted.

        The noise-aware contrast while :attr:`contrast_noise_halves` is within
        :data:`~sss_core.analysis.metrics.NOISE_AWARE_NOISE_LIMITS` at both percentiles (they are resolved: not set
        by unlit pixels, nor by a mixture that the noise shuffled); the plain one while the noise at its
        percentiles, :attr:`contrast_noise`, is at most :data:`~sss_core.analysis.metrics.CONTRAST_NOISE_LIMIT`;
        a method without noise always.
        """
        from sss_core.analysis.metrics import CONTRAST_NOISE_LIMIT, NOISE_AWARE_NOISE_LIMITS

        if self.contrast_stops_noise_aware is not None:
            halves = self.contrast_noise_halves
            return halves is not None and all(n <= limit for n, limit in zip(halves, NOISE_AWARE_NOISE_LIMITS, strict=True))
        return self.contrast_noise is None or self.contrast_noise <= CONTRAST_NOISE_LIMIT


#: How near the reference's contrast a method's must be to be "within" it, in stops (issue 23's goal).
CONTRAST_GOAL_STOPS = 1.0


def contrast_within(stops: float | None, *, reference_stops: float | None, reference_noise_aware: float | None,
                    reference_trusted: bool, tolerance: float = CONTRAST_GOAL_STOPS) -> bool | None:
    """Whether a method's contrast is within ``tolerance`` stops of the reference's truth; None where undecided.

    A trusted reference contrast (the noise-aware one where there is one) is the truth. An untrusted one
    still brackets it: noise only inflates the plain contrast, and the noise-aware one errs only low (see
    :func:`sss_core.analysis.metrics.noise_aware_contrast_stops`), so the truth lies between them (below the
    plain one, with no noise-aware one). Within ``tolerance`` of both ends is within it whatever the truth;
    more than ``tolerance`` beyond the bracket is not; anything else is undecided.

    Examples
    --------
    >>> from sss_core.compare.result import contrast_within
    >>> contrast_within(8.2, reference_stops=8.7, reference_noise_aware=7.6, reference_trusted=False)
    True
    >>> contrast_within(4.2, reference_stops=8.7, reference_noise_aware=7.6, reference_trusted=False)
    False
    >>> contrast_within(10.7, reference_stops=10.3, reference_noise_aware=8.6, reference_trusted=False) is None
    True
    >>> contrast_within(6.5, reference_stops=7.5, reference_noise_aware=None, reference_trusted=True)
    True
    """
    if stops is None or reference_stops is None or not np.isfinite(stops) or not np.isfinite(reference_stops):
        return None
    if reference_trusted:
        judged = reference_stops if reference_noise_aware is None else reference_noise_aware
        return bool(abs(stops - judged) <= tolerance)
    low = -np.inf if reference_noise_aware is None else min(reference_noise_aware, reference_stops)
    high = reference_stops if reference_noise_aware is None else max(reference_noise_aware, reference_stops)
    if stops < low - tolerance or stops > high + tolerance:
        return False
    if abs(stops - low) <= tolerance and abs(stops - high) <= tolerance:
        return True
    return None


@dataclass(frozen=True, eq=False)
class Comparison:
    """The outcome of :func:`sss_core.compare.compare`.

    Parameters
    ----------
    scene : SceneResult
    reference : str
        Name of the reference method.
    space : {"vertex", "image"}
        Where the metrics were taken.
    results : dict
        :class:`MethodResult` per method name, in the order asked for.
    camera : Camera
        The camera given to the methods and used for images.
    timings_ms : dict
        Wall time of each stage of the comparison.
    skipped : dict
        Methods that failed or refused the scene, with the reason.
    reference_relative_noise : float, optional
        The reference's relative noise on the compared samples (:func:`sss_core.analysis.metrics.relative_noise`):
        the relative RMSE a perfect method would score; None where the reference gives no noise
        estimate (a deterministic method, or a path tracer of one pass).
    """

    scene: SceneResult
    reference: str
    space: Space
    results: dict[str, MethodResult]
    camera: Camera
    timings_ms: dict[str, float] = field(default_factory=dict)
    skipped: dict[str, str] = field(default_factory=dict)
    reference_relative_noise: float | None = None

    def contrast_within_goal(self, name: str) -> bool | None:
        """Whether method ``name``'s contrast is within a stop of the reference's (:func:`contrast_within`)."""
        if name == self.reference or self.reference not in self.results:
            return None
        reference = self.results[self.reference]
        return contrast_within(self.results[name].contrast_stops, reference_stops=reference.contrast_stops,
                               reference_noise_aware=reference.contrast_stops_noise_aware,
                               reference_trusted=reference.contrast_trusted)

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-ready values: settings, statistics, camera, per-method timings, info, metrics and contrast."""
        return plain({
            "scene": self.scene.settings.to_dict(),
            "statistics": self.scene.statistics(),
            "reference": self.reference,
            "space": self.space,
            "camera": self.camera.to_dict(),
            "methods": {
                name: {"label": r.label, "wall_ms": r.wall_ms, "timings_ms": r.estimate.timings_ms,
                       "info": r.estimate.info, "metrics": r.metrics,
                       "contrast_stops": r.contrast_stops, "contrast_stops_noise_aware": r.contrast_stops_noise_aware,
                       "contrast_noise": r.contrast_noise, "contrast_noise_halves": r.contrast_noise_halves,
                       "contrast_trusted": r.contrast_trusted,
                       "contrast_within_1_stop": self.contrast_within_goal(name),
                       "has_volume": r.estimate.volume_radiance is not None, "has_image": r.estimate.image is not None}
                for name, r in self.results.items()
            },
            "reference_contrast_stops": self.results[self.reference].contrast_stops if self.reference in self.results
            else None,
            "reference_contrast_stops_noise_aware": self.results[self.reference].contrast_stops_noise_aware
            if self.reference in self.results else None,
            "reference_contrast_trusted": self.results[self.reference].contrast_trusted
            if self.reference in self.results else None,
            "reference_relative_noise": self.reference_relative_noise,
            "skipped": self.skipped,
            "timings_ms": self.timings_ms,
            "machine": {"platform": platform.platform(), "processor": platform.processor() or platform.machine(),
                        "cpu_count": os.cpu_count(), "python": platform.python_version()},
        })


def plain(value: Any) -> Any:
    """``value`` with numpy arrays and scalars as lists and numbers, and NaN or infinity as None (JSON has neither).

    Examples
    --------
    >>> import numpy as np
    >>> from sss_core.compare.result import plain
    >>> plain({"a": np.array([1.0, np.nan]), "b": (np.int64(2),)})
    {'a': [1.0, None], 'b': [2]}
    """
    if isinstance(value, Mapping):
        return {str(k): plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return plain(value.tolist())
    if isinstance(value, np.generic):
        return plain(value.item())
    if isinstance(value, float) and not np.isfinite(value):
        return None
    return value
