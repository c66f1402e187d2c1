"""File dialogs the panels share."""

from __future__ import annotations

from pathlib import Path

from qtpy import QtWidgets


def ask_csv_path(parent: QtWidgets.QWidget, title: str) -> Path | None:
    """Ask where to save a CSV table; None when cancelled. A name without a suffix gets ``.csv``."""
    name, _ = QtWidgets.QFileDialog.getSaveFileName(parent, title, "", "CSV tables (*.csv)")
    if not name:
        return None
    path = Path(name)
    return path if path.suffix else path.with_suffix(".csv")
