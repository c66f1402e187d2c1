"""Twist a veined bunny into a movie
=================================

Twist a veined marble bunny and write a movie: every frame runs the whole method again.

The veins are evaluated in the rest pose, so they twist with the bunny. The
camera is fixed over the animation, framed on the rest pose. Run it with
``python examples/animate_twist.py``; files go to ``$SSS_EXAMPLE_OUT``
(default: the current folder).
"""

from __future__ import annotations

import os
from pathlib import Path

from sss_core import (
    Animation,
    AnimationSpec,
    FrameRenderer,
    Light,
    MovieWriter,
    Pipeline,
    SceneSettings,
    default_camera,
    occupancy_components,
    update_frame,
)

out = Path(os.environ.get("SSS_EXAMPLE_OUT", "."))
quick = os.environ.get("SSS_EXAMPLE_QUICK") == "1"

settings = SceneSettings(model="bunny", resolution=20 if quick else 64, material="veined:marble+ketchup",
                         light=Light(direction=(-1.0, -0.3, 0.4)), shadow_map_resolution=128 if quick else 512)
spec = AnimationSpec(model="bunny", deformer="twist", amplitude=0.8, n_frames=4 if quick else 48, fps=24.0)
animation = Animation.from_settings(spec, settings)
camera = default_camera(animation.framing_box(), azimuth=-30.0, elevation=15.0)

pipeline = Pipeline()
# One offscreen renderer draws every frame (opening a plotter costs more than drawing a frame).
with (MovieWriter(out / "bunny_twist.mp4", fps=spec.fps) as movie,
      FrameRenderer(camera=camera, width=320 if quick else 640, height=240 if quick else 480) as renderer):
    for index in range(animation.n_frames):
        frame = animation.frame(index)
        result = update_frame(pipeline, settings, frame)
        movie.append(renderer.render(result))
        print(f"frame {index}: {frame.label}, {result.timings_ms['total']:.0f} ms, "
              f"{occupancy_components(result.grid)} part(s), {result.grid.n_occupied} voxels")
print(f"wrote {movie.path}")
