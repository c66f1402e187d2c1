"""The Animation panel and the movie progress dialog.

Like the other panels they only show :class:`app.animation.AnimationState`
and set it: the player (:class:`app.animation.AnimationPlayer`) asks the
engine for frames, and the movie is written on the export bridge's thread.
"""

from __future__ import annotations

from pathlib import Path

from qtpy import QtCore, QtWidgets

from app.animation import MOVIE_SIZES, SOURCES, AnimationState, FrameInfo
from app.qt.quiet import quiet
from app.state import AppState
from sss_core.geometry.deform import DEFORMERS
from sss_core.outputs.render import ANTIALIAS

#: The amplitude slider counts in these steps from -max to +max of the deformer.
AMPLITUDE_STEPS = 200
SOURCE_LABELS = {
    **{name: f"{name} (the model)" for name in DEFORMERS},
    "blobs": "blobs (merge and split)",
    "sequence": "mesh sequence (files)",
}
MOVIE_FILTER = "MP4 movies (*.mp4);;GIF animations (*.gif)"


def _double(low: float, high: float, step: float, decimals: int, suffix: str = "") -> QtWidgets.QDoubleSpinBox:
    spin = QtWidgets.QDoubleSpinBox()
    spin.setRange(low, high)
    spin.setSingleStep(step)
    spin.setDecimals(decimals)
    spin.setKeyboardTracking(False)
    if suffix:
        spin.setSuffix(suffix)
    return spin


class AnimationPanel(QtWidgets.QWidget):
    """What moves (a deformer on the model, the blobs, mesh files), Play/Pause, the time, figures and the movie."""

    def __init__(self, state: AppState, animation: AnimationState, parent: QtWidgets.QWidget | None = None) -> None:
        super().__init__(parent)
        self.state = state
        self.animation = animation
        settings = animation.settings
        form = QtWidgets.QFormLayout(self)
        self.source = QtWidgets.QComboBox()
        for name in SOURCES:
            self.source.addItem(SOURCE_LABELS[name], name)
        self.source.setToolTip("A deformer moves the current model (its material moves with it); the blobs merge "
                               "and split (a change of topology); a sequence plays mesh files in order.")
        self.path = QtWidgets.QLineEdit()
        self.path.setReadOnly(True)
        self.path.setPlaceholderText("no sequence chosen")
        self.folder = QtWidgets.QPushButton("Folder…")
        self.folder.setToolTip("A folder of PLY, OBJ, STL or OFF frames, played in natural order.")
        self.series = QtWidgets.QPushButton(".pvd…")
        self.series.setToolTip("A ParaView .pvd series.")
        files = QtWidgets.QHBoxLayout()
        files.addWidget(self.path, 1)
        files.addWidget(self.folder)
        files.addWidget(self.series)
        self.amplitude_slider = QtWidgets.QSlider(QtCore.Qt.Orientation.Horizontal)
        self.amplitude_slider.setRange(-AMPLITUDE_STEPS, AMPLITUDE_STEPS)
        self.amplitude = _double(-1.0, 1.0, 0.05, 3)
        amplitude = QtWidgets.QHBoxLayout()
        amplitude.addWidget(self.amplitude_slider, 1)
        amplitude.addWidget(self.amplitude)
        self.speed = _double(0.0, 10.0, 0.1, 2, " /s")
        self.speed.setSpecialValueText("one cycle a pass")
        self.speed.setToolTip("Cycles per second of the deformer or the blobs; at the lowest value, one cycle over "
                              "the animation's frames, so it loops seamlessly.")
        self.frames = QtWidgets.QSpinBox()
        self.frames.setRange(1, 10_000)
        self.frames.setKeyboardTracking(False)
        self.frames.setToolTip("Frames in one pass of a deformer or the blobs (a sequence has one per file).")
        self.fps = _double(1.0, 240.0, 1.0, 1, " fps")
        self.fps.setToolTip("Frames per second of the animation's clock and of a movie.")
        timing = QtWidgets.QHBoxLayout()
        timing.addWidget(self.frames)
        timing.addWidget(self.fps)
        self.play = QtWidgets.QPushButton("Play")
        self.play.setToolTip("Each frame runs the whole pipeline; frames that cannot be computed in time are "
                             "skipped. The light stays draggable.")
        self.still = QtWidgets.QPushButton("Still model")
        self.still.setToolTip("Stop the animation and show the model at rest.")
        self.loop = QtWidgets.QCheckBox("Loop")
        buttons = QtWidgets.QHBoxLayout()
        buttons.addWidget(self.play, 1)
        buttons.addWidget(self.still)
        buttons.addWidget(self.loop)
        self.time = QtWidgets.QSlider(QtCore.Qt.Orientation.Horizontal)
        self.time.setToolTip("Scrub: show any frame (paused, the light then re-runs only the light stages).")
        self.frame_label = QtWidgets.QLabel("")
        self.frame_label.setWordWrap(True)
        self.rate_label = QtWidgets.QLabel("")
        self.message = QtWidgets.QLabel("")
        self.message.setWordWrap(True)
        self.message.setStyleSheet("color: #e0a040")
        self.message.setTextInteractionFlags(QtCore.Qt.TextInteractionFlag.TextSelectableByMouse)
        self.movie_size = QtWidgets.QComboBox()
        for width, height in MOVIE_SIZES:
            self.movie_size.addItem(f"{width} x {height}", f"{width}x{height}")  # a tuple would come back a list
        self.movie_antialias = QtWidgets.QComboBox()
        for name, meaning in ANTIALIAS.items():
            self.movie_antialias.addItem(name, name)
            self.movie_antialias.setItemData(self.movie_antialias.count() - 1, meaning,
                                             QtCore.Qt.ItemDataRole.ToolTipRole)
        self.movie_antialias.setToolTip("How the movie's edges are smoothed (sss animate --antialias): fxaa as the "
                                        "window when still; msaa the pictures of earlier versions, slower; none the "
                                        "fastest, with stair-stepped edges.")
        self.export = QtWidgets.QPushButton("Export movie…")
        self.export.setToolTip("Every frame of the animation, computed in full and rendered offscreen, as .mp4, "
                               ".gif or a folder of PNGs.")
        movie = QtWidgets.QHBoxLayout()
        movie.addWidget(self.movie_size)
        movie.addWidget(self.movie_antialias)
        movie.addWidget(self.export, 1)
        self.export_note = QtWidgets.QLabel("")
        self.export_note.setWordWrap(True)
        form.addRow("Source", self.source)
        form.addRow("Sequence", files)
        form.addRow("Amplitude", amplitude)
        form.addRow("Speed", self.speed)
        form.addRow("Frames", timing)
        form.addRow(buttons)
        form.addRow("Time", self.time)
        form.addRow(self.frame_label)
        form.addRow(self.rate_label)
        form.addRow(self.message)
        form.addRow("Movie", movie)
        form.addRow(self.export_note)

        self.source.activated.connect(lambda i: animation.choose_source(self.source.itemData(i)))
        self.folder.clicked.connect(lambda: self.choose_sequence(folder=True))
        self.series.clicked.connect(lambda: self.choose_sequence(folder=False))
        self.amplitude_slider.valueChanged.connect(self._set_amplitude_step)
        self.amplitude.valueChanged.connect(lambda v: setattr(settings, "amplitude", float(v)))
        self.speed.valueChanged.connect(lambda v: setattr(settings, "speed", float(v)))
        self.frames.valueChanged.connect(lambda v: setattr(settings, "n_frames", int(v)))
        self.fps.valueChanged.connect(lambda v: setattr(settings, "fps", float(v)))
        self.play.clicked.connect(lambda: setattr(settings, "playing", not settings.playing))
        self.still.clicked.connect(lambda: setattr(settings, "active", False))
        self.loop.toggled.connect(lambda on: setattr(settings, "loop", bool(on)))
        self.time.valueChanged.connect(lambda i: setattr(settings, "time_s", i / float(settings.fps)))
        self.movie_size.activated.connect(
            lambda i: setattr(settings, "movie_size", tuple(int(n) for n in self.movie_size.itemData(i).split("x"))))
        self.movie_antialias.activated.connect(
            lambda i: setattr(settings, "movie_antialias", str(self.movie_antialias.itemData(i))))
        self.export.clicked.connect(lambda: self.export_movie())
        settings.events.connect(lambda *_: self._show())
        animation.frame_changed.connect(lambda _: self._show())
        animation.rate_changed.connect(lambda _: self._show_rate())
        animation.message_changed.connect(lambda text: self.message.setText(text))
        animation.export_running_changed.connect(lambda running: self.export.setEnabled(not running))
        animation.export_note_changed.connect(lambda text: self.export_note.setText(text))
        self._show()
        self._show_rate()

    # -- files ---------------------------------------------------------------------------------------------------
    def choose_sequence(self, path: str | Path | None = None, *, folder: bool = True) -> None:
        """Play a folder of mesh frames or a ``.pvd`` series (asks for one when no path is given)."""
        if path is None:
            if folder:
                path = QtWidgets.QFileDialog.getExistingDirectory(self, "Folder of mesh frames")
            else:
                path, _ = QtWidgets.QFileDialog.getOpenFileName(self, "ParaView series", "",
                                                                "ParaView series (*.pvd);;All files (*)")
            if not path:
                return
        self.animation.update(kind="sequence", path=str(path))

    def export_movie(self, path: str | Path | None = None) -> bool:
        """Write the animation as a movie (asks where when no path is given); False when none was started."""
        if path is None:
            name, chosen = QtWidgets.QFileDialog.getSaveFileName(
                self, "Export movie", "", MOVIE_FILTER + ";;A folder of PNG frames (*)")
            if not name:
                return False
            path = Path(name)
            if path.suffix == "":
                path = path.with_suffix(".gif") if "gif" in chosen else (
                    path.with_suffix(".mp4") if "mp4" in chosen else Path(str(path) + "/"))
        return self.animation.request_export(path)

    # -- state to widgets ----------------------------------------------------------------------------------------
    def _set_amplitude_step(self, step: int) -> None:
        largest = DEFORMERS[self.animation.settings.deformer].max_amplitude
        self.animation.settings.amplitude = round(step / AMPLITUDE_STEPS * largest, 4)

    def frame_text(self) -> str:
        """The frame label's line: which frame, its time or file, and the occupancy's connected parts."""
        frame: FrameInfo | None = self.animation.frame
        if not self.animation.settings.active:
            return "Still model: press Play or move the time slider to animate."
        if frame is None:
            return "Computing the first frame…"
        parts = "1 part" if frame.components == 1 else f"{frame.components} parts"
        return f"Frame {frame.index + 1} of {frame.n_frames} ({frame.label}); {parts}"

    def rate_text(self) -> str:
        settings = self.animation.settings
        if not settings.playing:
            return "Paused" if settings.active else ""
        rate = self.animation.rate
        return f"{rate:.1f} frames/s shown" if rate > 0 else "Playing…"

    def _show_rate(self) -> None:
        self.rate_label.setText(self.rate_text())

    def _show(self) -> None:
        animation, settings = self.animation, self.animation.settings
        deform = settings.kind == "deform"
        deformer = DEFORMERS.get(settings.deformer)
        largest = deformer.max_amplitude if deformer is not None else 1.0
        frames = animation.n_frames()
        widgets = (self.source, self.amplitude_slider, self.amplitude, self.speed, self.frames, self.fps, self.loop,
                   self.time, self.movie_size, self.movie_antialias)
        with quiet(*widgets):
            self.source.setCurrentIndex(max(0, self.source.findData(animation.source)))
            self.path.setText(settings.path)
            self.amplitude.setRange(-largest, largest)
            self.amplitude.setValue(settings.amplitude)
            self.amplitude_slider.setValue(round(settings.amplitude / largest * AMPLITUDE_STEPS))
            if deformer is not None:
                tip = f"{deformer.amplitude_meaning}; from -{largest:g} to {largest:g}"
                self.amplitude.setToolTip(tip)
                self.amplitude_slider.setToolTip(tip)
            self.speed.setValue(settings.speed)
            self.frames.setValue(int(settings.n_frames))
            self.fps.setValue(settings.fps)
            self.loop.setChecked(settings.loop)
            self.time.setRange(0, max((frames or 1) - 1, 0))
            index = int(settings.time_s * settings.fps + 1e-6)
            self.time.setValue(min(index, (frames or 1) - 1))
            width, height = settings.movie_size
            self.movie_size.setCurrentIndex(max(0, self.movie_size.findData(f"{width}x{height}")))
            self.movie_antialias.setCurrentIndex(max(0, self.movie_antialias.findData(settings.movie_antialias)))
        self.amplitude.setEnabled(deform)
        self.amplitude_slider.setEnabled(deform)
        self.speed.setEnabled(settings.kind != "sequence")
        self.frames.setEnabled(settings.kind != "sequence")
        for control in (self.path, self.folder, self.series):
            control.setEnabled(settings.kind == "sequence")
        self.time.setEnabled(frames is not None)
        self.play.setText("Pause" if settings.playing else "Play")
        self.still.setEnabled(settings.active)
        self.frame_label.setText(self.frame_text())
        self._show_rate()


class MovieProgressDialog(QtWidgets.QProgressDialog):
    """Progress of the movie being written; Cancel asks it to stop. Not modal: the window stays usable."""

    def __init__(self, animation: AnimationState, parent: QtWidgets.QWidget | None = None) -> None:
        super().__init__("Writing the movie…", "Cancel", 0, 0, parent)
        self.animation = animation
        self.setWindowTitle("Export movie")
        self.setModal(False)
        self.setAutoClose(False)
        self.setAutoReset(False)
        self.setMinimumDuration(0)
        self.reset()  # no show of its own after minimumDuration: it shows while a movie is written
        self.hide()
        self.canceled.connect(animation.request_cancel_export)
        animation.export_running_changed.connect(self._on_running)
        animation.export_progress_changed.connect(self._on_progress)
        if animation.export_running:
            self._on_running(True)

    def _on_running(self, running: bool) -> None:
        if running:
            self.setRange(0, 0)
            self.setLabelText("Writing the movie…")
            self.show()
        else:
            self.hide()

    def _on_progress(self, done: int, total: int) -> None:
        if total > 0:
            self.setRange(0, total)
            self.setValue(done)
            self.setLabelText(f"Writing the movie: frame {done} of {total}")
