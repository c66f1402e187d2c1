"""The first-start hint: the two gestures the view answers, written in the view until one of them is used.

A person opening the explorer sees a bunny and a yellow ball; nothing else says
that the ball can be dragged or that a right-click traces a light path. The
hint says both, in the lower-left corner of the 3D view, and goes away for good
(:meth:`app.state.preferences.Preferences.mark_hint_seen`) the first time the
light is dragged or a point is picked.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from app.state import AppState

#: What the hint says.
HINT_TEXT = ("Drag the yellow ball to move the light.\n"
             "Right-click the object (or press P) to trace a light path.\n"
             "Left-drag turns the view, wheel zooms; F1 explains the method.")
NAME = "first-start-hint"


class HintVisual:
    """The hint's text actor, shown until the first drag of the light or the first pick.

    Parameters
    ----------
    plotter : pyvista.Plotter
    state : AppState
    show : bool
        Whether to show it at all (False once it was used, in an earlier start).
    used : callable, optional
        Called once, when the person first uses a gesture.
    """

    def __init__(self, plotter: Any, state: AppState, *, show: bool, used: Callable[[], None] | None = None) -> None:
        self.plotter = plotter
        self._used = used
        self.actor: Any = None
        if not show:
            return
        self.actor = plotter.add_text(HINT_TEXT, position="lower_left", font_size=11, color="white", name=NAME,
                                      render=False)
        prop = self.actor.GetTextProperty()
        prop.SetBackgroundColor(0.0, 0.0, 0.0)
        prop.SetBackgroundOpacity(0.55)
        prop.SetFrame(False)
        state.dragging_changed.connect(lambda dragging: self.dismiss() if dragging else None)
        state.picked_changed.connect(lambda voxel: self.dismiss() if voxel is not None else None)

    @property
    def shown(self) -> bool:
        return self.actor is not None

    def dismiss(self) -> None:
        """Take the hint away (the first use of a gesture, or asked for)."""
        if self.actor is None:
            return
        self.plotter.remove_actor(NAME, render=True)
        self.actor = None
        if self._used is not None:
            self._used()
