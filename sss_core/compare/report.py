"""A comparison for people: the side-by-side PNG panel, the JSON report and the terminal table.

Both files are written atomically (:mod:`sss_core.atomic`): a failed write
leaves an earlier file of the same name as it was.
"""

from __future__ import annotations

import json
import os
import textwrap
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from sss_core.analysis.metrics import luminance
from sss_core.atomic import atomic_path, write_text
from sss_core.compare.engine import method_images
from sss_core.compare.result import Comparison, plain
from sss_core.errors import SSSInputError


def check_output_path(path: str | os.PathLike[str], suffix: str, what: str, option: str) -> Path:
    """``path`` when it ends in ``suffix`` and its folder exists; one sentence otherwise.

    Examples
    --------
    >>> from sss_core.compare.report import check_output_path
    >>> check_output_path("x.txt", ".json", "The comparison report", "--json")
    Traceback (most recent call last):
    ...
    sss_core.errors.SSSInputError: The comparison report is written as JSON; give a --json path ending in .json, not 'x.txt'.
    """
    target = Path(path)
    if target.suffix.lower() != suffix:
        raise SSSInputError(f"{what} is written as {suffix[1:].upper()}; give a {option} path ending in {suffix}, "
                            f"not '{target}'.")
    if not target.parent.exists():
        raise SSSInputError(f"{option} names '{target}', whose folder '{target.parent}' does not exist; create it or "
                            f"choose another {option} path.")
    return target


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

    from sss_core.shading.radiance import tone_map

    target = check_output_path(path, ".png", "The comparison panel", "--out")
    results = comparison.results
    reference = results[comparison.reference].estimate
    if reference.image is not None:
        height, width = reference.image.shape[:2]
    raw, mask = method_images(comparison.scene.mesh, {n: r.estimate for n, r in results.items()},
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
        # A long label is wrapped to its tile (about 6 px a character at 9 pt), so it does not run into the next one.
        label = textwrap.fill(result.label, width=max(int(tile_width * 100 / 6.5), 20))
        top.set_title(f"{label}\n{name} ({role}), {result.wall_ms / 1000.0:.2f} s", fontsize=9)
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
            # Two lines: on one, neighbouring tiles' labels ran into each other.
            bottom.set_xlabel(f"log2({name} / {comparison.reference})\nrel. RMSE {result.metrics['relative_rmse']:.3f}, "
                              f"corr(log L) {result.metrics['correlation_log_luminance']:.3f}", fontsize=8)
        for axis in (top, bottom):
            axis.set_xticks([])
            axis.set_yticks([])
    if colour_map is not None:
        bar = figure.colorbar(colour_map, ax=list(axes[1]), orientation="horizontal", fraction=0.05, shrink=0.6)
        bar.set_label("stops (log2 ratio of luminance after the best scale)", fontsize=8)
    figure.suptitle(f"{comparison.scene.mesh.name}, {comparison.scene.material.description}: "
                    f"compared in {comparison.space} space against {comparison.reference}", fontsize=10)
    try:
        with atomic_path(target, allow_empty=False) as temporary:
            # zlib's fastest level: seconds saved on big panels
            figure.savefig(temporary, format="png", dpi=100, pil_kwargs={"compress_level": 1})
    finally:
        plt.close(figure)
    return target


def _summary_text(comparison: Comparison) -> str:
    lines = [f"reference: {comparison.reference} ({comparison.space} space)", ""]
    for name, result in comparison.results.items():
        noisy = "" if result.contrast_trusted else " (noisy)"
        aware = (f" ({result.contrast_stops_noise_aware:.1f} noise-aware)"
                 if result.contrast_stops_noise_aware is not None else "")
        lines.append(f"{name}: {result.wall_ms / 1000.0:.2f} s, contrast {result.contrast_stops:.1f} stops{aware}{noisy}")
        if result.metrics:
            m = result.metrics
            lines.append(f"  scale {m['scale']:.3g}, rel. RMSE {m['relative_rmse']:.3f} "
                         f"({m['relative_rmse_debiased']:.3f} debiased)")
            lines.append(f"  corr log L {m['correlation_log_luminance']:.3f}, log RMSE {m['log_rmse_stops']:.2f} stops")
    for name, reason in comparison.skipped.items():
        lines.append(f"{name}: skipped ({reason[:40]})")
    if comparison.reference_relative_noise is not None:
        lines.append(f"reference noise {comparison.reference_relative_noise:.3f}")
    return "\n".join(lines)


def noise_lines(comparison: Comparison) -> list[str]:
    """What the reference's noise means for the figures: its relative noise, its noise-aware contrast, and a
    contrast that even so is not to be trusted."""
    from sss_core.analysis.metrics import CONTRAST_NOISE_LIMIT, NOISE_AWARE_NOISE_LIMITS

    lines = []
    noise = comparison.reference_relative_noise
    if noise is not None:
        info = comparison.results[comparison.reference].estimate.info
        samples = f" at {info['spp']} spp" if isinstance(info.get("spp"), int) else ""
        lines.append(f"  reference noise{samples}: {noise:.3f} (a perfect method's rel RMSE; 'debiased' has it "
                     "taken out)")
    reference = comparison.results.get(comparison.reference)
    if reference is not None and reference.contrast_stops_noise_aware is not None:
        lines.append(f"  reference contrast {reference.contrast_stops_noise_aware:.2f} stops noise-aware "
                     f"({reference.contrast_stops:.2f} plain): the methods' contrast is judged against the first")
    for name, result in comparison.results.items():
        if result.contrast_trusted:
            continue
        if result.contrast_stops_noise_aware is not None:
            halves = result.contrast_noise_halves
            measured = "unknown" if halves is None else f"{halves[0]:.2f} and {halves[1]:.2f}"
            lines.append(f"  ? {name}'s contrast is not resolved even noise-aware (each half's relative noise at its "
                         f"percentiles {measured}, over {NOISE_AWARE_NOISE_LIMITS[0]:g} and {NOISE_AWARE_NOISE_LIMITS[1]:g}; "
                         "1 where unlit pixels set them): more samples (a lower --target-noise) would tell")
        else:
            lines.append(f"  ? {name}'s contrast is inflated by its noise ({result.contrast_noise:.2f} relative at its "
                         f"percentiles, over {CONTRAST_NOISE_LIMIT:g}): more samples (a lower --target-noise) would tell")
    return lines


def write_comparison_json(comparison: Comparison, path: str | os.PathLike[str],
                          extra_timings: Mapping[str, float] | None = None) -> Path:
    """Write :meth:`Comparison.to_dict` (plus any ``extra_timings``) as JSON, atomically; the path must end in .json."""
    target = check_output_path(path, ".json", "The comparison report", "--json")
    document = comparison.to_dict()
    if extra_timings:
        document["timings_ms"].update(plain(dict(extra_timings)))
    write_text(target, json.dumps(document, indent=2, allow_nan=False))
    return target


def format_comparison(comparison: Comparison) -> str:
    """A plain-text table of the comparison for the terminal."""
    scene = comparison.scene
    lines = [
        f"{scene.mesh.name} ({scene.material.description}, {scene.grid.shape[0]}x{scene.grid.shape[1]}x"
        f"{scene.grid.shape[2]} voxels, h = {scene.grid.voxel_size:.3f} mm): reference {comparison.reference}, "
        f"{comparison.space} space",
        f"  {'method':<16}{'time s':>9}{'contrast':>9}{'scale':>11}{'rel RMSE':>10}{'debiased':>10}"
        f"{'corr logL':>11}{'log RMSE':>10}",
    ]
    for name, result in comparison.results.items():
        m = result.metrics
        figures = (f"{m['scale']:>11.4g}{m['relative_rmse']:>10.3f}{m['relative_rmse_debiased']:>10.3f}"
                   f"{m['correlation_log_luminance']:>11.3f}{m['log_rmse_stops']:>10.2f}") if m else "  (reference)"
        flag = "" if result.contrast_trusted else "?"
        # The contrast column is the one the methods are judged by: the noise-aware one where there is one.
        lines.append(f"  {name:<16}{result.wall_ms / 1000.0:>9.2f}{result.compared_contrast_stops:>8.2f}{flag or ' '}"
                     f"{figures}")
    for name, reason in comparison.skipped.items():
        lines.append(f"  {name:<16} skipped: {reason}")
    lines.extend(noise_lines(comparison))
    if comparison.timings_ms:
        lines.append("  " + ", ".join(f"{k} {v:.0f} ms" for k, v in comparison.timings_ms.items()))
    return "\n".join(lines)
