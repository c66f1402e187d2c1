"""The soft model on the voxel grid: the solver's graph as CSR rows, D_T in every voxel, a picked voxel's path density.

:mod:`sss_core.solver.soft` holds the model on any graph (its derivation, the path use) and :mod:`sss_core.solver.soft_solve` its solve;
this module puts it on the voxels: :func:`voxel_adjacency` makes the solver's own graph (the same stencil and
crossed-voxel rule) once per grid, :func:`soft_optical_depth` gives D_T for a solved scene, :func:`path_density`
how often the paths that bring a picked voxel its light cross each voxel, and :func:`nearest_occupied_voxel` the
voxel a point picks (the window's right-click and ``sss render --pick`` share it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from sss_core.errors import SSSInputError
from sss_core.solver.graph import check_neighbourhood, edge_clearance, stencil
from sss_core.solver.paths import OpticalPaths, shortest_optical_paths
from sss_core.solver.soft import (
    SoftGraph,
    _seed_values,
    check_temperature,
    soft_node_values,
    soft_path_use,
)
from sss_core.solver.soft_solve import DEFAULT_TOLERANCE, SoftRows, same_objects

if TYPE_CHECKING:
    from sss_core.geometry.voxelize import VoxelGrid


@dataclass(frozen=True, eq=False)
class VoxelAdjacency:
    """The solver's voxel graph as CSR rows, without costs: it depends on the grid and the stencil only.

    Build it with :func:`voxel_adjacency`; :meth:`graph` adds a κ field's costs.

    Parameters
    ----------
    occupancy : numpy.ndarray
        ``(nx, ny, nz)`` bool.
    voxel_size : float
        h in mm.
    neighbourhood : int
    voxels : numpy.ndarray
        ``(n,)`` the C-order linear index of each node (the occupied voxels, in order).
    start, neighbour : numpy.ndarray
        The CSR rows, as in :class:`SoftGraph`.
    length : numpy.ndarray
        ``(s,)`` each slot's edge length h·|o| in mm.
    """

    occupancy: NDArray[np.bool_]
    voxel_size: float
    neighbourhood: int
    voxels: NDArray[np.int64]
    start: NDArray[np.int64]
    neighbour: NDArray[np.int64]
    length: NDArray[np.float64]

    @property
    def shape(self) -> tuple[int, int, int]:
        """The grid's shape."""
        nx, ny, nz = self.occupancy.shape
        return int(nx), int(ny), int(nz)

    def node_of(self) -> NDArray[np.int64]:
        """``(nx·ny·nz,)`` the node of each voxel, -1 where empty."""
        out = np.full(self.occupancy.size, -1, dtype=np.int64)
        out[self.voxels] = np.arange(len(self.voxels))
        return out

    def graph(self, kappa: NDArray[np.floating]) -> SoftGraph:
        """The costs c = h·|o|·(κ(u) + κ(w))/2 per channel of a κ field ``(nx, ny, nz, C)`` or uniform ``(C,)``."""
        kappa = np.asarray(kappa, dtype=np.float64)
        if kappa.ndim == 1:
            cost = kappa[:, None] * self.length[None, :]
        else:
            per_node = kappa.reshape(-1, kappa.shape[-1])[self.voxels].T  # (C, n)
            tail = np.repeat(np.arange(len(self.voxels)), np.diff(self.start))
            cost = self.length[None, :] * (per_node[:, tail] + per_node[:, self.neighbour]) / 2.0
        if cost.size and not (np.all(np.isfinite(cost)) and cost.min() > 0):
            raise SSSInputError("The soft radiance model needs a positive, finite attenuation κ in every occupied voxel "
                                "(without absorption its sum over paths has no end); choose another material or "
                                "the paper model.")
        return SoftGraph(self.start, self.neighbour, np.ascontiguousarray(cost))


def nearest_occupied_voxel(grid: VoxelGrid, point: tuple[float, float, float] | NDArray[np.floating]) -> int:
    """C-order linear index of the occupied voxel whose centre is nearest to a point in mm.

    Examples
    --------
    >>> import numpy as np
    >>> from sss_core.geometry.voxelize import VoxelGrid
    >>> from sss_core.solver.soft_voxels import nearest_occupied_voxel
    >>> occupancy = np.zeros((4, 4, 4), bool)
    >>> occupancy[1, 1, 1] = occupancy[2, 2, 2] = True
    >>> grid = VoxelGrid(occupancy, np.zeros(3), 1.0)
    >>> int(np.ravel_multi_index((2, 2, 2), grid.shape)) == nearest_occupied_voxel(grid, (3.0, 3.0, 2.5))
    True
    """
    p = np.asarray(point, dtype=np.float64).reshape(3)
    ijk = grid.voxel_of(p[None])[0]
    shape = np.asarray(grid.shape)
    # Search growing blocks around the containing voxel: a picked surface point is within a voxel or two of
    # an occupied centre, so this almost always ends at radius 1 without touching the whole grid.
    for radius in (1, 2, 4):
        lo = np.maximum(ijk - radius, 0)
        hi = np.minimum(ijk + radius + 1, shape)
        block = grid.occupancy[lo[0] : hi[0], lo[1] : hi[1], lo[2] : hi[2]]
        if block.any():
            local = np.argwhere(block) + lo
            centres = grid.origin + local * grid.voxel_size
            best = local[np.argmin(np.sum((centres - p) ** 2, axis=1))]
            # A voxel outside the block can only be nearer when the best one is further than the block's margin.
            if np.sqrt(np.sum((grid.origin + best * grid.voxel_size - p) ** 2)) <= radius * grid.voxel_size:
                return int(np.ravel_multi_index(tuple(best), grid.shape))
    index = np.flatnonzero(grid.occupancy)
    if len(index) == 0:
        raise ValueError("The grid has no occupied voxel to pick.")
    return int(index[np.argmin(np.sum((grid.centres(index) - p) ** 2, axis=1))])


def voxel_adjacency(occupancy: NDArray[np.bool_], voxel_size: float, *, neighbourhood: int = 26) -> VoxelAdjacency:
    """The voxel graph of :mod:`sss_core.solver.graph` (the solver's: stencil and crossed-voxel rule) as CSR rows.

    Examples
    --------
    >>> import numpy as np
    >>> from sss_core.solver.soft_voxels import voxel_adjacency
    >>> occupancy = np.zeros((5, 3, 3), bool); occupancy[1:4, 1, 1] = True
    >>> adjacency = voxel_adjacency(occupancy, 0.5, neighbourhood=6)
    >>> np.diff(adjacency.start).tolist(), adjacency.neighbour.tolist(), adjacency.length.tolist()
    ([1, 2, 1], [1, 0, 2, 1], [0.5, 0.5, 0.5, 0.5])
    """
    neighbourhood = check_neighbourhood(neighbourhood)
    occupancy = np.asarray(occupancy, dtype=bool)
    if not (math.isfinite(voxel_size) and voxel_size > 0):
        raise SSSInputError(f"The voxel size must be positive; got {voxel_size}.")
    occupied = np.flatnonzero(occupancy)
    node_of = np.full(occupancy.size, -1, dtype=np.int64)
    node_of[occupied] = np.arange(len(occupied))
    coords = np.stack(np.unravel_index(occupied, occupancy.shape), axis=1)
    shape = np.asarray(occupancy.shape)

    def node_at(offset: NDArray[np.int64]) -> NDArray[np.int64]:
        other = coords + offset
        inside = np.all((other >= 0) & (other < shape), axis=1)
        target = np.full(len(occupied), -1, dtype=np.int64)
        target[inside] = node_of[np.ravel_multi_index(other[inside].T, occupancy.shape)]
        return target

    crossed_start, crossed = edge_clearance(neighbourhood)
    offsets = stencil(neighbourhood)
    targets = np.empty((len(offsets), len(occupied)), dtype=np.int64)
    for k, offset in enumerate(offsets):
        target = node_at(offset)
        for step in crossed[crossed_start[k]:crossed_start[k + 1]]:
            target[node_at(step) < 0] = -1
        targets[k] = target
    # Slots ordered by node, then by stencil offset: one row per node.
    present = targets.T >= 0  # (n, K)
    start = np.zeros(len(occupied) + 1, dtype=np.int64)
    np.cumsum(present.sum(axis=1), out=start[1:])
    neighbour = targets.T[present]
    lengths = voxel_size * np.linalg.norm(offsets, axis=1)
    length = np.broadcast_to(lengths, present.shape)[present]
    return VoxelAdjacency(occupancy, float(voxel_size), neighbourhood, occupied.astype(np.int64), start,
                          neighbour.astype(np.int64), np.ascontiguousarray(length, dtype=np.float64))


def _voxel_inputs(adjacency: VoxelAdjacency, paths: OpticalPaths, seed_index: NDArray[np.integer]
                  ) -> tuple[NDArray[np.int64], tuple[NDArray[np.float64], NDArray[np.int64]]]:
    """The seeds as nodes and the solver's D and predecessors as node arrays."""
    node_of = adjacency.node_of()
    seed_nodes = node_of[np.asarray(seed_index, dtype=np.int64).reshape(-1)]
    if np.any(seed_nodes < 0):
        raise SSSInputError("A seed lies in an empty voxel; seeds must be occupied voxels.")
    n_channels = paths.depth_by_channel.shape[0]
    depth = paths.depth_by_channel.reshape(n_channels, -1)[:, adjacency.voxels]
    pred_voxel = paths.predecessor_by_channel.reshape(n_channels, -1)[:, adjacency.voxels].astype(np.int64)
    pred = np.where(pred_voxel >= 0, node_of[np.maximum(pred_voxel, 0)], -1)
    return seed_nodes, (np.ascontiguousarray(depth), np.ascontiguousarray(pred))


def _grid_field(adjacency: VoxelAdjacency, per_node: NDArray[np.float64], fill: float) -> NDArray[np.float64]:
    out = np.full((per_node.shape[0], adjacency.occupancy.size), fill)
    out[:, adjacency.voxels] = per_node
    return out.reshape(per_node.shape[0], *adjacency.shape)


def soft_optical_depth(adjacency: VoxelAdjacency, kappa: NDArray[np.floating], paths: OpticalPaths,
                       seed_index: NDArray[np.integer], seed_depth: NDArray[np.floating], *, temperature: float,
                       tolerance: float = DEFAULT_TOLERANCE, guess: NDArray[np.floating] | None = None,
                       rows: SoftRows | None = None) -> NDArray[np.float64]:
    """D_T of (1) on the voxel graph, ``(C, nx, ny, nz)``; inf where empty or unreached. T = 0 gives ``paths``' D.

    Parameters
    ----------
    adjacency : VoxelAdjacency
        The solver's graph (:func:`voxel_adjacency`, on the same grid and stencil as ``paths``).
    kappa : numpy.ndarray
        ``(nx, ny, nz, C)`` or uniform ``(C,)`` attenuation, mm⁻¹, > 0 in the object.
    paths : OpticalPaths
        The exact solve from the same seeds: its D and tree rescale the system (module doc).
    seed_index, seed_depth : numpy.ndarray
        ``(k,)`` seed voxels and their −ln(E_s / I), ``(k,)`` or ``(k, C)``, as given to the solver.
    temperature : float
        T ≥ 0.
    tolerance : float, default: 1e-12
    guess : numpy.ndarray, optional
        ``(C, nx, ny, nz)`` D_T of the same scene at a nearby T (a slider's last step): the solve starts from it and
        reaches the same answer in a few fewer sweeps.
    rows : SoftRows, optional
        Kept by the caller from one call to the next: with the same ``adjacency`` and ``kappa`` (the same
        objects) the graph's costs are reused, and with the same ``paths`` and ``seed_index`` too, a change of T
        alone reuses the rows laid out without T (what the pipeline does for the window's slider).

    Examples
    --------
    >>> import numpy as np
    >>> from sss_core.solver.paths import shortest_optical_paths
    >>> from sss_core.solver.soft_voxels import soft_optical_depth, voxel_adjacency
    >>> occupancy = np.zeros((6, 3, 3), bool); occupancy[1:5, 1, 1] = True
    >>> kappa = np.full((6, 3, 3, 1), 1.0)
    >>> seed = np.array([np.ravel_multi_index((1, 1, 1), occupancy.shape)])
    >>> paths = shortest_optical_paths(occupancy, kappa, 1.0, seed, np.zeros(1))
    >>> adjacency = voxel_adjacency(occupancy, 1.0)
    >>> soft = soft_optical_depth(adjacency, kappa, paths, seed, np.zeros(1), temperature=0.0)
    >>> soft[0, 1:5, 1, 1].tolist()  # T = 0: the solver's D
    [0.0, 1.0, 2.0, 3.0]
    >>> warm = soft_optical_depth(adjacency, kappa, paths, seed, np.zeros(1), temperature=1.0)
    >>> warm[0, 1:5, 1, 1].round(3).tolist()  # the walks that return add light; the walk's choices cost it
    [-0.073, 0.89, 2.513, 4.206]
    """
    temperature = check_temperature(temperature)
    if temperature == 0.0:
        return np.array(paths.depth_by_channel, dtype=np.float64)
    # With rows kept: the graph's costs per grid and κ (the same across light changes), the node arrays per solve.
    graph_owner, node_owner = (adjacency, kappa), (paths, seed_index)
    kept = rows.inputs if rows is not None else None
    same_graph = kept is not None and same_objects(kept[0], graph_owner)
    graph = kept[1] if kept is not None and same_graph else adjacency.graph(kappa)
    if kept is not None and same_graph and same_objects(kept[2], node_owner):
        seed_nodes, exact = kept[3]
    else:
        seed_nodes, exact = _voxel_inputs(adjacency, paths, seed_index)
    if rows is not None:
        rows.inputs = (graph_owner, graph, node_owner, (seed_nodes, exact))
    values = _seed_values(seed_depth, len(seed_nodes), graph.cost.shape[0])
    start = None
    if guess is not None:
        start = np.asarray(guess, dtype=np.float64).reshape(values.shape[1], -1)[:, adjacency.voxels]
    per_node = soft_node_values(graph, seed_nodes, values, temperature=temperature, exact=exact, tolerance=tolerance,
                                guess=start, rows=rows)
    return _grid_field(adjacency, per_node, np.inf)


def path_density(adjacency: VoxelAdjacency, kappa: NDArray[np.floating], paths: OpticalPaths,
                 seed_index: NDArray[np.integer], seed_depth: NDArray[np.floating], voxel: int, *,
                 temperature: float, tolerance: float = DEFAULT_TOLERANCE) -> NDArray[np.float64]:
    """The picked voxel's path density ``(C, nx, ny, nz)``: how often the paths to ``voxel`` cross each voxel.

    The arguments are those of :func:`soft_optical_depth`, with ``voxel`` the C-order linear index of the picked
    (occupied, reached) voxel. At T = 0 it is 1 on the solver's best path to ``voxel`` and 0 elsewhere; it is 0
    in empty voxels.

    Examples
    --------
    >>> import numpy as np
    >>> from sss_core.solver.paths import shortest_optical_paths
    >>> from sss_core.solver.soft_voxels import path_density, voxel_adjacency
    >>> occupancy = np.zeros((6, 4, 3), bool); occupancy[1:5, 1:3, 1] = True
    >>> kappa = np.full((6, 4, 3, 1), 1.0)
    >>> seed = np.array([np.ravel_multi_index((1, 1, 1), occupancy.shape)])
    >>> paths = shortest_optical_paths(occupancy, kappa, 1.0, seed, np.zeros(1), neighbourhood=6)
    >>> adjacency = voxel_adjacency(occupancy, 1.0, neighbourhood=6)
    >>> picked = int(np.ravel_multi_index((4, 1, 1), occupancy.shape))
    >>> density = path_density(adjacency, kappa, paths, seed, np.zeros(1), picked, temperature=0.0)
    >>> density[0, 1:5, 1:3, 1].T.tolist()  # the straight row from the seed
    [[1.0, 1.0, 1.0, 1.0], [0.0, 0.0, 0.0, 0.0]]
    """
    temperature = check_temperature(temperature)
    node_of = adjacency.node_of()
    if not 0 <= int(voxel) < len(node_of) or node_of[int(voxel)] < 0:
        raise SSSInputError(f"The picked voxel {voxel} is not an occupied voxel of the grid.")
    graph = adjacency.graph(kappa)
    seed_nodes, exact = _voxel_inputs(adjacency, paths, seed_index)
    n_channels = graph.cost.shape[0]
    values = _seed_values(seed_depth, len(seed_nodes), n_channels)
    kappa_field = np.asarray(kappa, dtype=np.float64)
    if kappa_field.ndim == 1:
        kappa_field = np.broadcast_to(kappa_field, (*adjacency.shape, n_channels))
    # The distances to the picked voxel: the solver from it alone (the costs are symmetric).
    back = shortest_optical_paths(adjacency.occupancy, kappa_field, adjacency.voxel_size, np.array([int(voxel)]),
                                  np.zeros(1), neighbourhood=adjacency.neighbourhood)
    _, target_tree = _voxel_inputs(adjacency, back, np.array([int(voxel)]))
    use = soft_path_use(graph, seed_nodes, values, int(node_of[int(voxel)]), temperature=temperature, exact=exact,
                        target_tree=target_tree, tolerance=tolerance)
    return _grid_field(adjacency, use.visits, 0.0)
