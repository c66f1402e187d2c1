"""Compare the shortest-path method with other estimates of the same scene: metrics, a PNG panel, JSON.

:func:`compare` runs every named :class:`~sss_core.plugins.ComparisonMethod`
on one :class:`~sss_core.pipeline.SceneResult` and measures each against a
reference method after the best single scale factor (see
:mod:`sss_core.metrics`).

Where the comparison happens
----------------------------
``vertex`` (the usual case)
    Every method gives radiance per scene-mesh vertex; samples are the
    vertices, weighted by their share of the surface area.
``image``
    When the reference returns an ``image`` (a path tracer rendering with the
    comparison's camera), the others are put in the same image space, either
    their own ``image`` of the same size or their per-vertex values
    ray-cast through :func:`sss_core.raster.render_linear_image`, and the
    metrics are taken over the pixels where the object is seen.

The reference defaults to the first method that is not ``dijkstra`` (the
method under test); a method that fails to load or crashes is skipped with
an :class:`~sss_core.warnings.SSSWarning`, unless it is the reference.

``sss compare`` is :func:`add_compare_arguments` plus :func:`run_compare`.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
from numpy.typing import NDArray

from sss_core.errors import SSSInputError
from sss_core.metrics import best_scale, comparison_metrics, luminance, vertex_area_weights
from sss_core.plugins import ComparisonMethod, MethodEstimate, ProgressCallback, available_methods, get_method
from sss_core.warnings import SSSWarning

if TYPE_CHECKING:
    from sss_core.camera import Camera
    from sss_core.mesh import Mesh
    from sss_core.pipeline import SceneResult

Space = Literal["vertex", "image"]
DEFAULT_METHOD = "tet-diffusion"
UNDER_TEST = "dijkstra"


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
    """

    name: str
    label: str
    estimate: MethodEstimate
    wall_ms: float
    metrics: dict[str, float] | None = None


@dataclass(frozen=True, eq=False)
class Comparison:
    """The outcome of :func:`compare`.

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
        Methods that failed, with the reason.
    """

    scene: SceneResult
    reference: str
    space: Space
    results: dict[str, MethodResult]
    camera: Camera
    timings_ms: dict[str, float] = field(default_factory=dict)
    skipped: dict[str, str] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-ready values: settings, statistics, per-method timings, info and metrics."""
        return _plain({
            "scene": self.scene.settings.to_dict(),
            "statistics": self.scene.statistics(),
            "reference": self.reference,
            "space": self.space,
            "camera": {"position": self.camera.position, "focal_point": self.camera.focal_point,
                       "view_up": self.camera.view_up, "view_angle": self.camera.view_angle},
            "methods": {
                name: {"label": r.label, "wall_ms": r.wall_ms, "timings_ms": r.estimate.timings_ms,
                       "info": r.estimate.info, "metrics": r.metrics,
                       "has_volume": r.estimate.volume_radiance is not None, "has_image": r.estimate.image is not None}
                for name, r in self.results.items()
            },
            "skipped": self.skipped,
            "timings_ms": self.timings_ms,
            "machine": {"platform": platform.platform(), "processor": platform.processor() or platform.machine(),
                        "cpu_count": os.cpu_count(), "python": platform.python_version()},
        })


def _plain(value: Any) -> Any:
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return _plain(value.tolist())
    if isinstance(value, np.generic):
        return _plain(value.item())
    if isinstance(value, float) and not np.isfinite(value):
        return None  # JSON has no NaN or infinity
    return value


def _resolve(entry: str | ComparisonMethod) -> ComparisonMethod:
    if isinstance(entry, str):
        return get_method(entry)
    if not isinstance(entry, ComparisonMethod):
        raise SSSInputError(
            f"{entry!r} is neither a method name nor an object with 'name', 'label' and 'estimate'."
        )
    return entry


def _check_estimate(name: str, estimate: Any, scene: SceneResult) -> MethodEstimate:
    if not isinstance(estimate, MethodEstimate):
        raise TypeError(f"estimate() returned {type(estimate).__name__}, not a MethodEstimate")
    shape = np.shape(estimate.vertex_radiance)
    if shape != (len(scene.mesh.vertices), 3):
        raise TypeError(f"its vertex_radiance has shape {shape}, not ({len(scene.mesh.vertices)}, 3)")
    if estimate.image is not None and (np.ndim(estimate.image) != 3 or np.shape(estimate.image)[2] != 3):
        raise TypeError(f"its image has shape {np.shape(estimate.image)}, not (height, width, 3)")
    return estimate


def _surface_image(mesh: Mesh, values: NDArray[np.float64], camera: Camera, width: int,
                   height: int) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    from sss_core.raster import render_linear_image

    return render_linear_image(mesh, values, camera, width, height)


def compare(
    scene: SceneResult,
    methods: Sequence[str | ComparisonMethod],
    *,
    reference: str | None = None,
    camera: Camera | None = None,
    options: Mapping[str, Mapping[str, Any]] | None = None,
    progress: ProgressCallback | None = None,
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
        :func:`sss_core.camera.default_camera` of the scene's mesh.
    options : dict, optional
        Options per method name, e.g. ``{"tet-diffusion": {"edge_length_fac": 0.02}}``.
    progress : callable, optional
        ``progress(fraction, message)`` over the whole comparison. It is also
        the way to stop a comparison: an exception that is not an
        ``Exception`` subclass (e.g. a ``BaseException`` of the caller's own)
        raised from it is never caught here and ends the run.

    Returns
    -------
    Comparison

    Examples
    --------
    >>> from sss_core.compare import compare
    >>> from sss_core.pipeline import Pipeline, SceneSettings
    >>> scene = Pipeline().update(SceneSettings(model="sphere", resolution=16, shadow_map_resolution=64))
    >>> result = compare(scene, ["dijkstra"])
    >>> result.reference, result.space, list(result.results)
    ('dijkstra', 'vertex', ['dijkstra'])
    """
    from sss_core.camera import default_camera

    if isinstance(methods, str):
        methods = [m for m in methods.split(",") if m]
    if not methods:
        raise SSSInputError(f"Name at least one comparison method; the known ones are {', '.join(available_methods())}.")
    options = dict(options or {})
    report = progress or (lambda fraction, message: None)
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
        if isinstance(entry, str) and name not in available_methods():
            raise SSSInputError(f"Unknown comparison method '{name}'; the known ones are {', '.join(available_methods())}.")
    camera = camera or default_camera(scene.mesh)

    estimates: dict[str, tuple[str, MethodEstimate, float]] = {}
    skipped: dict[str, str] = {}
    for index, (name, entry) in enumerate(zip(names, entries, strict=True)):
        low, high = index / len(names), (index + 1) / len(names)

        def method_progress(fraction: float, message: str, low: float = low, high: float = high,
                            name: str = name) -> None:
            report(0.95 * (low + (high - low) * min(max(fraction, 0.0), 1.0)), f"{name}: {message}")

        report(0.95 * low, f"{name}: starting")
        start = time.perf_counter()
        try:
            method = _resolve(entry)
        except SSSInputError as error:
            if name == reference or not isinstance(entry, str):
                raise
            # get_method has already warned with the cause; a broken plugin must not stop the others.
            skipped[name] = str(error)
            continue
        try:
            estimate = _check_estimate(name, method.estimate(
                scene, camera=camera, options=options.get(name), progress=method_progress), scene)
        except SSSInputError:
            raise  # bad options or scene: the person can fix it
        except Exception as error:  # a plugin's bug becomes a warning, as a broken plugin does
            reason = f"{type(error).__name__}: {error}"
            if name == reference:
                raise SSSInputError(
                    f"The reference method '{name}' failed ({reason}); choose another with --reference."
                ) from error
            warnings.warn(f"The comparison method '{name}' failed and is left out: {reason}", SSSWarning, stacklevel=2)
            skipped[name] = reason
            continue
        wall = (time.perf_counter() - start) * 1000.0
        timings[f"method_{name}"] = wall
        estimates[name] = (str(getattr(method, "label", name)), estimate, wall)

    report(0.95, "metrics")
    start = time.perf_counter()
    ref_estimate = estimates[reference][1]
    space: Space = "image" if ref_estimate.image is not None else "vertex"
    results: dict[str, MethodResult] = {}
    weights = vertex_area_weights(scene.mesh)
    if space == "image":
        ref_image = np.asarray(ref_estimate.image, dtype=np.float64)
        others = {name: estimate for name, (_, estimate, _) in estimates.items() if name != reference}
        images, mask = _method_images(scene.mesh, others, camera, ref_image.shape[1], ref_image.shape[0])
        mask = mask & np.all(np.isfinite(ref_image), axis=-1)
    for name, (label, estimate, wall) in estimates.items():
        metrics: dict[str, float] | None = None
        if name != reference:
            # In image space the reference's per-vertex values are only its visible pixels (a path
            # tracer sees no hidden vertex), so only the image on the object's mask is compared.
            if space == "image":
                metrics = comparison_metrics(images[name][mask], ref_image[mask])
            else:
                metrics = comparison_metrics(estimate.vertex_radiance, ref_estimate.vertex_radiance, weights=weights)
        results[name] = MethodResult(name, label, estimate, wall, metrics)
    timings["metrics"] = (time.perf_counter() - start) * 1000.0
    report(1.0, "comparison done")
    return Comparison(scene, reference, space, results, camera, timings, skipped)


def _method_images(mesh: Mesh, estimates: Mapping[str, MethodEstimate], camera: Camera, width: int,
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
    >>> from sss_core.pipeline import Pipeline, SceneSettings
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


def write_panel(
    comparison: Comparison,
    path: str | os.PathLike[str],
    *,
    width: int = 480,
    height: int = 360,
    exposure: float = 0.0,
    stops: float = 2.0,
) -> Path:
    """Write the side-by-side PNG: each method shaded on the surface, and its difference from the reference.

    The top row shows every method after its best scale factor, all with the
    reference's exposure (its 99th-percentile luminance maps to 0.9 before
    ``exposure`` stops), in sRGB. The bottom row shows log₂ of each method's
    scaled luminance over the reference's, from −``stops`` (blue, too dark) to
    +``stops`` (red, too bright), and the figures.
    """
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    from sss_core.radiance import tone_map

    target = Path(path)
    if target.suffix.lower() != ".png":
        raise SSSInputError(f"The comparison panel is written as PNG; give a path ending in .png, not '{target}'.")
    if not target.parent.exists():
        raise SSSInputError(f"The folder '{target.parent}' does not exist; create it or choose another --out path.")
    results = comparison.results
    reference = results[comparison.reference].estimate
    if reference.image is not None:
        height, width = reference.image.shape[:2]
    raw, mask = _method_images(comparison.scene.mesh, {n: r.estimate for n, r in results.items()},
                               comparison.camera, width, height)
    images = {name: raw[name] * (r.metrics["scale"] if r.metrics else 1.0) for name, r in results.items()}
    ref_lum = luminance(images[comparison.reference])
    norm = float(np.quantile(ref_lum[mask], 0.99)) if mask.any() else 1.0
    norm = norm if norm > 0 else 1.0
    columns = len(results)
    tile_width = max(width / 100.0, 3.6)  # inches; room for the titles however small the images
    tile_height = tile_width * height / width
    figure, axes = plt.subplots(2, columns, figsize=(columns * tile_width, 2 * tile_height + 1.4), dpi=100,
                                squeeze=False, layout="constrained")
    colour_map = None
    for column, (name, result) in enumerate(results.items()):
        top, bottom = axes[0, column], axes[1, column]
        shown = tone_map(images[name] * (0.9 / norm), exposure=exposure)
        shown[~mask] = 40
        top.imshow(shown, interpolation="nearest")
        role = "reference" if name == comparison.reference else f"× {result.metrics['scale']:.3g}" if result.metrics else ""
        top.set_title(f"{result.label}\n{name} ({role}), {result.wall_ms / 1000.0:.2f} s", fontsize=9)
        if name == comparison.reference:
            bottom.axis("off")
            bottom.text(0.0, 1.0, _summary_text(comparison), va="top", ha="left", fontsize=8, family="monospace",
                        transform=bottom.transAxes)
        else:
            tiny = 1e-4 * max(float(ref_lum.max()), 1e-300)
            ratio = np.log2(np.maximum(luminance(images[name]), tiny) / np.maximum(ref_lum, tiny))
            ratio = np.where(mask, ratio, np.nan)
            colour_map = bottom.imshow(ratio, cmap="RdBu_r", vmin=-stops, vmax=stops, interpolation="nearest")
            assert result.metrics is not None
            bottom.set_xlabel(f"log2({name} / {comparison.reference}): rel. RMSE {result.metrics['relative_rmse']:.3f}, "
                              f"corr(log L) {result.metrics['correlation_log_luminance']:.3f}", fontsize=8)
        for axis in (top, bottom):
            axis.set_xticks([])
            axis.set_yticks([])
    if colour_map is not None:
        bar = figure.colorbar(colour_map, ax=list(axes[1]), orientation="horizontal", fraction=0.05, shrink=0.6)
        bar.set_label("stops (log2 ratio of luminance after the best scale)", fontsize=8)
    figure.suptitle(f"{comparison.scene.mesh.name}, {comparison.scene.material.description}: "
                    f"compared in {comparison.space} space against {comparison.reference}", fontsize=10)
    figure.savefig(target, dpi=100, pil_kwargs={"compress_level": 1})  # zlib's fastest: seconds saved on big panels
    plt.close(figure)
    return target


def _summary_text(comparison: Comparison) -> str:
    lines = [f"reference: {comparison.reference} ({comparison.space} space)", ""]
    for name, result in comparison.results.items():
        lines.append(f"{name}: {result.wall_ms / 1000.0:.2f} s")
        if result.metrics:
            m = result.metrics
            lines.append(f"  scale {m['scale']:.3g}, rel. RMSE {m['relative_rmse']:.3f}")
            lines.append(f"  corr log L {m['correlation_log_luminance']:.3f}, log RMSE {m['log_rmse_stops']:.2f} stops")
    for name, reason in comparison.skipped.items():
        lines.append(f"{name}: skipped ({reason[:40]})")
    return "\n".join(lines)


def write_comparison_json(comparison: Comparison, path: str | os.PathLike[str],
                          extra_timings: Mapping[str, float] | None = None) -> Path:
    """Write :meth:`Comparison.to_dict` (plus any ``extra_timings``) as JSON."""
    target = Path(path)
    if not target.parent.exists():
        raise SSSInputError(f"The folder '{target.parent}' does not exist; create it or choose another --json path.")
    document = comparison.to_dict()
    if extra_timings:
        document["timings_ms"].update(_plain(dict(extra_timings)))
    target.write_text(json.dumps(document, indent=2, allow_nan=False))
    return target


def parse_method_options(items: Sequence[str] | None) -> dict[str, dict[str, Any]]:
    """``["tet-diffusion.edge_length_fac=0.02", ...]`` as ``{"tet-diffusion": {"edge_length_fac": 0.02}}``.

    Values are read as JSON where they parse (numbers, true/false) and kept as text otherwise.

    Examples
    --------
    >>> from sss_core.compare import parse_method_options
    >>> parse_method_options(["tet-diffusion.edge_length_fac=0.02", "tet-diffusion.solver=amg"])
    {'tet-diffusion': {'edge_length_fac': 0.02, 'solver': 'amg'}}
    """
    parsed: dict[str, dict[str, Any]] = {}
    for item in items or []:
        key, equals, text = item.partition("=")
        method, dot, option = key.partition(".")
        if not equals or not dot or not method or not option:
            raise SSSInputError(f"'{item}' is not a method option; write METHOD.OPTION=VALUE, e.g. tet-diffusion.eta=1.3.")
        try:
            value: Any = json.loads(text)
        except json.JSONDecodeError:
            value = text
        parsed.setdefault(method, {})[option] = value
    return parsed


def add_compare_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``sss compare`` beyond the scene and camera ones.

    ``sss_core.cli`` adds its scene and camera options first; when they are
    missing (a parser of one's own) they are added here too.
    """
    if "--model" not in parser._option_string_actions:
        from sss_core.cli import add_camera_arguments, add_scene_arguments

        add_scene_arguments(parser)
        add_camera_arguments(parser)
    group = parser.add_argument_group("comparison")
    group.add_argument("--method", action="append", default=None, metavar="NAME[,NAME]",
                       help=f"method(s) to compare with dijkstra (default {DEFAULT_METHOD}); repeat or comma-separate")
    group.add_argument("--reference", default=None, help="the method the others are measured against "
                       "(default: the first --method)")
    group.add_argument("--method-option", action="append", default=None, metavar="METHOD.OPTION=VALUE",
                       help="an option for one method, e.g. tet-diffusion.edge_length_fac=0.02; repeatable")
    group.add_argument("--spp", type=int, default=None,
                       help="samples per pixel of the path-traced reference (its image is --width x --height)")
    group.add_argument("--list-methods", action="store_true", help="print the available methods and exit")
    if "--out" not in parser._option_string_actions:
        group.add_argument("--out", help="PNG panel: each method on the surface and the difference maps, "
                           "each tile --width x --height pixels")
    if "--json" not in parser._option_string_actions:
        group.add_argument("--json", help="metrics, timings and settings as JSON")


class _ProgressPrinter:
    """Progress on stderr, one line per new message."""

    def __init__(self) -> None:
        self._last = ""

    def __call__(self, fraction: float, message: str) -> None:
        if message != self._last:
            self._last = message
            print(f"  [{100.0 * fraction:5.1f}%] {message}", file=sys.stderr, flush=True)


def run_compare(args: argparse.Namespace) -> int:
    """Run ``sss compare`` from parsed arguments; returns the exit code."""
    from sss_core.cli import camera_from_args, settings_from_args
    from sss_core.pipeline import Pipeline

    if getattr(args, "list_methods", False):
        print("\n".join(available_methods()))
        return 0
    requested = [name.strip() for item in (args.method or [DEFAULT_METHOD]) for name in item.split(",") if name.strip()]
    methods = requested if UNDER_TEST in requested else [*requested, UNDER_TEST]
    options = parse_method_options(args.method_option)
    if "path-traced" in methods or args.reference == "path-traced":
        # The reference renders the camera's image itself: its size and samples come from the command line
        # unless --method-option path-traced.* says otherwise.
        traced = options.setdefault("path-traced", {})
        traced.setdefault("width", args.width)
        traced.setdefault("height", args.height)
        if args.spp is not None:
            if args.spp < 1:
                raise SSSInputError(f"--spp must be at least 1 sample per pixel; got {args.spp}.")
            traced.setdefault("spp", args.spp)
    for path, suffix in ((args.out, ".png"), (args.json, ".json")):
        if path and not Path(path).parent.exists():
            raise SSSInputError(f"The folder of '{path}' does not exist; create it first.")
        if path and suffix == ".png" and not str(path).lower().endswith(suffix):
            raise SSSInputError(f"The comparison panel is written as PNG; give a path ending in .png, not '{path}'.")
    start_all = time.perf_counter()
    settings = settings_from_args(args)
    progress = _ProgressPrinter()
    progress(0.0, "scene: voxel graph and shortest paths")
    start = time.perf_counter()
    scene = Pipeline().update(settings)
    scene_ms = (time.perf_counter() - start) * 1000.0
    for note in scene.mesh.notes:
        print(f"note: {note}", file=sys.stderr)
    camera = camera_from_args(args, scene.mesh)
    comparison = compare(scene, methods, reference=args.reference, camera=camera, options=options, progress=progress)
    extra = {"scene": scene_ms, **{f"scene_{k}": v for k, v in scene.timings_ms.items() if k != "total"}}
    if args.out:
        start = time.perf_counter()
        write_panel(comparison, args.out, width=args.width, height=args.height, exposure=args.exposure)
        extra["panel"] = (time.perf_counter() - start) * 1000.0
    extra["total"] = (time.perf_counter() - start_all) * 1000.0
    comparison.timings_ms.update(extra)
    if args.json:
        write_comparison_json(comparison, args.json)
    print(format_comparison(comparison))
    for path in (args.out, args.json):
        if path:
            print(f"  wrote {path}")
    return 0


def format_comparison(comparison: Comparison) -> str:
    """A plain-text table of the comparison for the terminal."""
    scene = comparison.scene
    lines = [
        f"{scene.mesh.name} ({scene.material.description}, {scene.grid.shape[0]}x{scene.grid.shape[1]}x"
        f"{scene.grid.shape[2]} voxels, h = {scene.grid.voxel_size:.3f} mm): reference {comparison.reference}, "
        f"{comparison.space} space",
        f"  {'method':<16}{'time s':>9}{'scale':>11}{'rel RMSE':>10}{'corr logL':>11}{'log RMSE':>10}",
    ]
    for name, result in comparison.results.items():
        m = result.metrics
        figures = (f"{m['scale']:>11.4g}{m['relative_rmse']:>10.3f}{m['correlation_log_luminance']:>11.3f}"
                   f"{m['log_rmse_stops']:>10.2f}") if m else "  (reference)"
        lines.append(f"  {name:<16}{result.wall_ms / 1000.0:>9.2f}{figures}")
    for name, reason in comparison.skipped.items():
        lines.append(f"  {name:<16} skipped: {reason}")
    if comparison.timings_ms:
        lines.append("  " + ", ".join(f"{k} {v:.0f} ms" for k, v in comparison.timings_ms.items()))
    return "\n".join(lines)
