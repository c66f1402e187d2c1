"""The examples in the app's docstrings run (the project's doctest run covers sss_core only)."""

from __future__ import annotations

import doctest
import importlib

import pytest


@pytest.mark.parametrize("module", [
    "app.state", "app.engine", "app.animation", "app.animation.state", "app.render.layers", "app.display",
    "app.state.view", "app.state.front", "app.state.light_angles", "app.state.comparison",
    "app.state.app_state", "app.state.session", "app.render.view_camera", "app.render.visuals.light_handle",
    "app.render.surface_mesh", "app.render.slice_fields", "app.render.front_geometry", "app.render.comparison_maps",
    "app.notebook",
    "app.state.graph_lab", "app.state.probe", "app.render.colour_bars", "app.qt.graph_lab",
    "app.render.status_line", "app.qt.bridge", "app.state.layout", "app.state.preferences", "app.state.history",
    "app.state.readout", "app.qt.side_panel", "app.state.path_density", "app.density",
])
def test_docstring_examples(module):
    failures, tried = doctest.testmod(importlib.import_module(module), optionflags=doctest.ELLIPSIS)
    assert tried > 0, f"{module} has no examples to run"
    assert failures == 0
