"""The comparison engine: run every method on one scene and measure each against the reference.

Faults are kept per method. A method that fails to load, raises (any
``Exception``, and ``SystemExit`` too: a plugin may not end the program), or
returns something that is not a usable estimate (wrong shapes, NaN or
infinite values) is left out with its reason in :attr:`Comparison.skipped`
and an :class:`~sss_core.warnings.SSSWarning`, and the others go on; when
that method is the reference, the comparison is refused in one sentence.
A reference that is black or negative everywhere it is compared gives no
measure at all, so it is refused too rather than reported as a match.

Noise. Where an estimate carries its ``image_variance`` (the path tracer's),
the comparison takes it out of the metrics (``relative_rmse_debiased``, see
:mod:`sss_core.analysis.metrics`), reports the reference's relative noise
(:attr:`Comparison.reference_relative_noise`). Where it also carries two
independent ``image_halves``, its contrast is measured a second time so that
the noise does not inflate it (:attr:`MethodResult.contrast_stops_noise_aware`,
:func:`sss_core.analysis.metrics.noise_aware_contrast_stops`), and that one
is the contrast the others are judged against; a contrast that even so is
not to be trusted is flagged (:attr:`MethodResult.contrast_trusted`).

Cancelling is the pipeline's mechanism: ``should_stop(method)`` is asked before
each method, at each of its progress reports and after it returns; when it
answers True, :class:`~sss_core.errors.Cancelled` (a ``BaseException``)
ends the comparison, even through a plugin that catches ``Exception``.
"""

from __future__ import annotations

import time
import warnings
from collections.abc import Callable, Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from sss_core.analysis.metrics import (
    best_scale,
    comparison_metrics,
    contrast_noise,
    contrast_stops,
    luminance,
    noise_aware_contrast_noise,
    noise_aware_contrast_stops,
    relative_noise,
    vertex_area_weights,
)
from sss_core.compare.result import Comparison, MethodResult, Space
from sss_core.errors import Cancelled, SSSInputError
from sss_core.plugins import (
    ComparisonMethod,
    MethodEstimate,
    ProgressCallback,
    available_methods,
    check_method_name,
    get_method,
    method_options,
    no_progress,
)
from sss_core.warnings import SSSWarning

if TYPE_CHECKING:
    from sss_core.geometry.camera import Camera
    from sss_core.geometry.mesh import Mesh
    from sss_core.result import SceneResult

DEFAULT_METHOD = "tet-diffusion"
UNDER_TEST = "dijkstra"


class MethodFault(Exception):
    """A method returned something that is not a usable estimate (it is left out, as a crash is)."""


def _resolve(entry: str | ComparisonMethod) -> ComparisonMethod:
    if isinstance(entry, str):
        return get_method(entry)
    if not isinstance(entry, ComparisonMethod):
        raise SSSInputError(
            f"{entry!r} is neither a method name nor an object with 'name', 'label' and 'estimate'."
        )
    return entry


def check_estimate(estimate: Any, scene: SceneResult) -> MethodEstimate:
    """``estimate`` when it is a usable :class:`MethodEstimate` for ``scene``; :class:`MethodFault` otherwise.

    Shapes must fit the scene, and the per-vertex values and the image must be
    finite (NaN or infinity would poison every metric).
    """
    if not isinstance(estimate, MethodEstimate):
        raise MethodFault(f"estimate() returned {type(estimate).__name__}, not a MethodEstimate")
    shape = np.shape(estimate.vertex_radiance)
    if shape != (len(scene.mesh.vertices), 3):
        raise MethodFault(f"its vertex_radiance has shape {shape}, not ({len(scene.mesh.vertices)}, 3)")
    if estimate.image is not None and (np.ndim(estimate.image) != 3 or np.shape(estimate.image)[2] != 3):
        raise MethodFault(f"its image has shape {np.shape(estimate.image)}, not (height, width, 3)")
    if estimate.image_variance is not None and (estimate.image is None
                                                or np.shape(estimate.image_variance) != np.shape(estimate.image)):
        raise MethodFault(f"its image_variance has shape {np.shape(estimate.image_variance)}, not its image's "
                          f"{np.shape(estimate.image) if estimate.image is not None else '(it has no image)'}")
    for what, values in (("vertex_radiance", estimate.vertex_radiance), ("image", estimate.image),
                         ("image_variance", estimate.image_variance)):
        if values is None:
            continue
        try:
            bad = int(np.count_nonzero(~np.isfinite(np.asarray(values, dtype=np.float64))))
        except (TypeError, ValueError) as error:
            raise MethodFault(f"its {what} is not numbers ({error})") from None
        if bad:
            raise MethodFault(f"its {what} has {bad} NaN or infinite values")
    if estimate.image_variance is not None and np.any(np.asarray(estimate.image_variance, dtype=np.float64) < 0):
        raise MethodFault("its image_variance has negative values")
    if estimate.image_halves is not None:
        wanted = (2, *np.shape(estimate.image)) if estimate.image is not None else None
        if wanted is None or np.shape(estimate.image_halves) != wanted:
            raise MethodFault(f"its image_halves has shape {np.shape(estimate.image_halves)}, not "
                              f"{wanted if wanted is not None else '(2, its image shape): it has no image'}")
        try:
            bad = int(np.count_nonzero(~np.isfinite(np.asarray(estimate.image_halves, dtype=np.float64))))
        except (TypeError, ValueError) as error:
            raise MethodFault(f"its image_halves is not numbers ({error})") from None
        if bad:
            raise MethodFault(f"its image_halves has {bad} NaN or infinite values")
    return estimate


#: Negative radiance within this fraction of the largest magnitude is rounding (a float32 renderer's), read as 0.
ROUNDING_NEGATIVE = 1e-6


def without_rounding_negatives(values: NDArray[np.floating]) -> NDArray[np.float64]:
    """``values`` with negatives of rounding size (≤ :data:`ROUNDING_NEGATIVE` × the largest magnitude) set to 0.

    Mitsuba's grid media give a few pixels of -1e-25 on a veined sphere whose
    brightest pixel is 0.27: float noise, not light, which must not make the
    reference "negative". Larger negatives are kept, for the check to refuse.

    Examples
    --------
    >>> import numpy as np
    >>> from sss_core.compare.engine import without_rounding_negatives
    >>> without_rounding_negatives(np.array([0.27, -1e-25, -0.1])).tolist()
    [0.27, 0.0, -0.1]
    """
    array = np.asarray(values, dtype=np.float64)
    if array.size == 0:
        return array
    tolerance = ROUNDING_NEGATIVE * float(np.max(np.abs(array)))
    return np.where((array < 0) & (array >= -tolerance), 0.0, array)


def _check_reference(name: str, values: NDArray[np.float64]) -> None:
    """Refuse a reference nothing can be measured against: negative, or black on every compared sample."""
    negative = int(np.count_nonzero(values < 0))
    if negative:
        raise SSSInputError(
            f"The reference method '{name}' gave negative radiance at {negative} samples, which no light can give, "
            "so the others cannot be measured against it; fix that method or choose another --reference."
        )
    if not np.any(luminance(values) > 0):
        raise SSSInputError(
            f"The reference method '{name}' is black on every compared sample, so any estimate would match it after "
            "scaling; light the object (check the light's direction) or choose another --reference."
        )


def _surface_image(mesh: Mesh, values: NDArray[np.float64], camera: Camera, width: int,
                   height: int) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    from sss_core.geometry.raster import render_linear_image

    return render_linear_image(mesh, values, camera, width, height)


def compare(
    scene: SceneResult,
    methods: Sequence[str | ComparisonMethod],
    *,
    reference: str | None = None,
    camera: Camera | None = None,
    options: Mapping[str, Mapping[str, Any]] | None = None,
    progress: ProgressCallback | None = None,
    should_stop: Callable[[str], bool] | None = None,
    skip_refusals: bool = False,
) -> Comparison:
    """Run comparison methods on a scene and measure them against a reference.

    Parameters
    ----------
    scene : SceneResult
        The pipeline's result; every method works from it.
    methods : sequence of str or ComparisonMethod
        Method names (see :func:`sss_core.plugins.available_methods`) or method
        objects; ``"dijkstra"`` is the project's own result.
    reference : str, optional
        The name of the method the others are measured against; by default the
        first one that is not ``dijkstra``. It is added to ``methods`` if missing.
    camera : Camera, optional
        Given to the methods (a path tracer renders with it); default
        :func:`sss_core.geometry.camera.default_camera` of the scene's mesh.
    options : dict, optional
        Options per method name, e.g. ``{"tet-diffusion": {"edge_length_fac": 0.02}}``;
        validated by each method's declared options (:func:`sss_core.plugins.validate_options`)
        before any method runs.
    progress : callable, optional
        ``progress(fraction, message)`` over the whole comparison.
    should_stop : callable, optional
        ``should_stop(method_name)`` is asked before each method, at each of its
        progress reports and after it returns, as the pipeline asks
        ``should_stop(stage)``; True ends the comparison with
        :class:`~sss_core.errors.Cancelled`.
    skip_refusals : bool, default: False
        A method other than the reference that refuses the scene in a sentence
        (:class:`~sss_core.errors.SSSInputError`, e.g. the dipole and a
        heterogeneous material) is left out with that sentence as its reason,
        as a failing one is, instead of ending the comparison (the suite, which
        runs every method on every scene, asks for this).

    Returns
    -------
    Comparison

    Examples
    --------
    >>> from sss_core.compare import compare
    >>> from sss_core.pipeline import Pipeline
    >>> from sss_core.settings import SceneSettings
    >>> scene = Pipeline().update(SceneSettings(model="sphere", resolution=16, shadow_map_resolution=64))
    >>> result = compare(scene, ["dijkstra"])
    >>> result.reference, result.space, list(result.results)
    ('dijkstra', 'vertex', ['dijkstra'])
    """
    from sss_core.geometry.camera import default_camera

    if isinstance(methods, str):
        methods = [m for m in methods.split(",") if m]
    if not methods:
        raise SSSInputError(f"Name at least one comparison method; the known ones are {', '.join(available_methods())}.")
    options = dict(options or {})
    report = progress or no_progress
    stop = should_stop or (lambda name: False)
    timings: dict[str, float] = {}
    names = [m if isinstance(m, str) else str(getattr(m, "name", "")) for m in methods]
    if reference is None:
        reference = next((n for n in names if n != UNDER_TEST), names[0])
    entries: list[str | ComparisonMethod] = list(methods)
    if reference not in names:
        entries.insert(0, reference)
        names.insert(0, reference)
    if len(set(names)) != len(names):
        raise SSSInputError(f"Each comparison method may be named once; got {', '.join(names)}.")
    unknown_options = set(options) - set(names)
    if unknown_options:
        raise SSSInputError(f"Options were given for {sorted(unknown_options)}, which are not being compared.")
    for name, entry in zip(names, entries, strict=True):
        if isinstance(entry, str):
            check_method_name(name)
    compared = [n for n in names if n != UNDER_TEST]
    if scene.light_inside and compared:
        raise SSSInputError(
            f"The comparison methods ({', '.join(compared)}) model light entering through the surface, and this point "
            "light is inside the object; compare with a light outside it, or show this scene with sss render.")
    camera = camera or default_camera(scene.mesh)

    # Load every method and check every option before any of them runs: a bad option costs no minutes.
    skipped: dict[str, str] = {}
    loaded: dict[str, tuple[ComparisonMethod, Any, float]] = {}
    for name, entry in zip(names, entries, strict=True):
        start = time.perf_counter()
        try:
            method = _resolve(entry)
        except SSSInputError as error:
            if name == reference or not isinstance(entry, str):
                raise
            skipped[name] = str(error)  # get_method has already warned with the cause
            continue
        loaded[name] = (method, method_options(method, options.get(name)), (time.perf_counter() - start) * 1000.0)

    estimates: dict[str, tuple[str, MethodEstimate, float]] = {}
    for index, name in enumerate(names):
        if name not in loaded:
            continue
        method, method_opts, load_ms = loaded[name]
        low, high = index / len(names), (index + 1) / len(names)

        def method_progress(fraction: float, message: str, low: float = low, high: float = high,
                            name: str = name) -> None:
            if stop(name):
                raise Cancelled(f"the comparison was stopped during {name}")
            report(0.95 * (low + (high - low) * min(max(fraction, 0.0), 1.0)), f"{name}: {message}")

        if stop(name):
            raise Cancelled(f"the comparison was stopped before {name}")
        report(0.95 * low, f"{name}: starting")
        start = time.perf_counter()
        try:
            estimate = check_estimate(method.estimate(scene, camera=camera, options=method_opts,
                                                      progress=method_progress), scene)
        except SSSInputError as refusal:
            if not skip_refusals or name == reference:
                raise  # bad options or scene: the person can fix it
            warnings.warn(f"The comparison method '{name}' refused this scene and is left out: {refusal}",
                          SSSWarning, stacklevel=2)
            skipped[name] = f"refused: {refusal}"
            continue
        except (Exception, SystemExit) as error:  # a plugin's bug (or exit) becomes that method's failure
            if stop(name):
                raise Cancelled(f"the comparison was stopped during {name}") from None
            reason = f"{type(error).__name__}: {error}" if str(error) else type(error).__name__
            if isinstance(error, SystemExit):
                reason = f"it raised SystemExit({error.code!r}), which would have ended the program"
            if name == reference:
                raise SSSInputError(
                    f"The reference method '{name}' failed ({reason}); choose another with --reference."
                ) from None
            warnings.warn(f"The comparison method '{name}' failed and is left out: {reason}", SSSWarning, stacklevel=2)
            skipped[name] = reason
            continue
        if stop(name):  # a method that swallowed Cancelled still ends here
            raise Cancelled(f"the comparison was stopped after {name}")
        wall = (time.perf_counter() - start) * 1000.0 + load_ms
        timings[f"method_{name}"] = wall
        estimates[name] = (str(getattr(method, "label", name)), estimate, wall)

    report(0.95, "metrics")
    start = time.perf_counter()
    ref_estimate = estimates[reference][1]
    space: Space = "image" if ref_estimate.image is not None else "vertex"
    results: dict[str, MethodResult] = {}
    weights = vertex_area_weights(scene.mesh)
    ref_vertices = without_rounding_negatives(np.asarray(ref_estimate.vertex_radiance, dtype=np.float64))
    if space == "image":
        ref_image = without_rounding_negatives(np.asarray(ref_estimate.image, dtype=np.float64))
        # The mask is the object's in the camera; with the reference alone, its own vertices give it.
        others = {name: estimate for name, (_, estimate, _) in estimates.items() if name != reference} or {
            reference: ref_estimate}
        images, mask = method_images(scene.mesh, others, camera, ref_image.shape[1], ref_image.shape[0])
        if len(estimates) > 1:
            _check_reference(reference, ref_image[mask])
    elif len(estimates) > 1:
        _check_reference(reference, ref_vertices[weights > 0])
    # The noise of a Monte Carlo estimate (the path tracer's) on the compared pixels, and its two independent
    # halves; None where none is given.
    variances: dict[str, NDArray[np.float64] | None] = {name: None for name in estimates}
    halves: dict[str, NDArray[np.float64] | None] = {name: None for name in estimates}
    if space == "image":
        for name, (_, estimate, _) in estimates.items():
            # Its own image is what is compared (method_images) when it has the reference's size.
            if estimate.image is None or np.shape(estimate.image)[:2] != ref_image.shape[:2]:
                continue
            if estimate.image_variance is not None:
                variances[name] = np.asarray(estimate.image_variance, dtype=np.float64)[mask]
            if estimate.image_halves is not None:
                halves[name] = without_rounding_negatives(np.asarray(estimate.image_halves, dtype=np.float64))[:, mask]
    ref_variance = variances[reference]
    reference_noise = (relative_noise(ref_image[mask], ref_variance) if space == "image" and ref_variance is not None
                       and mask.any() else None)
    for name, (label, estimate, wall) in estimates.items():
        metrics: dict[str, float] | None = None
        # In image space the reference's per-vertex values are only its visible pixels (a path
        # tracer sees no hidden vertex), so only the image on the object's mask is compared.
        if space == "image":
            samples = ref_image[mask] if name == reference else images[name][mask]
            sample_weights = None
        else:
            samples = ref_vertices if name == reference else np.asarray(estimate.vertex_radiance, dtype=np.float64)
            sample_weights = weights
        if name != reference:
            if space == "image":
                metrics = comparison_metrics(samples, ref_image[mask], reference_variance=ref_variance,
                                             estimate_variance=variances[name])
            else:
                metrics = comparison_metrics(samples, ref_vertices, weights=weights)
        own_variance, own_halves = variances[name], halves[name]
        noise_at_contrast = (contrast_noise(samples, own_variance) if own_variance is not None and len(samples)
                             else None)
        noise_aware = halves_noise = None
        if own_halves is not None and len(samples):
            noise_aware = noise_aware_contrast_stops(own_halves[0], own_halves[1])
            # Without a variance the halves' noise is unknown: the noise-aware contrast is then not trusted.
            halves_noise = (noise_aware_contrast_noise(own_halves[0], own_halves[1], own_variance)
                            if own_variance is not None else None)
        results[name] = MethodResult(name, label, estimate, wall, metrics, _contrast_or_nan(samples, sample_weights),
                                     noise_at_contrast, noise_aware, halves_noise)
    timings["metrics"] = (time.perf_counter() - start) * 1000.0
    report(1.0, "comparison done")
    return Comparison(scene, reference, space, results, camera, timings, skipped, reference_noise)


def _contrast_or_nan(samples: NDArray[np.float64], weights: NDArray[np.float64] | None) -> float:
    """:func:`sss_core.analysis.metrics.contrast_stops`, or NaN where there is nothing to measure (no sample on the mask)."""
    if len(samples) == 0 or (weights is not None and not np.any(weights > 0)):
        return float("nan")
    return contrast_stops(samples, weights=weights)


def method_images(mesh: Mesh, estimates: Mapping[str, MethodEstimate], camera: Camera, width: int,
                  height: int) -> tuple[dict[str, NDArray[np.float64]], NDArray[np.bool_]]:
    """Each estimate in image space: its own image when it has one of this size, else its vertices ray-cast.

    All the per-vertex estimates go through one ray cast, stacked as channels.
    """
    names = list(estimates)
    stacked = np.concatenate([np.asarray(estimates[n].vertex_radiance, dtype=np.float64) for n in names], axis=1)
    image, mask = _surface_image(mesh, stacked, camera, width, height)
    images: dict[str, NDArray[np.float64]] = {}
    for index, name in enumerate(names):
        own = estimates[name].image
        if own is not None and np.shape(own)[:2] == (height, width):
            images[name] = np.asarray(own, dtype=np.float64)
        else:
            images[name] = image[..., 3 * index:3 * index + 3]
    return images, mask



def difference_maps(
    comparison: Comparison, name: str, *, floor: float = 1e-4, scaled: bool = True
) -> tuple[NDArray[np.float64], NDArray[np.float64] | None]:
    """log₂ of one method's luminance over the reference's: per vertex and per voxel.

    The volume map is given where both the method and the reference have a
    volume field (NaN outside the object), for slices; it is None otherwise.
    Values below ``floor`` × the reference's largest luminance are raised to it.
    With ``scaled`` (default) the surface map is taken after the method's best
    scale factor, and the volume map after a best scale of its own: methods'
    volume fields need not be the same quantity (radiance along the best path,
    fluence / 4π), only proportional where they agree. ``scaled=False`` compares
    the raw values.

    Examples
    --------
    >>> from sss_core.compare import compare, difference_maps
    >>> from sss_core.pipeline import Pipeline
    >>> from sss_core.settings import SceneSettings
    >>> scene = Pipeline().update(SceneSettings(model="sphere", resolution=16, shadow_map_resolution=64))
    >>> surface, volume = difference_maps(compare(scene, ["dijkstra"]), "dijkstra")
    >>> float(abs(surface).max()), volume.shape == scene.grid.shape
    (0.0, True)
    """
    if name not in comparison.results:
        raise SSSInputError(f"'{name}' is not in this comparison; it has {', '.join(comparison.results)}.")
    result, reference = comparison.results[name], comparison.results[comparison.reference].estimate
    surface_scale = result.metrics["scale"] if (scaled and result.metrics) else 1.0

    def log_ratio(values: NDArray[np.float64], against: NDArray[np.float64], scale: float) -> NDArray[np.float64]:
        lum, lum_ref = luminance(scale * np.asarray(values)), luminance(np.asarray(against))
        tiny = floor * max(float(np.nanmax(lum_ref)) if lum_ref.size else 0.0, 1e-300)
        return np.asarray(np.log2(np.maximum(lum, tiny) / np.maximum(lum_ref, tiny)), dtype=np.float64)

    surface = log_ratio(result.estimate.vertex_radiance, reference.vertex_radiance, surface_scale)
    volume = None
    if result.estimate.volume_radiance is not None and reference.volume_radiance is not None:
        occupied = comparison.scene.grid.occupancy
        volume_scale = 1.0
        if scaled:
            volume_scale = best_scale(np.asarray(result.estimate.volume_radiance)[occupied],
                                      np.asarray(reference.volume_radiance)[occupied])
        volume = log_ratio(result.estimate.volume_radiance, reference.volume_radiance, volume_scale)
        volume[~occupied] = np.nan
    return surface, volume
