"""The Graph lab window: the search step by step, the method's rounds beside Dijkstra's order.

A thin client of :class:`app.state.graph_lab.GraphLabState`: the buttons and
the click on a node set the state, and every change of it redraws the two
panels (matplotlib's Qt canvas, imported when the lab first opens). The
panels keep their size from step to step (fixed margins, the sentences in a
box of fixed height), a slice writes its values only in cells large enough to
read them, and Close or Esc closes the lab.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from qtpy import QtCore, QtGui, QtWidgets

from app.state import CHANNEL_NAMES, AppState
from app.state.graph_lab import GraphLabState, SliceChoice, cell_label_points
from sss_core.teach import AXES, SearchStep
from sss_core.teach.rounds import number

#: Colours of the lab: a node written in the step shown, an edge that improved a value, the picked path, a node
#: Dijkstra has settled, a seed's ring, a node nothing has reached yet.
WRITTEN, IMPROVED, PATH, SETTLED, SEED, UNREACHED = "#ff9f1c", "#ff9f1c", "#1d4ed8", "#b7e4c7", "#f4d03f", "#e5e5e5"
#: A slice writes the values in its cells up to this many voxels (and only where the cells are large enough).
MAX_LABELLED_VOXELS = 900
#: The panels' margins, fractions of the figure: fixed, so the panels do not move or resize between steps.
MARGINS = {"left": 0.06, "right": 0.99, "bottom": 0.11, "top": 0.92, "wspace": 0.18}
#: Lines of text the box under the panels holds (the longest sentence and the counts); more scrolls.
TEXT_LINES = 8


class GraphLabWindow(QtWidgets.QWidget):
    """The Graph lab, a window of its own: the graph, Step / Step back / Play / Reset, and what each step did.

    Parameters
    ----------
    app_state : AppState
        The explorer's state; its current result is where a slice comes from.
    lab : GraphLabState, optional
        The lab's own state (a new one, on the paper graph, by default).
    """

    def __init__(self, app_state: AppState, lab: GraphLabState | None = None,
                 parent: QtWidgets.QWidget | None = None) -> None:
        super().__init__(parent, QtCore.Qt.WindowType.Window)
        self.setWindowTitle("Graph lab: the search step by step")
        self.app_state = app_state
        self.lab = lab if lab is not None else GraphLabState()
        layout = QtWidgets.QVBoxLayout(self)
        layout.addLayout(self._source_row())
        layout.addLayout(self._step_row())
        self.title = QtWidgets.QLabel()
        self.title.setStyleSheet("font-weight: bold")
        layout.addWidget(self.title)
        legend = QtWidgets.QLabel(
            f"<span style='color:{WRITTEN}'>■</span> written in this step (its edge thick) &nbsp; "
            f"<span style='color:{SETTLED}'>■</span> settled by Dijkstra: final (in a slice, pale: not yet) &nbsp; "
            f"<span style='color:#aaaaaa'>■</span> nothing written yet &nbsp; "
            f"<span style='color:#b8860b'>○</span> seed &nbsp; <span style='color:{PATH}'>━</span> path of the picked "
            f"node (click one)")
        layout.addWidget(legend)
        from matplotlib.backends.backend_qtagg import FigureCanvasQTAgg
        from matplotlib.figure import Figure

        self.figure = Figure(figsize=(10, 4.4), dpi=90)
        self.figure.subplots_adjust(**MARGINS)
        self.canvas = FigureCanvasQTAgg(self.figure)
        self.canvas.setMinimumHeight(320)
        self.rounds_axes, self.dijkstra_axes = self.figure.subplots(1, 2)
        layout.addWidget(self.canvas, 1)
        # The sentences grow and shrink from step to step: in a box of fixed height, so the panels above do not.
        text_box = QtWidgets.QWidget()
        text_column = QtWidgets.QVBoxLayout(text_box)
        text_column.setContentsMargins(0, 0, 0, 0)
        texts = QtWidgets.QGridLayout()
        self.rounds_sentence, self.dijkstra_sentence = QtWidgets.QLabel(), QtWidgets.QLabel()
        self.rounds_counts, self.dijkstra_counts = QtWidgets.QLabel(), QtWidgets.QLabel()
        for column, widgets in enumerate(((self.rounds_sentence, self.rounds_counts),
                                          (self.dijkstra_sentence, self.dijkstra_counts))):
            for row, widget in enumerate(widgets):
                widget.setWordWrap(True)
                widget.setAlignment(QtCore.Qt.AlignmentFlag.AlignTop | QtCore.Qt.AlignmentFlag.AlignLeft)
                texts.addWidget(widget, row, column)
            texts.setColumnStretch(column, 1)
        text_column.addLayout(texts)
        self.path_label = QtWidgets.QLabel()
        self.path_label.setWordWrap(True)
        self.note = QtWidgets.QLabel()
        self.note.setWordWrap(True)
        self.note.setStyleSheet("color: #b00020")
        text_column.addWidget(self.path_label)
        text_column.addWidget(self.note)
        text_column.addStretch(1)
        self.text_area = QtWidgets.QScrollArea()
        self.text_area.setWidget(text_box)
        self.text_area.setWidgetResizable(True)
        self.text_area.setFrameShape(QtWidgets.QFrame.Shape.NoFrame)
        self.text_area.setHorizontalScrollBarPolicy(QtCore.Qt.ScrollBarPolicy.ScrollBarAlwaysOff)
        self.text_area.setFixedHeight(TEXT_LINES * self.fontMetrics().lineSpacing() + 8)
        layout.addWidget(self.text_area)
        self.timer = QtCore.QTimer(self)
        self.timer.timeout.connect(self.lab.step_forward)
        self.canvas.mpl_connect("button_press_event", self._clicked)
        # A slice's cell labels are sized for the cells on screen: sized again when the window is.
        self.canvas.mpl_connect("resize_event", lambda _: self.refresh() if self.lab.graph.slice is not None else None)
        self.lab.changed.connect(self.refresh)
        self.lab.error.connect(self._show_error)
        self.lab.playing_changed.connect(self._on_playing)
        self.resize(1100, 680)
        self.refresh()

    # -- controls ------------------------------------------------------------------------------------------------
    def _source_row(self) -> QtWidgets.QHBoxLayout:
        row = QtWidgets.QHBoxLayout()
        self.source = QtWidgets.QComboBox()
        self.source.addItems(["Paper graph A–F", "Slice of the scene"])
        self.axis = QtWidgets.QComboBox()
        self.axis.addItems(list(AXES))
        self.axis.setCurrentText("z")
        self.index = QtWidgets.QSpinBox()
        self.index.setRange(-1, 1024)
        self.index.setValue(-1)
        self.index.setSpecialValueText("most seeds")  # -1: the middle layer with the most seeds
        self.channel = QtWidgets.QComboBox()
        self.channel.addItems(list(CHANNEL_NAMES))
        self.take = QtWidgets.QPushButton("Take slice")
        self.take.setToolTip("Take the slice again from the scene as it is now (after the light or material moved)")
        for label, widget in (("Graph", self.source), ("Axis", self.axis), ("Layer", self.index),
                              ("Channel", self.channel)):
            row.addWidget(QtWidgets.QLabel(label))
            row.addWidget(widget)
        row.addWidget(self.take)
        row.addStretch(1)
        self.source.activated.connect(lambda _: self._take())
        self.axis.activated.connect(lambda _: self._take())
        self.index.editingFinished.connect(self._take)
        self.channel.activated.connect(lambda _: self._take())
        self.take.clicked.connect(lambda: self._take(force_slice=True))
        return row

    def _step_row(self) -> QtWidgets.QHBoxLayout:
        row = QtWidgets.QHBoxLayout()
        self.reset_button = QtWidgets.QPushButton("Reset")
        self.back_button = QtWidgets.QPushButton("◀ Step back")
        self.step_button = QtWidgets.QPushButton("Step ▶")
        self.play_button = QtWidgets.QPushButton("Play")
        self.play_button.setCheckable(True)
        self.step_label = QtWidgets.QLabel()
        for widget in (self.reset_button, self.back_button, self.step_button, self.play_button, self.step_label):
            row.addWidget(widget)
        row.addStretch(1)
        self.close_button = QtWidgets.QPushButton("Close")
        self.close_button.setToolTip("Close the Graph lab (Esc); View → Graph lab opens it again as it was")
        row.addWidget(self.close_button)
        self.close_button.clicked.connect(self.close)
        self._escape = QtGui.QShortcut(QtGui.QKeySequence(QtCore.Qt.Key.Key_Escape), self)
        self._escape.setContext(QtCore.Qt.ShortcutContext.WindowShortcut)
        self._escape.activated.connect(self.close)
        self.reset_button.clicked.connect(self.lab.reset)
        self.back_button.clicked.connect(self.lab.step_back)
        self.step_button.clicked.connect(self.lab.step_forward)
        self.play_button.toggled.connect(lambda on: setattr(self.lab, "playing", on))
        return row

    def _take(self, *, force_slice: bool = False) -> None:
        """Show what the controls name: the paper graph, or the slice they choose of the current result."""
        if self.source.currentIndex() == 0 and not force_slice:
            self.lab.use_paper()
            return
        index = self.index.value()
        choice = SliceChoice(axis=self.axis.currentText(), index=None if index < 0 else index,
                             channel=self.channel.currentIndex())
        self.lab.use_slice(self.app_state.result, choice)
        self._show_source()

    def _show_source(self) -> None:
        """The graph combo follows what is shown (a slice that could not be made leaves the last graph)."""
        self.source.blockSignals(True)
        self.source.setCurrentIndex(0 if self.lab.graph.slice is None else 1)
        self.source.blockSignals(False)

    def _clicked(self, event: Any) -> None:
        if event.inaxes in (self.rounds_axes, self.dijkstra_axes) and event.xdata is not None:
            self.lab.pick_near(float(event.xdata), float(event.ydata))

    def _on_playing(self, playing: bool) -> None:
        self.play_button.blockSignals(True)
        self.play_button.setChecked(playing)
        self.play_button.setText("Pause" if playing else "Play")
        self.play_button.blockSignals(False)
        if playing:
            self.timer.start(self.lab.play_interval_ms)
        else:
            self.timer.stop()

    def hideEvent(self, event: QtGui.QHideEvent) -> None:  # noqa: N802 - Qt's name
        """A closed lab stops playing."""
        self.lab.playing = False
        super().hideEvent(event)

    def _show_error(self, message: str) -> None:
        self.note.setText(message)
        self._show_source()

    # -- drawing -------------------------------------------------------------------------------------------------
    def refresh(self) -> None:
        """Show the lab's state: both panels, the sentences, the counts and the path."""
        lab = self.lab
        self.title.setText(lab.title())
        self.step_label.setText(lab.step_text())
        self.back_button.setEnabled(lab.step > 0)
        self.step_button.setEnabled(not lab.finished)
        self.rounds_sentence.setText(lab.rounds_step().sentence)
        self.dijkstra_sentence.setText(lab.dijkstra_step().sentence)
        self.rounds_counts.setText(lab.counts_text()[0])
        self.dijkstra_counts.setText(lab.counts_text()[1])
        self.path_label.setText(lab.path_text())
        if not lab.note:
            self.note.setText("")
        self._show_source()
        for axes, values, step, settled, heading in (
            (self.rounds_axes, lab.rounds_values(), lab.rounds_step(), None, "The method: one round per step"),
            (self.dijkstra_axes, lab.dijkstra_values(), lab.dijkstra_step(), lab.settled(),
             "Dijkstra's order: one node settled per step"),
        ):
            axes.clear()
            if lab.graph.slice is None:
                draw_node_link(axes, lab, values, step, settled)
            else:
                draw_slice(axes, lab, values, step, settled)
            axes.set_title(heading, fontsize=10)
        self.canvas.draw_idle()


def _segments(lab: GraphLabState, edges: list[int] | np.ndarray) -> np.ndarray:
    """``(k, 2, 2)`` the drawn ends of some edges (x, y), for a LineCollection."""
    graph = lab.graph
    points = graph.positions if graph.slice is None else graph.positions[:, ::-1]
    edges = np.asarray(edges, dtype=np.int64)
    return np.stack([points[graph.edge_from[edges]], points[graph.edge_to[edges]]], axis=1).reshape(-1, 2, 2)


def _path_edges(lab: GraphLabState) -> list[int]:
    """The graph's edges along the picked node's path."""
    graph, path = lab.graph, lab.path()
    pairs = {frozenset(pair): e for e, pair in enumerate(zip(graph.edge_from.tolist(), graph.edge_to.tolist(),
                                                             strict=True))}
    return [pairs[frozenset(pair)] for pair in zip(path[:-1], path[1:], strict=True)]


def draw_node_link(axes: Any, lab: GraphLabState, values: np.ndarray, step: SearchStep,
                   settled: np.ndarray | None) -> None:
    """The paper graph as nodes and links, each node with its value, the step's writes and improving edges lit."""
    from matplotlib.collections import LineCollection

    graph = lab.graph
    axes.add_collection(LineCollection(_segments(lab, np.arange(graph.n_edges)), colors="#9a9a9a", linewidths=1.5,
                                       zorder=1))
    improved = [int(e) for e in step.edges if e >= 0]
    if improved:
        axes.add_collection(LineCollection(_segments(lab, improved), colors=IMPROVED, linewidths=5, zorder=2))
    if lab.path():
        axes.add_collection(LineCollection(_segments(lab, _path_edges(lab)), colors=PATH, linewidths=2.5, zorder=3))
    for edge in range(graph.n_edges):
        (x0, y0), (x1, y1) = _segments(lab, [edge])[0]
        axes.text((x0 + x1) / 2, (y0 + y1) / 2, number(graph.edge_cost[edge]), fontsize=9, ha="center", va="center",
                  zorder=4, bbox={"boxstyle": "round,pad=0.15", "fc": "white", "ec": "none"})
    written = set(step.written.tolist())
    seeds = set(graph.seed_nodes.tolist())
    for node, (x, y) in enumerate(graph.positions):
        if node in written:
            face = WRITTEN
        elif settled is not None and settled[node]:
            face = SETTLED
        elif math.isfinite(values[node]):
            face = "white"
        else:
            face = UNREACHED
        edge_colour = PATH if node == lab.picked else ("#b8860b" if node in seeds else "black")
        axes.scatter([x], [y], s=900, c=face, edgecolors=edge_colour, linewidths=3 if node in seeds else 1.5,
                     zorder=5)
        axes.text(x, y, graph.names[node], fontsize=12, fontweight="bold", ha="center", va="center", zorder=6)
        axes.text(x, y + 0.28, number(values[node]), fontsize=11, ha="center", va="bottom", zorder=6,
                  color="#b35900" if node in written else "black")
    low, high = graph.positions.min(axis=0), graph.positions.max(axis=0)
    axes.set_xlim(low[0] - 0.4, high[0] + 0.4)
    axes.set_ylim(low[1] - 0.4, high[1] + 0.6)
    axes.set_aspect("equal")
    axes.axis("off")


def draw_slice(axes: Any, lab: GraphLabState, values: np.ndarray, step: SearchStep,
               settled: np.ndarray | None) -> None:
    """A slice as an image of the values so far (grey: not reached yet; pale: Dijkstra's values not yet final)."""
    from matplotlib import colormaps
    from matplotlib.collections import LineCollection
    from matplotlib.colors import Normalize

    graph = lab.graph
    where = graph.slice
    assert where is not None
    rows, cols = graph.positions[:, 0].astype(int), graph.positions[:, 1].astype(int)
    final = lab.rounds.final_values
    norm = Normalize(0.0, float(np.max(final[np.isfinite(final)], initial=1.0)))
    image = np.ones((*where.plane_shape, 4))
    reached = np.isfinite(values)
    colours = np.asarray(colormaps["viridis"](norm(np.where(reached, values, 0.0))))
    colours[~reached] = (0.85, 0.85, 0.85, 1.0)
    if settled is not None:
        tentative = reached & ~settled
        colours[tentative, :3] = 0.45 * colours[tentative, :3] + 0.55  # pale until settled
    image[rows, cols] = colours
    axes.imshow(image, origin="upper", interpolation="nearest")
    improved = [int(e) for e in step.edges if e >= 0]
    if improved:
        axes.add_collection(LineCollection(_segments(lab, improved), colors=IMPROVED, linewidths=1.2))
    if step.writes:
        axes.scatter(cols[step.written], rows[step.written], s=40, marker="s", facecolors="none", edgecolors=WRITTEN,
                     linewidths=1.5)
    in_plane = [AXES[a] for a in range(3) if a != where.axis]
    axes.set_xlabel(f"{in_plane[1]} (voxels)")
    axes.set_ylabel(f"{in_plane[0]} (voxels)")
    axes.set_xlim(cols.min() - 1, cols.max() + 1)
    axes.set_ylim(rows.max() + 1, rows.min() - 1)
    labelled = _label_cells(axes, cols, rows, values, reached, colours)
    # A seed's dot in its cell's corner where the cell shows its value, so that the digits stay whole.
    corner, size = (0.36, 7) if labelled else (0.0, 10)
    axes.scatter(cols[graph.seed_nodes] - corner, rows[graph.seed_nodes] - corner, s=size, c=SEED,
                 edgecolors="black", linewidths=0.4, zorder=5)
    path = lab.path()
    if path:
        axes.plot(cols[path], rows[path], color=PATH, linewidth=2.0)
        axes.scatter([cols[path[-1]]], [rows[path[-1]]], s=40, c="white", edgecolors=PATH, linewidths=1.5, zorder=5)


def cell_text(value: float) -> str:
    """A value as a slice's cell shows it: three characters at most below 1000 (the sentences give it exactly).

    Examples
    --------
    >>> from app.qt.graph_lab import cell_text
    >>> cell_text(0.0307), cell_text(4.25), cell_text(12.6)
    ('0.0', '4.2', '13')
    """
    return f"{value:.1f}" if value < 10 else f"{value:.0f}"


def cell_pixels(axes: Any) -> float:
    """The width (= height) of one voxel's cell on the screen, pixels, as the axes are laid out and drawn."""
    axes.apply_aspect()  # the equal aspect shrinks the axes' box at draw time: its final size now
    box = axes.get_window_extent()
    (x0, x1), (y0, y1) = axes.get_xlim(), axes.get_ylim()
    return float(min(box.width / abs(x1 - x0), box.height / abs(y1 - y0)))


def _label_cells(axes: Any, cols: np.ndarray, rows: np.ndarray, values: np.ndarray, reached: np.ndarray,
                 colours: np.ndarray) -> bool:
    """The values in their cells, where the cells are large enough to read them; none otherwise (colour only).

    True when the values are written, white on dark cells and black on light ones (``colours``, RGBA per node). A
    thin outline keeps the digits whole where an improving edge or the path crosses them.
    """
    from matplotlib import patheffects

    shown = np.flatnonzero(reached)
    if len(shown) == 0 or len(shown) > MAX_LABELLED_VOXELS:
        return False
    labels = [cell_text(float(values[node])) for node in shown]
    points = cell_label_points(cell_pixels(axes), max(len(label) for label in labels), axes.figure.dpi)
    if points is None:
        return False
    for node, label in zip(shown, labels, strict=True):
        red, green, blue = colours[node, :3]
        dark_cell = 0.2126 * red + 0.7152 * green + 0.0722 * blue < 0.5
        outline = patheffects.withStroke(linewidth=1.5, foreground="#202020" if dark_cell else "#f0f0f0")
        axes.text(cols[node], rows[node], label, fontsize=points, ha="center", va="center", zorder=4,
                  color="white" if dark_cell else "black", path_effects=[outline])
    return True
