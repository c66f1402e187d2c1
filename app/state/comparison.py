"""The comparison with other methods: what the person asked for, the last good result, progress and notes."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from psygnal import Signal, evented

from sss_core.result import SceneResult

#: The method the explorer computes; the one measured against a reference.
UNDER_TEST = "dijkstra"
#: The reference chosen when it is installed (the tetrahedral diffusion solver).
PREFERRED_REFERENCE = "tet-diffusion"


@dataclass(frozen=True, eq=False)
class ComparisonRequest:
    """One comparison to run: the scene as it was when Run was pressed, the methods and the reference.

    ``methods`` holds every method to run, the reference included.
    """

    scene: SceneResult
    methods: tuple[str, ...]
    reference: str


@evented
@dataclass
class ComparisonSettings:
    """What the person asked the comparison for and how its result is shown."""

    #: Methods measured against the reference (ticked in the panel).
    methods: tuple[str, ...] = (UNDER_TEST,)
    #: The method the others are measured against ("" until the available methods are known).
    reference: str = ""
    #: The method the side-by-side view shows next to the reference.
    shown: str = ""
    #: Colour the shown method's surface (and slices) by log2 of its radiance over the reference's.
    show_difference: bool = False
    #: The difference before the best single scale factor instead of after it.
    raw_difference: bool = False
    #: Slices through both methods' volume fields (where they have one), at the main view's slice positions.
    show_slices: bool = False


def metric_rows(comparison: Any) -> list[tuple[str, str, str, str, str]]:
    """Table rows for a :class:`sss_core.compare.Comparison`: method, scale, relative RMSE, corr. log L, time (s).

    Examples
    --------
    >>> from sss_core.compare import compare
    >>> from sss_core.pipeline import Pipeline
    >>> from sss_core.settings import SceneSettings
    >>> scene = Pipeline().update(SceneSettings(model="sphere", resolution=12, shadow_map_resolution=32))
    >>> metric_rows(compare(scene, ["dijkstra"]))[0][:2]
    ('dijkstra', 'reference')
    """
    rows = []
    for name, result in comparison.results.items():
        seconds = f"{result.wall_ms / 1000.0:.2f}"
        m = result.metrics
        if m is None:
            rows.append((name, "reference", "", "", seconds))
        else:
            rows.append((name, f"{m['scale']:.4g}", f"{m['relative_rmse']:.3f}",
                         f"{m['correlation_log_luminance']:.3f}", seconds))
    return rows


class ComparisonState:
    """The comparison with plugin methods: settings, the last good result, progress and messages.

    The panel sets ``settings`` and calls :meth:`request_run` / :meth:`request_cancel`; the Qt bridge runs the
    comparison off the GUI thread and reports back through :meth:`begin`, :meth:`set_progress`, :meth:`accept`,
    :meth:`fail` and :meth:`cancelled`, all on the GUI thread. A failure never replaces the last good comparison.

    Examples
    --------
    >>> from app.state.comparison import ComparisonState
    >>> state = ComparisonState()
    >>> state.refresh_available(["dijkstra", "tet-diffusion"])
    >>> state.settings.reference, state.settings.methods
    ('tet-diffusion', ('dijkstra',))
    >>> state.request_run(None)
    False
    >>> state.note
    'There is no result to compare yet; wait for the first computation to finish.'
    """

    comparison_changed = Signal(object)
    available_changed = Signal(object)
    running_changed = Signal(bool)
    #: (fraction 0..1, message) from the running comparison.
    progress_changed = Signal(float, str)
    #: A line for the panel: skipped methods, a failure, a cancellation ("" clears it).
    note_changed = Signal(str)
    #: A failure worth telling the person about beyond the panel.
    error = Signal(str)
    run_requested = Signal(object)
    cancel_requested = Signal()

    def __init__(self) -> None:
        self.settings = ComparisonSettings()
        self._available: tuple[str, ...] = ()
        self._comparison: Any = None
        self._running = False
        self._cancelling = False
        self._progress: tuple[float, str] = (0.0, "")
        self._note = ""

    # -- methods -------------------------------------------------------------------------------------------------
    @property
    def available(self) -> tuple[str, ...]:
        """Names of the comparison methods, read from the entry points (none is imported)."""
        return self._available

    def refresh_available(self, names: list[str] | tuple[str, ...] | None = None) -> None:
        """Read the method names again (``names`` overrides, for tests); keeps choices that still exist."""
        if names is None:
            from sss_core.plugins import available_methods

            names = available_methods()
        names = tuple(names)
        changed = names != self._available
        self._available = names
        settings = self.settings
        if settings.reference not in names:
            others = [n for n in names if n != UNDER_TEST]
            settings.reference = PREFERRED_REFERENCE if PREFERRED_REFERENCE in names else (
                others[0] if others else (names[0] if names else ""))
        kept = tuple(n for n in settings.methods if n in names)
        if kept != settings.methods:
            settings.methods = kept
        if changed:
            self.available_changed.emit(names)

    def set_method(self, name: str, ticked: bool) -> None:
        """Tick or untick one method to be measured against the reference."""
        methods = [n for n in self.settings.methods if n != name]
        if ticked:
            methods.append(name)
        self.settings.methods = tuple(n for n in self._available if n in methods) or tuple(methods)

    # -- running -------------------------------------------------------------------------------------------------
    @property
    def running(self) -> bool:
        return self._running

    @property
    def cancelling(self) -> bool:
        """True from Cancel until the worker has stopped."""
        return self._cancelling

    @property
    def progress(self) -> tuple[float, str]:
        return self._progress

    @property
    def note(self) -> str:
        return self._note

    def _set_note(self, text: str) -> None:
        if text != self._note:
            self._note = text
            self.note_changed.emit(text)

    def request_run(self, scene: SceneResult | None) -> bool:
        """Ask for a comparison of ``scene`` with the ticked methods; False (and a note) when it cannot start."""
        settings = self.settings
        problem = None
        if self._running:
            problem = "A comparison is already running; wait for it or cancel it."
        elif scene is None:
            problem = "There is no result to compare yet; wait for the first computation to finish."
        elif not settings.reference:
            problem = "No comparison method is available; install a plugin that provides one."
        elif not [n for n in settings.methods if n != settings.reference]:
            problem = f"Tick at least one method to measure against the reference '{settings.reference}'."
        if problem is not None:
            self._set_note(problem)
            return False
        assert scene is not None
        methods = (settings.reference, *[n for n in settings.methods if n != settings.reference])
        self.run_requested.emit(ComparisonRequest(scene, methods, settings.reference))
        return True

    def request_cancel(self) -> None:
        """Ask the running comparison to stop at its next progress report."""
        if self._running and not self._cancelling:
            self._cancelling = True
            self._set_note("Cancelling… (the method stops at its next progress report)")
            self.cancel_requested.emit()

    def begin(self) -> None:
        self._cancelling = False
        self._set_note("")
        self.set_progress(0.0, "starting")
        self._set_running(True)

    def set_progress(self, fraction: float, message: str) -> None:
        self._progress = (float(min(max(fraction, 0.0), 1.0)), str(message))
        self.progress_changed.emit(*self._progress)

    def _set_running(self, value: bool) -> None:
        if value != self._running:
            self._running = value
            self.running_changed.emit(value)

    # -- results -------------------------------------------------------------------------------------------------
    @property
    def comparison(self) -> Any:
        """The last good :class:`sss_core.compare.Comparison`, or None."""
        return self._comparison

    def accept(self, comparison: Any) -> None:
        """Take a finished comparison; one where every measured method failed is a failure instead."""
        measured = [n for n in comparison.results if n != comparison.reference]
        skipped = "; ".join(f"{name}: {reason}" for name, reason in comparison.skipped.items())
        if not measured:
            self.fail(f"No method could be compared with '{comparison.reference}' ({skipped or 'none ran'}); "
                      "the previous results stay.")
            return
        self._comparison = comparison
        if self.settings.shown not in measured:
            self.settings.shown = measured[0]
        self._set_running(False)
        self._set_note(f"Left out: {skipped}" if skipped else "")
        self.set_progress(1.0, "comparison done")
        self.comparison_changed.emit(comparison)

    def fail(self, message: str) -> None:
        """The comparison failed: say so and keep the previous result."""
        self._cancelling = False
        self._set_running(False)
        self._set_note(message)
        self.set_progress(0.0, "failed")
        self.error.emit(message)

    def cancelled(self) -> None:
        self._cancelling = False
        self._set_running(False)
        self._set_note("Cancelled; the previous results stay.")
        self.set_progress(0.0, "cancelled")
