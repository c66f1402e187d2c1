"""The examples in the app's docstrings run (the project's doctest run covers sss_core only)."""

from __future__ import annotations

import doctest
import importlib

import pytest


@pytest.mark.parametrize("module", [
    "app.state", "app.engine", "app.animation", "app.animation.state", "app.render.layers", "app.display",
])
def test_docstring_examples(module):
    failures, _ = doctest.testmod(importlib.import_module(module), optionflags=doctest.ELLIPSIS)
    assert failures == 0
