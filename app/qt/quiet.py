"""Copying state into widgets without their signals firing: showing a value is not an edit."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

from qtpy import QtWidgets


@contextmanager
def quiet(*widgets: QtWidgets.QWidget) -> Iterator[None]:
    """Block the widgets' signals while the state is copied into them."""
    blocked = [w.blockSignals(True) for w in widgets]
    try:
        yield
    finally:
        for w, was in zip(widgets, blocked, strict=False):
            w.blockSignals(was)
