"""The comparison panel: methods, reference, Run and Cancel, progress, the metrics table (copy, save as CSV) and
the view toggles.

Like the other panels it only shows :class:`app.state.ComparisonState` and
sets it; the comparison itself runs on the bridge's worker thread.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from qtpy import QtCore, QtWidgets

from app.qt.files import ask_csv_path
from app.qt.quiet import quiet
from app.state import AppState, metric_rows
from sss_core.compare.suite_table import TABLE_COLUMNS, comparison_table
from sss_core.errors import SSSInputError
from sss_core.outputs.tables import format_csv, write_csv

COLUMNS = ("Method", "Scale", "Rel. RMSE", "Corr. log L", "Time (s)")
#: The progress bar counts in thousandths.
PROGRESS_STEPS = 1000


class ComparisonPanel(QtWidgets.QWidget):
    """Choose methods and a reference, run the comparison, read its metrics, pick what the side-by-side view shows."""

    def __init__(self, state: AppState, parent: QtWidgets.QWidget | None = None) -> None:
        super().__init__(parent)
        self.state = state
        comparison = state.comparison
        layout = QtWidgets.QVBoxLayout(self)
        form = QtWidgets.QFormLayout()
        self.methods = QtWidgets.QListWidget()
        self.methods.setToolTip("The methods measured against the reference; dijkstra is this tool's own result.")
        self.methods.setMaximumHeight(96)
        self.reference = QtWidgets.QComboBox()
        self.reference.setToolTip("The method the others are measured against, after their best single scale factor.")
        form.addRow("Methods", self.methods)
        form.addRow("Reference", self.reference)
        layout.addLayout(form)
        buttons = QtWidgets.QHBoxLayout()
        self.run = QtWidgets.QPushButton("Run comparison")
        self.cancel = QtWidgets.QPushButton("Cancel")
        buttons.addWidget(self.run, 1)
        buttons.addWidget(self.cancel)
        layout.addLayout(buttons)
        self.progress = QtWidgets.QProgressBar()
        self.progress.setRange(0, PROGRESS_STEPS)
        self.progress.setFormat("%p%")
        self.message = QtWidgets.QLabel("")
        self.message.setWordWrap(True)
        self.note = QtWidgets.QLabel("")
        self.note.setWordWrap(True)
        self.note.setStyleSheet("color: #e0a040")
        self.note.setTextInteractionFlags(QtCore.Qt.TextInteractionFlag.TextSelectableByMouse)
        layout.addWidget(self.progress)
        layout.addWidget(self.message)
        layout.addWidget(self.note)
        self.table = QtWidgets.QTableWidget(0, len(COLUMNS))
        self.table.setHorizontalHeaderLabels(list(COLUMNS))
        self.table.verticalHeader().setVisible(False)
        self.table.setEditTriggers(QtWidgets.QAbstractItemView.EditTrigger.NoEditTriggers)
        self.table.setSelectionMode(QtWidgets.QAbstractItemView.SelectionMode.NoSelection)
        self.table.horizontalHeader().setSectionResizeMode(QtWidgets.QHeaderView.ResizeMode.ResizeToContents)
        self.table.setMinimumHeight(90)
        layout.addWidget(self.table, 1)
        table_buttons = QtWidgets.QHBoxLayout()
        self.copy_table = QtWidgets.QPushButton("Copy table")
        self.copy_table.setToolTip("Copy every method's figures, tab-separated, to paste into a spreadsheet.")
        self.save_table = QtWidgets.QPushButton("Save CSV…")
        self.save_table.setToolTip("Save the table as CSV: the columns `sss compare --csv` writes.")
        table_buttons.addWidget(self.copy_table)
        table_buttons.addWidget(self.save_table)
        layout.addLayout(table_buttons)
        view = QtWidgets.QFormLayout()
        self.shown = QtWidgets.QComboBox()
        self.shown.setToolTip("The method shown next to the reference in the side-by-side view.")
        self.difference = QtWidgets.QCheckBox("Difference map (log2 ratio)")
        self.difference.setToolTip("Colour the method's surface and slices by log2 of its radiance over the "
                                   "reference's: red brighter, blue darker.")
        self.raw = QtWidgets.QCheckBox("Before the best scale factor")
        self.raw.setToolTip("Compare the raw radiance instead of the method scaled to fit the reference.")
        view.addRow("Show", self.shown)
        view.addRow(self.difference)
        view.addRow(self.raw)
        self.slices = QtWidgets.QCheckBox("Slices")
        self.slices.setToolTip("Slices through the methods' volume fields at the main view's slice positions "
                               "(only where a method has a volume solution).")
        view.addRow(self.slices)
        layout.addLayout(view)
        self.scene_note = QtWidgets.QLabel("")
        self.scene_note.setWordWrap(True)
        layout.addWidget(self.scene_note)

        settings = comparison.settings
        self.methods.itemChanged.connect(
            lambda item: comparison.set_method(item.text(), item.checkState() == QtCore.Qt.CheckState.Checked)
        )
        self.reference.activated.connect(lambda i: setattr(settings, "reference", self.reference.itemText(i)))
        self.run.clicked.connect(lambda: comparison.request_run(state.result))
        self.cancel.clicked.connect(comparison.request_cancel)
        self.copy_table.clicked.connect(lambda: self.copy_to_clipboard())
        self.save_table.clicked.connect(lambda: self.save_csv())
        self.shown.activated.connect(lambda i: setattr(settings, "shown", self.shown.itemText(i)))
        self.difference.toggled.connect(lambda on: setattr(settings, "show_difference", bool(on)))
        self.raw.toggled.connect(lambda on: setattr(settings, "raw_difference", bool(on)))
        self.slices.toggled.connect(lambda on: setattr(settings, "show_slices", bool(on)))
        comparison.available_changed.connect(lambda _: self._show_settings())
        settings.events.connect(lambda *_: self._show_settings())
        comparison.running_changed.connect(lambda _: self._show_running())
        comparison.progress_changed.connect(self._show_progress)
        comparison.note_changed.connect(lambda text: self.note.setText(text))
        comparison.comparison_changed.connect(lambda _: self._show_comparison())
        state.result_changed.connect(lambda _: self._show_scene_note())
        self._show_settings()
        self._show_running()

    def showEvent(self, event: Any) -> None:  # noqa: N802 - Qt's name
        # Read the method names when the panel first shows (entry-point metadata only; nothing is imported).
        super().showEvent(event)
        self.state.comparison.refresh_available()

    # -- state to widgets ----------------------------------------------------------------------------------------
    def _show_settings(self) -> None:
        comparison = self.state.comparison
        settings = comparison.settings
        with quiet(self.methods, self.reference, self.shown, self.difference, self.raw, self.slices):
            if [self.methods.item(i).text() for i in range(self.methods.count())] != list(comparison.available):
                self.methods.clear()
                for name in comparison.available:
                    item = QtWidgets.QListWidgetItem(name)
                    item.setFlags(item.flags() | QtCore.Qt.ItemFlag.ItemIsUserCheckable)
                    self.methods.addItem(item)
                self.reference.clear()
                self.reference.addItems(list(comparison.available))
            for i in range(self.methods.count()):
                item = self.methods.item(i)
                ticked = item.text() in settings.methods
                item.setCheckState(QtCore.Qt.CheckState.Checked if ticked else QtCore.Qt.CheckState.Unchecked)
            self.reference.setCurrentText(settings.reference)
            self.shown.setCurrentText(settings.shown)
            self.difference.setChecked(settings.show_difference)
            self.raw.setChecked(settings.raw_difference)
            self.raw.setEnabled(settings.show_difference)
            self.slices.setChecked(settings.show_slices)

    def _show_running(self) -> None:
        running = self.state.comparison.running
        self.run.setEnabled(not running)
        self.cancel.setEnabled(running)
        for widget in (self.methods, self.reference):
            widget.setEnabled(not running)

    def _show_progress(self, fraction: float, message: str) -> None:
        self.progress.setValue(round(fraction * PROGRESS_STEPS))
        self.message.setText(message)

    def _show_comparison(self) -> None:
        comparison = self.state.comparison.comparison
        rows = metric_rows(comparison) if comparison is not None else []
        self.table.setRowCount(len(rows))
        for r, row in enumerate(rows):
            for c, text in enumerate(row):
                item = QtWidgets.QTableWidgetItem(text)
                if c > 0:
                    item.setTextAlignment(QtCore.Qt.AlignmentFlag.AlignRight | QtCore.Qt.AlignmentFlag.AlignVCenter)
                self.table.setItem(r, c, item)
        with quiet(self.shown):
            self.shown.clear()
            if comparison is not None:
                self.shown.addItems([n for n in comparison.results if n != comparison.reference])
                self.shown.setCurrentText(self.state.comparison.settings.shown)
        self._show_scene_note()

    def _show_scene_note(self) -> None:
        comparison, result = self.state.comparison.comparison, self.state.result
        notes = []
        if comparison is not None and result is not None and comparison.scene.settings != result.settings:
            notes.append("The scene has changed since this comparison; run it again to update it.")
        if comparison is not None and comparison.space == "image":
            notes.append("The reference is an image: the metrics are over its pixels, the surface view shows "
                         "per-vertex values, which are zero where the reference cannot see.")
        self.scene_note.setText(" ".join(notes))

    # -- the table as text and files -----------------------------------------------------------------------------
    def _table(self) -> list[dict[str, Any]] | None:
        comparison = self.state.comparison.comparison
        if comparison is None:
            self.state.error.emit("There is no comparison to copy or save yet; run one first.")
            return None
        return comparison_table(comparison)

    def copy_to_clipboard(self) -> str | None:
        """Put the table on the clipboard as tab-separated text (a header, then one row per method)."""
        rows = self._table()
        if rows is None:
            return None
        text = format_csv(rows, TABLE_COLUMNS, delimiter="\t")
        QtWidgets.QApplication.clipboard().setText(text)
        return text

    def save_csv(self, path: str | Path | None = None) -> Path | None:
        """Save the table as CSV (the columns of ``sss compare --csv``); a failed write is a message."""
        rows = self._table()
        if rows is None:
            return None
        if path is None:
            path = ask_csv_path(self, "Save comparison table")
            if path is None:
                return None
        try:
            return write_csv(path, rows, TABLE_COLUMNS)
        except SSSInputError as err:
            self.state.error.emit(str(err))
            return None

    def table_rows(self) -> list[list[str]]:
        """The table's text, row by row (for tests)."""
        return [[self.table.item(r, c).text() for c in range(self.table.columnCount())]
                for r in range(self.table.rowCount())]
