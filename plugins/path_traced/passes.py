"""The path tracer's passes: their sizes, their running sums, the noise they measure, how many more a target needs.

An image is the mean of independent passes (each with its own seed). Their
spread gives the variance of the mean per pixel and channel: for P passes
x_k of n_k samples (N in all, mean m),

    var(m) = Σ_k n_k (x_k − m)² / ((P − 1) N),

unbiased for passes of any sizes (E Σ n_k (x_k − m)² = (P − 1) σ² for a
per-sample variance σ²); for two equal halves a and b it is (a − b)² / 4.
So there are always two passes at least (:func:`pass_sizes`).

Two half images come from the same passes: A, the sample-weighted mean of
the even passes (the first, third, ...), and B, that of the odd ones. Their
noise is independent, so one can pick pixels by A's values and read them in
B without the selection favouring B's noise (the noise-aware contrast,
:func:`sss_core.analysis.metrics.noise_aware_contrast_stops`). The image is
their sample-weighted mean.

The relative noise of an image is sqrt(Σ var) / sqrt(Σ image²) over the
object's pixels and the channels (:func:`sss_core.analysis.metrics.relative_noise`):
the relative RMSE a perfect method would score against it. It falls as
1/sqrt(N), so a target X is reached after about N (R / X)² samples
(:func:`next_round`).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

#: Samples asked for beyond N (R / X)², since the measured R is itself an estimate.
TARGET_MARGIN = 1.1


def pass_sizes(spp: int, pass_spp: int) -> list[int]:
    """The samples of each pass: ``pass_spp`` each, the last one what is left; two halves when one pass would do.

    Two passes at least (where ``spp`` ≥ 2), so that the noise can always be estimated from their spread.

    Examples
    --------
    >>> from plugins.path_traced.passes import pass_sizes
    >>> pass_sizes(10, 4), pass_sizes(4, 4), pass_sizes(3, 8), pass_sizes(1, 4)
    ([4, 4, 2], [2, 2], [2, 1], [1])
    """
    if 2 <= spp <= pass_spp:
        return [spp - spp // 2, spp // 2]
    return [min(pass_spp, spp - done) for done in range(0, spp, pass_spp)]


class PassSums:
    """Running sums over passes, per pixel and channel: Σ n_k x_k, Σ n_k x_k², the samples N and the passes P.

    And Σ n_k x_k over the even and over the odd passes (:meth:`halves`).

    Examples
    --------
    >>> import numpy as np
    >>> from plugins.path_traced.passes import PassSums
    >>> sums = PassSums(1)
    >>> sums.add(0, np.array([1.0]), 2); sums.count(2); sums.add(0, np.array([3.0]), 2); sums.count(2)
    >>> float(sums.mean()[0, 0]), float(sums.variance_of_mean()[0, 0])  # (a + b) / 2 and (a − b)² / 4
    (2.0, 1.0)
    >>> sums.halves()[:, 0, 0].tolist()  # the even passes' mean, the odd passes'
    [1.0, 3.0]
    """

    def __init__(self, pixels: int) -> None:
        self.first = np.zeros((pixels, 3))
        self.second = np.zeros((pixels, 3))
        self.half_sums = np.zeros((2, pixels, 3))
        self.half_samples = [0, 0]
        self.samples = 0
        self.passes = 0

    def add(self, channel: int, values: NDArray[np.float64], spp: int) -> None:
        """One pass's mean ``values`` ``(pixels,)`` of ``spp`` samples in one channel (the pass :meth:`count` ends)."""
        self.first[:, channel] += values * spp
        self.second[:, channel] += values**2 * spp
        self.half_sums[self.passes % 2, :, channel] += values * spp

    def count(self, spp: int) -> None:
        """A pass of ``spp`` samples is done in every channel."""
        self.half_samples[self.passes % 2] += spp
        self.samples += spp
        self.passes += 1

    def mean(self) -> NDArray[np.float64]:
        """The image so far, ``(pixels, 3)``."""
        return self.first / max(self.samples, 1)

    def variance_of_mean(self) -> NDArray[np.float64]:
        """Σ n_k (x_k − m)² / ((P − 1) N) ``(pixels, 3)``; 0 with a single pass (unknown: see :func:`relative_noise_on_mask`)."""
        if self.passes < 2:
            return np.zeros_like(self.first)
        mean = self.mean()
        spread = np.maximum(self.second - self.samples * mean**2, 0.0)
        return spread / ((self.passes - 1) * self.samples)

    def halves(self) -> NDArray[np.float64]:
        """``(2, pixels, 3)``: the even passes' and the odd passes' sample-weighted means; zeros with a single pass."""
        if self.passes < 2:
            return np.zeros_like(self.half_sums)
        counts = np.asarray(self.half_samples, dtype=np.float64)[:, None, None]
        return np.asarray(self.half_sums / counts, dtype=np.float64)


def relative_noise_on_mask(image: NDArray[np.float64], variance: NDArray[np.float64], mask: NDArray[np.bool_],
                           passes: int) -> float | None:
    """:func:`sss_core.analysis.metrics.relative_noise` on the ``mask`` pixels; None with one pass or no light on the mask.

    Examples
    --------
    >>> import numpy as np
    >>> from plugins.path_traced.passes import relative_noise_on_mask
    >>> image, variance = np.full((4, 3), 10.0), np.full((4, 3), 1.0)
    >>> relative_noise_on_mask(image, variance, np.ones(4, bool), passes=2)
    0.1
    >>> relative_noise_on_mask(image, variance, np.ones(4, bool), passes=1) is None
    True
    """
    from sss_core.plugins import relative_noise

    if passes < 2 or not mask.any() or not np.any(image[mask] > 0):
        return None
    return relative_noise(image[mask], variance[mask])


def next_round(samples: int, noise: float | None, *, target: float, max_spp: int, pass_spp: int) -> list[int]:
    """The passes still to render for ``target``: to about ``samples`` · (noise / target)² in all, at most ``max_spp``.

    None when the target is met, the noise unknown, or ``max_spp`` reached.

    Examples
    --------
    >>> from plugins.path_traced.passes import next_round
    >>> next_round(128, 0.1, target=0.05, max_spp=16384, pass_spp=64)  # 4 × 128 × 1.1 = 564 in all
    [64, 64, 64, 64, 64, 64, 52]
    >>> next_round(128, 0.04, target=0.05, max_spp=16384, pass_spp=64), next_round(128, 0.5, target=0.05,
    ...                                                                        max_spp=160, pass_spp=64)
    ([], [32])
    """
    if noise is None or noise <= target or samples >= max_spp:
        return []
    wanted = min(max_spp, math.ceil(samples * (noise / target) ** 2 * TARGET_MARGIN))
    more = wanted - samples
    return [min(pass_spp, more - done) for done in range(0, more, pass_spp)]
