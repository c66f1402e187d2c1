"""Read-mostly views in docks: the light-path explorer and the reflective shadow map."""

from __future__ import annotations

from typing import Any

import numpy as np
from qtpy import QtCore, QtGui, QtWidgets

from app.qt.throttle import REDRAW_MS, Coalescer
from app.state import CHANNEL_NAMES, AppState, LightPath
from sss_core.result import SceneResult


def info_and_plot_area(layout: QtWidgets.QBoxLayout, text: str) -> tuple[QtWidgets.QLabel, QtWidgets.QVBoxLayout]:
    """A wrapping, selectable line of text and below it the (empty) place a plot's canvas goes when first drawn."""
    info = QtWidgets.QLabel(text)
    info.setWordWrap(True)
    info.setAlignment(QtCore.Qt.AlignmentFlag.AlignTop | QtCore.Qt.AlignmentFlag.AlignLeft)
    info.setTextInteractionFlags(QtCore.Qt.TextInteractionFlag.TextSelectableByMouse)
    layout.addWidget(info)
    plot_area = QtWidgets.QVBoxLayout()
    layout.addLayout(plot_area, 1)
    return info, plot_area


class PathPanel(QtWidgets.QWidget):
    """The picked voxel's light path: where it starts, its seed, its optical depth, and D and radiance along it."""

    def __init__(self, state: AppState, parent: QtWidgets.QWidget | None = None) -> None:
        super().__init__(parent)
        self.state = state
        layout = QtWidgets.QVBoxLayout(self)
        row = QtWidgets.QHBoxLayout()
        row.addWidget(QtWidgets.QLabel("Channel"))
        self.channel = QtWidgets.QComboBox()
        self.channel.addItems(list(CHANNEL_NAMES))
        row.addWidget(self.channel, 1)
        self.clear = QtWidgets.QPushButton("Clear")
        row.addWidget(self.clear)
        layout.addLayout(row)
        self.info, self._plot_area = info_and_plot_area(
            layout, "Right-click the surface or a slice (or press P over it) to trace a light path.")
        #: What the translucent surfaces around the path are (the soft model's path density), or why none show yet.
        self.density_legend = QtWidgets.QLabel()
        self.density_legend.setWordWrap(True)
        self.density_legend.setVisible(False)
        layout.insertWidget(layout.indexOf(self.info) + 1, self.density_legend)
        self.canvas: Any = None
        self._axes: Any = None
        self._redraw = Coalescer(self._draw, REDRAW_MS, self)
        self.channel.activated.connect(lambda i: setattr(state.view, "path_channel", int(i)))
        self.clear.clicked.connect(lambda: state.pick_point(None))
        state.view.events.path_channel.connect(self._show_channel)
        state.path_changed.connect(self._on_path)
        state.density_changed.connect(lambda _: self._show_density())

    def density_text(self) -> str:
        """The legend of the path density drawn (or being computed), or "" when the model draws none."""
        state, density = self.state, self.state.path_density
        if state.density_pending:
            temperature = state.result.settings.temperature if state.result is not None else 0.0
            return f"<b>Path density</b>: computing at T = {temperature:g}…"
        return density.legend() if density is not None else ""

    def _show_density(self) -> None:
        text = self.density_text()
        self.density_legend.setText(text)
        self.density_legend.setVisible(bool(text))

    def _show_channel(self, channel: int) -> None:
        self.channel.blockSignals(True)
        self.channel.setCurrentIndex(int(channel))
        self.channel.blockSignals(False)

    def describe(self, path: LightPath | None) -> str:
        """The text the panel shows for a path."""
        result = self.state.result
        if path is None or result is None:
            if self.state.picked_voxel is not None:
                return "No light reaches the picked voxel in this channel."
            return "Right-click the surface or a slice (or press P over it) to trace a light path."
        grid = result.grid
        start = np.unravel_index(int(path.voxels[0]), grid.shape)
        seed = np.unravel_index(path.seed, grid.shape)
        channel = CHANNEL_NAMES[path.channel]
        depth = float(path.optical_depth[0])
        seed_depth = float(path.optical_depth[-1])
        seed_index = int(np.searchsorted(result.seeds.voxel_index, path.seed))
        factor = float(result.seeds.factor[seed_index]) if seed_index < len(result.seeds) else float("nan")
        px, py, pz = path.points[0]
        sx, sy, sz = path.points[-1]
        return (
            f"<b>Voxel</b> {tuple(int(i) for i in start)} at ({px:.1f}, {py:.1f}, {pz:.1f}) mm<br>"
            f"<b>Optical depth</b> D = {depth:.3f} ({channel}), radiance L/I = {np.exp(-depth):.3g}<br>"
            f"<b>Seed</b> {tuple(int(i) for i in seed)} at ({sx:.1f}, {sy:.1f}, {sz:.1f}) mm, "
            f"E_s/I = {factor:.3f} (D = {seed_depth:.3f})<br>"
            f"<b>Path</b> {len(path.voxels)} voxels, {path.length_mm:.1f} mm"
        )

    def _on_path(self, path: LightPath | None) -> None:
        if self.state.dragging:
            self._redraw.request_with_result()  # the text too: a label that changes length relayouts the dock
            return
        self.info.setText(self.describe(path))
        self._redraw.request()

    def _draw(self) -> None:
        self.info.setText(self.describe(self.state.path))
        self._draw_plot()

    def _ensure_canvas(self) -> None:
        if self.canvas is not None:
            return
        # matplotlib is imported on first use so that start-up stays quick.
        from matplotlib.backends.backend_qtagg import FigureCanvasQTAgg
        from matplotlib.figure import Figure

        figure = Figure(figsize=(3.2, 2.2), dpi=90, layout="constrained")
        self.canvas = FigureCanvasQTAgg(figure)
        self._axes = figure.add_subplot()
        #: The radiance along the path, on its own (log) axis at the right.
        self._radiance_axes = self._axes.twinx()
        self._plot_area.addWidget(self.canvas)

    def _draw_plot(self) -> None:
        path = self.state.path
        if path is None and self.canvas is None:
            return
        self._ensure_canvas()
        axes = self._axes
        axes.clear()
        self._radiance_axes.clear()
        self._radiance_axes.yaxis.tick_right()  # clearing a twin axis may put its ticks back on the left
        self._radiance_axes.yaxis.set_label_position("right")
        self._radiance_axes.set_visible(path is not None)
        if path is not None:
            # Distance measured from the seed, so the curve reads in the direction light travels.
            steps = np.linalg.norm(np.diff(path.points[::-1], axis=0), axis=1)
            distance = np.concatenate([[0.0], np.cumsum(steps)])
            colour = ("tab:red", "tab:green", "tab:blue")[path.channel]
            axes.plot(distance, path.optical_depth[::-1], color=colour, marker=".", markersize=3)
            axes.set_xlabel("distance from seed along path (mm)")
            axes.set_ylabel(f"optical depth D ({CHANNEL_NAMES[path.channel]})")
            axes.grid(alpha=0.3)
            # L = I·exp(−D) of the path's channel: the light the path carries, falling as D grows.
            assert self.state.result is not None
            intensity = float(self.state.result.settings.light.rgb_intensity[path.channel])
            radiance = intensity * np.exp(-path.optical_depth[::-1])
            self._radiance_axes.plot(distance, radiance, color="0.75", linestyle="--", linewidth=1.2)
            # A title, not a second axis label: the dock's plot is small, and labels on both sides crowd it out.
            axes.set_title("D (solid), radiance L = I exp(-D) (dashed)", fontsize="small")
            if np.all(radiance > 0):
                self._radiance_axes.set_yscale("log")
        self.canvas.draw_idle()


class ImageView(QtWidgets.QWidget):
    """An image scaled to fit, aspect kept, centred.

    Painted by the widget itself rather than shown as a QLabel's pixmap: a new
    pixmap changes a label's size hint, and that relays out the whole main window
    (every dock) at each new image during a light drag.
    """

    def __init__(self, parent: QtWidgets.QWidget | None = None) -> None:
        super().__init__(parent)
        self._image: QtGui.QImage | None = None
        self.setSizePolicy(QtWidgets.QSizePolicy.Policy.Ignored, QtWidgets.QSizePolicy.Policy.Ignored)

    def image(self) -> QtGui.QImage | None:
        """The image shown (None before the first)."""
        return self._image

    def set_image(self, image: QtGui.QImage) -> None:
        self._image = image
        self.update()

    def paintEvent(self, event: QtGui.QPaintEvent) -> None:  # noqa: N802 - Qt's name
        if self._image is None or self._image.isNull():
            return
        size = self._image.size().scaled(self.size(), QtCore.Qt.AspectRatioMode.KeepAspectRatio)
        target = QtCore.QRect(QtCore.QPoint(0, 0), size)
        target.moveCenter(self.rect().center())
        painter = QtGui.QPainter(self)
        painter.setRenderHint(QtGui.QPainter.RenderHint.SmoothPixmapTransform)
        painter.drawImage(target, self._image)
        painter.end()


class ShadowMapView(QtWidgets.QWidget):
    """The reflective shadow map's channels as images: hit position x, y, z and N·L."""

    def __init__(self, state: AppState, parent: QtWidgets.QWidget | None = None) -> None:
        super().__init__(parent)
        self.state = state
        layout = QtWidgets.QVBoxLayout(self)
        self.caption = QtWidgets.QLabel("position x | position y | position z | N·L  (seen from the light)")
        self.caption.setWordWrap(True)
        layout.addWidget(self.caption)
        self.image = ImageView()
        self.image.setMinimumSize(200, 60)
        layout.addWidget(self.image, 1)
        self._shown: int | None = None
        self._redraw = Coalescer(self._draw, REDRAW_MS, self)
        state.result_changed.connect(
            lambda _: self._redraw.request_with_result() if state.dragging else self._redraw.request())

    def tiles(self) -> np.ndarray | None:
        """The image shown now, ``(H, W, 3)`` uint8, or None before the first result."""
        result: SceneResult | None = self.state.result
        if result is None:
            return None
        from app.render.layers import shadow_map_tiles

        return shadow_map_tiles(result)

    def _draw(self) -> None:
        result = self.state.result
        if result is None or id(result.shadow_map) == self._shown or not self.isVisible():
            return
        self._shown = id(result.shadow_map)
        tiles = self.tiles()
        assert tiles is not None
        height, width, _ = tiles.shape
        self.image.set_image(QtGui.QImage(tiles.data, width, height, 3 * width, QtGui.QImage.Format.Format_RGB888).copy())

    def showEvent(self, event: QtGui.QShowEvent) -> None:  # noqa: N802 - Qt's name
        super().showEvent(event)
        self._redraw.request()
