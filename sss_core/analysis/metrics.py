"""How close one radiance estimate is to another, up to one unknown scale.

Methods disagree on units and normalisation (the voxel graph carries
irradiance along its best path, diffusion gives radiant exitance, a path
tracer gives radiance), so every comparison first finds the single scale
factor s, the same for all samples and channels, that best fits the estimate
to the reference in the weighted least-squares sense:

    s = Σ w e·r / Σ w e·e

and then reports

``relative_rmse``
    sqrt(Σ w |s e − r|²) / sqrt(Σ w |r|²) over all channels: 0 is a perfect
    match, 1 is as far off as predicting black.
``correlation_log_luminance``
    Pearson correlation of log luminance (Rec. 709 weights), weighted: whether
    the two agree on where the object is bright and dark, over its whole
    dynamic range. It does not depend on s.
``correlation_log_rgb``
    The same over the three channels pooled.
``log_rmse_stops``
    The RMS difference of log₂ luminance after the best constant shift (in
    stops; 1 means typically off by a factor of two).
``relative_rmse_debiased``
    ``relative_rmse`` with the Monte Carlo noise taken out. A noisy reference
    r = t + ε (truth t, noise of variance var_r per sample, independent of the
    estimate) gives E Σ w |s e − r|² = Σ w |s e − t|² + Σ w var_r, so even a
    perfect estimate scores sqrt(Σ w var_r / Σ w r²), the reference's
    relative noise (:func:`relative_noise`). The debiased figure is

        sqrt(max(0, Σ w |s e − r|² − Σ w var_r − s² Σ w var_e)) / sqrt(Σ w r² − Σ w var_r)

    (var_e: the estimate's own noise, where it is a Monte Carlo estimate too;
    0 otherwise), the error of the estimate's expectation against the truth.
    With no variances given it equals ``relative_rmse``. The variances come
    from independent passes: two passes a and b of half the samples each give
    var(mean) ≈ (a − b)² / 4 per sample, and P passes x_k of mean m give
    var(mean) ≈ Σ_k (x_k − m)² / (P (P − 1)), which is the same for P = 2.

and, for each estimate on its own (the reference's too), ``contrast_stops``:
log₂ of the 95th over the 5th percentile of its luminance on the samples
(:func:`contrast_stops`), the dynamic range a viewer sees; it does not depend
on scale, so a method that flattens the picture shows fewer stops than the
reference. Noise spreads a reference's luminance, above all in its dark
pixels, and so adds stops: :func:`contrast_noise` measures the relative
noise of the samples at the two percentiles, and a contrast whose
samples there are noisier than :data:`CONTRAST_NOISE_LIMIT` is not to be
trusted.

``contrast_stops_noise_aware`` is the contrast of a Monte Carlo estimate
that gives two independent halves A and B (the path tracer's even and odd
passes) with its noise kept out (:func:`noise_aware_contrast_stops`): the
samples around each percentile are picked by A's luminance and read in B
(and the reverse, averaged), so the choice no longer favours the samples
that noise made dark. It reads a little low, never high, where the picking
noise mixes samples of different truth; :func:`noise_aware_contrast_noise`
gives each half's noise among the picked samples, and the figure is trusted
within :data:`NOISE_AWARE_NOISE_LIMITS`.

Values below ``floor`` times the reference's largest luminance are raised to
it before taking logs, so unlit black regions count as "very dark" rather
than as minus infinity.

Samples are surface points: mesh vertices weighted by a third of the area of
their triangles (so a densely meshed ear does not outvote a flat back), or
image pixels on the object's mask, weighted equally.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from sss_core.errors import SSSInputError
from sss_core.geometry.mesh import Mesh
from sss_core.medium.optics import luminance as luminance  # re-exported: the metrics are stated in luminance


def vertex_area_weights(mesh: Mesh) -> NDArray[np.float64]:
    """A third of the area of the triangles around each vertex, ``(n,)``."""
    tri = mesh.vertices[mesh.faces]
    area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    weights = np.repeat(area / 3.0, 3)
    return np.bincount(mesh.faces.ravel(), weights=weights, minlength=len(mesh.vertices)).astype(np.float64)


def best_scale(
    estimate: NDArray[np.floating], reference: NDArray[np.floating], weights: NDArray[np.floating] | None = None
) -> float:
    """The factor s minimising Σ w |s · estimate − reference|² (1 when the estimate is all zero).

    Examples
    --------
    >>> import numpy as np
    >>> from sss_core.analysis.metrics import best_scale
    >>> best_scale(np.array([[1.0], [2.0]]), np.array([[3.0], [6.0]]))
    3.0
    """
    e, r, w = _prepare(estimate, reference, weights)
    denominator = float(np.sum(w[:, None] * e * e))
    if denominator <= 0:
        return 1.0
    return float(np.sum(w[:, None] * e * r)) / denominator


def _prepare(
    estimate: NDArray[np.floating], reference: NDArray[np.floating], weights: NDArray[np.floating] | None
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    e = np.asarray(estimate, dtype=np.float64)
    r = np.asarray(reference, dtype=np.float64)
    e = e[:, None] if e.ndim == 1 else e
    r = r[:, None] if r.ndim == 1 else r
    if e.shape != r.shape or e.ndim != 2:
        raise SSSInputError(f"An estimate and its reference must have the same (samples, channels) shape; "
                            f"got {e.shape} and {r.shape}.")
    if len(e) == 0:
        raise SSSInputError("There is nothing to compare: the estimate has no samples (an empty mask or mesh).")
    w = np.ones(len(e)) if weights is None else np.asarray(weights, dtype=np.float64).reshape(-1)
    if len(w) != len(e) or np.any(w < 0) or not np.all(np.isfinite(w)):
        raise SSSInputError(f"The weights must be {len(e)} finite non-negative numbers, one per sample.")
    finite = np.all(np.isfinite(e), axis=1) & np.all(np.isfinite(r), axis=1)
    return np.where(finite[:, None], e, 0.0), np.where(finite[:, None], r, 0.0), np.where(finite, w, 0.0)


def _variance(variance: NDArray[np.floating] | None, shape: tuple[int, ...], weights: NDArray[np.float64],
              what: str) -> NDArray[np.float64]:
    """``variance`` as ``shape`` (zeros when None); one sentence when it is not finite and non-negative where used."""
    if variance is None:
        return np.zeros(shape)
    v = np.asarray(variance, dtype=np.float64)
    v = v[:, None] if v.ndim == 1 else v
    if v.shape != shape:
        raise SSSInputError(f"The {what}'s variance must have the shape of its values, {shape}; got {v.shape}.")
    used = weights > 0
    if not np.all(np.isfinite(v[used])) or np.any(v[used] < 0):
        raise SSSInputError(f"The {what}'s variance must be finite and non-negative at every compared sample.")
    return np.where(used[:, None], v, 0.0)


def relative_noise(
    reference: NDArray[np.floating],
    variance: NDArray[np.floating],
    *,
    weights: NDArray[np.floating] | None = None,
) -> float:
    """sqrt(Σ w var) / sqrt(Σ w r²): the relative RMSE a perfect estimate would score against this noisy reference.

    The same sums as ``relative_rmse`` (all channels), so the two compare
    directly: a method whose ``relative_rmse`` is near this figure is as close
    as the reference can tell.

    Parameters
    ----------
    reference : numpy.ndarray
        ``(samples, channels)`` (or ``(samples,)``) values.
    variance : numpy.ndarray
        The variance of each value (of the mean a Monte Carlo estimate gives).
    weights : numpy.ndarray, optional

    Examples
    --------
    >>> import numpy as np
    >>> from sss_core.analysis.metrics import relative_noise
    >>> relative_noise(np.full(4, 10.0), np.full(4, 1.0))  # a standard error of 1 on 10
    0.1
    """
    r, _, w = _prepare(reference, reference, weights)
    var = _variance(variance, r.shape, w, "reference")
    signal = float(np.sum(w[:, None] * r * r))
    return float(np.sqrt(np.sum(w[:, None] * var) / signal)) if signal > 0 else float("nan")


def _weighted_correlation(x: NDArray[np.float64], y: NDArray[np.float64], w: NDArray[np.float64]) -> float:
    total = w.sum()
    if total <= 0:
        return float("nan")
    mx, my = (w * x).sum() / total, (w * y).sum() / total
    cov = (w * (x - mx) * (y - my)).sum()
    var = np.sqrt((w * (x - mx) ** 2).sum() * (w * (y - my) ** 2).sum())
    return float(cov / var) if var > 0 else float("nan")


def comparison_metrics(
    estimate: NDArray[np.floating],
    reference: NDArray[np.floating],
    *,
    weights: NDArray[np.floating] | None = None,
    floor: float = 1e-4,
    reference_variance: NDArray[np.floating] | None = None,
    estimate_variance: NDArray[np.floating] | None = None,
) -> dict[str, float]:
    """Scale, relative RMSE (raw and debiased) and log correlations of an estimate against a reference.

    See the module documentation for the definitions.

    Parameters
    ----------
    estimate, reference : numpy.ndarray
        ``(samples, channels)`` linear values (or ``(samples,)``).
    weights : numpy.ndarray, optional
        ``(samples,)`` non-negative weights (e.g. vertex areas).
    floor : float, default: 1e-4
        Values below ``floor`` × the reference's largest luminance are raised to it before logs.
    reference_variance, estimate_variance : numpy.ndarray, optional
        The variance of each value of the reference (of the estimate), the shape of the values: the noise
        ``relative_rmse_debiased`` removes (none where not given).

    Examples
    --------
    >>> import numpy as np
    >>> from sss_core.analysis.metrics import comparison_metrics
    >>> reference = np.array([[1.0, 1.0, 1.0], [0.1, 0.1, 0.1], [0.01, 0.01, 0.01]])
    >>> metrics = comparison_metrics(reference * 7.0, reference)
    >>> round(metrics["scale"], 6), round(metrics["relative_rmse"], 6), round(metrics["correlation_log_luminance"], 6)
    (0.142857, 0.0, 1.0)
    """
    if not np.isfinite(floor) or floor <= 0:
        raise SSSInputError(f"The log floor must be a positive fraction; got {floor}.")
    e, r, w = _prepare(estimate, reference, weights)
    var_r = _variance(reference_variance, r.shape, w, "reference")
    var_e = _variance(estimate_variance, e.shape, w, "estimate")
    scale = best_scale(e, r, w)
    squared_error = float(np.sum(w[:, None] * (scale * e - r) ** 2))
    residual = float(np.sqrt(squared_error))
    norm = float(np.sqrt(np.sum(w[:, None] * r * r)))
    noise_r = float(np.sum(w[:, None] * var_r))
    noise_e = scale * scale * float(np.sum(w[:, None] * var_e))
    signal = norm * norm - noise_r  # Σ w t², the truth's: E Σ w r² = Σ w t² + Σ w var_r
    debiased = (float(np.sqrt(max(0.0, squared_error - noise_r - noise_e)) / np.sqrt(signal))
                if signal > 0 else float("nan"))
    lum_e, lum_r = luminance(scale * e), luminance(r)
    tiny = floor * max(float(lum_r.max()), 1e-300)
    log_e, log_r = np.log2(np.maximum(lum_e, tiny)), np.log2(np.maximum(lum_r, tiny))
    total = w.sum()
    shift = float((w * (log_r - log_e)).sum() / total) if total > 0 else 0.0
    log_rmse = float(np.sqrt((w * (log_e + shift - log_r) ** 2).sum() / total)) if total > 0 else float("nan")
    tiny_rgb = floor * max(float(r.max()), 1e-300)
    rgb_e = np.log(np.maximum(scale * e, tiny_rgb)).ravel()
    rgb_r = np.log(np.maximum(r, tiny_rgb)).ravel()
    return {
        "scale": scale,
        "relative_rmse": residual / norm if norm > 0 else float("nan"),
        "relative_rmse_debiased": debiased,
        "correlation_log_luminance": _weighted_correlation(log_e, log_r, w),
        "correlation_log_rgb": _weighted_correlation(rgb_e, rgb_r, np.repeat(w, e.shape[1])),
        "log_rmse_stops": log_rmse,
        "samples": float(np.count_nonzero(w > 0)),
    }


def weighted_quantile(values: NDArray[np.floating], quantile: float,
                      weights: NDArray[np.floating] | None = None) -> float:
    """The ``quantile`` (0-1) of ``values`` with ``weights`` (equal by default), by the inverted weighted CDF.

    A sample's weight is its share of the total; the quantile is the smallest
    value whose cumulative share reaches ``quantile`` (with equal weights, the
    ``inverted_cdf`` method of :func:`numpy.quantile`).

    Examples
    --------
    >>> import numpy as np
    >>> from sss_core.analysis.metrics import weighted_quantile
    >>> weighted_quantile(np.array([1.0, 2.0, 3.0, 4.0]), 0.5)
    2.0
    >>> weighted_quantile(np.array([1.0, 2.0, 3.0, 4.0]), 0.5, np.array([0.0, 0.0, 1.0, 1.0]))
    3.0
    """
    v = np.asarray(values, dtype=np.float64).reshape(-1)
    w = np.ones(len(v)) if weights is None else np.asarray(weights, dtype=np.float64).reshape(-1)
    if len(w) != len(v) or np.any(w < 0) or not np.all(np.isfinite(w)):
        raise SSSInputError(f"The weights must be {len(v)} finite non-negative numbers, one per sample.")
    if not 0.0 <= quantile <= 1.0:
        raise SSSInputError(f"A quantile is a fraction from 0 to 1; got {quantile}.")
    keep = np.isfinite(v) & (w > 0)
    v, w = v[keep], w[keep]
    if len(v) == 0:
        raise SSSInputError("There is nothing to take a quantile of: no finite sample has a positive weight.")
    order = np.argsort(v, kind="stable")
    cumulative = np.cumsum(w[order])
    index = int(np.searchsorted(cumulative, quantile * cumulative[-1], side="left"))
    return float(v[order][min(index, len(v) - 1)])


#: The percentiles :func:`contrast_stops` spans.
CONTRAST_LOW, CONTRAST_HIGH = 0.05, 0.95


def contrast_stops(
    radiance: NDArray[np.floating],
    *,
    weights: NDArray[np.floating] | None = None,
    floor: float = 1e-4,
) -> float:
    """Contrast in stops: log₂ of the 95th over the 5th percentile of luminance over the samples.

    The dynamic range a viewer sees on the object, robust to a few hot or
    black pixels. It does not depend on the estimate's scale, so the method's
    and the reference's contrasts compare directly: a method that flattens
    the picture has fewer stops than the reference. Luminance below ``floor``
    × the largest is raised to it (as in :func:`comparison_metrics`), so an
    unlit region counts as very dark rather than as infinitely many stops;
    an all-black estimate has no contrast (0).

    Parameters
    ----------
    radiance : numpy.ndarray
        ``(samples, 3)`` linear RGB (or ``(samples,)``, ``(samples, 1)`` grey) on the
        object: image pixels on its mask, or mesh vertices.
    weights : numpy.ndarray, optional
        ``(samples,)`` non-negative weights (vertex areas); pixels weigh the same.
    floor : float, default: 1e-4

    Examples
    --------
    >>> import numpy as np
    >>> from sss_core.analysis.metrics import contrast_stops
    >>> grey = np.geomspace(1.0, 1024.0, 101)  # 10 stops from end to end
    >>> round(contrast_stops(grey), 6)  # the 5th to the 95th sample: 9 stops
    9.0
    """
    if not np.isfinite(floor) or floor <= 0:
        raise SSSInputError(f"The log floor must be a positive fraction; got {floor}.")
    values = np.asarray(radiance, dtype=np.float64)
    values = values[:, None] if values.ndim == 1 else values
    if values.ndim != 2 or values.shape[1] not in (1, 3):
        raise SSSInputError(f"Contrast is taken over (samples, 3) RGB or (samples,) grey values; got shape {values.shape}.")
    lum = luminance(values)
    finite = np.isfinite(lum)
    if not finite.any():
        raise SSSInputError("There is nothing to take a contrast of: the estimate has no finite samples.")
    brightest = float(lum[finite].max())
    if brightest <= 0:
        return 0.0
    lum = np.maximum(lum, floor * brightest)
    low = weighted_quantile(lum, CONTRAST_LOW, weights)
    high = weighted_quantile(lum, CONTRAST_HIGH, weights)
    return float(np.log2(high / low))


#: A contrast is trusted when the relative standard error of the samples at its percentiles is at most this:
#: a 20 % error on the 5th-percentile pixels moves that percentile by about a quarter of a stop.
CONTRAST_NOISE_LIMIT = 0.2
#: The relative error :func:`contrast_noise` gives a sample at the floor: as uncertain as its own size.
FLOORED_NOISE = 1.0


def contrast_noise(
    radiance: NDArray[np.floating],
    variance: NDArray[np.floating],
    *,
    weights: NDArray[np.floating] | None = None,
    floor: float = 1e-4,
) -> float:
    """The relative noise of the samples that set :func:`contrast_stops`: the larger of its two percentiles'.

    For each percentile p (:data:`CONTRAST_LOW`, :data:`CONTRAST_HIGH`), the
    samples whose luminance lies between the p/2 and 3p/2 quantiles (for the
    high one, mirrored: 1 − 3(1 − p)/2 to 1 − (1 − p)/2), and their median
    relative standard error σ_L / L, where σ_L = Σ_c w_c σ_c (Rec. 709
    weights w_c; the bound for fully correlated channels, as the path
    tracer's are, rendered with the same random numbers). A sample at or
    below the floor (or with no finite variance) counts as a relative error
    of :data:`FLOORED_NOISE` (1): its value is the floor, not a measurement,
    so a percentile among such samples is never trusted. Noise spreads the luminance and so adds stops; a
    contrast whose figure here exceeds :data:`CONTRAST_NOISE_LIMIT` is not to
    be trusted.

    Parameters
    ----------
    radiance : numpy.ndarray
        ``(samples, 3)`` (or grey ``(samples,)``) linear values, as for :func:`contrast_stops`.
    variance : numpy.ndarray
        The variance of each value.
    weights : numpy.ndarray, optional
    floor : float, default: 1e-4

    Examples
    --------
    >>> import numpy as np
    >>> from sss_core.analysis.metrics import contrast_noise
    >>> grey = np.geomspace(1.0, 1024.0, 101)
    >>> round(contrast_noise(grey, (0.05 * grey) ** 2), 6)  # 5 % noise on every sample
    0.05
    """
    values = np.asarray(radiance, dtype=np.float64)
    values = values[:, None] if values.ndim == 1 else values
    var = np.asarray(variance, dtype=np.float64)
    var = var[:, None] if var.ndim == 1 else var
    if values.ndim != 2 or values.shape[1] not in (1, 3) or var.shape != values.shape:
        raise SSSInputError(f"Contrast noise needs (samples, 3) or (samples,) values and variances of the same shape; "
                            f"got {values.shape} and {var.shape}.")
    lum = luminance(values)
    measured = np.all(np.isfinite(var), axis=1)
    sd = _luminance_sd(var)
    finite = np.isfinite(lum)
    if not finite.any() or float(lum[finite].max()) <= 0:
        return FLOORED_NOISE
    tiny = floor * float(lum[finite].max())
    relative = np.where((lum > tiny) & measured, sd / np.maximum(lum, 1e-300), FLOORED_NOISE)
    w = np.ones(len(lum)) if weights is None else np.asarray(weights, dtype=np.float64).reshape(-1)
    floored = np.maximum(lum, tiny)
    worst = 0.0
    for percentile in (CONTRAST_LOW, CONTRAST_HIGH):
        band = finite & _percentile_band(floored, w, percentile)
        worst = max(worst, weighted_quantile(relative[band], 0.5, w[band]))
    return float(worst)


def _percentile_band(values: NDArray[np.float64], weights: NDArray[np.float64], percentile: float) -> NDArray[np.bool_]:
    """The samples around a contrast percentile p: between the p/2 and 3p/2 quantiles of ``values``.

    For the high percentile mirrored: 1 − 3(1 − p)/2 to 1 − (1 − p)/2. Samples
    tied at an edge (at the floor) are all in; weightless ones never.
    """
    tail = min(percentile, 1.0 - percentile)
    centre = percentile
    low = weighted_quantile(values, max(centre - tail / 2, 0.0), weights)
    high = weighted_quantile(values, min(centre + tail / 2, 1.0), weights)
    return np.asarray((values >= low) & (values <= high) & (weights > 0), dtype=np.bool_)


def noise_aware_contrast_stops(
    half_a: NDArray[np.floating],
    half_b: NDArray[np.floating],
    *,
    weights: NDArray[np.floating] | None = None,
    floor: float = 1e-4,
) -> float:
    """Contrast in stops of a Monte Carlo estimate, from two independent halves, which its noise does not inflate.

    Each percentile p of :func:`contrast_stops` is taken by cross-validation:
    the samples are ranked by half A's luminance, those around A's p-th
    quantile are picked (between its p/2 and 3p/2 quantiles, mirrored for the
    high one; :func:`contrast_noise` takes the same band) and their luminance
    is read in half B: its weighted mean over them, an unbiased estimate of
    the truth's mean over them since B's noise is independent of the choice
    (the choice no longer picks the samples that noise made dark), times A's
    own ratio of its p-th quantile to its mean over the band (1 where the
    band is straight; it turns the mean over a curved band, such as a
    back-lit body's steep bright end, into the percentile). The same with A
    and B swapped, and the two levels averaged; the contrast is log₂ of the
    high level over the low one.
    Values below ``floor`` × the largest luminance of the halves' mean are
    raised to it, as in :func:`contrast_stops`.

    On a noiseless estimate (A = B) it is the plain contrast exactly (the
    band's mean alone was 0.3 stops high on a back-lit sphere's image). With
    noise it errs the other way from the plain contrast, never high: where
    the noise shuffles the ranking among samples whose truth differs, the
    picked samples are a mixture around the percentile whose mean lies
    nearer the middle (0.1 stops low where each half's relative noise at the
    dark end is 0.5 and falls with brightness, on a luminance spread evenly
    over 7 stops; nothing where the dark end is a plateau of equal truth,
    the far side of a back-lit body). Where a half leaves
    more samples at the floor than the band holds (pixels no sample lit),
    the band takes them all and the low level is the mean of every unlit
    pixel. :func:`noise_aware_contrast_noise` measures both, and
    :data:`NOISE_AWARE_NOISE_LIMITS` says when the figure is to be trusted.

    Parameters
    ----------
    half_a, half_b : numpy.ndarray
        ``(samples, 3)`` (or grey ``(samples,)``) linear values: two estimates of the same image with
        independent noise (the path tracer's even and odd passes).
    weights : numpy.ndarray, optional
        ``(samples,)`` non-negative weights; pixels weigh the same.
    floor : float, default: 1e-4

    Examples
    --------
    >>> import numpy as np
    >>> from sss_core.analysis.metrics import contrast_stops, noise_aware_contrast_stops
    >>> grey = np.geomspace(1.0, 1024.0, 1001)
    >>> round(noise_aware_contrast_stops(grey, grey), 2), round(contrast_stops(grey), 2)  # noiseless: the same
    (9.0, 9.0)
    >>> truth = np.concatenate([np.full(500, 1.0), np.geomspace(1.0, 256.0, 500)])  # a dark half, then 8 stops
    >>> rng = np.random.default_rng(0)  # each half's relative noise 1/sqrt(2 truth), the mean's 0.5 in the dark
    >>> a, b = (rng.gamma(2 * truth, 0.5) for _ in range(2))
    >>> [round(c, 1) for c in (contrast_stops(truth), contrast_stops((a + b) / 2), noise_aware_contrast_stops(a, b))]
    [7.2, 8.5, 7.1]
    """
    levels = [max(0.5 * (band.read_level + other.read_level), band.tiny)
              for band, other in _cross_bands(half_a, half_b, weights=weights, floor=floor)]
    if not levels:
        return 0.0
    return float(np.log2(levels[1] / levels[0]))


def noise_aware_contrast_noise(
    half_a: NDArray[np.floating],
    half_b: NDArray[np.floating],
    variance: NDArray[np.floating],
    *,
    weights: NDArray[np.floating] | None = None,
    floor: float = 1e-4,
) -> tuple[float, float]:
    """Each half's relative noise among the samples :func:`noise_aware_contrast_stops` picks, at its low and high percentile.

    For each percentile, the larger over the two ways round (picked by A, by
    B) of the weighted median of σ_half / L over the picked samples, L the
    band's level as the other half reads it and σ_half = sqrt(2) σ_L (σ_L = Σ_c w_c σ_c from
    the ``variance`` of the halves' mean, as :func:`contrast_noise` takes it;
    a half of half the samples has twice the variance). A picked sample at or
    below the floor counts :data:`FLOORED_NOISE` (1): where a half leaves more
    samples unlit than the band holds, the band is every unlit sample and the
    percentile is not resolved at all.

    The noise-aware contrast is low (never high) by what the picking noise
    mixes into the band: samples whose truth lies nearer the middle. How much
    depends on how fast the truth's distribution falls at the percentile
    (nothing inside a plateau of equal values, the dark side of a back-lit
    body), so :data:`NOISE_AWARE_NOISE_LIMITS` bounds the two ends apart.

    Parameters
    ----------
    half_a, half_b : numpy.ndarray
        As for :func:`noise_aware_contrast_stops`.
    variance : numpy.ndarray
        The variance of each value of the halves' mean (the estimate's own), of their shape.
    weights : numpy.ndarray, optional
    floor : float, default: 1e-4

    Examples
    --------
    >>> import numpy as np
    >>> from sss_core.analysis.metrics import noise_aware_contrast_noise
    >>> grey = np.geomspace(1.0, 1024.0, 1000)
    >>> [round(x, 2) for x in noise_aware_contrast_noise(grey, grey, (0.05 * grey) ** 2)]  # each half 0.05 sqrt(2)
    [0.07, 0.07]
    >>> unlit = np.concatenate([np.zeros(100), grey])
    >>> noise_aware_contrast_noise(unlit, unlit, np.zeros(1100))[0]
    1.0
    """
    half = _samples(half_a, "half")
    var = np.asarray(variance, dtype=np.float64)
    var = var[:, None] if var.ndim == 1 else var
    if var.shape != half.shape:
        raise SSSInputError(f"The variance must have the halves' shape, {half.shape}; got {var.shape}.")
    sd_half = np.sqrt(2.0) * _luminance_sd(var)
    noise = []
    for pair in _cross_bands(half_a, half_b, weights=weights, floor=floor):
        worst = 0.0
        for band in pair:
            # Relative to the band's level as the other half reads it: the picking half's own values are those
            # its noise made dark (or bright), so the noise over them would read larger (smaller) than it is.
            relative = np.where(band.chosen > band.tiny, sd_half[band.picked] / max(band.read_level, band.tiny),
                                FLOORED_NOISE)
            # A level read at the floor (most of the picked samples unlit in the other half) is no measurement.
            worst = max(worst, FLOORED_NOISE if band.read_level <= band.tiny
                        else weighted_quantile(relative, 0.5, band.weights))
        noise.append(float(worst))
    if not noise:
        return FLOORED_NOISE, FLOORED_NOISE
    return noise[0], noise[1]


#: The noise-aware contrast is trusted while each half's relative noise at its percentiles
#: (:func:`noise_aware_contrast_noise`) is at most these, at the low and at the high one. In synthetic tests
#: (luminance spread evenly in log, log-normal, a dark plateau under a ramp; 3-7 stops; gamma noise falling
#: with brightness as a path tracer's or the same everywhere; ``scripts/noise_aware_contrast_check.py``) it was
#: then at most 0.34 stops low; the bright end is bound harder because there the truth's distribution falls
#: fast, so noise mixes more in.
NOISE_AWARE_NOISE_LIMITS = (0.5, 0.25)


@dataclass(frozen=True)
class _Band:
    """The samples one half picks around one percentile (their values in it) and the level the other half reads."""

    picked: NDArray[np.bool_]
    chosen: NDArray[np.float64]
    weights: NDArray[np.float64]
    read_level: float
    tiny: float


def _cross_bands(half_a: NDArray[np.floating], half_b: NDArray[np.floating], *,
                 weights: NDArray[np.floating] | None, floor: float) -> list[tuple[_Band, _Band]]:
    """For the low and the high percentile: the band picked by A and read in B, and the reverse (empty: all black)."""
    if not np.isfinite(floor) or floor <= 0:
        raise SSSInputError(f"The log floor must be a positive fraction; got {floor}.")
    lum_a, lum_b = (luminance(_samples(half, "half")) for half in (half_a, half_b))
    if lum_a.shape != lum_b.shape:
        raise SSSInputError(f"The two halves must have the same samples; got {lum_a.shape[0]} and {lum_b.shape[0]}.")
    w = _sample_weights(weights, len(lum_a))
    finite = np.isfinite(lum_a) & np.isfinite(lum_b)
    if not np.any(finite & (w > 0)):
        raise SSSInputError("There is nothing to take a contrast of: the halves have no finite samples.")
    w = np.where(finite, w, 0.0)
    lum_a, lum_b = np.where(finite, lum_a, 0.0), np.where(finite, lum_b, 0.0)
    brightest = float(np.max((lum_a + lum_b)[w > 0])) / 2.0
    if brightest <= 0:
        return []
    tiny = floor * brightest
    pairs = []
    for percentile in (CONTRAST_LOW, CONTRAST_HIGH):
        bands = []
        for chosen, read in ((lum_a, lum_b), (lum_b, lum_a)):
            floored = np.maximum(chosen, tiny)
            picked = _percentile_band(floored, w, percentile)
            band_w = w[picked]
            total = float(np.sum(band_w))
            # The picking half's own percentile over its own mean on the band: 1 where the band is straight, and
            # what turns a mean over a curved band (a steep bright end) into the percentile, exactly when A = B.
            shape = weighted_quantile(floored, percentile, w) / (float(np.sum(band_w * floored[picked])) / total)
            level = float(np.sum(band_w * read[picked])) / total * shape
            bands.append(_Band(picked, chosen[picked], band_w, level, tiny))
        pairs.append((bands[0], bands[1]))
    return pairs


def _luminance_sd(variance: NDArray[np.float64]) -> NDArray[np.float64]:
    """The luminance of each sample's standard deviation per channel, from ``(samples, 1 or 3)`` variances; an
    unmeasured (non-finite) or negative variance counts as none."""
    return luminance(np.sqrt(np.maximum(np.where(np.isfinite(variance), variance, 0.0), 0.0)))


def _samples(values: NDArray[np.floating], what: str) -> NDArray[np.float64]:
    """``values`` as ``(samples, 1 or 3)`` floats; one sentence otherwise."""
    array = np.asarray(values, dtype=np.float64)
    array = array[:, None] if array.ndim == 1 else array
    if array.ndim != 2 or array.shape[1] not in (1, 3):
        raise SSSInputError(f"Contrast is taken over (samples, 3) RGB or (samples,) grey values; the {what} has "
                            f"shape {array.shape}.")
    return array


def _sample_weights(weights: NDArray[np.floating] | None, count: int) -> NDArray[np.float64]:
    """``weights`` as ``(count,)`` (ones by default); one sentence when they are not finite non-negative numbers."""
    w = np.ones(count) if weights is None else np.asarray(weights, dtype=np.float64).reshape(-1)
    if len(w) != count or np.any(w < 0) or not np.all(np.isfinite(w)):
        raise SSSInputError(f"The weights must be {count} finite non-negative numbers, one per sample.")
    return w
