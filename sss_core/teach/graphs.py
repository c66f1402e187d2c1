"""The graphs of the Graph lab: the six-node paper graph and a 2-D slice of a scene's voxel graph.

Both are small undirected graphs with a cost on every edge and one or more
seeds (the paper's "goal nodes") with their starting values, which is all the
shortest-path search needs (:mod:`sss_core.teach.rounds`).

The slice graph is the scene's own graph restricted to one plane: the voxels
of one grid layer across ``axis``, the edges of the scene's stencil that join
two of them (the in-plane offsets, with their clearance check), each costing
h · |o| · (κ(u) + κ(v)) / 2 for one channel as everywhere in the solver, and
the scene's seeds that lie in the layer with their depths −ln(E_s / I). The
edges come from :func:`sss_core.solver.graph.scipy_graph` on a copy of the grid in
which only that layer is occupied, so the stencil, its costs and which edges
exist are the solver's, not derived again here; the same thin grid, solved
by :func:`sss_core.solver.paths.shortest_optical_paths`, is the restricted problem
whose answer the lab's rounds must reproduce.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
from numpy.typing import NDArray

from sss_core.errors import SSSInputError

if TYPE_CHECKING:
    from sss_core.result import SceneResult

AXES = ("x", "y", "z")
CHANNELS = ("red", "green", "blue")
GraphKind = Literal["paper", "slice"]

#: The paper graph: (one end, other end, cost). The shortest path from A to E is A→B→D→C→E (cost 6); each shortcut
#: (A→E, A→C→E, A→B→E) has fewer edges and costs more, so the rounds write E three times, and F, lit only through
#: E, each time after it. Dijkstra writes E twice (C is settled after B) and F once.
PAPER_EDGES: tuple[tuple[str, str, float], ...] = (
    ("A", "B", 2.0), ("B", "D", 1.0), ("D", "C", 2.0), ("C", "E", 1.0),
    ("A", "C", 6.0), ("A", "E", 9.0), ("B", "E", 6.0), ("E", "F", 1.0),
)
#: Where the paper graph's nodes are drawn (A on the left, the path over the top and down to E).
PAPER_POSITIONS = {"A": (0.0, 1.0), "B": (1.0, 2.0), "D": (2.0, 2.0), "C": (2.8, 1.2), "E": (2.2, 0.0),
                   "F": (3.4, -0.2)}


@dataclass(frozen=True, eq=False)
class SliceInfo:
    """Where a slice graph's nodes are in the scene's grid.

    Parameters
    ----------
    axis : int
        0, 1 or 2: the slice is the grid layer ``index`` across this axis.
    index : int
    channel : int
        The colour channel whose κ gives the costs (0 red, 1 green, 2 blue).
    grid_shape : tuple of int
        The scene's grid ``(nx, ny, nz)``.
    plane_shape : tuple of int
        The slice's shape: ``grid_shape`` without ``axis``.
    voxel_index : numpy.ndarray
        ``(n,)`` C-order linear index in the scene's grid of each node.
    voxel_size : float
        h in mm.
    neighbourhood : int
    """

    axis: int
    index: int
    channel: int
    grid_shape: tuple[int, int, int]
    plane_shape: tuple[int, int]
    voxel_index: NDArray[np.int64]
    voxel_size: float
    neighbourhood: int

    @property
    def voxel_coords(self) -> NDArray[np.int64]:
        """``(n, 3)`` grid coordinates (i, j, k) of each node."""
        return np.stack(np.unravel_index(self.voxel_index, self.grid_shape), axis=1).astype(np.int64)


@dataclass(frozen=True, eq=False)
class TeachGraph:
    """An undirected graph with edge costs and seeds, small enough to watch being solved.

    Parameters
    ----------
    kind : {"paper", "slice"}
    names : tuple of str
        A label per node.
    positions : numpy.ndarray
        ``(n, 2)`` where each node is drawn: the paper layout, or (row, column) in the slice plane.
    edge_from, edge_to : numpy.ndarray
        ``(m,)`` the two ends of each edge, ``edge_from < edge_to``, each edge once.
    edge_cost : numpy.ndarray
        ``(m,)`` non-negative costs.
    seed_nodes : numpy.ndarray
        ``(k,)`` the nodes the search starts from.
    seed_values : numpy.ndarray
        ``(k,)`` their starting values.
    target : int, optional
        The node whose path the lesson is about (E of the paper graph).
    slice : SliceInfo, optional
        For a slice graph, where its nodes are in the scene's grid.
    """

    kind: GraphKind
    names: tuple[str, ...]
    positions: NDArray[np.float64] = field(repr=False)
    edge_from: NDArray[np.int64] = field(repr=False)
    edge_to: NDArray[np.int64] = field(repr=False)
    edge_cost: NDArray[np.float64] = field(repr=False)
    seed_nodes: NDArray[np.int64] = field(repr=False)
    seed_values: NDArray[np.float64] = field(repr=False)
    target: int | None = None
    slice: SliceInfo | None = None

    @property
    def n_nodes(self) -> int:
        """Number of nodes."""
        return len(self.names)

    @property
    def n_edges(self) -> int:
        """Number of (undirected) edges."""
        return int(len(self.edge_cost))

    @functools.cached_property
    def adjacency(self) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.int64]]:
        """Both directions of every edge in CSR order: ``(start (n + 1,), neighbour (2m,), edge (2m,))``.

        Node u's neighbours are ``neighbour[start[u]:start[u + 1]]``, joined by the edges of the same slots,
        in increasing neighbour order.
        """
        tails = np.concatenate([self.edge_from, self.edge_to])
        heads = np.concatenate([self.edge_to, self.edge_from])
        edges = np.concatenate([np.arange(self.n_edges)] * 2).astype(np.int64)
        order = np.lexsort((heads, tails))
        start = np.zeros(self.n_nodes + 1, dtype=np.int64)
        np.cumsum(np.bincount(tails, minlength=self.n_nodes), out=start[1:])
        return start, heads[order].astype(np.int64), edges[order]

    def node_named(self, name: str) -> int:
        """The node with this label; one sentence naming the labels when there is none."""
        if name not in self.names:
            shown = ", ".join(self.names[:8]) + (" …" if self.n_nodes > 8 else "")
            raise SSSInputError(f"The graph has no node named {name!r}; its nodes are {shown}.")
        return self.names.index(name)


def paper_graph() -> TeachGraph:
    """The six-node graph A–F of the lesson, with the seed A at 0; its shortest path from A to E is A→B→D→C→E.

    Examples
    --------
    >>> from sss_core.teach.graphs import paper_graph
    >>> graph = paper_graph()
    >>> graph.names, graph.n_edges, graph.names[graph.target]
    (('A', 'B', 'C', 'D', 'E', 'F'), 8, 'E')
    """
    names = ("A", "B", "C", "D", "E", "F")
    pairs = np.array([sorted((names.index(a), names.index(b))) for a, b, _ in PAPER_EDGES], dtype=np.int64)
    return TeachGraph(
        kind="paper", names=names, positions=np.array([PAPER_POSITIONS[n] for n in names]),
        edge_from=pairs[:, 0], edge_to=pairs[:, 1], edge_cost=np.array([c for _, _, c in PAPER_EDGES]),
        seed_nodes=np.array([0], dtype=np.int64), seed_values=np.zeros(1), target=names.index("E"),
    )


def check_axis(axis: object) -> int:
    """``axis`` (x, y, z or 0, 1, 2) as 0, 1 or 2; one sentence otherwise.

    Examples
    --------
    >>> from sss_core.teach.graphs import check_axis
    >>> check_axis("z"), check_axis(1)
    (2, 1)
    """
    if isinstance(axis, str) and axis.lower() in AXES:
        return AXES.index(axis.lower())
    if isinstance(axis, (int, np.integer)) and not isinstance(axis, bool) and 0 <= int(axis) < 3:
        return int(axis)
    raise SSSInputError(f"The slice axis must be x, y or z; got {axis!r}.")


def busiest_layer(occupancy: NDArray[np.bool_], seed_index: NDArray[np.integer], axis: int) -> int:
    """The default slice: of the layers across ``axis`` in the middle half of the object, the one with the most seeds.

    A layer near the object's end along ``axis`` may hold many seeds (the
    surface runs along it) but few voxels, so the middle half of the layers
    the object occupies is searched first; ties go to the layer nearest the
    middle. When no layer there has a seed, the layer with the most seeds
    anywhere.

    Examples
    --------
    >>> import numpy as np
    >>> from sss_core.teach.graphs import busiest_layer
    >>> occupancy = np.zeros((11, 4, 4), bool); occupancy[1:10, 1:3, 1:3] = True  # layers 1 to 9 across x
    >>> seeds = np.ravel_multi_index(([1, 1, 1, 3, 6, 6], [1, 1, 2, 1, 1, 2], [1, 2, 1, 1, 1, 1]), occupancy.shape)
    >>> busiest_layer(occupancy, seeds, 0)  # layer 1 has three seeds, but 6 has the most of the middle layers 3 to 7
    6
    """
    occupancy = np.asarray(occupancy, dtype=bool)
    layers = np.unravel_index(np.asarray(seed_index, dtype=np.int64), occupancy.shape)[axis]
    counts = np.bincount(layers, minlength=occupancy.shape[axis])
    if counts.max(initial=0) == 0:
        raise SSSInputError("The scene has no seeds (no lit voxel), so no slice can show the search; "
                            "light the object or choose another model.")
    filled = np.flatnonzero(occupancy.any(axis=tuple(a for a in range(3) if a != axis)))
    low, high = float(filled.min()), float(filled.max())
    middle = (low + high) / 2.0
    central = np.zeros_like(counts)
    inside = slice(int(np.ceil(middle - (high - low) / 4.0)), int(np.floor(middle + (high - low) / 4.0)) + 1)
    central[inside] = counts[inside]
    if central.max() > 0:
        counts = central
    best = np.flatnonzero(counts == counts.max())
    return int(best[np.argmin(np.abs(best - middle))])


def slice_graph(
    occupancy: NDArray[np.bool_],
    kappa: NDArray[np.float64],
    voxel_size: float,
    seed_index: NDArray[np.integer],
    seed_depth: NDArray[np.floating],
    *,
    axis: int | str = "z",
    index: int | None = None,
    channel: int = 0,
    neighbourhood: int = 26,
) -> TeachGraph:
    """One grid layer of a scene's voxel graph, with its real κ-weighted edges and its seeds.

    Parameters
    ----------
    occupancy : numpy.ndarray
        ``(nx, ny, nz)`` bool, with its empty padding.
    kappa : numpy.ndarray
        ``(nx, ny, nz, C)`` κ in mm⁻¹.
    voxel_size : float
        h in mm.
    seed_index, seed_depth : numpy.ndarray
        ``(k,)`` the scene's seeds (C-order linear indices) and their depths −ln(E_s / I).
    axis : {"x", "y", "z"} or int, default: "z"
    index : int, optional
        The layer across ``axis``; by default the middle one with the most seeds (:func:`busiest_layer`).
    channel : int, default: 0
        The channel whose κ gives the costs.
    neighbourhood : int, default: 26
        The scene's stencil; only its offsets within the plane join two nodes.

    Examples
    --------
    >>> import numpy as np
    >>> from sss_core.teach.graphs import slice_graph
    >>> occupancy = np.zeros((5, 5, 3), bool); occupancy[1:4, 1:4, 1] = True  # a 3 x 3 square in layer z = 1
    >>> kappa = np.full((5, 5, 3, 3), 2.0)
    >>> seed = np.ravel_multi_index((1, 1, 1), occupancy.shape)
    >>> graph = slice_graph(occupancy, kappa, 0.5, np.array([seed]), np.zeros(1), axis="z", neighbourhood=26)
    >>> graph.n_nodes, graph.n_edges, sorted(set(np.round(graph.edge_cost, 3).tolist()))  # 12 sides, 8 diagonals
    (9, 20, [1.0, 1.414])
    """
    from sss_core.solver.graph import scipy_graph

    axis = check_axis(axis)
    occupancy = np.asarray(occupancy, dtype=bool)
    if occupancy.ndim != 3:
        raise SSSInputError(f"The occupancy grid must be 3-D; got shape {occupancy.shape}.")
    grid_shape = (int(occupancy.shape[0]), int(occupancy.shape[1]), int(occupancy.shape[2]))
    n_channels = kappa.shape[-1] if kappa.ndim == 4 else 1
    if not 0 <= channel < n_channels:
        raise SSSInputError(f"Channel {channel} does not exist; the κ field has {n_channels} (0 to {n_channels - 1}).")
    seed_index = np.asarray(seed_index, dtype=np.int64).reshape(-1)
    seed_depth = np.asarray(seed_depth, dtype=np.float64).reshape(-1)
    if index is None:
        index = busiest_layer(occupancy, seed_index, axis)
    if isinstance(index, bool) or not isinstance(index, (int, np.integer)) or not 0 <= index < grid_shape[axis]:
        raise SSSInputError(f"The slice index must be a layer of the grid, from 0 to {grid_shape[axis] - 1} along "
                            f"{AXES[axis]}; got {index!r} (leave it out for the middle layer with the most seeds).")
    index = int(index)
    seed_coords = np.unravel_index(seed_index, grid_shape)
    in_layer = seed_coords[axis] == index
    if not in_layer.any():
        what = "no object voxel" if not occupancy.take(index, axis=axis).any() else "no seed (no lit voxel)"
        raise SSSInputError(f"Layer {index} across {AXES[axis]} has {what}, so the search cannot start there; "
                            f"choose another index or leave it out for the middle layer with the most seeds.")

    # The thin grid: the layer between two empty ones, so that the scene's stencil keeps only in-plane edges.
    def thin(field: NDArray[Any]) -> NDArray[Any]:
        layer = np.expand_dims(field.take(index, axis=axis), axis)
        empty = np.zeros_like(layer)
        return np.concatenate([empty, layer, empty], axis=axis)

    thin_occupancy: NDArray[np.bool_] = thin(occupancy)
    field_kappa = kappa if kappa.ndim == 4 else kappa[..., None]
    thin_kappa: NDArray[np.float64] = thin(np.asarray(field_kappa[..., channel], dtype=np.float64))
    thin_shape = thin_occupancy.shape
    plane_coords = [np.asarray(c) for c in seed_coords]
    plane_coords[axis] = np.ones(len(seed_index), dtype=np.int64)
    thin_seeds = np.ravel_multi_index(tuple(c[in_layer] for c in plane_coords), thin_shape)
    matrix, occupied = scipy_graph(thin_occupancy, thin_kappa, voxel_size, thin_seeds, seed_depth[in_layer],
                                   neighbourhood=neighbourhood)
    source = len(occupied)
    edges = matrix.tocoo()
    keep = (edges.row < edges.col) & (edges.col < source)  # each edge once, without the super-source's
    thin_coords = np.unravel_index(occupied, thin_shape)
    grid_coords = [np.asarray(c, dtype=np.int64) for c in thin_coords]
    grid_coords[axis] = np.full(len(occupied), index, dtype=np.int64)
    voxel_index = np.ravel_multi_index(tuple(grid_coords), grid_shape).astype(np.int64)
    in_plane = [a for a in range(3) if a != axis]
    rows, cols = grid_coords[in_plane[0]], grid_coords[in_plane[1]]
    node_of = np.full(thin_occupancy.size, -1, dtype=np.int64)
    node_of[occupied] = np.arange(source)
    names = tuple(f"({r},{c})" for r, c in zip(rows.tolist(), cols.tolist(), strict=True))
    info = SliceInfo(axis=axis, index=index, channel=int(channel), grid_shape=grid_shape,
                     plane_shape=(grid_shape[in_plane[0]], grid_shape[in_plane[1]]), voxel_index=voxel_index,
                     voxel_size=float(voxel_size), neighbourhood=int(neighbourhood))
    return TeachGraph(
        kind="slice", names=names, positions=np.stack([rows, cols], axis=1).astype(np.float64),
        edge_from=edges.row[keep].astype(np.int64), edge_to=edges.col[keep].astype(np.int64),
        edge_cost=np.asarray(edges.data[keep], dtype=np.float64), seed_nodes=node_of[thin_seeds],
        seed_values=seed_depth[in_layer].copy(), slice=info,
    )


def scene_slice_graph(result: SceneResult, *, axis: int | str = "z", index: int | None = None,
                      channel: int = 0) -> TeachGraph:
    """:func:`slice_graph` of a computed scene: its grid, κ, seeds and stencil.

    Examples
    --------
    >>> from sss_core.pipeline import run_scene
    >>> from sss_core.settings import SceneSettings
    >>> from sss_core.teach.graphs import scene_slice_graph
    >>> graph = scene_slice_graph(run_scene(SceneSettings(model="sphere", resolution=12)), axis="z")
    >>> graph.kind, graph.slice.plane_shape, len(graph.seed_nodes) > 0
    ('slice', (14, 14), True)
    """
    return slice_graph(result.grid.occupancy, result.kappa, result.grid.voxel_size, result.seeds.voxel_index,
                       result.seeds.initial_depth, axis=axis, index=index, channel=channel,
                       neighbourhood=result.settings.neighbourhood)
