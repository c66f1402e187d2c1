"""P1 finite elements for steady diffusion on a tetrahedral mesh, with the partial-current boundary.

Pure arrays in, arrays out: nothing here knows about scenes, shadow maps or
files, so the analytic tests drive it directly. See the package docstring of
:mod:`plugins.tet_diffusion` for the equations and references.

The discrete problem, per colour channel, is

    (K + M + B / (2A)) φ = f

with, over tetrahedra e with per-tetrahedron D_e and σa_e and linear hat
functions v_i,

    K_ij = Σ_e D_e ∫_e ∇v_i · ∇v_j dV        (stiffness)
    M_ij = Σ_e σa_e ∫_e v_i v_j dV            (absorption mass, vol/20 · (1 + δij))
    B_ij = ∫_Γ v_i v_j dS                     (boundary mass on the Robin faces, area/12 · (1 + δij))
    f_i  = 2/(1 + F_dr) ∫_Γ q v_i dS          (the incident flux q that enters)

Every element matrix is computed for all elements at once with numpy and
assembled with one ``scipy.sparse.coo_matrix`` per matrix.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numba
import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from sss_core.plugins import SSSInputError, boundary_coefficient_a, diffuse_fresnel_reflectance

LinearSolver = Literal["auto", "direct", "amg"]

# The four faces of a tetrahedron (a, b, c, d), each listed opposite one vertex.
_TET_FACES = np.array([[1, 2, 3], [0, 3, 2], [0, 1, 3], [0, 2, 1]], dtype=np.int64)


@dataclass(frozen=True, eq=False)
class TetMesh:
    """A tetrahedral mesh in mm.

    Parameters
    ----------
    vertices : numpy.ndarray
        ``(n, 3)`` float64 positions.
    tets : numpy.ndarray
        ``(m, 4)`` int64 vertex indices (either orientation).
    """

    vertices: NDArray[np.float64]
    tets: NDArray[np.int64]
    _cache: dict[str, NDArray[np.float64] | NDArray[np.int64]] = field(default_factory=dict, repr=False)

    @property
    def n_vertices(self) -> int:
        """Number of vertices."""
        return int(len(self.vertices))

    @property
    def n_tets(self) -> int:
        """Number of tetrahedra."""
        return int(len(self.tets))

    def centroids(self) -> NDArray[np.float64]:
        """Centroids of the tetrahedra, ``(m, 3)``."""
        return self.vertices[self.tets].mean(axis=1)

    def volumes(self) -> NDArray[np.float64]:
        """Unsigned volumes of the tetrahedra, ``(m,)``."""
        p = self.vertices[self.tets]
        return np.abs(np.linalg.det(p[:, 1:] - p[:, :1])) / 6.0

    def boundary_faces(self) -> NDArray[np.int64]:
        """Triangles that belong to one tetrahedron only, ``(k, 3)``, oriented outwards.

        Examples
        --------
        >>> from plugins.tet_diffusion.fem import structured_box
        >>> structured_box((0, 0, 0), (1, 1, 1), (1, 1, 1)).boundary_faces().shape
        (12, 3)
        """
        if "boundary" not in self._cache:
            p = self.vertices[self.tets]
            positive = np.linalg.det(p[:, 1:] - p[:, :1]) > 0
            tets = np.where(positive[:, None], self.tets, self.tets[:, [1, 0, 2, 3]])
            faces = tets[:, _TET_FACES].reshape(-1, 3)
            ordered = np.sort(faces, axis=1)
            n = np.int64(self.n_vertices)
            # One integer per face (exact while n³ fits in int64: n < 2 million) makes np.unique fast.
            key = (ordered[:, 0] * n + ordered[:, 1]) * n + ordered[:, 2]
            _, inverse, counts = np.unique(key, return_inverse=True, return_counts=True)
            self._cache["boundary"] = faces[counts[inverse.reshape(-1)] == 1]
        return self._cache["boundary"].astype(np.int64)


def tet_mesh_from_arrays(vertices: NDArray[np.floating], tets: NDArray[np.integer]) -> TetMesh:
    """Validate and wrap arrays as a :class:`TetMesh`, dropping degenerate tetrahedra."""
    v = np.ascontiguousarray(vertices, dtype=np.float64)
    t = np.ascontiguousarray(tets, dtype=np.int64)
    if v.ndim != 2 or v.shape[1] != 3 or t.ndim != 2 or t.shape[1] != 4 or len(t) == 0:
        raise SSSInputError(f"A tetrahedral mesh needs (n, 3) vertices and (m, 4) tets; got {v.shape} and {t.shape}.")
    if t.min() < 0 or t.max() >= len(v) or not np.all(np.isfinite(v)):
        raise SSSInputError("The tetrahedral mesh names vertices it does not have or has non-finite coordinates.")
    mesh = TetMesh(v, t)
    volume = mesh.volumes()
    keep = volume > 1e-12 * max(float(volume.max()), 1e-300)
    return mesh if keep.all() else TetMesh(v, t[keep])


def structured_box(
    lower: tuple[float, float, float], upper: tuple[float, float, float], divisions: tuple[int, int, int]
) -> TetMesh:
    """A box split into ``divisions`` cells, each cut into six tetrahedra around its main diagonal.

    The Kuhn (Freudenthal) subdivision: conforming, every tetrahedron the same
    shape, so refinement by halving the cells is exactly nested. Used by the
    analytic tests.

    Examples
    --------
    >>> from plugins.tet_diffusion.fem import structured_box
    >>> box = structured_box((0, 0, 0), (2, 1, 1), (2, 1, 1))
    >>> box.n_tets, round(float(box.volumes().sum()), 12)
    (12, 2.0)
    """
    nx, ny, nz = (int(d) for d in divisions)
    if min(nx, ny, nz) < 1:
        raise SSSInputError(f"A structured box needs at least one cell along each axis; got {divisions}.")
    axes = [np.linspace(lo, hi, n + 1) for lo, hi, n in zip(lower, upper, (nx, ny, nz), strict=True)]
    gx, gy, gz = np.meshgrid(*axes, indexing="ij")
    vertices = np.column_stack([gx.ravel(), gy.ravel(), gz.ravel()])
    index = np.arange(len(vertices)).reshape(nx + 1, ny + 1, nz + 1)
    i, j, k = (a.ravel() for a in np.meshgrid(np.arange(nx), np.arange(ny), np.arange(nz), indexing="ij"))
    tets = []
    # Each of the 6 permutations of the axes gives the monotone lattice path from corner 000 to 111.
    for order in ((0, 1, 2), (0, 2, 1), (1, 0, 2), (1, 2, 0), (2, 0, 1), (2, 1, 0)):
        step = np.zeros(3, dtype=np.int64)
        corners = [index[i, j, k]]
        for axis in order:
            step[axis] += 1
            corners.append(index[i + step[0], j + step[1], k + step[2]])
        tets.append(np.stack(corners, axis=1))
    return TetMesh(vertices, np.concatenate(tets))


def _gradients(mesh: TetMesh) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Gradients of the four hat functions per tetrahedron ``(m, 4, 3)`` and volumes ``(m,)``."""
    p = mesh.vertices[mesh.tets]
    edges = p[:, 1:] - p[:, :1]  # rows are p1-p0, p2-p0, p3-p0
    determinant = np.linalg.det(edges)
    if np.any(np.abs(determinant) <= 0):
        raise SSSInputError("The tetrahedral mesh has flat tetrahedra; tetrahedralize it again.")
    # λ_k for k = 1..3 has gradient = row k-1 of inv(edges)^T's columns, i.e. inv(edges)[:, :, k-1].
    inverse = np.linalg.inv(edges)
    grad = np.empty((mesh.n_tets, 4, 3))
    grad[:, 1:] = np.transpose(inverse, (0, 2, 1))
    grad[:, 0] = -grad[:, 1:].sum(axis=1)
    return grad, np.abs(determinant) / 6.0


def _element_pairs(cells: NDArray[np.int64]) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    k = cells.shape[1]
    rows = np.repeat(cells, k, axis=1).ravel()
    cols = np.tile(cells, (1, k)).ravel()
    return rows, cols


def _mass_pattern(k: int) -> NDArray[np.float64]:
    """∫ v_i v_j over a simplex of unit measure with k vertices (k = 3 triangle, 4 tetrahedron)."""
    denominator = {3: 12.0, 4: 20.0}[k]
    return (np.ones((k, k)) + np.eye(k)) / denominator


def stiffness_and_mass(
    mesh: TetMesh, diffusion: NDArray[np.floating], absorption: NDArray[np.floating]
) -> tuple[sp.csr_matrix, sp.csr_matrix]:
    """Assemble K (with D per tetrahedron) and M (with σa per tetrahedron) as CSR matrices."""
    diffusion = np.asarray(diffusion, dtype=np.float64).reshape(-1)
    absorption = np.asarray(absorption, dtype=np.float64).reshape(-1)
    if len(diffusion) != mesh.n_tets or len(absorption) != mesh.n_tets:
        raise SSSInputError(
            f"Coefficients must be given per tetrahedron ({mesh.n_tets}); got {len(diffusion)} and {len(absorption)}."
        )
    grad, volume = _gradients(mesh)
    local_k = np.einsum("eia,eja->eij", grad, grad) * (volume * diffusion)[:, None, None]
    local_m = _mass_pattern(4)[None] * (volume * absorption)[:, None, None]
    rows, cols = _element_pairs(mesh.tets)
    n = mesh.n_vertices
    stiffness = sp.coo_matrix((local_k.ravel(), (rows, cols)), shape=(n, n)).tocsr()
    mass = sp.coo_matrix((local_m.ravel(), (rows, cols)), shape=(n, n)).tocsr()
    return stiffness, mass


def face_areas(vertices: NDArray[np.float64], faces: NDArray[np.int64]) -> NDArray[np.float64]:
    """Areas of triangles, ``(k,)``."""
    p = vertices[faces]
    return 0.5 * np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), axis=1)


def boundary_mass(mesh: TetMesh, faces: NDArray[np.int64] | None = None) -> sp.csr_matrix:
    """B_ij = ∫ v_i v_j dS over ``faces`` (default: the whole boundary)."""
    faces = mesh.boundary_faces() if faces is None else np.asarray(faces, dtype=np.int64)
    local = _mass_pattern(3)[None] * face_areas(mesh.vertices, faces)[:, None, None]
    rows, cols = _element_pairs(faces)
    n = mesh.n_vertices
    return sp.coo_matrix((local.ravel(), (rows, cols)), shape=(n, n)).tocsr()


def lumped_boundary_area(mesh: TetMesh, faces: NDArray[np.int64] | None = None) -> NDArray[np.float64]:
    """A third of the area of the boundary triangles around each vertex (0 inside), ``(n,)``."""
    faces = mesh.boundary_faces() if faces is None else np.asarray(faces, dtype=np.int64)
    areas = np.repeat(face_areas(mesh.vertices, faces) / 3.0, 3)
    return np.bincount(faces.ravel(), weights=areas, minlength=mesh.n_vertices).astype(np.float64)


def solve_diffusion(
    mesh: TetMesh,
    sigma_s_prime: NDArray[np.floating],
    sigma_a: NDArray[np.floating],
    boundary_flux: NDArray[np.floating],
    *,
    eta: float = 1.0,
    robin_faces: NDArray[np.int64] | None = None,
    solver: LinearSolver = "auto",
    tolerance: float = 1e-10,
) -> NDArray[np.float64]:
    """Fluence φ at the vertices for coefficients per tetrahedron and the inward flux at the boundary.

    Parameters
    ----------
    mesh : TetMesh
    sigma_s_prime, sigma_a : numpy.ndarray
        ``(m,)`` or ``(m, C)`` reduced scattering and absorption per tetrahedron, mm⁻¹.
    boundary_flux : numpy.ndarray
        ``(n,)`` or ``(n, C)``: the load ∫_Γ q v_i dS of the transmitted incident
        flux q (W mm⁻²) per vertex, e.g. ``boundary_mass(mesh, faces) @ q`` or
        point loads from sampled hits. The factor 2/(1 + F_dr) is applied here.
    eta : float, default: 1.0
        Relative index of refraction; 1 is index matched (A = 1).
    robin_faces : numpy.ndarray, optional
        Boundary triangles that carry the partial-current condition (default:
        all of them). Faces left out have zero flux, a mirror symmetry plane.
    solver : {"auto", "direct", "amg"}, default: "auto"
        "auto" is conjugate gradients with a Jacobi preconditioner, falling
        back to "amg" (CG preconditioned by pyamg's smoothed-aggregation
        multigrid) if it stalls; "direct" is SuperLU.
    tolerance : float, default: 1e-10
        Relative residual for the iterative solvers.

    Returns
    -------
    numpy.ndarray
        ``(n, C)`` fluence φ (W mm⁻²).

    Examples
    --------
    >>> import numpy as np
    >>> from plugins.tet_diffusion.fem import boundary_mass, structured_box, solve_diffusion
    >>> box = structured_box((0, 0, 0), (1, 1, 1), (2, 2, 2))
    >>> phi = solve_diffusion(box, np.full(box.n_tets, 1.0), np.full(box.n_tets, 0.0),
    ...                       boundary_mass(box) @ np.ones(box.n_vertices))
    >>> bool(np.allclose(phi, 4.0))  # no absorption: φ = 4q everywhere, whatever D is
    True
    """
    s = np.asarray(sigma_s_prime, dtype=np.float64)
    a = np.asarray(sigma_a, dtype=np.float64)
    f = np.asarray(boundary_flux, dtype=np.float64)
    s = s[:, None] if s.ndim == 1 else s
    a = a[:, None] if a.ndim == 1 else a
    f = f[:, None] if f.ndim == 1 else f
    channels = max(s.shape[1], a.shape[1], f.shape[1])
    s, a = np.broadcast_to(s, (mesh.n_tets, channels)), np.broadcast_to(a, (mesh.n_tets, channels))
    f = np.broadcast_to(f, (mesh.n_vertices, channels))
    if np.any(~np.isfinite(s)) or np.any(~np.isfinite(a)) or np.any(s < 0) or np.any(a < 0):
        raise SSSInputError("The scattering and absorption coefficients must be finite and non-negative.")
    extinction = s + a
    if np.any(extinction <= 0):
        raise SSSInputError("Diffusion needs σs' + σa > 0 everywhere; the material has a tetrahedron with neither.")
    reflectance = diffuse_fresnel_reflectance(eta)
    coefficient_a = boundary_coefficient_a(eta)
    robin = boundary_mass(mesh, robin_faces) / (2.0 * coefficient_a)
    # The geometry of the element matrices is shared by all channels; only the coefficients change.
    grad, volume = _gradients(mesh)
    unit_k = np.einsum("eia,eja->eij", grad, grad) * volume[:, None, None]
    unit_m = _mass_pattern(4)[None] * volume[:, None, None]
    rows, cols = _element_pairs(mesh.tets)
    n = mesh.n_vertices
    phi = np.empty((n, channels))
    for channel in range(channels):
        diffusion = 1.0 / (3.0 * extinction[:, channel])
        local = unit_k * diffusion[:, None, None] + unit_m * a[:, channel, None, None]
        system = (sp.coo_matrix((local.ravel(), (rows, cols)), shape=(n, n)).tocsr() + robin).tocsr()
        rhs = f[:, channel] * (2.0 / (1.0 + reflectance))
        phi[:, channel] = _linear_solve(system, rhs, solver=solver, tolerance=tolerance)
    return phi


def _linear_solve(system: sp.csr_matrix, rhs: NDArray[np.float64], *, solver: LinearSolver,
                  tolerance: float) -> NDArray[np.float64]:
    """SuperLU, Jacobi-preconditioned CG, or multigrid-preconditioned CG.

    The absorption and boundary terms keep the system well conditioned at the
    mesh sizes used here, so plain Jacobi-CG converges in tens of iterations;
    "auto" falls back to multigrid when it does not.
    """
    import scipy.sparse.linalg as spla

    if solver not in ("auto", "direct", "amg"):
        raise SSSInputError(f"Unknown linear solver '{solver}'; use 'auto', 'direct' or 'amg'.")
    if solver == "direct":
        return np.asarray(spla.spsolve(system.tocsc(), rhs), dtype=np.float64)
    if not np.any(rhs):
        return np.zeros_like(rhs)
    if solver == "auto":
        inverse_diagonal = 1.0 / system.diagonal()
        preconditioner = spla.LinearOperator(system.shape, matvec=lambda v: inverse_diagonal * v, dtype=np.float64)
        x, info = spla.cg(system, rhs, rtol=tolerance, atol=0.0, maxiter=2000, M=preconditioner)
        if info == 0:
            return np.asarray(x, dtype=np.float64)
    import pyamg

    hierarchy = pyamg.smoothed_aggregation_solver(system, symmetry="symmetric")
    residuals: list[float] = []
    x = hierarchy.solve(rhs, tol=tolerance, accel="cg", maxiter=500, residuals=residuals)
    if residuals and residuals[-1] > 1e3 * tolerance * max(residuals[0], 1e-300):
        raise RuntimeError(f"The multigrid solve did not converge (relative residual {residuals[-1] / residuals[0]:.2e}).")
    return np.asarray(x, dtype=np.float64)


def radiant_exitance(
    phi: NDArray[np.floating], incident_flux: NDArray[np.floating], *, eta: float = 1.0
) -> NDArray[np.float64]:
    """The flux leaving the surface, M = (φ/2 − q) / A, clipped at 0 (see the package docstring).

    ``incident_flux`` is the transmitted incident flux density q at the same
    points (0 where unlit).
    """
    coefficient_a = boundary_coefficient_a(eta)
    return np.maximum(0.0, (np.asarray(phi) / 2.0 - np.asarray(incident_flux)) / coefficient_a)


def slab_fluence(
    depth: NDArray[np.floating], *, thickness: float, sigma_s_prime: float, sigma_a: float, flux: float = 1.0,
    eta: float = 1.0,
) -> NDArray[np.float64]:
    """The exact φ(z) of an infinitely wide slab ``0 ≤ z ≤ thickness`` whose face z = 0 receives ``flux``.

    Solves φ'' = φ / L², L² = D / σa, with φ − 2AD φ' = 4q/(1 − F_dr) at z = 0
    and φ + 2AD φ' = 0 at z = thickness (the partial-current conditions with
    outward normals −z and +z).

    Examples
    --------
    >>> from plugins.tet_diffusion.fem import slab_fluence
    >>> round(float(slab_fluence(0.0, thickness=1e3, sigma_s_prime=1.0, sigma_a=1e-2)), 4)
    3.5878
    """
    z = np.asarray(depth, dtype=np.float64)
    diffusion = 1.0 / (3.0 * (sigma_s_prime + sigma_a))
    reflectance = diffuse_fresnel_reflectance(eta)
    coefficient_a = boundary_coefficient_a(eta)
    length = np.sqrt(diffusion / sigma_a)
    k = 2.0 * coefficient_a * diffusion / length
    # φ = c1 exp(−z/L) + c2 exp((z − d)/L), written so that neither exponential overflows.
    decay = np.exp(-thickness / length)
    matrix = np.array([[1.0 + k, decay * (1.0 - k)], [decay * (1.0 - k), 1.0 + k]])
    c1, c2 = np.linalg.solve(matrix, np.array([4.0 * flux / (1.0 - reflectance), 0.0]))
    return np.asarray(c1 * np.exp(-z / length) + c2 * np.exp((z - thickness) / length), dtype=np.float64)


@numba.njit(cache=True, nogil=True)
def _rasterize(vertices: NDArray[np.float64], tets: NDArray[np.int64], grad: NDArray[np.float64],
               values: NDArray[np.float64], origin: NDArray[np.float64], spacing: float,
               mask: NDArray[np.bool_], out: NDArray[np.float64], found: NDArray[np.bool_]) -> None:  # pragma: no cover
    nx, ny, nz = mask.shape
    tolerance = -1e-9
    for e in range(tets.shape[0]):
        lower = np.empty(3, dtype=np.int64)
        upper = np.empty(3, dtype=np.int64)
        for axis in range(3):
            low = np.inf
            high = -np.inf
            for k in range(4):
                coordinate = vertices[tets[e, k], axis]
                low = min(low, coordinate)
                high = max(high, coordinate)
            size = (nx, ny, nz)[axis]
            lower[axis] = max(0, int(np.ceil((low - origin[axis]) / spacing)))
            upper[axis] = min(size - 1, int(np.floor((high - origin[axis]) / spacing)))
        for i in range(lower[0], upper[0] + 1):
            for j in range(lower[1], upper[1] + 1):
                for m in range(lower[2], upper[2] + 1):
                    if not mask[i, j, m] or found[i, j, m]:
                        continue
                    point = (origin[0] + i * spacing, origin[1] + j * spacing, origin[2] + m * spacing)
                    weights = np.empty(4)
                    inside = True
                    for k in range(4):
                        corner = tets[e, k]
                        # λ_k(x) = 1 + ∇λ_k · (x − p_k)
                        weight = 1.0
                        for axis in range(3):
                            weight += grad[e, k, axis] * (point[axis] - vertices[corner, axis])
                        weights[k] = weight
                        if weight < tolerance:
                            inside = False
                            break
                    if not inside:
                        continue
                    found[i, j, m] = True
                    for c in range(values.shape[1]):
                        total = 0.0
                        for k in range(4):
                            total += weights[k] * values[tets[e, k], c]
                        out[i, j, m, c] = total


def sample_on_grid(
    mesh: TetMesh, values: NDArray[np.floating], *, origin: NDArray[np.floating], spacing: float,
    mask: NDArray[np.bool_],
) -> NDArray[np.float64]:
    """Linear interpolation of vertex values at the centres of a regular grid's ``mask`` voxels.

    Each tetrahedron visits the grid points in its bounding box and keeps
    those its barycentric coordinates contain (a numba kernel). Masked points
    that no tetrahedron contains (the mesh's boundary lies slightly inside the
    voxels') take the value of the nearest mesh vertex. Unmasked points are 0.

    Returns
    -------
    numpy.ndarray
        ``(nx, ny, nz, C)``.

    Examples
    --------
    >>> import numpy as np
    >>> from plugins.tet_diffusion.fem import sample_on_grid, structured_box
    >>> box = structured_box((0, 0, 0), (1, 1, 1), (2, 2, 2))
    >>> grid = sample_on_grid(box, box.vertices[:, :1] * 2.0, origin=np.zeros(3), spacing=0.25,
    ...                       mask=np.ones((5, 5, 5), dtype=bool))
    >>> bool(np.allclose(grid[:, 0, 0, 0], [0.0, 0.5, 1.0, 1.5, 2.0]))
    True
    """
    from scipy.spatial import cKDTree

    table = np.asarray(values, dtype=np.float64)
    table = table[:, None] if table.ndim == 1 else table
    mask = np.ascontiguousarray(mask, dtype=np.bool_)
    out = np.zeros((*mask.shape, table.shape[1]))
    found = np.zeros(mask.shape, dtype=np.bool_)
    grad, _ = _gradients(mesh)
    _rasterize(mesh.vertices, mesh.tets, grad, np.ascontiguousarray(table), np.asarray(origin, dtype=np.float64),
               float(spacing), mask, out, found)
    missing = np.argwhere(mask & ~found)
    if len(missing):
        # Only vertices of some tetrahedron carry a solution; dropping degenerate tets can leave others unused.
        used = np.unique(mesh.tets)
        _, nearest = cKDTree(mesh.vertices[used]).query(np.asarray(origin) + missing * spacing)
        out[missing[:, 0], missing[:, 1], missing[:, 2]] = table[used[nearest]]
    return out
