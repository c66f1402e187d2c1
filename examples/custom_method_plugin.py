"""Write your own comparison method
================================

Write your own comparison method and measure the shortest-path method against it.

A method is any class with a ``name``, a ``label`` and an ``estimate(scene, *,
camera, options, progress)`` that returns a :class:`sss_core.plugins.MethodEstimate`
(the :class:`sss_core.plugins.ComparisonMethod` protocol; no base class needed).
This one is the classic "thickness" translucency of real-time graphics: each
vertex gets the light attenuated by exp(−σtr · t), where t is how far the
object extends from that vertex towards the light.

To ship it as a plugin, put the class in a package and declare it in that
package's ``pyproject.toml``; ``sss compare --method thickness`` then finds it::

    [project.entry-points."sss_explorer.methods"]
    thickness = "my_package.thickness:ThicknessMethod"

Here, in a script, it is simply passed to :func:`sss_core.compare.compare`
(or registered by name with :func:`sss_core.plugins.register_method`).

Run: ``python examples/custom_method_plugin.py [panel.png]`` (by default the
panel goes to ``$SSS_EXAMPLE_OUT`` or a temporary folder).
"""

from __future__ import annotations

import os
import sys
import tempfile
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from sss_core import MethodEstimate, Pipeline, ProgressCallback, SceneResult, SceneSettings, get_method, register_method
from sss_core.compare import compare, format_comparison, write_panel


class ThicknessMethod:
    """Light attenuated through the object's thickness towards a directional light."""

    name = "thickness"
    label = "Thickness towards the light"

    def estimate(
        self,
        scene: SceneResult,
        *,
        camera: Any = None,
        options: Mapping[str, Any] | None = None,
        progress: ProgressCallback | None = None,
    ) -> MethodEstimate:
        import open3d as o3d

        start = time.perf_counter()
        mesh, light = scene.mesh, scene.settings.light
        towards = light.unit_direction
        # The mean transport coefficient of the object's voxels, per channel.
        sigma_tr = scene.kappa[scene.grid.occupancy].mean(axis=0)
        # From just inside each vertex, how far until the ray towards the light leaves the object?
        inside = mesh.vertices - 1e-3 * mesh.vertex_normals()
        rays = np.hstack([inside, np.broadcast_to(towards, inside.shape)]).astype(np.float32)
        ray_scene = o3d.t.geometry.RaycastingScene()
        ray_scene.add_triangles(o3d.core.Tensor(mesh.vertices.astype(np.float32)),
                                o3d.core.Tensor(mesh.faces.astype(np.uint32)))
        thickness = ray_scene.cast_rays(o3d.core.Tensor(rays))["t_hit"].numpy().astype(np.float64)
        thickness[~np.isfinite(thickness)] = 0.0
        radiance = light.rgb_intensity * np.exp(-thickness[:, None] * sigma_tr[None, :])
        if progress is not None:
            progress(1.0, "thickness done")
        return MethodEstimate(
            vertex_radiance=radiance,
            timings_ms={"ray_cast": (time.perf_counter() - start) * 1000.0},
            info={"mean_thickness_mm": float(thickness.mean())},
        )


def main(argv: list[str]) -> int:
    folder = Path(os.environ.get("SSS_EXAMPLE_OUT") or tempfile.mkdtemp())
    out = Path(argv[1]) if len(argv) > 1 else folder / "custom_method.png"
    scene = Pipeline().update(SceneSettings(model="sphere", size_mm=20, resolution=24, shadow_map_resolution=128))

    # Measure the shortest-path method ("dijkstra") against the new method.
    comparison = compare(scene, ["dijkstra", ThicknessMethod()], reference="thickness")
    print(format_comparison(comparison))
    write_panel(comparison, out, width=240, height=180)
    print(f"wrote {out}")

    # Registered by name, the method is found like an installed plugin.
    register_method("thickness", ThicknessMethod)
    assert get_method("thickness").label == ThicknessMethod.label
    return 0


if __name__ == "__main__" and (code := main(sys.argv)) != 0:  # no SystemExit on success: the docs' gallery runs it in-process
    sys.exit(code)
