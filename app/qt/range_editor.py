"""A colour bar's data range as a widget: Auto, or two numbers typed low before high."""

from __future__ import annotations

from qtpy import QtCore, QtWidgets

from app.qt.quiet import quiet


class RangeEditor(QtWidgets.QWidget):
    """A colour bar's data range: Auto (the data's own span) or two numbers, low before high.

    ``changed`` carries None (automatic) or ``(low, high)``; :meth:`show_range` shows a range without emitting.
    A low above the high is refused with ``refused`` (one sentence) and the last good range stays.
    """

    changed = QtCore.Signal(object)
    refused = QtCore.Signal(str)

    def __init__(self, what: str, parent: QtWidgets.QWidget | None = None) -> None:
        super().__init__(parent)
        self.what = what
        row = QtWidgets.QHBoxLayout(self)
        row.setContentsMargins(0, 0, 0, 0)
        self.auto = QtWidgets.QCheckBox("Auto")
        self.auto.setToolTip(f"The {what}: the data's whole span; untick to type the colour bar's ends")
        self.low, self.high = (self._spin() for _ in range(2))
        row.addWidget(self.auto)
        row.addWidget(self.low, 1)
        row.addWidget(QtWidgets.QLabel("to"))
        row.addWidget(self.high, 1)
        self.auto.toggled.connect(lambda _on: self._edited())
        self.low.valueChanged.connect(lambda _value: self._edited())
        self.high.valueChanged.connect(lambda _value: self._edited())

    @staticmethod
    def _spin() -> QtWidgets.QDoubleSpinBox:
        spin = QtWidgets.QDoubleSpinBox()
        spin.setRange(-1e12, 1e12)
        spin.setDecimals(4)
        spin.setKeyboardTracking(False)
        # Its hint is as wide as the widest number it takes: the panel would grow by 200 px for a number never typed.
        spin.setSizePolicy(QtWidgets.QSizePolicy.Policy.Ignored, QtWidgets.QSizePolicy.Policy.Fixed)
        spin.setMinimumWidth(70)
        return spin

    def _edited(self) -> None:
        if self.auto.isChecked():
            self.changed.emit(None)
            return
        low, high = self.low.value(), self.high.value()
        if low < high:
            self.changed.emit((low, high))
        else:
            self.refused.emit(f"The {self.what} must run from low to high; got {low:g} to {high:g}.")

    def show_range(self, chosen: tuple[float, float] | None, shown: tuple[float, float] | None,
                   enabled: bool = True) -> None:
        """Show the person's range (``chosen``, None for Auto) and the numbers now in use (``shown``)."""
        with quiet(self.auto, self.low, self.high):
            self.auto.setChecked(chosen is None)
            if shown is not None:
                self.low.setValue(shown[0])
                self.high.setValue(shown[1])
            self.auto.setEnabled(enabled)
            for spin in (self.low, self.high):
                spin.setEnabled(enabled and chosen is not None)
