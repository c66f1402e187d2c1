"""What the status bar says while the scene is recomputed: the stage, how far it is, and Cancel.

A recompute at a high resolution takes seconds (resolution 256: about 11 s);
the pipeline names each stage before it runs (:data:`sss_core.pipeline.STAGES`,
always in that order, the cached ones skipped), so the stage's place in that
list is the progress. Cancel stops the computation before its next stage; the
result on screen stays.
"""

from __future__ import annotations

from qtpy import QtCore, QtWidgets

from sss_core.pipeline import STAGES

#: What each stage does, in words for the status bar.
STAGE_WORDS = {
    "mesh": "loading and checking the mesh",
    "grid": "voxelizing the mesh",
    "material": "filling the voxels with the material",
    "kappa": "computing the attenuation",
    "medium": "building the voxel graph",
    "shadow": "tracing the shadow map",
    "seeds": "placing the lit seeds",
    "solve": "solving the shortest paths",
    "shade": "shading the surface",
}
assert set(STAGE_WORDS) == set(STAGES)


def stage_text(stage: str, index: int, total: int) -> str:
    """The status line for a stage under way.

    Examples
    --------
    >>> from app.qt.status import stage_text
    >>> stage_text("grid", 1, 9)
    'Computing: voxelizing the mesh (stage 2 of 9)… Esc cancels.'
    """
    return f"Computing: {STAGE_WORDS.get(stage, stage)} (stage {index + 1} of {total})… Esc cancels."


class ComputeProgress(QtWidgets.QWidget):
    """A progress bar over the pipeline's stages and a Cancel button, shown while a recompute runs.

    It only shows what it is told (:meth:`show_stage`, :meth:`finish`); ``cancel_requested`` is for the window
    to connect to the engine bridge.
    """

    cancel_requested = QtCore.Signal()

    def __init__(self, parent: QtWidgets.QWidget | None = None) -> None:
        super().__init__(parent)
        row = QtWidgets.QHBoxLayout(self)
        row.setContentsMargins(0, 0, 0, 0)
        self.bar = QtWidgets.QProgressBar()
        self.bar.setRange(0, len(STAGES))
        self.bar.setFormat("%v/%m")
        self.bar.setToolTip("Stages of the pipeline done")
        self.bar.setMaximumWidth(160)
        self.cancel = QtWidgets.QToolButton()
        self.cancel.setText("Cancel")
        self.cancel.setToolTip("Stop this computation before its next stage (Esc); the result on screen stays.")
        self.cancel.clicked.connect(self.cancel_requested.emit)
        row.addWidget(self.bar)
        row.addWidget(self.cancel)
        self.hide()

    def show_stage(self, index: int, total: int) -> None:
        """A stage starts: ``index`` stages of ``total`` are done."""
        self.bar.setRange(0, total)
        self.bar.setValue(index)
        self.cancel.setEnabled(True)
        self.show()

    def cancelling(self) -> None:
        """Cancel was asked for; the worker stops before its next stage."""
        self.cancel.setEnabled(False)

    def finish(self) -> None:
        self.hide()
        self.bar.setValue(0)
