"""The search step by step: the method's rounds of writes, and the same graph in Dijkstra's order.

The method describes its search in three steps:

1. write a starting value into the goal nodes (the lit seeds; several are allowed);
2. for every node written in the previous step, write n + d into each
   neighbour joined by an edge of cost d, unless it already holds a smaller
   value;
3. repeat until nothing is written.

:func:`relaxation_rounds` runs exactly that, one round per step. All nodes
written in a round write together, from the values they were written with
(as parallel hardware would run it), and a neighbour that several of them
reach takes the smallest n + d, one write. So after round k every node
holds the cheapest path of at most k edges from a seed, and the rounds end
once no path with one more edge is cheaper anywhere.

:func:`dijkstra_order` solves the same graph with a priority queue: each step
settles the node with the smallest value not yet final, which is then never
written again, and writes n + d into its neighbours where that is smaller.
Both end with the same values. The rounds write a node again each time a
cheaper path with more edges reaches it and send every new value on to its
neighbours; Dijkstra sends on final values only, so it sends each node's value
on once and looks at each edge from each side once: never more of either than
the rounds. Its writes (a value lowered in the queue) are usually fewer too,
as on the paper graph (9 against 11), but not always: where many seeds of
different values surround a node, Dijkstra may lower it once per seed in
order while a round takes the smallest offer in one write.

Both are plain Python and numpy, for graphs of a few thousand nodes: the
lab's, not the solver's (:mod:`sss_core.solver.paths`).
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from sss_core.teach.graphs import TeachGraph

#: At most this many nodes are named in one sentence.
NAMED_IN_SENTENCE = 6


@dataclass(frozen=True, eq=False)
class SearchStep:
    """What one step of a search wrote.

    Parameters
    ----------
    written : numpy.ndarray
        ``(w,)`` the nodes whose value this step lowered, each once.
    values : numpy.ndarray
        ``(w,)`` their new values.
    before : numpy.ndarray
        ``(w,)`` what they held before (inf: nothing yet).
    sources : numpy.ndarray
        ``(w,)`` the node each value came from; -1 for a seed's starting value.
    edges : numpy.ndarray
        ``(w,)`` the edge it came along (an index into the graph's edges); -1 for a seed's starting value.
    relaxations : int
        Edges looked at in this step.
    expanded : int
        Nodes that sent their value on to their neighbours in this step.
    settled : int, default: -1
        Dijkstra's order: the node settled in this step (-1 for the seeds' step).
    sentence : str
        What happened, in plain language.
    """

    written: NDArray[np.int64] = field(repr=False)
    values: NDArray[np.float64] = field(repr=False)
    before: NDArray[np.float64] = field(repr=False)
    sources: NDArray[np.int64] = field(repr=False)
    edges: NDArray[np.int64] = field(repr=False)
    relaxations: int
    expanded: int = 0
    settled: int = -1
    sentence: str = ""

    @property
    def writes(self) -> int:
        """Number of values written in this step."""
        return int(len(self.written))


@dataclass(frozen=True, eq=False)
class SearchTrace:
    """A whole search, step by step.

    Parameters
    ----------
    method : {"rounds", "dijkstra"}
    graph : TeachGraph
    steps : tuple of SearchStep
        Step 0 writes the seeds' starting values.
    """

    method: Literal["rounds", "dijkstra"]
    graph: TeachGraph = field(repr=False)
    steps: tuple[SearchStep, ...] = field(repr=False)

    def __len__(self) -> int:
        return len(self.steps)

    def values_after(self, step: int) -> NDArray[np.float64]:
        """``(n,)`` what every node holds after ``step`` (0 is the seeds' step); inf where nothing is written yet."""
        values = np.full(self.graph.n_nodes, np.inf)
        for done in self.steps[: max(0, min(step, len(self.steps) - 1)) + 1]:
            values[done.written] = done.values
        return values

    @property
    def final_values(self) -> NDArray[np.float64]:
        """``(n,)`` the shortest-path values; inf where no seed reaches."""
        return self.values_after(len(self.steps) - 1)

    @property
    def writes(self) -> int:
        """Values written in all, the seeds' starting values included."""
        return sum(step.writes for step in self.steps)

    def writes_until(self, step: int) -> int:
        """Values written in steps 0 to ``step``."""
        return sum(done.writes for done in self.steps[: max(0, step) + 1])

    @property
    def relaxations(self) -> int:
        """Edges looked at in all (each direction of an edge counts once)."""
        return sum(step.relaxations for step in self.steps)

    @property
    def expansions(self) -> int:
        """Nodes that sent a value on to their neighbours, in all: every write for the rounds, each node once for
        Dijkstra's order."""
        return sum(step.expanded for step in self.steps)

    @property
    def settle_order(self) -> list[int]:
        """Dijkstra's order: the nodes in the order they were settled (empty for the rounds)."""
        return [step.settled for step in self.steps if step.settled >= 0]

    def predecessor(self) -> NDArray[np.int64]:
        """``(n,)`` the node each final value came from; -1 at a seed that kept its value and where none reaches."""
        predecessor = np.full(self.graph.n_nodes, -1, dtype=np.int64)
        for step in self.steps:
            predecessor[step.written] = step.sources
        return predecessor

    def path_to_seed(self, node: int) -> list[int]:
        """The final shortest path from ``node`` back to its seed: ``node`` first, the seed last; empty if unreached.

        Examples
        --------
        >>> from sss_core.teach import paper_graph, relaxation_rounds
        >>> graph = paper_graph()
        >>> [graph.names[n] for n in relaxation_rounds(graph).path_to_seed(graph.node_named("E"))]
        ['E', 'C', 'D', 'B', 'A']
        """
        if not 0 <= node < self.graph.n_nodes:
            from sss_core.errors import SSSInputError

            raise SSSInputError(f"Node {node} is not in the graph; it has nodes 0 to {self.graph.n_nodes - 1}.")
        if not math.isfinite(self.final_values[node]):
            return []
        predecessor = self.predecessor()
        path = [int(node)]
        while predecessor[path[-1]] >= 0:
            path.append(int(predecessor[path[-1]]))
            if len(path) > self.graph.n_nodes:
                raise RuntimeError("The predecessors form a cycle; the search is corrupt.")
        return path


def number(value: float) -> str:
    """A value as the lab writes it: ∞ for nothing yet, else three significant digits.

    Examples
    --------
    >>> from sss_core.teach.rounds import number
    >>> number(6.0), number(0.123456), number(float("inf"))
    ('6', '0.123', '∞')
    """
    return "∞" if not math.isfinite(value) else f"{value:.3g}"


def _names(graph: TeachGraph, nodes: NDArray[np.int64] | list[int]) -> str:
    """Up to NAMED_IN_SENTENCE node names, and how many more."""
    nodes = list(nodes)
    shown = ", ".join(graph.names[n] for n in nodes[:NAMED_IN_SENTENCE])
    return shown + (f" and {len(nodes) - NAMED_IN_SENTENCE} more" if len(nodes) > NAMED_IN_SENTENCE else "")


def _changes(graph: TeachGraph, step: SearchStep) -> str:
    """"C 7 → 6, D ∞ → 3" for the first NAMED_IN_SENTENCE writes of a step, and how many more."""
    parts = [f"{graph.names[n]} {number(b)} → {number(v)}"
             for n, b, v in zip(step.written[:NAMED_IN_SENTENCE].tolist(), step.before.tolist(), step.values.tolist(),
                                strict=False)]
    extra = step.writes - NAMED_IN_SENTENCE
    return ", ".join(parts) + (f" and {extra} more" if extra > 0 else "")


def _plural(count: int, one: str, many: str | None = None) -> str:
    return f"{count} {one if count == 1 else (many or one + 's')}"


def _seed_step(graph: TeachGraph, method: str) -> SearchStep:
    """Step 0: the seeds' starting values (the smallest where a node is given several)."""
    order = np.lexsort((graph.seed_values, graph.seed_nodes))
    nodes, values = graph.seed_nodes[order], graph.seed_values[order]
    first = np.ones(len(nodes), dtype=bool)
    first[1:] = nodes[1:] != nodes[:-1]
    nodes, values = nodes[first].astype(np.int64), values[first].astype(np.float64)
    none = np.full(len(nodes), -1, dtype=np.int64)
    if len(nodes) == 1:
        what = f"the seed {graph.names[nodes[0]]} gets its starting value {number(values[0])}"
    else:
        what = (f"the {len(nodes)} seeds ({_names(graph, nodes)}) get their starting values, from "
                f"{number(values.min())} to {number(values.max())}")
    if method == "dijkstra":
        what += "; it waits in the priority queue" if len(nodes) == 1 else "; they wait in the priority queue"
    label = "Round" if method == "rounds" else "Step"
    return SearchStep(nodes, values, np.full(len(nodes), np.inf), none, none.copy(), 0,
                      sentence=f"{label} 0: {what}.")


def _out_slots(start: NDArray[np.int64], nodes: NDArray[np.int64]) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """The CSR slots of every edge out of ``nodes`` and the node each leaves from."""
    counts = start[nodes + 1] - start[nodes]
    first = np.repeat(start[nodes] - (np.cumsum(counts) - counts), counts)
    return first + np.arange(int(counts.sum()), dtype=np.int64), np.repeat(nodes, counts)


def relaxation_rounds(graph: TeachGraph) -> SearchTrace:
    """The method's search, one round per step, until a round writes nothing (see the module's description).

    Examples
    --------
    >>> from sss_core.teach import paper_graph, relaxation_rounds
    >>> rounds = relaxation_rounds(paper_graph())
    >>> len(rounds), rounds.writes, rounds.final_values.tolist()
    (7, 11, [0.0, 2.0, 5.0, 3.0, 6.0, 7.0])
    >>> print(rounds.steps[2].sentence)
    Round 2: the 3 nodes written in round 1 (B, C, E) write n + d into their neighbours; 3 values get smaller: D ∞ → 3, E 9 → 7, F ∞ → 10.
    """
    start, neighbour, edge_of = graph.adjacency
    steps = [_seed_step(graph, "rounds")]
    values = np.full(graph.n_nodes, np.inf)
    values[steps[0].written] = steps[0].values
    frontier = steps[0].written
    while len(frontier):
        slots, tails = _out_slots(start, frontier)
        heads, edges = neighbour[slots], edge_of[slots]
        candidates = values[tails] + graph.edge_cost[edges]
        better = candidates < values[heads]
        heads, tails, edges, candidates = heads[better], tails[better], edges[better], candidates[better]
        order = np.lexsort((tails, candidates, heads))  # per neighbour, the smallest n + d (then the lowest writer)
        heads, tails, edges, candidates = heads[order], tails[order], edges[order], candidates[order]
        first = np.ones(len(heads), dtype=bool)
        first[1:] = heads[1:] != heads[:-1]
        written = heads[first]
        step = SearchStep(written, candidates[first], values[written].copy(), tails[first], edges[first],
                          int(len(slots)), expanded=len(frontier))
        number_of_round = len(steps)
        writers = (f"{'the node' if len(frontier) == 1 else f'the {len(frontier)} nodes'} written in round "
                   f"{number_of_round - 1} ({_names(graph, frontier)})")
        if step.writes:
            one = len(frontier) == 1
            sentence = (f"Round {number_of_round}: {writers} write{'s' if one else ''} n + d into "
                        f"{'its' if one else 'their'} neighbours; {_plural(step.writes, 'value gets', 'values get')} smaller: "
                        f"{_changes(graph, step)}.")
        else:
            sentence = (f"Round {number_of_round}: {writers} can make no neighbour's value smaller, so nothing is "
                        f"written: every value is final and the search stops after "
                        f"{_plural(sum(s.writes for s in steps), 'write')}.")
        steps.append(_with_sentence(step, sentence))
        values[written] = step.values
        frontier = written
    return SearchTrace("rounds", graph, tuple(steps))


def _with_sentence(step: SearchStep, sentence: str) -> SearchStep:
    return SearchStep(step.written, step.values, step.before, step.sources, step.edges, step.relaxations,
                      step.expanded, step.settled, sentence)


def dijkstra_order(graph: TeachGraph) -> SearchTrace:
    """The same graph by Dijkstra's order: one node settled per step, with the writes it makes.

    Ties between equal values go to the lower node.

    Examples
    --------
    >>> from sss_core.teach import dijkstra_order, paper_graph
    >>> graph = paper_graph()
    >>> dijkstra = dijkstra_order(graph)
    >>> [graph.names[n] for n in dijkstra.settle_order], dijkstra.writes
    (['A', 'B', 'D', 'C', 'E', 'F'], 9)
    >>> print(dijkstra.steps[3].sentence)
    Step 3: D holds the smallest value in the queue (3), so it is final; it writes C 6 → 5.
    """
    start, neighbour, edge_of = graph.adjacency
    first = _seed_step(graph, "dijkstra")
    steps = [first]
    values = np.full(graph.n_nodes, np.inf)
    values[first.written] = first.values
    settled = np.zeros(graph.n_nodes, dtype=bool)
    queue = [(float(v), int(n)) for n, v in zip(first.written.tolist(), first.values.tolist(), strict=True)]
    heapq.heapify(queue)
    waiting = len(queue)  # nodes with a value that are not settled yet
    while queue:
        value, node = heapq.heappop(queue)
        if settled[node] or value > values[node]:
            continue  # an older entry of a node written again since
        settled[node] = True
        waiting -= 1
        written, new, before, edges = [], [], [], []
        for slot in range(int(start[node]), int(start[node + 1])):
            head, edge = int(neighbour[slot]), int(edge_of[slot])
            candidate = value + float(graph.edge_cost[edge])
            if not settled[head] and candidate < values[head]:
                waiting += int(values[head] == np.inf)
                written.append(head)
                new.append(candidate)
                before.append(float(values[head]))
                edges.append(edge)
                values[head] = candidate
                heapq.heappush(queue, (candidate, head))
        step = SearchStep(np.array(written, dtype=np.int64), np.array(new), np.array(before),
                          np.full(len(written), node, dtype=np.int64), np.array(edges, dtype=np.int64),
                          int(start[node + 1] - start[node]), expanded=1, settled=node)
        what = (f"it writes {_changes(graph, step)}" if written
                else "none of its neighbours gets a smaller value from it")
        sentence = (f"Step {len(steps)}: {graph.names[node]} holds the smallest value in the queue ({number(value)}), "
                    f"so it is final; {what}.")
        if waiting == 0:
            sentence += (f" The queue is empty: every node is settled, after "
                         f"{_plural(sum(s.writes for s in steps) + step.writes, 'write')}.")
        steps.append(_with_sentence(step, sentence))
    return SearchTrace("dijkstra", graph, tuple(steps))
