"""Validate against a path-traced reference
========================================

Reproduce the method's original validation: a marble Buddha lit from the side, against a path-traced reference.

The paper compared its marble Buddha with a path-traced image that took
hours. Here the reference is Mitsuba 3's volumetric path tracer (the
``path-traced`` plugin) seen by the same camera, and the shortest-path
method's per-vertex radiance is put in the same image with the project's
linear ray-cast renderer (:func:`sss_core.geometry.raster.render_linear_image`), so the
two compare pixel by pixel on the object's mask. The Jensen dipole is shown
too. For each, after the best single scale factor: the relative RMSE and the
correlation of log luminance (:func:`sss_core.analysis.metrics.comparison_metrics`).

The Happy Buddha is used when ``buddha.ply`` is in the shared data folder
(``$SSS_DATA_DIR`` or ``../shared/data``), otherwise the Stanford Bunny.

By default the run is tiny (80×60 pixels, 16 samples per pixel, a 64³ grid)
and takes well under a minute; ask for more with, e.g.::

    python examples/validate_buddha.py --width 320 --height 240 --spp 256 --resolution 160

A PNG (reference | shortest path | dipole, each at its best scale) is written
to ``$SSS_EXAMPLE_OUT`` (or the current folder) as ``validate_buddha.png``.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

from sss_core import (
    Camera,
    Light,
    Mesh,
    Pipeline,
    SceneSettings,
    comparison_metrics,
    default_camera,
    find_large_model,
    load_bunny,
    load_model,
    render_linear_image,
    tone_map,
)


def validation_mesh() -> Mesh:
    """The Happy Buddha turned z-up when it is on this machine, else the bunny."""
    path = find_large_model("buddha")
    if path is None:
        print("buddha.ply is not in the shared data folder (set SSS_DATA_DIR); using the Stanford Bunny.")
        return load_bunny()
    return load_model("buddha")  # turned z-up like the bunny


def front_camera(mesh: Mesh, view_angle: float = 30.0) -> Camera:
    """Looking at the object from -y (its front), level with its centre, framing its bounding sphere."""
    return default_camera(mesh, azimuth=0.0, elevation=0.0, view_angle=view_angle)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="Compare the shortest-path method and the dipole with a path-traced reference.")
    parser.add_argument("--width", type=int, default=80)
    parser.add_argument("--height", type=int, default=60)
    parser.add_argument("--spp", type=int, default=16, help="path-traced samples per pixel and channel")
    parser.add_argument("--resolution", type=int, default=64, help="voxels along the longest side")
    parser.add_argument("--max-depth", type=int, default=4096)
    parser.add_argument("--shadow-map", type=int, default=256, help="shadow-map resolution (seeds and dipole samples)")
    parser.add_argument("--material", default="marble")
    parser.add_argument("--out", default=None, help="PNG path (default $SSS_EXAMPLE_OUT/validate_buddha.png)")
    args = parser.parse_args(argv)

    from plugins.dipole import DipoleMethod
    from plugins.path_traced import PathTracedMethod

    start = time.perf_counter()
    mesh = validation_mesh()
    pipeline = Pipeline()
    pipeline.set_mesh("validation", mesh)
    # Lit from the side (the viewer's left), as in the paper.
    light = Light(direction=(-1.0, 0.0, 0.0))
    scene = pipeline.update(
        SceneSettings(
            model="validation",
            size_mm=50.0,
            resolution=args.resolution,
            material=args.material,
            light=light,
            shadow_map_resolution=args.shadow_map,
        )
    )
    camera = front_camera(scene.mesh)
    print(
        f"{mesh.name}: {len(scene.mesh.faces)} faces, grid {scene.grid.shape}, {args.material}, "
        f"shortest paths in {scene.timings_ms['total']:.0f} ms"
    )

    reference = PathTracedMethod().estimate(
        scene,
        camera=camera,
        options={"spp": args.spp, "width": args.width, "height": args.height, "max_depth": args.max_depth},
    )
    assert reference.image is not None
    noise = reference.info.get("relative_noise")
    print(
        f"path-traced reference: {args.width}x{args.height}, {args.spp} spp, "
        f"{reference.timings_ms['total'] / 1000:.1f} s ({reference.info['cache']}), "
        f"relative noise {noise if noise is None else f'{noise:.1%}'}"
    )
    dipole = DipoleMethod().estimate(scene, camera=camera)

    panels = [reference.image]
    print(f"{'method':<14}{'rel. RMSE':>10}{'corr. log lum.':>16}{'scale':>10}{'time':>10}")
    for name, values, ms in (
        ("shortest path", scene.vertex_radiance, scene.timings_ms["total"]),
        ("dipole", dipole.vertex_radiance, dipole.timings_ms["total"]),
    ):
        image, mask = render_linear_image(scene.mesh, values, camera, args.width, args.height)
        metrics = comparison_metrics(image[mask], reference.image[mask])
        print(
            f"{name:<14}{metrics['relative_rmse']:>10.3f}{metrics['correlation_log_luminance']:>16.3f}"
            f"{metrics['scale']:>10.3g}{ms:>8.0f} ms"
        )
        panels.append(image * metrics["scale"])

    out = Path(args.out) if args.out else Path(os.environ.get("SSS_EXAMPLE_OUT", ".")) / "validate_buddha.png"
    from PIL import Image

    exposure = -float(np.log2(max(np.percentile(reference.image[reference.image > 0], 99), 1e-12)))
    strip = np.concatenate([tone_map(panel, exposure=exposure) for panel in panels], axis=1)
    Image.fromarray(strip).save(out)
    print(f"wrote {out} (reference | shortest path | dipole) in {time.perf_counter() - start:.1f} s total")
    return 0


if __name__ == "__main__" and (code := main()) != 0:  # no SystemExit on success: the docs' gallery runs it in-process
    sys.exit(code)
