"""The line probe's segment in the 3D view: a thin magenta line with its two ends."""

from __future__ import annotations

from typing import Any

import numpy as np
import pyvista as pv

from app.render.style import PROBE_COLOUR
from app.state import AppState
from sss_core.analysis.probe import LineProbe


class ProbeLineVisual:
    """The probe's segment, made once and given new ends when the line changes."""

    NAMES = ("probe-line", "probe-ends")

    def __init__(self, plotter: Any, state: AppState) -> None:
        self.plotter = plotter
        self.state = state

    def update(self, probe: LineProbe | None) -> None:
        if probe is None:
            for name in self.NAMES:
                self.plotter.remove_actor(name, render=False)
            return
        ends = np.vstack([probe.start, probe.end])
        datasets = (pv.Line(probe.start, probe.end), pv.PolyData(ends))
        if all(name in self.plotter.actors for name in self.NAMES):
            for name, data in zip(self.NAMES, datasets, strict=True):
                self.plotter.actors[name].mapper.dataset = data
            return
        self.plotter.add_mesh(datasets[0], color=PROBE_COLOUR, line_width=3, name="probe-line", render=False,
                              reset_camera=False, pickable=False, lighting=False)
        self.plotter.add_mesh(datasets[1], color=PROBE_COLOUR, point_size=12, render_points_as_spheres=True,
                              name="probe-ends", render=False, reset_camera=False, pickable=False)
