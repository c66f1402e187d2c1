r"""Voxel diffusion: the diffusion equation solved by finite volumes on the scene's own occupied voxels.

The same physics as :mod:`plugins.tet_diffusion` (the diffusion
approximation of multiple scattering with the partial-current boundary), on
the voxel grid the shortest-path method already has. It needs no tetrahedral
mesh, so it runs every frame on a deforming object or one whose topology
changes, and while only the light moves it reuses its matrices and multigrid
hierarchies and only solves.

The equation
------------
Per RGB channel the fluence φ (W mm⁻²) satisfies

.. math::

    -\nabla\cdot\big(D\,\nabla\phi\big) + \sigma_a\,\phi = q \quad\text{in } V,
    \qquad D = \frac{1}{3\sigma_t'}, \quad \sigma_t' = \sigma_a + \sigma_s',

with σs' and σa per voxel from the scene's :class:`~sss_core.medium.material.MaterialField`
(heterogeneous materials included) and the partial-current (Robin) condition
φ + 2AD ∂φ/∂n = 0 on the surface, A = (1 + F_dr)/(1 − F_dr)
(:func:`sss_core.medium.optics.boundary_coefficient_a`; A = 1 index matched, the default
``eta = 1`` as for ``tet-diffusion``).

Finite volumes
--------------
Each occupied voxel is a cell. Across a face between two occupied voxels the
flux is h·D_f (φ_i − φ_j) with D_f the harmonic mean of their D (exact for a
layered medium: two half-cells of conductance in series). A face between an
occupied and an empty voxel carries the Robin condition: half a cell of
diffusion in series with the boundary's 1/(2A), so its outward flux density,
which is also the radiant exitance there, is M = φ_i / (h/(2D_i) + 2A). A
staircase of voxel faces has ``‖n‖₁ = |n_x| + |n_y| + |n_z|`` times the area of
the surface it stands for, so each open face counts 1/‖n‖₁ of its area
(n from the smoothed occupancy; option ``area_correction``): without it a
sphere leaks through 1.5 times its area and its exitance depends on how the
surface faces the grid. See :mod:`plugins.voxel_diffusion.fvm`.

The source: in the surface voxels, as a volume source
-----------------------------------------------------
The incident light is the scene's reflective shadow map, exactly as for
``tet-diffusion``: every lit pixel is a sample carrying the flux
:func:`sss_core.lighting.lit_samples.lit_samples` gives it, of which F_t(η, N·L)
enters (:func:`sss_core.medium.optics.fresnel_transmittance`). Each sample's
entering power is a volume source P in the cells around its hit point
(trilinear weights over the occupied voxels among the eight around it,
renormalised: in practice the surface layer), and the Robin faces get no
incident flux. As h → 0 this is a source at depth 0⁺, the boundary source
of the tet method in the limit (φ − 2AD ∂φ/∂z = 2AS at the face; the tet
method's q gives the same φ for S = 2q/(1 + F_dr) and reports M = φ/(2A) − q/A,
so the two agree to within the albedo's few per cent). Why not a boundary
flux on the faces, as the tet method has: on the voxels the boundary is a
staircase whose open faces are not the surface, so a boundary q would be
spread over faces of the wrong area and orientation, and the exitance
(φ/2 − q)/A would subtract two nearly equal numbers on them. A volume source
puts every watt into the cells exactly (``info`` has the power balance:
entering = exitant + absorbed, to the solver's tolerance), and M = φ_b/(2A)
is a plain positive flux.

``source="depth"`` instead puts the power one reduced mean free path 1/σt'
along each ray (per channel), where Jensen et al. and Farrell et al. put the
first scattering. It is exact in 1-D (the tests check it against the
analytic slab), but at the resolutions this tool runs (h ≈ 1/σt', 0.4 mm at
R = 128 on a 50 mm marble object) the point lands zero to two staircase cells
deep depending on how the surface meets the grid; measured on a 20 mm marble
sphere at R = 48 it lowers the lit cap's exitance by 12 % and raises the
terminator's by 50 % against both ``tet-diffusion`` and the surface source,
and converges slowly with R. Hence "surface" is the default.

The solve
---------
The matrix is symmetric positive definite and a 7-point stencil
(:mod:`plugins.voxel_diffusion.stencil`), assembled by numba straight into
that form. By default (``solver="multigrid"``) each channel is solved by
flexible conjugate gradients in float64, preconditioned by the voxels' own
geometric multigrid in float32 (:mod:`plugins.voxel_diffusion.multigrid`:
2×2×2 aggregation whose coarse levels are again 7-point stencils, each
built in one numba pass with no algebraic set-up; red-black Gauss-Seidel;
K-cycle), one channel per task on the project's worker threads
(:mod:`plugins.voxel_diffusion.solver` has the measured choices). ``"amg"``
(CG preconditioned by pyamg's classical Ruge-Stüben multigrid) and ``"cg"``
(Jacobi) solve the same matrix and are kept for checking: the tests hold
the three to the same φ. The matrices and hierarchies are kept in the
method instance, keyed by the identity of the scene's grid and material
(which the pipeline keeps while only the light changes), and the previous
frame's φ is the starting guess.

Speed
-----
``python -m plugins.voxel_diffusion.bench`` times, in one run, first frames
on a new grid (a fresh method instance: assembly, multigrid set-up, solve:
what every frame of a deforming object or one that changes topology
costs), relit frames (matrices and hierarchies kept) and, on the same
scene, the pipeline's Dijkstra solve and ``tet-diffusion`` with its mesh
cached; ``--solver multigrid amg cg`` times the solvers side by side.
Measured on the project's shared two-core machine (figures move with the
load, so the old code (this plugin before this solver) and the new were
run alternately, three times each, and every run is given), bunny, marble,
tolerance 1e-3, ``OPENBLAS_NUM_THREADS=1 python -m
plugins.voxel_diffusion.bench --resolution 128 --no-tet --frames 6``
(``--resolution 64`` with tet-diffusion), medians within each run:

==============================  ====================  ========================
figure                          R = 64 (52 372 vox)   R = 128 (419 435 vox)
==============================  ====================  ========================
relit frame                     19.6 ms               125 / 133 / 131 ms
  of which solve                13 ms                 101 / 103 / 107 ms
  CG iterations per channel     2                     2
first frame on a new grid       75 ms                 358 / 386 / 427 ms
Dijkstra solve, same run        9 ms                  40 / 49 / 43 ms
relit / Dijkstra                2.2                   3.1 / 2.7 / 3.1
before: relit frame (amg)       63 ms                 570 / 541 / 558 ms
before: first frame (amg)       0.74 s                9.4 / 7.7 / 7.2 s
before: first frame (cg)        0.17 s                2.95 / 2.69 / 3.03 s
tet-diffusion (cached)          165–178 ms            (not run)
==============================  ====================  ========================

Without ``OPENBLAS_NUM_THREADS=1`` the R = 128 figures are the same (relit
127 ms, new grid 372 ms): no BLAS call is left in the solve. So the 150 ms
target is met at R = 128 on this machine, and a new grid costs well under
half a second instead of eight. At R = 128 a new grid's frame is the
assembly stage 120–140 ms (the stencil's numba pass, the vertices' reading
weights and one k-d tree over the open cells), the hierarchy about 80 ms,
and 3 CG iterations per channel from zero; a relit frame is the source
(17 ms: the shadow map's 76 000 lit samples deposited by a numba kernel)
and 2 iterations per channel from the last φ. Before, a relit frame was 3
channels × 2–3 CG iterations of a Ruge-Stüben V-cycle at about 40 ms each,
and a new grid's assembly in ``scipy.sparse`` 0.5–1.9 s and AMG set-up
6.4–7.4 s. numpy's multithreaded BLAS was the largest single cost before
this plugin's CG loops took their inner products from numba: a dot product
of 177 000 numbers took 6.7 ms with two BLAS threads on the loaded machine
and 0.23 ms with one, pyamg's set-up was 9 times slower with two, and
LAPACK's inverse of the 217 × 217 coarsest matrix took 136 ms a channel
with its threads (hence the numba Cholesky). The numba kernels run on one
thread each: with another process on the second core, ``parallel=True``
kernels made a V-cycle 5 times slower (220 against 46 ms: every kernel's
threads wait for the one that is descheduled), so the parallelism is per
channel, on the worker pool, where no thread waits for another until the
end.

The output
----------
The radiant exitance M is interpolated trilinearly from the voxels with
open faces to every scene-mesh vertex, and ``vertex_radiance`` is the
outgoing radiance towards the camera in the path tracer's unit (as for
``tet-diffusion``; :mod:`sss_core.shading.single_scattering`): diffusion's P1
radiance F_t(μ_o) (2A + 3μ_i) M / (4π η²) normalised to leave with M
((2 + 3μ_o)/4 · M/π index matched; the open face's φ_b = 2A M is the P1
fluence there), plus the single-scattering term along the straight ray to
the light (option ``single_scattering``). Before issue 23 it was M itself,
about π times the radiance. ``volume_radiance`` is the mean
radiance φ/(4π) on the occupied voxels (4π times it is the fluence), 0 outside.

References
----------
- H. W. Jensen, S. R. Marschner, M. Levoy, P. Hanrahan, "A practical model for
  subsurface light transport", SIGGRAPH 2001: the source at 1/σt', the
  partial-current boundary, A and F_dr.
- T. J. Farrell, M. S. Patterson, B. Wilson, "A diffusion theory model of
  spatially resolved, steady-state diffusion reflectance", Medical Physics
  19(4), 1992: the isotropic source at one transport mean free path.
- J. Wang, S. Zhao, X. Tong, S. Lin, Z. Lin, Y. Dong, B. Guo, H.-Y. Shum,
  "Modeling and rendering of heterogeneous translucent materials using the
  diffusion equation", ACM TOG 27(1), 2008: the diffusion equation on a
  regular grid (their polygrid) with this boundary.
- R. Eymard, T. Gallouët, R. Herbin, "Finite volume methods", Handbook of
  Numerical Analysis VII, 2000: two-point fluxes with harmonic means.
- Y. Notay, P. S. Vassilevski, "Recursive Krylov-based multigrid cycles",
  Numerical Linear Algebra with Applications 15, 2008: the K-cycle (see
  :mod:`plugins.voxel_diffusion.multigrid` for the multigrid's references).
"""

from plugins.voxel_diffusion.method import VoxelDiffusionMethod
from plugins.voxel_diffusion.options import VoxelDiffusionOptions

__all__ = ["VoxelDiffusionMethod", "VoxelDiffusionOptions"]
