r"""Tetrahedral diffusion: the diffusion equation solved with P1 finite elements on a tetrahedral mesh.

This is the comparison the shortest-path method is measured against: the
approach of Wang et al. 2010 and Arbree, Walter and Bala 2011, the diffusion
approximation of multiple scattering solved on a volumetric mesh of the
object, heterogeneous coefficients included.

The equation
------------
Per RGB channel, the fluence φ (W mm⁻²) inside the object V satisfies the
steady diffusion equation

.. math::

    -\nabla\cdot\big(D(x)\,\nabla\phi(x)\big) + \sigma_a(x)\,\phi(x) = 0 \quad\text{in } V,
    \qquad D = \frac{1}{3\sigma_t'}, \quad \sigma_t' = \sigma_a + \sigma_s',

with σs' and σa in mm⁻¹ taken per tetrahedron from the *same* per-voxel
material field as the voxel graph (trilinear, at the tetrahedron's centroid,
:func:`sss_core.shading.radiance.sample_at_points`), so layered and veined
materials work as they do for the graph.

The boundary term
-----------------
Light enters through the surface. With the outward normal n, the partial
currents in the diffusion approximation are
J⁺ = φ/4 − (D/2) ∂φ/∂n (leaving) and J⁻ = φ/4 + (D/2) ∂φ/∂n (entering). At a
boundary with internal diffuse Fresnel reflectance F_dr the entering current is
the reflected part of the leaving one plus the transmitted incident flux q:
J⁻ = F_dr J⁺ + q. That is the Robin (partial-current) condition

.. math::

    \phi + 2 A D\,\frac{\partial \phi}{\partial n} = \frac{4 q}{1 - F_{dr}}, \qquad
    A = \frac{1 + F_{dr}}{1 - F_{dr}},

the form used by Wang et al. 2010 and by Arbree et al. 2011.
``eta`` is the relative index of refraction; F_dr is Egan and Hilgeman's fit
(as in Jensen et al. 2001), and q = (1 − F_r(θ)) E with the exact unpolarized
Fresnel reflectance at the incident angle. **The default is index matched,
eta = 1: F_dr = 0, A = 1, q = E**, the same assumption as the voxel graph,
which has no Fresnel term either.

Weak form and discretization
----------------------------
Multiplying by a test function v, integrating by parts and substituting the
boundary condition for D ∂φ/∂n gives

.. math::

    \int_V D\,\nabla\phi\cdot\nabla v + \sigma_a \phi v \,dV
    + \frac{1}{2A}\int_{\partial V} \phi v \,dS
    = \frac{2}{1 + F_{dr}} \int_{\partial V} q\, v \,dS .

With linear (P1) hat functions on the tetrahedra this is the sparse,
symmetric positive definite system (K + M + B/(2A)) φ = f, assembled for all
elements at once with numpy (:mod:`plugins.tet_diffusion.fem`) and solved per
channel with SuperLU or with conjugate gradients preconditioned by pyamg's
smoothed-aggregation multigrid.

The source
----------
The incident light is the scene's reflective shadow map, the same one that
seeds the voxel graph. Every lit pixel is a ray that hit the surface at a
known point; it carries the power I·(2r/n)² for a directional light
(I·dω for a point light), which is E = I N·L times the footprint of the
pixel on the surface (:func:`sss_core.lighting.lit_samples.lit_samples`, which reads
r, n and dω from the map's own frame). Each hit is snapped to the nearest point of the
tetrahedral mesh's boundary and its power is shared among that triangle's
three vertices by barycentric weights, which is exactly the Galerkin load
∫ q v_i dS of a sum of point fluxes: no light is lost or invented.

The output
----------
The radiant exitance leaving the surface, per the same partial currents, is

.. math::

    M = (1 - F_{dr})\,J^+ = \frac{\phi/2 - q}{A} ,

with q the incident flux density at the boundary vertex (its load over a
third of the area of its triangles), clipped at 0. It is interpolated from the
tetrahedral boundary to every scene-mesh vertex (nearest point, barycentric),
and :attr:`MethodEstimate.vertex_radiance` is the outgoing radiance towards
the camera in the path tracer's unit (:mod:`sss_core.shading.single_scattering`):
diffusion's P1 radiance F_t(μ_o) (2A + 3μ_i) M / (4π η²) normalised to leave
with M ((2 + 3μ_o)/4 · M/π index matched), plus the single-scattering term
along the straight ray to the light (option ``single_scattering``). Before
issue 23 it was M itself, about π times the radiance. The mean radiance
φ/(4π) sampled at the occupied voxel centres is the volume field.

The mesh
--------
pytetwild (fTetWild, in a child process that dies with its parent) after a
pymeshlab decimation of the surface, kept in the project's cache
(:mod:`sss_core.cache`; see :mod:`plugins.tet_diffusion.mesher`).

Options
-------
:class:`~plugins.tet_diffusion.options.TetDiffusionOptions`, validated by
:func:`sss_core.plugins.validate_options`.

References
----------
- J. Wang, S. Zhao, X. Tong, S. Lin, Z. Lin, Y. Dong, B. Guo, H.-Y. Shum,
  "Modeling and rendering of heterogeneous translucent materials using the
  diffusion equation", ACM Transactions on Graphics 27(1), 2008; and
  Y. Wang, J. Wang, N. Holzschuch, K. Subr, J.-H. Yong, B. Guo,
  "Real-time rendering of heterogeneous translucent objects with arbitrary
  shapes", Computer Graphics Forum 29(2) (Eurographics 2010): the diffusion
  equation on a tetrahedral mesh of the object with this boundary condition.
- A. Arbree, B. Walter, K. Bala, "Heterogeneous subsurface scattering using
  the finite element method", IEEE Transactions on Visualization and
  Computer Graphics 17(7), 2011: P1 finite elements on tetrahedra.
- H. W. Jensen, S. R. Marschner, M. Levoy, P. Hanrahan, "A practical model for
  subsurface light transport", SIGGRAPH 2001: the partial-current boundary,
  A and F_dr.
- Y. Hu, T. Schneider, B. Wang, D. Zorin, D. Panozzo, "Fast Tetrahedral
  Meshing in the Wild", ACM Transactions on Graphics 39(4), 2020 (fTetWild).
"""

from plugins.tet_diffusion.method import TetDiffusionMethod
from plugins.tet_diffusion.options import TetDiffusionOptions

__all__ = ["TetDiffusionMethod", "TetDiffusionOptions"]
