"""The line probe's model: a segment through the object and the fields sampled along it.

The person picks two points (the next two picks go to the probe while it
waits for them) or takes the light path's ends; the samples are
:func:`sss_core.analysis.probe.probe_line` of the current result's fields, with the
comparison methods' volume radiance beside them when a comparison of this
grid has run. A line the core refuses (zero length, not through the object)
is an ``error`` and the last good line and samples stay. A new result is
sampled along the same line; a scene preset or another model (mesh, size or
scale) clears the line, whose ends were picked on the object that was there.

Examples
--------
>>> from app.state.probe import ProbeState
>>> probe = ProbeState()
>>> probe.arm()
>>> probe.waiting_for
'start'
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from psygnal import Signal

from sss_core.analysis.probe import DEFAULT_SAMPLES, Interpolation, LineProbe, probe_line, scene_fields
from sss_core.errors import SSSInputError
from sss_core.outputs.tables import write_csv
from sss_core.result import SceneResult

Point = tuple[float, float, float]


def inside_segments(probe: LineProbe) -> list[tuple[float, float]]:
    """The stretches of the line inside the object: ``(from_mm, to_mm)`` per run of inside samples, in order.

    A line that leaves the body and enters it again (between a bunny's ears, across a U) has several.

    Examples
    --------
    >>> import numpy as np
    >>> from sss_core.analysis.probe import LineProbe
    >>> from app.state.probe import inside_segments
    >>> inside = np.array([False, True, True, False, False, True, False])
    >>> probe = LineProbe(np.zeros(3), np.ones(3), np.zeros((7, 3)), np.arange(7.0), inside, {})
    >>> inside_segments(probe)
    [(1.0, 2.0), (5.0, 5.0)]
    """
    inside = np.asarray(probe.inside, dtype=bool)
    # Where a run starts (+1) or ends (-1), with the line padded outside at both ends.
    change = np.diff(np.concatenate([[0], inside.astype(np.int8), [0]]))
    starts, stops = np.flatnonzero(change == 1), np.flatnonzero(change == -1) - 1
    distance = probe.distance_mm
    return [(float(distance[a]), float(distance[b])) for a, b in zip(starts, stops, strict=True)]


def _model_of(settings: Any) -> tuple[Any, ...]:
    """What decides the object's shape and place: another value means the line's ends may lie elsewhere."""
    return (settings.model, settings.size_mm, settings.mm_per_unit)


class ProbeState:
    """A line through the object, its samples, and the two-point pick."""

    #: The new :class:`~sss_core.analysis.probe.LineProbe` (or None when cleared).
    probe_changed = Signal(object)
    #: "start", "end" or None: which end the next pick sets.
    waiting_changed = Signal(object)
    error = Signal(str)

    def __init__(self) -> None:
        self._line: tuple[NDArray[np.float64], NDArray[np.float64]] | None = None
        self._probe: LineProbe | None = None
        self._waiting: str | None = None
        self._first: NDArray[np.float64] | None = None
        self.samples = DEFAULT_SAMPLES
        self.interpolation: Interpolation = "linear"
        self._model: tuple[Any, ...] | None = None

    @property
    def probe(self) -> LineProbe | None:
        """The samples along the line in the current result, or None."""
        return self._probe

    @property
    def line(self) -> tuple[NDArray[np.float64], NDArray[np.float64]] | None:
        """The line's ends in mm, or None."""
        return self._line

    @property
    def waiting_for(self) -> str | None:
        return self._waiting

    def _set_waiting(self, value: str | None) -> None:
        if value != self._waiting:
            self._waiting = value
            self.waiting_changed.emit(value)

    def arm(self) -> None:
        """The next two picks set the line's start and end."""
        self._first = None
        self._set_waiting("start")

    def disarm(self) -> None:
        self._first = None
        self._set_waiting(None)

    def take_point(self, point: Any, result: SceneResult | None, comparison: Any = None) -> None:
        """A pick while armed: the start, then the end (which samples the line)."""
        if self._waiting == "start":
            self._first = np.asarray(point, dtype=np.float64).reshape(3)
            self._set_waiting("end")
        elif self._waiting == "end" and self._first is not None:
            start = self._first
            self.disarm()
            self.set_line(start, point, result, comparison)

    def set_line(self, start: Any, end: Any, result: SceneResult | None, comparison: Any = None) -> bool:
        """Sample the line from ``start`` to ``end`` (mm); False, an ``error`` and nothing changed when refused."""
        if result is None:
            self.error.emit("There is no result to probe yet; wait for the first computation to finish.")
            return False
        try:
            probe = self._sample(np.asarray(start, float), np.asarray(end, float), result, comparison)
        except SSSInputError as err:
            self.error.emit(str(err))
            return False
        self._line = (probe.start, probe.end)
        self._probe = probe
        self.probe_changed.emit(probe)
        return True

    def _sample(self, start: NDArray[np.float64], end: NDArray[np.float64], result: SceneResult,
                comparison: Any) -> LineProbe:
        same_grid = comparison is not None and comparison.scene.grid is result.grid
        return probe_line(result.grid, scene_fields(result, comparison if same_grid else None), start, end,
                          samples=self.samples, interpolation=self.interpolation)

    def resample(self, result: SceneResult | None, comparison: Any = None) -> None:
        """Sample the same line in a new result (or with a new comparison); a line the new grid refuses is cleared."""
        if self._line is None or result is None:
            return
        try:
            self._probe = self._sample(*self._line, result, comparison)
        except SSSInputError as err:
            self._line = self._probe = None
            self.error.emit(f"The probe line was cleared: {err}")
        self.probe_changed.emit(self._probe)

    def follow_model(self, settings: Any) -> None:
        """New scene settings: another model (mesh, size or scale) clears the line and a pick in progress."""
        model = _model_of(settings)
        if self._model is not None and model != self._model:
            self.clear()
        self._model = model

    def clear(self) -> None:
        """No line, and no pick in progress."""
        self.disarm()
        if self._line is not None:
            self._line = self._probe = None
            self.probe_changed.emit(None)

    def export_csv(self, path: str | os.PathLike[str]) -> Path:
        """Write the samples as CSV (one row per sample); raises SSSInputError when there are none or on failure."""
        if self._probe is None:
            raise SSSInputError("There is no probe line to export; pick two points through the object first.")
        return write_csv(path, self._probe.rows(), self._probe.columns())
