"""Render the back-lit bunny
=========================

Render the built-in bunny lit from behind, and save the image, fields and statistics.

Run it with ``python examples/render_bunny.py``; files go to ``$SSS_EXAMPLE_OUT``
(default: the current folder).
"""

from __future__ import annotations

import os
from pathlib import Path

from sss_core import Light, Pipeline, SceneSettings, default_camera, render_png, write_fields, write_json

out = Path(os.environ.get("SSS_EXAMPLE_OUT", "."))
quick = os.environ.get("SSS_EXAMPLE_QUICK") == "1"

# Back-lit: the light is behind the bunny as the camera sees it, so thin parts glow.
settings = SceneSettings(model="bunny", size_mm=50.0, resolution=48 if quick else 128, material="marble",
                         light=Light(direction=(0.45, 0.8, 0.4)), shadow_map_resolution=256 if quick else 512)
result = Pipeline().update(settings)
camera = default_camera(result.mesh, azimuth=-20.0, elevation=10.0)
render_png(result, out / "bunny.png", camera=camera, width=640, height=480, exposure=1.0)
write_fields(result, out / "bunny.vti")
write_json(result.statistics(), out / "bunny.json")
print(f"{result.grid.n_occupied} voxels, {len(result.seeds)} seeds; stages (ms):",
      {name: round(ms, 1) for name, ms in result.timings_ms.items()})
