"""The voxel diffusion's stencil, numba assembly and geometric multigrid against their definitions and the old solvers.

The reference assembly here is the finite-volume matrix written with
``scipy.sparse`` straight from the equations of :mod:`plugins.voxel_diffusion.fvm`
(as the plugin assembled it before the stencil); the multigrid solver must
give the φ of pyamg's multigrid and of a direct solve to the solver's
tolerance, on heterogeneous and homogeneous grids, several components, and
parts one voxel thin.
"""

from __future__ import annotations

import doctest

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from scipy.ndimage import uniform_filter

import plugins.voxel_diffusion.cycle as cycle
import plugins.voxel_diffusion.multigrid as multigrid
import plugins.voxel_diffusion.stencil as stencil_module
from plugins.voxel_diffusion import VoxelDiffusionMethod
from plugins.voxel_diffusion.analytic import layered_slab_fluence
from plugins.voxel_diffusion.cycle import v_cycle
from plugins.voxel_diffusion.fvm import VoxelSystem, assemble
from plugins.voxel_diffusion.multigrid import build_hierarchy, coarsen
from plugins.voxel_diffusion.solver import solve
from plugins.voxel_diffusion.sources import deposit
from sss_core.errors import SSSInputError
from sss_core.medium.optics import boundary_coefficient_a
from sss_core.pipeline import Pipeline
from sss_core.settings import SceneSettings


def _reference_matrix(occupancy: np.ndarray, scattering: np.ndarray, absorption: np.ndarray, h: float, eta: float,
                      robin_axes: tuple[int, ...]) -> sp.csr_matrix:
    """The finite-volume matrix of one channel from its definition, with the staircase's area correction."""
    n = int(occupancy.sum())
    diffusion = 1.0 / (3.0 * (scattering + absorption))
    padded = np.pad(occupancy, 1)
    index = np.full(padded.shape, -1)
    index[padded] = np.arange(n)
    smooth = uniform_filter(padded.astype(np.float64), size=3, mode="constant")
    matrix = sp.lil_matrix((n, n))
    exit_area = np.zeros(n)
    for cell, (i, j, k) in enumerate(np.argwhere(padded)):
        normal = np.zeros(3)
        for axis in range(3):
            step = np.eye(3, dtype=int)[axis]
            if axis in robin_axes:
                normal[axis] = smooth[tuple((i, j, k) - step)] - smooth[tuple((i, j, k) + step)]
            for sign in (-1, 1):
                other = index[tuple((i, j, k) + sign * step)]
                if other >= 0:
                    d_i, d_j = diffusion[cell], diffusion[other]
                    matrix[cell, other] = -h * 2 * d_i * d_j / (d_i + d_j)
                elif axis in robin_axes:
                    exit_area[cell] += h * h
        one = np.abs(normal).sum()
        exit_area[cell] *= np.linalg.norm(normal) / one if one > 1e-6 else 1.0
    matrix = matrix.tocsr()
    exit_conductance = 1.0 / (h / (2 * diffusion) + 2 * boundary_coefficient_a(eta))
    diagonal = absorption * h**3 - np.asarray(matrix.sum(axis=1)).ravel() + exit_area * exit_conductance
    return (matrix + sp.diags(diagonal)).tocsr()


def _ragged_grid(seed: int, shape: tuple[int, int, int] = (9, 8, 7)) -> np.ndarray:
    return np.random.default_rng(seed).random(shape) > 0.35


def _heterogeneous(occupancy: np.ndarray, seed: int = 0, *, eta: float = 1.0) -> VoxelSystem:
    n = int(occupancy.sum())
    rng = np.random.default_rng(seed)
    return assemble(occupancy, rng.uniform(0.5, 3.0, (n, 3)), rng.uniform(0.0, 0.2, (n, 3)), voxel_size=0.4, eta=eta)


@pytest.mark.parametrize("robin_axes", [(0, 1, 2), (2,), (0, 2)])
def test_the_numba_assembly_is_the_finite_volume_definition(robin_axes: tuple[int, ...]) -> None:
    occupancy = _ragged_grid(1)
    n = int(occupancy.sum())
    rng = np.random.default_rng(2)
    scattering, absorption = rng.uniform(0.5, 3.0, (n, 2)), rng.uniform(0.0, 0.2, (n, 2))
    system = assemble(occupancy, scattering, absorption, voxel_size=0.3, eta=1.3, robin_axes=robin_axes)
    for channel in range(2):
        reference = _reference_matrix(occupancy, scattering[:, channel], absorption[:, channel], 0.3, 1.3, robin_axes)
        difference = abs(system.matrices[channel] - reference).max()
        assert difference < 1e-12 * abs(reference).max()


def test_the_stencil_product_is_the_matrix_product() -> None:
    system = _heterogeneous(_ragged_grid(3))
    x = np.random.default_rng(4).normal(size=(system.n_cells, 3))
    product = system.stencil.apply(x)
    for channel in range(3):
        np.testing.assert_allclose(product[:, channel], system.matrices[channel] @ x[:, channel], rtol=1e-12,
                                   atol=1e-14)


@pytest.mark.parametrize("scale", [1.0, 0.5])
def test_the_coarse_stencil_is_the_galerkin_product_with_its_conductances_scaled(scale: float) -> None:
    system = _heterogeneous(_ragged_grid(5, (10, 9, 8)))
    coarse, parent = coarsen(system.stencil, scale=scale)
    prolongation = sp.csr_matrix((np.ones(system.n_cells), (np.arange(system.n_cells), parent)))
    for channel in range(3):
        fine = system.matrices[channel]
        galerkin = (prolongation.T @ fine @ prolongation).toarray()
        if scale != 1.0:  # the leak (row sums) is kept; the couplings between blocks are scaled
            leak = np.diag(galerkin.sum(axis=1))
            galerkin = leak + scale * (galerkin - leak)
        np.testing.assert_allclose(coarse.matrices[channel].toarray(), galerkin, rtol=1e-12, atol=1e-14)


def test_the_preconditioner_is_symmetric_positive_definite(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(multigrid, "COARSEST_CELLS", 4)
    occupancy = np.zeros((12, 12, 12), dtype=bool)
    occupancy[1:11, 1:11, 1:10] = True
    occupancy[4:7, 4:7, :] = False  # a hole through it
    system = _heterogeneous(occupancy, 6)
    hierarchy = build_hierarchy(system.stencil, dtype=np.float64)
    assert hierarchy.depth >= 4
    n = system.n_cells
    columns = np.stack([v_cycle(hierarchy, np.eye(n)[k], 1, sweeps=2, coarse_sweeps=2) for k in range(n)], axis=1)
    np.testing.assert_allclose(columns, columns.T, atol=1e-12 * np.abs(columns).max())
    assert np.linalg.eigvalsh(0.5 * (columns + columns.T)).min() > 0


@pytest.mark.parametrize("heterogeneous", [True, False])
def test_the_multigrid_solver_gives_the_phi_of_pyamg_and_of_a_direct_solve(heterogeneous: bool) -> None:
    occupancy = np.zeros((14, 13, 12), dtype=bool)
    occupancy[1:13, 1:12, 1:11] = True
    occupancy[3:6, 2:5, :] = False
    n = int(occupancy.sum())
    if heterogeneous:
        system = _heterogeneous(occupancy, 7, eta=1.4)
    else:
        system = assemble(occupancy, np.full(n, 2.19), np.full(n, 0.0041), voxel_size=0.4, eta=1.4)
    source = np.random.default_rng(8).uniform(0.0, 1.0, (n, system.channels))
    fast, fast_iterations = solve(system, source, solver="multigrid", tolerance=1e-11)
    amg, _ = solve(system, source, solver="amg", tolerance=1e-11)
    assert 0 < max(fast_iterations) < 30
    np.testing.assert_allclose(fast, amg, rtol=1e-8, atol=1e-8 * np.abs(amg).max())
    for channel in range(system.channels):
        exact = spla.spsolve(system.matrices[channel].tocsc(), source[:, channel])
        np.testing.assert_allclose(fast[:, channel], exact, rtol=1e-8, atol=1e-8 * np.abs(exact).max())
    warm, warm_iterations = solve(system, source * 1.01, solver="multigrid", tolerance=1e-11, initial=fast)
    assert sum(warm_iterations) < sum(fast_iterations)
    np.testing.assert_allclose(warm, fast * 1.01, rtol=1e-8, atol=1e-8 * np.abs(fast).max())


def test_the_multigrid_converges_on_several_components_and_parts_one_voxel_thin(
        monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(multigrid, "COARSEST_CELLS", 4)  # down to blocks that hold several components
    occupancy = np.zeros((20, 18, 16), dtype=bool)
    occupancy[1:9, 1:9, 1:9] = True  # a block
    occupancy[11, 1:17, 1:15] = True  # a sheet one voxel thin, apart from the block
    occupancy[2:19, 12, 3] = True  # a line one voxel thin through the sheet
    occupancy[15, 3, 12] = True  # a single voxel on its own
    occupancy[4, 4, 10:15] = True  # a stalk one voxel thin on the block
    system = _heterogeneous(occupancy, 9)
    assert build_hierarchy(system.stencil).depth >= 4
    source = np.zeros((system.n_cells, 3))
    source[::7] = 1.0
    phi, iterations = solve(system, source, solver="multigrid", tolerance=1e-10)
    assert max(iterations) < 40
    for channel in range(3):
        exact = spla.spsolve(system.matrices[channel].tocsc(), source[:, channel])
        np.testing.assert_allclose(phi[:, channel], exact, rtol=1e-7, atol=1e-9 * exact.max())


def test_a_wide_slab_through_the_multigrid_matches_the_analytic_solution() -> None:
    # 6 x 6 x 64 cells with mirror sides (Robin only along z): a piece of an infinite slab, big enough for levels.
    thickness, cells, scattering, absorption = 2.0, 64, 1.0, 0.1
    h = thickness / cells
    occupancy = np.ones((6, 6, cells), dtype=bool)
    n = int(occupancy.sum())
    system = assemble(occupancy, np.full(n, scattering), np.full(n, absorption), voxel_size=h, robin_axes=(2,))
    assert build_hierarchy(system.stencil).depth >= 2
    depth = 1.0 / (scattering + absorption)
    corners = np.array([[x, y, depth] for x in np.arange(6) * h for y in np.arange(6) * h])
    source = deposit(occupancy, origin=np.array([0.0, 0.0, 0.5 * h]), voxel_size=h, points=corners,
                     power=np.full((36, 1), h * h))
    phi, _ = solve(system, source, solver="multigrid", tolerance=1e-10)
    column = phi[:, 0].reshape(6, 6, cells)
    np.testing.assert_allclose(column, np.broadcast_to(column[:1, :1], column.shape), rtol=1e-7)  # the same in every column
    z = (np.arange(cells) + 0.5) * h
    exact = layered_slab_fluence(z, layers=[(thickness, scattering, absorption)], source_depth=depth)
    assert np.abs(column[0, 0] - exact).max() < 0.005 * exact.max()


@pytest.mark.parametrize(
    ("arguments", "message"),
    [
        ({"solver": "lu"}, "Unknown linear solver 'lu'; use one of multigrid, amg, cg\\."),
        ({"source": np.ones((5, 3))}, "The source must be given per occupied voxel \\(8 of them\\); got shape \\(5, 3\\)"),
        ({"source": np.ones((8, 2))}, "The source must have 1 or 3 channels; got 2\\."),
        ({"initial": np.ones((8, 1))}, "The starting guess must have shape \\(8, 3\\); got \\(8, 1\\)\\."),
    ],
)
def test_bad_solver_input_is_refused_in_one_sentence(arguments: dict[str, object], message: str) -> None:
    system = assemble(np.ones((2, 2, 2), dtype=bool), np.ones((8, 3)), np.full((8, 3), 0.1), voxel_size=1.0)
    options: dict[str, object] = {"source": np.ones((8, 3))} | arguments
    source = options.pop("source")
    with pytest.raises(SSSInputError, match=message):
        solve(system, source, **options)  # type: ignore[arg-type]


def test_the_module_examples() -> None:
    for module in (stencil_module, multigrid, cycle):
        failures, tried = doctest.testmod(module, optionflags=doctest.NORMALIZE_WHITESPACE)
        assert tried > 0 and failures == 0, module.__name__


def test_the_method_gives_the_old_solvers_exitance_with_the_new_default() -> None:
    scene = Pipeline().update(SceneSettings(model="sphere", size_mm=20, resolution=16, shadow_map_resolution=64,
                                            material="layered:skin1+marble"))
    fast = VoxelDiffusionMethod().estimate(scene, options={"tolerance": 1e-10})
    old = VoxelDiffusionMethod().estimate(scene, options={"tolerance": 1e-10, "solver": "amg"})
    assert fast.info["solver"] == "multigrid" and old.info["solver"] == "amg"
    np.testing.assert_allclose(fast.vertex_radiance, old.vertex_radiance, rtol=1e-7,
                               atol=1e-9 * old.vertex_radiance.max())
    assert fast.volume_radiance is not None and old.volume_radiance is not None
    np.testing.assert_allclose(fast.volume_radiance, old.volume_radiance, rtol=1e-7,
                               atol=1e-9 * old.volume_radiance.max())
