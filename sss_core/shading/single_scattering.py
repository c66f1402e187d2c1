r"""One unit for every method, and the single-scattering term along the ray to the light.

Every physical comparison method (``dipole``, ``dijkstra-spreading``,
``voxel-diffusion``, ``tet-diffusion``) returns what the path-traced reference's
camera measures: the **outgoing radiance** L(x, ω_o) in W mm⁻² sr⁻¹ per unit
of the light's intensity unit, at the surface point x towards the camera.
The reference (:mod:`plugins.path_traced`) is Mitsuba's ``volpath`` with the
reduced coefficients σs', σt' = σa + σs' and an isotropic phase function
inside the mesh, and a ``null`` (index-matched, the default) or rough
dielectric boundary; each camera sample is the radiance along one ray. So a
method's value is L = L_d + L_ss: multiple scattering from diffusion, and
single scattering, which diffusion leaves out.

Multiple scattering: exitance to radiance
-----------------------------------------
A diffusion solve (or the dipole's profile) gives the radiant exitance M,
the net flux density J_n leaving the surface. Diffusion's radiance is the P1
field, L(ω) = (φ + 3 J·ω)/(4π), and at a surface with the partial-current
condition the fluence is φ = 2A J_n, A = (1 + F_dr)/(1 − F_dr)
(:func:`sss_core.medium.optics.boundary_coefficient_a`). Inside, towards the
boundary at the internal cosine μ_i, the radiance is therefore
M (2A + 3μ_i)/(4π), and crossing the boundary multiplies it by F_t(μ_o) and
divides it by η² (the n² law of radiance), with Snell's μ_i = sqrt(1 − (1 −
μ_o²)/η²):

.. math::

    L_d(\mu_o) = F_t(\mu_o; \eta)\,\frac{(2A + 3\mu_i)\,M}{4\pi\,\eta^2}
    \qquad(\eta = 1:\; L_d = \frac{M}{\pi}\cdot\frac{2 + 3\mu_o}{4})

(:func:`exit_radiance`). Index matched, its cosine-weighted integral over the
hemisphere is exactly M (2π ∫(2 + 3μ)μ dμ/(4π) = 1); with a dielectric, the
étendue μ_o dω_o = η² μ_i dω_i makes it ∫ F_t (2A + 3μ_i) μ_i dω_i / (4π),
which is 1.03-1.07 M for η from 1.05 to 2 (F_dr is a fit, and the boundary
condition holds on average only), so it is divided by that integral
(:func:`exit_normalisation`) and the flux leaving is M exactly. This is not
fitted: it is what the diffusion methods' own φ and M say the radiance is.
Where the light has diffused from deep inside (back-lit, or far from
the lit area) this is Chandrasekhar's exact law of darkening H(μ_o)/H(1)
for conservative isotropic scattering within 0.06 at every angle; on a face
lit directly the low orders of scattering leave flatter, and P1 is about
13 % too bright along the normal (diffusion's own error there).
Lambert's M/π (Jensen et al. 2001, whose S_d is F_t R_d F_t/π) is its
average: for η = 1 it is 1.25 M/π looking straight at the surface, M/π at
μ_o = 2/3 and 0.5 M/π at grazing. The voxel and tetrahedral diffusions
returned M itself before (about π, not 1, times the radiance).

Single scattering
-----------------
Jensen et al. (2001, eq. 3-5) with the refracted-ray approximation: light
that scatters once, at distance s along the refracted camera ray x_o − s ω'_o
into the medium,

.. math::

    L_{ss}(x_o, \omega_o) = F_t(\mu_o)\,F_t(\mu_l)\,\frac{1}{4\pi}
    \int_0^{s_{exit}} \sigma_s'(x_s)\, e^{-\tau_o(s)}\, e^{-\tau_l(x_s)}\, E_l(x_s)\, ds

with the isotropic phase 1/(4π) of the reference's medium, τ_o(s) the
optical depth of the camera ray from x_o to x_s, τ_l(x_s) that of the
**straight ray from x_s to the light** through every part of the object it
crosses (σt' along it, the air between parts costing nothing), E_l the
light's irradiance normal to its beam (I, or I/r² for a point light at
distance r) and s_exit where the camera ray leaves the object. With a
dielectric, ω'_o is the refracted camera direction, and the light's last
inside segment (from the surface it enters through, cosine μ_l to its
normal) is counted at Jensen's refracted length s μ_l / sqrt(1 − (1 − μ_l²)/η²).

The ray to the light is cast against the mesh (Open3D's ``list_intersections``:
every crossing, entries and exits told apart by the face normal), not read
from the shortest-path solve: the solve's D is the best path to the
*nearest* lit voxel with κ = σtr (by default), whereas light that scatters
once came straight along the light's direction with σt'; on a half-space lit
at cosine μ_l the two differ by σt' z (1/μ_l − 1) at depth z. Along the
segments the coefficients are the voxels' (nearest occupied voxel), so a
heterogeneous material is followed; a homogeneous one uses its three values.

The integral is taken on nodes s_k = u_k/σt'(x_o) (u from 0 to 30 optical
depths, denser near the surface) with the exponent τ_o + τ_l linear between
nodes, so it is exact for a homogeneous slab lit by a directional light,
whose closed form (:func:`slab_single_scattering`) is

.. math::

    L_{ss} = \frac{\alpha' I}{4\pi}\,\frac{\mu_l}{\mu_l + \mu_o}
    \Big(1 - e^{-\sigma_t' T (1/\mu_o + 1/\mu_l)}\Big)

(index matched, thickness T; α' I/(8π) for a half-space seen and lit along
its normal). Where the albedo is high (marble) single scattering is a few
per cent of the light; where it is low (ketchup, skin1's blue) it is much of it.

References: H. W. Jensen, S. R. Marschner, M. Levoy, P. Hanrahan, "A
practical model for subsurface light transport", SIGGRAPH 2001 (eq. 3-5);
A. Ishimaru, "Wave propagation and scattering in random media", 1978 (the
P1 radiance and the partial-current boundary).
"""

from __future__ import annotations

import functools
from typing import TYPE_CHECKING

import numba
import numpy as np
from numpy.typing import NDArray

from sss_core.medium.optics import boundary_coefficient_a, check_eta, fresnel_transmittance

if TYPE_CHECKING:
    from sss_core.geometry.camera import Camera
    from sss_core.geometry.mesh import Mesh
    from sss_core.geometry.voxelize import VoxelGrid
    from sss_core.lighting.light import Light
    from sss_core.result import SceneResult

#: Optical depths (in σt' of the surface point) of the camera ray's nodes: the integral's quadrature.
DEPTH_NODES: NDArray[np.float64] = np.array(
    [0.0, 0.05, 0.12, 0.22, 0.35, 0.52, 0.75, 1.05, 1.45, 2.0, 2.8, 3.9, 5.5, 8.0, 12.0, 18.0, 30.0])

#: How a method's ``info`` states its unit (every physical method returns this).
RADIANCE_UNIT = ("outgoing radiance towards the camera, the path tracer's unit (W mm^-2 sr^-1 per unit intensity): "
                 "multiple scattering F_t (2A + 3 mu_i) M / (4 pi eta^2) plus single scattering")


def view_cosines(mesh: Mesh, camera: Camera) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Unit vectors from each vertex to the camera ``(n, 3)`` and their cosine to the vertex normal ``(n,)``.

    Examples
    --------
    >>> from sss_core.geometry.camera import Camera
    >>> from sss_core.geometry.models import load_sphere
    >>> from sss_core.shading.single_scattering import view_cosines
    >>> _, cosine = view_cosines(load_sphere(radius=1.0), Camera(position=(0.0, 0.0, 100.0)))
    >>> round(float(cosine.max()), 2), bool(cosine.min() < 0)
    (1.0, True)
    """
    to_eye = np.asarray(camera.position, dtype=np.float64) - mesh.vertices
    to_eye /= np.maximum(np.linalg.norm(to_eye, axis=1, keepdims=True), 1e-12)
    return to_eye, np.einsum("ij,ij->i", mesh.vertex_normals(), to_eye)


def _exit_shape(mu_o: NDArray[np.float64], eta: float) -> NDArray[np.float64]:
    """F_t(μ_o) (2A + 3μ_i) / (4π η²): the P1 radiance leaving at μ_o per unit M, before normalisation."""
    mu_i = np.sqrt(np.maximum(0.0, 1.0 - (1.0 - mu_o**2) / eta**2))
    transmitted = 1.0 if eta == 1.0 else fresnel_transmittance(mu_o, eta)  # index matched: 1 even at grazing
    return np.asarray(transmitted * (2.0 * boundary_coefficient_a(eta) + 3.0 * mu_i) / (4.0 * np.pi * eta**2),
                      dtype=np.float64)


@functools.lru_cache(maxsize=64)
def exit_normalisation(eta: float) -> float:
    """2π ∫₀¹ L(μ_o) μ_o dμ_o per unit M of the unnormalised P1 exit radiance: 1 index matched.

    With a dielectric it is 1.03-1.07 for η from 1.05 to 2 (F_dr is a fit, and the P1 boundary condition
    holds only on average); :func:`exit_radiance` divides by it, so that the flux leaving is M exactly.

    Examples
    --------
    >>> from sss_core.shading.single_scattering import exit_normalisation
    >>> exit_normalisation(1.0), round(exit_normalisation(1.3), 2)
    (1.0, 1.07)
    """
    eta = check_eta(eta)
    if eta == 1.0:
        return 1.0  # 2π ∫ (2 + 3μ) μ dμ / (4π) = 1 exactly
    mu = (np.arange(4096) + 0.5) / 4096  # midpoint rule: the integrand is smooth up to the critical angle's kink
    return float(2.0 * np.pi * np.mean(_exit_shape(mu, eta) * mu))


def exit_radiance(exitance: NDArray[np.floating], cos_out: NDArray[np.floating] | float, *,
                  eta: float) -> NDArray[np.float64]:
    """Outgoing radiance of multiple scattering from the exitance M ``(n, C)``: F_t (2A + 3μ_i) M / (4π η²).

    ``cos_out`` ``(n,)`` is μ_o, the cosine between the normal and the
    direction to the camera; values below 0 (the vertex faces away) are taken
    as grazing (0), where the radiance is F_t(0) = 0 through a dielectric and
    M/(2π) index matched. The result is divided by
    :func:`exit_normalisation` (1 index matched), so that its flux over the
    hemisphere is M. See the module documentation for the derivation.

    Examples
    --------
    >>> import numpy as np
    >>> from sss_core.shading.single_scattering import exit_radiance
    >>> radiance = exit_radiance(np.array([[np.pi]]), np.array([1.0]), eta=1.0)  # M = π seen along the normal
    >>> float(radiance[0, 0])  # (2 + 3)/4
    1.25
    """
    eta = check_eta(eta)
    exitance = np.asarray(exitance, dtype=np.float64)
    mu_o = np.clip(np.asarray(cos_out, dtype=np.float64), 0.0, 1.0)
    factor = _exit_shape(mu_o, eta) / exit_normalisation(eta)
    return np.asarray(exitance * np.reshape(factor, np.shape(factor) + (1,) * (exitance.ndim - np.ndim(factor))),
                      dtype=np.float64)


def slab_single_scattering(albedo: NDArray[np.floating] | float, *,
                           optical_thickness: NDArray[np.floating] | float = np.inf,
                           cos_light: float = 1.0, cos_view: float = 1.0) -> NDArray[np.float64]:
    """The closed-form single-scattering radiance of a homogeneous slab per unit irradiance, index matched.

    α'/(4π) · μ_l/(μ_l + μ_o) · (1 − exp(−τ_T (1/μ_o + 1/μ_l))), lit by a
    directional light at cosine μ_l and seen at μ_o on the same side, with an
    isotropic phase function; τ_T = σt' T is the optical thickness (∞: a half-space).

    Examples
    --------
    >>> import numpy as np
    >>> from sss_core.shading.single_scattering import slab_single_scattering
    >>> bool(np.isclose(slab_single_scattering(1.0), 1 / (8 * np.pi)))
    True
    """
    albedo = np.asarray(albedo, dtype=np.float64)
    depth = 1.0 / cos_view + 1.0 / cos_light
    kept = 1.0 - np.exp(-np.asarray(optical_thickness, dtype=np.float64) * depth)  # exp(−∞) = 0: a half-space
    return np.asarray(albedo / (4.0 * np.pi) * cos_light / (cos_light + cos_view) * kept, dtype=np.float64)


def _refract_inwards(to_eye: NDArray[np.float64], normals: NDArray[np.float64], eta: float) -> NDArray[np.float64]:
    """The direction into the medium of the camera ray refracted at each vertex (−to_eye index matched)."""
    if eta == 1.0:
        return -to_eye
    cos_o = np.clip(np.einsum("ij,ij->i", normals, to_eye), 0.0, 1.0)[:, None]
    cos_t = np.sqrt(np.maximum(0.0, 1.0 - (1.0 - cos_o**2) / eta**2))
    direction = -to_eye / eta + (cos_o / eta - cos_t) * normals
    return np.asarray(direction / np.maximum(np.linalg.norm(direction, axis=1, keepdims=True), 1e-12))


def _crossings(mesh: Mesh, scene: object, origins: NDArray[np.float64], directions: NDArray[np.float64]
               ) -> tuple[NDArray[np.int64], NDArray[np.float64], NDArray[np.float64]]:
    """Every crossing of each ray with the mesh: ray splits, distance, and the cosine of the ray with the face normal.

    ``scene`` is the mesh's Open3D ``RaycastingScene``.
    """
    from sss_core.geometry.voxelize import o3d_tensor

    rays = np.concatenate([origins, directions], axis=1).astype(np.float32)
    hits = scene.list_intersections(o3d_tensor(rays))  # type: ignore[attr-defined]
    splits = hits["ray_splits"].numpy().astype(np.int64)
    t_hit = hits["t_hit"].numpy().astype(np.float64)
    ray_ids = hits["ray_ids"].numpy().astype(np.int64)
    faces = hits["primitive_ids"].numpy().astype(np.int64)
    cosine = np.einsum("ij,ij->i", mesh.face_normals()[faces], directions[ray_ids])
    order = np.lexsort((t_hit, ray_ids))  # by ray, then along it
    return splits, t_hit[order], cosine[order]


@numba.njit(cache=True)
def _inside_segments(splits: NDArray[np.int64], t_hit: NDArray[np.float64], cosine: NDArray[np.float64],
                     start: float) -> tuple[NDArray[np.int64], NDArray[np.float64], NDArray[np.float64],
                                            NDArray[np.float64]]:
    """The parts of each ray inside the object, from its start (taken as inside) on.

    A crossing whose face normal points along the ray is an exit, against it an
    entry; repeated crossings (a ray through an edge or a vertex) are
    skipped, so the count stays right. Returns per segment its ray, start
    and end distance, and per ray the cosine of the ray with the face it
    last leaves through: where light coming back along it enters (1 if none).
    """
    n_rays = len(splits) - 1
    rays = np.empty(len(t_hit) + n_rays, np.int64)
    lows = np.empty(len(t_hit) + n_rays)
    highs = np.empty(len(t_hit) + n_rays)
    last_exit_cos = np.ones(n_rays)
    count = 0
    for ray in range(n_rays):
        inside = True
        low = start
        for k in range(splits[ray], splits[ray + 1]):
            if t_hit[k] <= start:
                continue
            if cosine[k] > 0.0 and inside:
                rays[count] = ray
                lows[count] = low
                highs[count] = t_hit[k]
                count += 1
                inside = False
                last_exit_cos[ray] = cosine[k]
            elif cosine[k] < 0.0 and not inside:
                low = t_hit[k]
                inside = True
        if inside:  # never left: the mesh is open or the ray grazed it; the light is blocked
            rays[count] = ray
            lows[count] = low
            highs[count] = np.inf
            count += 1
    return rays[:count], lows[:count], highs[:count], last_exit_cos


@numba.njit(cache=True)
def _segment_depth(rays: NDArray[np.int64], lows: NDArray[np.float64], highs: NDArray[np.float64],
                   origins: NDArray[np.float64], directions: NDArray[np.float64], extinction: NDArray[np.float64],
                   channel_of_ray: NDArray[np.int64], grid_origin: NDArray[np.float64], voxel_size: float,
                   tau_max: float, n_rays: int) -> NDArray[np.float64]:
    """∫ σt' ds over each ray's inside segments, σt' of the nearest voxel in a filled ``(nx, ny, nz, C)`` field."""
    depth = np.zeros(n_rays)
    shape = extinction.shape
    step = 0.5 * voxel_size
    for k in range(len(rays)):
        ray = rays[k]
        channel = channel_of_ray[ray]
        if depth[ray] > tau_max:
            continue
        high = highs[k]
        if not np.isfinite(high):
            depth[ray] = np.inf
            continue
        length = high - lows[k]
        n_steps = max(1, int(np.ceil(length / step)))
        ds = length / n_steps
        for j in range(n_steps):
            t = lows[k] + (j + 0.5) * ds
            index = np.empty(3, np.int64)
            for axis in range(3):
                value = int(np.floor((origins[ray, axis] + t * directions[ray, axis] - grid_origin[axis])
                                     / voxel_size + 0.5))
                index[axis] = min(max(value, 0), shape[axis] - 1)
            depth[ray] += extinction[index[0], index[1], index[2], channel] * ds
            if depth[ray] > tau_max:
                break
    return depth


def _filled(values: NDArray[np.float64], occupancy: NDArray[np.bool_]) -> NDArray[np.float64]:
    """Each empty voxel takes its nearest occupied voxel's value (as the path tracer's grid medium does)."""
    from scipy import ndimage

    _, nearest = ndimage.distance_transform_edt(~occupancy, return_indices=True)
    return np.ascontiguousarray(values[nearest[0], nearest[1], nearest[2]])


def single_scattering(
    mesh: Mesh,
    camera: Camera,
    light: Light,
    *,
    sigma_s_prime: NDArray[np.floating],
    sigma_a: NDArray[np.floating],
    grid: VoxelGrid | None = None,
    eta: float = 1.0,
) -> NDArray[np.float64]:
    """Single-scattering radiance towards the camera at every vertex, ``(n, 3)`` (see the module documentation).

    Parameters
    ----------
    mesh : Mesh
        The closed, outward-oriented scene mesh, mm.
    camera : Camera
        The viewer; a vertex facing away from it gets 0.
    light : Light
        A directional or point light outside the object; its RGB intensity scales the result.
    sigma_s_prime, sigma_a : numpy.ndarray
        ``(3,)`` for a homogeneous medium, or ``(nx, ny, nz, 3)`` per voxel of ``grid``.
    grid : VoxelGrid, optional
        The voxels of per-voxel coefficients.
    eta : float, default: 1.0
        Relative index of refraction of the boundary (1: index matched).

    Examples
    --------
    >>> import numpy as np
    >>> from sss_core.geometry.camera import Camera
    >>> from sss_core.geometry.models import load_slab
    >>> from sss_core.lighting.light import Light
    >>> from sss_core.shading.single_scattering import single_scattering
    >>> slab = load_slab(width=40.0, thickness=10.0, divisions=8)  # lit and seen from +z
    >>> top = int(np.argmin(np.linalg.norm(slab.vertices - [0.0, 0.0, 5.0], axis=1)))
    >>> value = single_scattering(slab, Camera(position=(0.0, 0.0, 1e4)), Light(direction=(0.0, 0.0, 1.0)),
    ...                           sigma_s_prime=np.array([1.0, 1.0, 1.0]), sigma_a=np.zeros(3))
    >>> round(float(value[top, 0] * 8 * np.pi), 3)  # alpha' I / (8 pi) for a half-space
    1.0
    """
    eta = check_eta(eta)
    sigma_s_prime = np.asarray(sigma_s_prime, dtype=np.float64)
    sigma_a = np.asarray(sigma_a, dtype=np.float64)
    homogeneous = sigma_s_prime.ndim == 1
    n_vertices = len(mesh.vertices)
    result = np.zeros((n_vertices, 3))
    to_eye, cos_out = view_cosines(mesh, camera)
    seen = np.flatnonzero(cos_out > 1e-6)
    if len(seen) == 0:
        return result
    normals = mesh.vertex_normals()[seen]
    inward = _refract_inwards(to_eye[seen], normals, eta)
    nudge = 1e-5 * max(float(np.ptp(mesh.vertices, axis=0).max()), 1.0)
    surface = mesh.vertices[seen] + nudge * inward

    if homogeneous:
        extinction_here = np.broadcast_to(sigma_s_prime + sigma_a, (len(seen), 3))
        filled_t = filled_s = None
    else:
        if grid is None:
            raise ValueError("single_scattering needs the grid of per-voxel coefficients")
        filled_t = _filled(sigma_s_prime + sigma_a, grid.occupancy)
        filled_s = _filled(sigma_s_prime, grid.occupancy)
        extinction_here = _nearest_voxel(filled_t, grid, surface)
    from sss_core.geometry.voxelize import _raycasting_scene

    tracer = _raycasting_scene(mesh)
    # Where the camera ray leaves the object: no scattering beyond it.
    splits, t_hit, cosine = _crossings(mesh, tracer, surface, inward)
    rays, lows, highs, _ = _inside_segments(splits, t_hit, cosine, 0.0)
    first = np.full(len(seen), np.inf)
    np.minimum.at(first, rays, highs)  # the end of each ray's first inside segment

    n_nodes = len(DEPTH_NODES)
    # Nodes per vertex and channel along the camera ray, cut where the ray leaves.
    with np.errstate(divide="ignore"):
        distance = np.minimum(DEPTH_NODES[None, None, :] / np.maximum(extinction_here, 1e-12)[:, :, None],
                              first[:, None, None])  # (v, C, K)
    points = surface[:, None, None, :] + distance[..., None] * inward[:, None, None, :]
    flat_points = points.reshape(-1, 3)
    if light.kind == "directional":
        towards = np.broadcast_to(np.asarray(light.unit_direction, dtype=np.float64), flat_points.shape)
        irradiance = np.ones(len(flat_points))
    else:
        offset = np.asarray(light.position, dtype=np.float64) - flat_points
        r = np.maximum(np.linalg.norm(offset, axis=1), 1e-9)
        towards = offset / r[:, None]
        irradiance = 1.0 / r**2
    towards = np.ascontiguousarray(towards)
    splits, t_hit, cosine = _crossings(mesh, tracer, flat_points, towards)
    rays, lows, highs, entry_cos = _inside_segments(splits, t_hit, cosine, 0.0)
    transmitted = np.ones(len(flat_points))
    if eta != 1.0:
        # Jensen's refracted length for the last segment and F_t where the light enters.
        refracted = entry_cos / np.sqrt(np.maximum(1e-12, 1.0 - (1.0 - entry_cos**2) / eta**2))
        stretch = np.ones(len(rays))
        if len(rays):
            ends = np.r_[rays[1:] != rays[:-1], True]  # each ray's last segment, the one the light enters by
            stretch[ends] = refracted[rays[ends]]
        highs = np.where(np.isfinite(highs), lows + (highs - lows) * stretch, highs)
        transmitted = fresnel_transmittance(entry_cos, eta)
    channel_of_ray = np.broadcast_to(np.arange(3)[None, :, None], (len(seen), 3, n_nodes)).reshape(-1)
    if homogeneous:
        length = np.zeros(len(flat_points))
        np.add.at(length, rays, highs - lows)
        light_depth = length * (sigma_s_prime + sigma_a)[channel_of_ray]
        scattering = np.broadcast_to(sigma_s_prime[None, :, None], (len(seen), 3, n_nodes))
        extinction_nodes = np.broadcast_to((sigma_s_prime + sigma_a)[None, :, None], (len(seen), 3, n_nodes))
    else:
        assert grid is not None and filled_t is not None and filled_s is not None
        light_depth = _segment_depth(rays, lows, highs, flat_points, towards, filled_t,
                                     np.ascontiguousarray(channel_of_ray, dtype=np.int64),
                                     np.asarray(grid.origin, dtype=np.float64), float(grid.voxel_size), 60.0,
                                     len(flat_points))
        flat_channels = np.broadcast_to(np.arange(3)[None, :, None], (len(seen), 3, n_nodes))
        scattering = _nearest_voxel(filled_s, grid, flat_points).reshape(len(seen), 3, n_nodes, 3)
        scattering = np.take_along_axis(scattering, flat_channels[..., None], axis=3)[..., 0]
        extinction_nodes = _nearest_voxel(filled_t, grid, flat_points).reshape(len(seen), 3, n_nodes, 3)
        extinction_nodes = np.take_along_axis(extinction_nodes, flat_channels[..., None], axis=3)[..., 0]
    light_depth = light_depth.reshape(len(seen), 3, n_nodes)
    weight = (irradiance * transmitted).reshape(len(seen), 3, n_nodes) * scattering
    # The camera ray's own optical depth: the trapezoid over the nodes (exact when σt' is constant).
    ds = np.diff(distance, axis=2)
    camera_depth = np.concatenate([np.zeros((len(seen), 3, 1)),
                                   np.cumsum(0.5 * (extinction_nodes[..., 1:] + extinction_nodes[..., :-1]) * ds,
                                             axis=2)], axis=2)
    with np.errstate(invalid="ignore", over="ignore"):
        exponent = camera_depth + light_depth
        e = np.exp(-exponent)
        rise = exponent[..., 1:] - exponent[..., :-1]
        # ∫ exp(−g) over an interval where g is linear: Δs (e^{−g0} − e^{−g1}) / (g1 − g0), Δs e^{−g0} when flat.
        flat = np.abs(rise) < 1e-9
        interval = np.where(flat, e[..., :-1], (e[..., :-1] - e[..., 1:]) / np.where(flat, 1.0, rise)) * ds
        interval = np.where(np.isfinite(interval), interval, 0.0)
    total = np.sum(0.5 * (weight[..., 1:] + weight[..., :-1]) * interval, axis=2)
    fresnel_out = 1.0 if eta == 1.0 else fresnel_transmittance(cos_out[seen], eta)[:, None]
    result[seen] = total * fresnel_out / (4.0 * np.pi) * np.asarray(light.rgb_intensity, dtype=np.float64)
    return result


def _nearest_voxel(field: NDArray[np.float64], grid: VoxelGrid, points: NDArray[np.float64]) -> NDArray[np.float64]:
    """The value of a filled ``(nx, ny, nz, C)`` field in the voxel holding each point ``(k, C)``."""
    index = np.rint((points - np.asarray(grid.origin, dtype=np.float64)) / grid.voxel_size).astype(np.int64)
    index = np.clip(index, 0, np.asarray(grid.shape) - 1)
    return np.asarray(field[index[:, 0], index[:, 1], index[:, 2]], dtype=np.float64)


def method_radiance(
    scene: SceneResult,
    camera: Camera | None,
    exitance: NDArray[np.floating],
    *,
    eta: float,
    coefficients: tuple[NDArray[np.floating], NDArray[np.floating]] | None = None,
    with_single_scattering: bool = True,
) -> tuple[NDArray[np.float64], dict[str, object]]:
    """A method's vertex radiance in the path tracer's unit: :func:`exit_radiance` of M plus :func:`single_scattering`.

    Parameters
    ----------
    scene : SceneResult
        Its mesh, light and (unless ``coefficients`` are given) material.
    camera : Camera, optional
        The viewer; default :func:`sss_core.geometry.camera.default_camera` of the mesh.
    exitance : numpy.ndarray
        ``(n, 3)`` the method's radiant exitance M of multiple scattering per vertex.
    eta : float
        The boundary's relative index (1: index matched).
    coefficients : tuple of numpy.ndarray, optional
        ``(3,)`` σs' and σa the method assumes (the dipole's, say); default the scene's material.
    with_single_scattering : bool, default: True

    Returns
    -------
    radiance : numpy.ndarray
        ``(n, 3)``.
    info : dict
        What the method's ``info`` should say about its unit and single scattering.
    """
    from sss_core.geometry.camera import default_camera

    camera = camera if camera is not None else default_camera(scene.mesh)
    _, cos_out = view_cosines(scene.mesh, camera)
    diffuse = exit_radiance(exitance, cos_out, eta=eta)
    info: dict[str, object] = {"vertex_radiance": RADIANCE_UNIT if with_single_scattering else
                               RADIANCE_UNIT.replace(" plus single scattering", " (single scattering left out)")}
    if not with_single_scattering:
        return diffuse, info
    if coefficients is not None:
        scattering, absorption = (np.asarray(c, dtype=np.float64) for c in coefficients)
        grid = None
    elif scene.material.values is not None:
        scattering, absorption = scene.material.values
        grid = None
    else:
        scattering, absorption, grid = scene.material.sigma_s_prime, scene.material.sigma_a, scene.grid
    single = single_scattering(scene.mesh, camera, scene.settings.light, sigma_s_prime=scattering,
                               sigma_a=absorption, grid=grid, eta=eta)
    total = diffuse + single
    seen = cos_out > 0
    summed = total[seen].sum(axis=0)
    info["single_scattering_share"] = np.divide(single[seen].sum(axis=0), summed, out=np.zeros(3),
                                                where=summed > 0).round(4).tolist()
    return total, info
