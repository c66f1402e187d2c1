"""The line probe's panel: pick two points, see D, radiance and κ along the line per channel, export CSV.

It shows :class:`app.state.ProbeState` and sets it; the samples come from the
core (:func:`sss_core.analysis.probe.probe_line`). The plot is drawn at most a few
times a second while results arrive quickly (a light drag).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from qtpy import QtWidgets

from app.qt.files import ask_csv_path
from app.qt.throttle import REDRAW_MS, Coalescer
from app.qt.views import info_and_plot_area
from app.state import CHANNEL_NAMES, AppState
from app.state.probe import inside_segments
from sss_core.analysis.probe import LineProbe
from sss_core.errors import SSSInputError

HINT = ("Press Pick two points, then right-click (or press P over) the start and the end of a line through the "
        "object: its D, radiance and κ are plotted along it. From light path uses the picked path's ends.")
#: The three plots, top to bottom: the field and its axis label.
PLOTS = (("optical_depth", "D"), ("radiance", "radiance L"), ("kappa", "κ (1/mm)"))
COLOURS = ("tab:red", "tab:green", "tab:blue")
#: Line styles of the comparison methods' radiance, in turn.
METHOD_STYLES = ("--", ":", "-.")


class ProbePanel(QtWidgets.QWidget):
    """Two points through the object and the fields along the line between them."""

    def __init__(self, state: AppState, parent: QtWidgets.QWidget | None = None) -> None:
        super().__init__(parent)
        self.state = state
        probe = state.probe
        layout = QtWidgets.QVBoxLayout(self)
        buttons = QtWidgets.QGridLayout()  # two by two: the side panel stays narrow
        self.pick = QtWidgets.QPushButton("Pick two points")
        self.pick.setToolTip("The next two picks in the 3D view (right-click or P) set the line's start and end.")
        self.from_path = QtWidgets.QPushButton("From light path")
        self.from_path.setToolTip("The line from the picked voxel to its seed.")
        self.clear = QtWidgets.QPushButton("Clear")
        self.export = QtWidgets.QPushButton("Export CSV…")
        for index, button in enumerate((self.pick, self.from_path, self.clear, self.export)):
            buttons.addWidget(button, index // 2, index % 2)
        layout.addLayout(buttons)
        options = QtWidgets.QHBoxLayout()
        options.addWidget(QtWidgets.QLabel("Interpolation"))
        self.interpolation = QtWidgets.QComboBox()
        self.interpolation.addItems(["linear", "nearest"])
        options.addWidget(self.interpolation, 1)
        layout.addLayout(options)
        self.info, self._plot_area = info_and_plot_area(layout, HINT)
        self.canvas: Any = None
        self._axes: Any = None
        self._redraw = Coalescer(self._draw, REDRAW_MS, self)
        self.pick.clicked.connect(probe.arm)
        self.from_path.clicked.connect(self.line_from_path)
        self.clear.clicked.connect(probe.clear)
        self.export.clicked.connect(lambda: self.export_csv())
        self.interpolation.activated.connect(lambda i: self._set_interpolation(self.interpolation.itemText(i)))
        probe.probe_changed.connect(lambda _: self._on_probe())
        probe.waiting_changed.connect(lambda _: self._show_info())

    def _set_interpolation(self, name: str) -> None:
        self.state.probe.interpolation = "nearest" if name == "nearest" else "linear"
        self.state.probe.resample(self.state.result, self.state.comparison.comparison)

    def line_from_path(self) -> bool:
        """Probe along the picked light path's straight line, picked voxel to seed."""
        path = self.state.path
        if path is None or len(path.points) < 2:
            self.state.error.emit("Pick a light path first (right-click the object); its ends make the probe line.")
            return False
        return self.state.probe.set_line(path.points[0], path.points[-1], self.state.result,
                                         self.state.comparison.comparison)

    def export_csv(self, path: str | Path | None = None) -> Path | None:
        """Save the samples as CSV; a message when there are none or the file cannot be written."""
        if path is None:
            path = ask_csv_path(self, "Export probe samples")
            if path is None:
                return None
        try:
            return self.state.probe.export_csv(path)
        except SSSInputError as err:
            self.state.error.emit(str(err))
            return None

    # -- state to widgets ----------------------------------------------------------------------------------------
    def describe(self, probe: LineProbe | None) -> str:
        """The line the panel shows, in words."""
        waiting = self.state.probe.waiting_for
        if waiting is not None:
            return f"Right-click (or press P over) the line's {waiting} in the 3D view."
        if probe is None:
            return HINT
        a, b = probe.start, probe.end
        return (f"From ({a[0]:.1f}, {a[1]:.1f}, {a[2]:.1f}) to ({b[0]:.1f}, {b[1]:.1f}, {b[2]:.1f}) mm: "
                f"{probe.distance_mm[-1]:.1f} mm, {len(probe.distance_mm)} samples, {_inside_words(probe)}.")

    def _show_info(self) -> None:
        self.info.setText(self.describe(self.state.probe.probe))

    def _on_probe(self) -> None:
        self._show_info()
        if self.state.dragging:
            self._redraw.request_with_result()
        else:
            self._redraw.request()

    def _ensure_canvas(self) -> None:
        if self.canvas is not None:
            return
        from matplotlib.backends.backend_qtagg import FigureCanvasQTAgg
        from matplotlib.figure import Figure

        figure = Figure(figsize=(3.4, 4.2), dpi=90, layout="constrained")
        self.canvas = FigureCanvasQTAgg(figure)
        self.canvas.setMinimumHeight(240)
        self._axes = figure.subplots(len(PLOTS), 1, sharex=True)
        self._legend: Any = None
        self._plot_area.addWidget(self.canvas)

    def _draw(self) -> None:
        self._show_info()
        probe = self.state.probe.probe
        if probe is None and self.canvas is None:
            return
        self._ensure_canvas()
        if self._legend is not None:
            self._legend.remove()
            self._legend = None
        for axes, (field, label) in zip(self._axes, PLOTS, strict=True):
            axes.clear()
            axes.set_ylabel(label)
            axes.grid(alpha=0.3)
            if probe is None:
                continue
            for channel, colour in enumerate(COLOURS):
                axes.plot(probe.distance_mm, probe.values[field][:, channel], color=colour, linewidth=1.2)
            if field == "radiance":
                self._draw_methods(axes, probe)
        self._axes[-1].set_xlabel("distance along the line (mm)")
        self.canvas.draw_idle()

    def _draw_methods(self, axes: Any, probe: LineProbe) -> None:
        """The comparison methods' radiance (after their best scale factor) beside the path method's."""
        methods = [name for name in probe.values if name.startswith("radiance:")]
        for index, name in enumerate(methods):
            values = probe.values[name]
            style = METHOD_STYLES[index % len(METHOD_STYLES)]
            for channel, colour in enumerate(COLOURS):
                axes.plot(probe.distance_mm, values[:, channel], color=colour, linestyle=style, linewidth=1.0)
        if methods:
            self._add_legend(methods)
        finite = np.concatenate([probe.values[n].ravel() for n in ("radiance", *methods)])
        if np.isfinite(finite).any() and np.nanmin(finite) > 0:
            axes.set_yscale("log")

    def _add_legend(self, methods: list[str]) -> None:
        """Colour is the channel, line style the method: one legend below the plots, where it covers no curve."""
        from matplotlib.lines import Line2D

        handles = [Line2D([], [], color=colour, linewidth=1.2, label=CHANNEL_NAMES[channel])
                   for channel, colour in enumerate(COLOURS)]
        handles.append(Line2D([], [], color="#555555", linewidth=1.2, label="this result"))
        handles += [Line2D([], [], color="#555555", linewidth=1.0, linestyle=METHOD_STYLES[i % len(METHOD_STYLES)],
                           label=f"{name.split(':', 1)[1]} (scaled)") for i, name in enumerate(methods)]
        # "outside": the constrained layout makes room for it under the x axis' label.
        self._legend = self.canvas.figure.legend(handles=handles, loc="outside lower center", ncols=3,
                                                 fontsize="x-small", frameon=False)

    def legend(self) -> Any:
        """The plots' legend (a matplotlib Legend), or None when no method is compared (for tests)."""
        return self._legend

    def plotted(self) -> list[tuple[str, int]]:
        """(plot's field, number of lines) per plot, for tests."""
        if self._axes is None:
            return []
        return [(field, len(axes.lines)) for axes, (field, _) in zip(self._axes, PLOTS, strict=True)]


def _inside_words(probe: LineProbe) -> str:
    """"inside the object from 2.0 to 9.5 mm and from 30.1 to 48.8 mm": each stretch where the line is inside."""
    stretches = [f"from {start:.1f} to {stop:.1f} mm" for start, stop in inside_segments(probe)]
    if not stretches:
        return "nowhere inside the object"
    if len(stretches) == 1:
        return f"inside the object {stretches[0]}"
    return f"inside the object {', '.join(stretches[:-1])} and {stretches[-1]}"
