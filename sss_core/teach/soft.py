"""The soft model on a lesson's graph: each node's D_T and how the paths to the lesson's node use each edge.

:mod:`sss_core.solver.soft` holds the model; here it is put beside the rounds
and Dijkstra's order of ``sss teach``. On the paper graph it shows how the
best path A→B→D→C→E shares E's light with the other routes as T grows: at
T → 0 only its edges are used, once each; at T = 1 the route A→C→E already
carries more (its walk takes fewer random choices).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from sss_core.solver.soft import check_temperature, graph_from_edges, soft_node_values, soft_path_use
from sss_core.teach.graphs import TeachGraph

#: A table lists every edge of a graph up to this size, and the most used ones of a larger graph (a slice).
MAX_EDGES_SHOWN = 16


@dataclass(frozen=True, eq=False)
class SoftLesson:
    """The soft model on a :class:`~sss_core.teach.graphs.TeachGraph` at one temperature.

    Parameters
    ----------
    temperature : float
    target : int
        The node whose paths are counted.
    values : numpy.ndarray
        ``(n,)`` D_T of each node.
    visits : numpy.ndarray
        ``(n,)`` the expected visits of each node by the paths to ``target``.
    edge_use : numpy.ndarray
        ``(m, 2)`` the expected uses of each edge by those paths, from ``edge_from`` to ``edge_to`` and back.
    """

    temperature: float
    target: int
    values: NDArray[np.float64]
    visits: NDArray[np.float64]
    edge_use: NDArray[np.float64]


def soft_lesson(graph: TeachGraph, target: int, *, temperature: float) -> SoftLesson:
    """The soft model on ``graph`` at ``temperature``, counting the paths to ``target``.

    Examples
    --------
    >>> from sss_core.teach import paper_graph
    >>> from sss_core.teach.soft import soft_lesson
    >>> graph = paper_graph()
    >>> cold = soft_lesson(graph, graph.target, temperature=0.0)
    >>> [float(u) for u in cold.edge_use.sum(axis=1)]  # A-B, B-D, D-C, C-E once; the shortcuts never
    [1.0, 1.0, 1.0, 1.0, 0.0, 0.0, 0.0, 0.0]
    """
    temperature = check_temperature(temperature)
    soft, slot_edge = graph_from_edges(graph.n_nodes, graph.edge_from, graph.edge_to, graph.edge_cost)
    values = soft_node_values(soft, graph.seed_nodes, graph.seed_values, temperature=temperature)[0]
    use = soft_path_use(soft, graph.seed_nodes, graph.seed_values, target, temperature=temperature)
    edge_use = np.zeros((graph.n_edges, 2))
    forward = soft.tail == graph.edge_from[slot_edge]
    np.add.at(edge_use, (slot_edge, np.where(forward, 0, 1)), use.slot_use[0])
    return SoftLesson(temperature, int(target), values, use.visits[0], edge_use)


def _plain(value: float) -> float | None:
    return float(value) if math.isfinite(value) else None


def soft_json(graph: TeachGraph, lesson: SoftLesson) -> dict[str, Any]:
    """The soft lesson as plain JSON values, keyed by the graph's node names.

    Examples
    --------
    >>> from sss_core.teach import paper_graph
    >>> from sss_core.teach.soft import soft_json, soft_lesson
    >>> graph = paper_graph()
    >>> part = soft_json(graph, soft_lesson(graph, graph.target, temperature=1.0))
    >>> part["target"], round(part["values"]["E"], 4), part["edge_use"][0][:2]
    ('E', 8.3378, ['A', 'B'])
    """
    names = graph.names
    return {
        "temperature": lesson.temperature,
        "target": names[lesson.target],
        "values": {names[n]: _plain(v) for n, v in enumerate(lesson.values.tolist())},
        "visits": {names[n]: float(v) for n, v in enumerate(lesson.visits.tolist())},
        # [one end, other end, uses from the first to the second, uses back]
        "edge_use": [[names[a], names[b], float(there), float(back)]
                     for a, b, (there, back) in zip(graph.edge_from.tolist(), graph.edge_to.tolist(),
                                                    lesson.edge_use.tolist(), strict=True)],
    }


def soft_table(graph: TeachGraph, lesson: SoftLesson) -> list[str]:
    """The soft lesson as lines of text: the values and visits per node, then each edge's use.

    Examples
    --------
    >>> from sss_core.teach import paper_graph
    >>> from sss_core.teach.soft import soft_lesson, soft_table
    >>> graph = paper_graph()
    >>> lines = soft_table(graph, soft_lesson(graph, graph.target, temperature=1.0))
    >>> print(lines[0]); print(lines[2]); print(lines[3])
    Soft values at T = 1 (every path, weighted by the random walk and exp(-cost/T)); the paths to E:
    D_T       -0.002   3.073   6.695   5.162   8.338  10.724
    visits     1.002   0.385   0.666   0.217   1.047   0.035
    """
    names = graph.names
    target = names[lesson.target]
    lines = [f"Soft values at T = {lesson.temperature:g} (every path, weighted by the random walk and exp(-cost/T)); "
             f"the paths to {target}:",
             "node    " + "".join(f"{name:>8}" for name in names),
             "D_T     " + "".join(f"{v:>8.3f}" if math.isfinite(v) else f"{'∞':>8}" for v in lesson.values.tolist()),
             "visits  " + "".join(f"{v:>8.3f}" for v in lesson.visits.tolist()),
             f"Expected uses of each edge by the paths to {target} (there, back)"
             + (":" if graph.n_edges <= MAX_EDGES_SHOWN else f", the {MAX_EDGES_SHOWN} most used:")]
    shown = np.argsort(-lesson.edge_use.sum(axis=1), kind="stable")[:MAX_EDGES_SHOWN]
    for edge in sorted(shown.tolist()) if graph.n_edges <= MAX_EDGES_SHOWN else shown.tolist():
        a, b = int(graph.edge_from[edge]), int(graph.edge_to[edge])
        there, back = lesson.edge_use[edge].tolist()
        lines.append(f"  {names[a]}–{names[b]}  {there:.3f}  {back:.3f}")
    return lines
