"""The Graph lab's model: a small graph, both searches of it, the step shown and the node picked. No Qt.

One step counter drives both searches side by side: step k shows round k of
the method (:func:`sss_core.teach.relaxation_rounds`) and step k of
Dijkstra's order (:func:`sss_core.teach.dijkstra_order`); the one that has
finished stays on its last step while the other goes on. Picking a node shows
its final shortest path back to its seed.

Examples
--------
>>> from app.state.graph_lab import GraphLabState
>>> lab = GraphLabState()
>>> lab.step_forward(); lab.step_forward()
True
True
>>> float(lab.rounds_values()[lab.graph.node_named("D")]), lab.writes_so_far()
(3.0, (7, 6))
>>> lab.pick(lab.graph.node_named("E"))
>>> lab.path_text()
'Path to E: A → B → D → C → E, value 6.'
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from psygnal import Signal

from sss_core.errors import SSSInputError
from sss_core.result import SceneResult
from sss_core.teach import AXES, SearchStep, SearchTrace, TeachGraph, dijkstra_order, paper_graph, relaxation_rounds
from sss_core.teach.graphs import scene_slice_graph
from sss_core.teach.rounds import number

#: Milliseconds between two steps while playing: the paper graph slowly enough to read, a slice's many steps faster.
PLAY_MS = {"paper": 900, "slice": 120}
#: The largest slice the lab takes: both searches run on the GUI thread, about 0.1 s per 1 000 voxels.
MAX_LAB_VOXELS = 8000


#: The smallest and largest font (points) of the values written in a slice's cells.
CELL_LABEL_POINTS = (6.5, 9.0)


def cell_label_points(cell_pixels: float, characters: int, dpi: float) -> float | None:
    """The font size (points) at which a value of ``characters`` fits in a cell ``cell_pixels`` wide, or None.

    None means the cells are too small for a readable value at :data:`CELL_LABEL_POINTS`'s smallest font: the
    slice is then shown by colour alone. A character is taken as 0.62 of the font size wide (DejaVu Sans digits
    are 0.64, a point 0.32), and a label may fill 90 % of its cell's width and 75 % of its height.

    Examples
    --------
    >>> from app.state.graph_lab import cell_label_points
    >>> cell_label_points(40.0, 3, 90.0), cell_label_points(8.0, 3, 90.0)
    (9.0, None)
    """
    if cell_pixels <= 0 or characters <= 0 or dpi <= 0:
        return None
    pixels_per_point = dpi / 72.0
    points = min(0.9 * cell_pixels / (0.62 * characters), 0.75 * cell_pixels) / pixels_per_point
    smallest, largest = CELL_LABEL_POINTS
    return None if points < smallest else min(points, largest)


@dataclass(frozen=True)
class SliceChoice:
    """Which slice of the scene the lab shows: the layer ``index`` across ``axis`` (None: the default layer)."""

    axis: str = "z"
    index: int | None = None
    channel: int = 0


class GraphLabState:
    """The lab: the graph, both searches, the step, the picked node and whether Play runs.

    ``changed`` is emitted after anything shown changes; ``error`` with one sentence when a slice cannot be made,
    and then the lab keeps what it showed.
    """

    changed = Signal()
    error = Signal(str)
    playing_changed = Signal(bool)

    def __init__(self) -> None:
        self._set_graph(paper_graph())
        self.choice = SliceChoice()
        self._playing = False
        #: The last error's sentence, "" when the last request worked.
        self.note = ""

    def _set_graph(self, graph: TeachGraph) -> None:
        self.graph = graph
        self.rounds: SearchTrace = relaxation_rounds(graph)
        self.dijkstra: SearchTrace = dijkstra_order(graph)
        self.step = 0
        self.picked: int | None = graph.target

    # -- which graph -------------------------------------------------------------------------------------------
    def use_paper(self) -> None:
        """Show the six-node paper graph from its first step."""
        self.note = ""
        self.playing = False
        self._set_graph(paper_graph())
        self.changed.emit()

    def use_slice(self, result: SceneResult | None, choice: SliceChoice | None = None) -> bool:
        """Show a slice of a computed scene; False (with ``error``) and no change when it cannot be made."""
        choice = choice if choice is not None else self.choice
        try:
            if result is None:
                raise SSSInputError("No scene has been computed yet; wait for the view to show the object, then "
                                    "take its slice.")
            graph = scene_slice_graph(result, axis=choice.axis, index=choice.index, channel=choice.channel)
            if graph.n_nodes > MAX_LAB_VOXELS:
                raise SSSInputError(f"This slice holds {graph.n_nodes} voxels and the lab steps through at most "
                                    f"{MAX_LAB_VOXELS}; lower the resolution (at 64 a slice holds about 1 500) or "
                                    f"run sss teach --graph slice for the whole table.")
        except SSSInputError as err:
            self.note = str(err)
            self.error.emit(self.note)
            return False
        self.note = ""
        self.playing = False
        self.choice = choice
        self._set_graph(graph)
        self.changed.emit()
        return True

    # -- stepping ----------------------------------------------------------------------------------------------
    @property
    def last_step(self) -> int:
        """The step at which both searches have finished."""
        return max(len(self.rounds), len(self.dijkstra)) - 1

    @property
    def finished(self) -> bool:
        """True on the last step."""
        return self.step >= self.last_step

    def set_step(self, step: int) -> None:
        """Show step ``step`` (clamped to 0 .. last_step)."""
        step = int(min(max(step, 0), self.last_step))
        if step != self.step:
            self.step = step
            self.changed.emit()

    def step_forward(self) -> bool:
        """One step on; False (and Play stops) at the end."""
        if self.finished:
            self.playing = False
            return False
        self.set_step(self.step + 1)
        if self.finished:
            self.playing = False
        return True

    def step_back(self) -> None:
        """One step back (Play stops)."""
        self.playing = False
        self.set_step(self.step - 1)

    def reset(self) -> None:
        """Back to step 0, the seeds' starting values (Play stops)."""
        self.playing = False
        self.set_step(0)

    @property
    def playing(self) -> bool:
        return self._playing

    @playing.setter
    def playing(self, value: bool) -> None:
        value = bool(value)
        if value and self.finished:
            self.set_step(0)  # Play at the end starts again
        if value != self._playing:
            self._playing = value
            self.playing_changed.emit(value)

    @property
    def play_interval_ms(self) -> int:
        """Milliseconds between steps while playing."""
        return PLAY_MS[self.graph.kind]

    # -- what each side shows ------------------------------------------------------------------------------------
    def _rounds_index(self) -> int:
        return min(self.step, len(self.rounds) - 1)

    def _dijkstra_index(self) -> int:
        return min(self.step, len(self.dijkstra) - 1)

    def rounds_step(self) -> SearchStep:
        """The round shown."""
        return self.rounds.steps[self._rounds_index()]

    def dijkstra_step(self) -> SearchStep:
        """Dijkstra's step shown."""
        return self.dijkstra.steps[self._dijkstra_index()]

    def rounds_values(self) -> NDArray[np.float64]:
        """What every node holds after the round shown (inf: nothing yet)."""
        return self.rounds.values_after(self._rounds_index())

    def dijkstra_values(self) -> NDArray[np.float64]:
        """What every node holds after Dijkstra's step shown (inf: nothing yet)."""
        return self.dijkstra.values_after(self._dijkstra_index())

    def settled(self) -> NDArray[np.bool_]:
        """The nodes Dijkstra has settled by the step shown."""
        out = np.zeros(self.graph.n_nodes, dtype=bool)
        out[self.dijkstra.settle_order[: self._dijkstra_index()]] = True
        return out

    def writes_so_far(self) -> tuple[int, int]:
        """Values written up to the step shown: (the rounds, Dijkstra's order)."""
        return self.rounds.writes_until(self._rounds_index()), self.dijkstra.writes_until(self._dijkstra_index())

    def step_text(self) -> str:
        """"Step 3 of 7"."""
        return f"Step {self.step} of {self.last_step}"

    def counts_text(self) -> tuple[str, str]:
        """The count line under each side."""
        rounds_so_far, dijkstra_so_far = self.writes_so_far()
        return (f"Rounds: {rounds_so_far} of {self.rounds.writes} writes; {self.rounds.expansions} values sent on in "
                f"all, {self.rounds.relaxations} edges looked at",
                f"Dijkstra: {dijkstra_so_far} of {self.dijkstra.writes} writes; {self.dijkstra.expansions} values "
                f"sent on in all, {self.dijkstra.relaxations} edges looked at")

    def title(self) -> str:
        """What graph is shown."""
        if self.graph.slice is None:
            return "The paper graph: the shortest path from A to E"
        where = self.graph.slice
        return (f"Layer {where.index} across {AXES[where.axis]} of the scene's voxel graph: {self.graph.n_nodes} "
                f"voxels, {len(self.graph.seed_nodes)} seeds, {where.neighbourhood} neighbours")

    # -- the path ----------------------------------------------------------------------------------------------
    def pick(self, node: int | None) -> None:
        """Show the final path from ``node`` (None: no path)."""
        if node is not None and not 0 <= node < self.graph.n_nodes:
            node = None
        if node != self.picked:
            self.picked = node
            self.changed.emit()

    def pick_near(self, x: float, y: float) -> None:
        """Pick the node drawn nearest to (x, y), in drawing coordinates."""
        positions = self.graph.positions
        if self.graph.slice is not None:
            positions = positions[:, ::-1]  # drawn as an image: columns across, rows down
        distance = np.hypot(positions[:, 0] - x, positions[:, 1] - y)
        self.pick(int(np.argmin(distance)))

    def path(self) -> list[int]:
        """The final path from its seed to the picked node (empty when none is picked or no light reaches it)."""
        if self.picked is None:
            return []
        return self.rounds.path_to_seed(self.picked)[::-1]

    def path_text(self) -> str:
        """The picked node's path in words."""
        if self.picked is None:
            return "Click a node to see its shortest path back to a seed."
        path = self.path()
        name = self.graph.names[self.picked]
        if not path:
            return f"No seed reaches {name}."
        return (f"Path to {name}: {' → '.join(self.graph.names[n] for n in path)}, value "
                f"{number(self.rounds.final_values[self.picked])}.")
