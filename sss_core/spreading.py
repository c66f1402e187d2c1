"""The ``spreading`` radiance model: the best path's tree, with diffusion's level, depth law and lateral sum.

The ``paper`` model gives a voxel L(v) = I·exp(−D(v)) = E_s·exp(−τ(s → v)),
the light of its best seed s attenuated along one path. Against the
path-traced reference (issue 10) that is 5–17× too bright, and too flat:
the lit surface leaves with its irradiance E instead of a diffuse exitance,
a path's light never spreads out, and the light of the many seeds around the
best one is never added. ``spreading`` keeps the same graph, the same solve
and the same shortest-path tree (so the light-path view shows the same path,
the one of largest contribution) and replaces what is made of it by factors
from diffusion theory:

    L(v) = (F_t · R_d / π) · E_s · [ w · G(t; s0, sb) · S(t, p) + (1 − w) · F(t; s0, sb) ]     (1)

with s the root of v's path in the tree, t the path's optical length in units
of σtr, w ∈ [0, 1] the cosine between the straight line from s to v and the
light's direction of travel at s (clipped at 0), and the rest as follows: a
path that runs into the object along the light reads as a slab, (b) and (c);
one that runs beside the lit surface, into its shadow, as (d).

**(a) Level at the lit surface.** A surface lit over a broad area with
irradiance E lets F_t(η) of it in, and diffusion sends back the total
diffuse reflectance R_d of it (Jensen, Marschner, Levoy and Hanrahan 2001,
eq. 14). Spread over the hemisphere as a diffuse exitance, the radiance is

    L_lit = F_t · R_d · E / π,   R_d = (α'/2) (e^(−s0) + e^(−s0 − 2sb)),

with α' = σs'/σt', s0 = σtr z_r = sqrt(3(1 − α')) the optical depth of the
dipole's real source z_r = 1/σt', and sb = σtr z_b, z_b = 2AD = 2A/(3σt')
the extrapolated-boundary distance (A from :func:`sss_core.optics.boundary_coefficient_a`),
so 2sb = (4/3) A s0: exactly Jensen's closed form. F_t is taken at normal
incidence (within 2 % of the angle's own value below 60° for η ≤ 1.5; the seed's
E already carries the cosine).

**(b) Depth law: the slab.** A path of optical length t from a lit point to
a voxel is read as a slab of that thickness: the light that reaches a surface
voxel there is what diffusion transmits through a slab lit on its other face.
Between the extrapolated boundaries −z_b and d + z_b, with the source at z_r,
the 1-D diffusion Green's function gives the transmitted and (thick slab)
reflected flux per unit incident flux

    T(d) = α' sinh(s0 + sb) cosh(sb) / sinh(σtr d + 2sb),
    R_d  = α' cosh(sb) e^(−s0 − sb)

(the same R_d as above: the dipole is this Green's function's image pair).
So relative to the lit face the light at optical depth t = σtr d is

    G(t) = T / R_d = sinh(s0 + sb) e^(s0 + sb) / sinh(t + 2sb)  → (e^(2(s0+sb)) − 1) e^(−2sb) e^(−t),

capped at 1, and 1 at the lit point itself (t = 0, where a "slab" thinner than
the source depth means nothing; g(0) ≈ (s0 + sb)/(2sb) is below 1). A seed
voxel keeps at least its own lit-face level: on a curved lit surface a dim
seed is often reached more cheaply from a brighter neighbour, whose path the
paper model takes, but its own face still shows its own light.
Far from the lit face the light falls as e^(−t) like the paper's, but with a
prefactor of about 2(s0 + sb) (≈ 0.3 for marble, η = 1.3): the light that
diffuses through an object is much dimmer than what the lit face shows,
which is the paper model's missing contrast. In ``transport`` mode t is the
path part of D (κ = σtr); in ``extinction`` mode it is rescaled by σtr/σt'
at the seed, so this model always decays at diffusion's rate.

**(c) Lateral spreading and the sum over seeds.** A lit patch is a sum of
point sources, each falling as e^(−σtr r)/r (Farrell, Patterson and Wilson
1992). Summed over a lit disc of optical radius p centred on the foot of a
path of optical length t,

    ∫₀^p e^(−√(t² + q²)) / √(t² + q²) 2πq dq = 2π (e^(−t) − e^(−√(t² + p²))),

that is the infinite plane's 2π e^(−t) times

    S(t, p) = 1 − exp(−(√(t² + p²) − t))  ≈ p² / (2t) for t ≫ p,

so a broad lit patch keeps the slab's law (S → 1) and a small one falls off
like one point source, 1/t, once the path is longer than the patch is wide.
p is the patch's optical radius σtr·sqrt(A_lit/π), A_lit the lit area the
light sees (the shadow map's lit footprint: the object's silhouette for a
directional light). This is the sum of many seeds' light in closed form; it
assumes the lit area around a path's foot is a disc facing the path, which is
exact for the lit slab and the lit half-space and an approximation elsewhere
(one lit area for the whole object; a back-lit thin part sees the same p as
a thick one).

**(d) Beside the lit surface.** A surface voxel in the shadow, t from the
edge of the lit region, gets what the dipole's profile R_d(r) (Jensen et al.,
eq. 4) brings from a lit half-plane. For σtr r ≫ 1 each of the dipole's
sources, at optical depth s_r = s0 (real) and s_v = s0 + 2sb (virtual),
contributes α'/(4π) s_z σtr² e^(−σtr d)/(σtr d)² with d ≈ r + z²/(2r); the
integral across the half-plane (Laplace's method along the edge, then out
from it) gives, relative to the lit face's R_d,

    F(t) = [s_r e^(−s_r²/2t) + s_v e^(−s_v²/2t)] e^(s0) / (√(2π) (1 + e^(−2sb))) · e^(−t) t^(−3/2) / (1 + 1/(t + 1/3)),

capped at 1; the last factor is the next order, fitted to the quadrature
(the tests check F against the dipole profile integrated over the half-plane,
within 5 % for t from 1 to 8, marble and skin1). It falls much faster than the
slab's e^(−t): light that runs just under a surface leaks out of it.

Measured against the path-traced reference (the README's table), the paper
model's darkest fifth of the surface is 3.2–3.9 stops too bright; (a) sets the
overall level right (best scale near 1 instead of 0.1–0.3), and (b)–(d) bring
that fifth to 1.2–2.1 stops and the contrast from ~3 to 5–6 stops (reference
7.5–8). Where the real light adds up along several different routes
(concave shapes lit from several sides) a single tree still misses it.

A channel without absorption (σtr = 0) loses no light on the way: there G
and S are 1, as in the paper model, and only the level (a) applies.

References: H. W. Jensen, S. R. Marschner, M. Levoy, P. Hanrahan, "A
practical model for subsurface light transport", SIGGRAPH 2001; T. J.
Farrell, M. S. Patterson, B. Wilson, "A diffusion theory model of spatially
resolved, steady-state diffuse reflectance", Med. Phys. 19 (1992).
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from numpy.typing import NDArray

from sss_core.errors import SSSInputError
from sss_core.light import Light, ShadowMap
from sss_core.material import CoefficientMode, MaterialField
from sss_core.optics import (
    boundary_coefficient_a,
    fresnel_transmittance,
    total_diffuse_reflectance,
    transport_coefficient,
)
from sss_core.paths import OpticalPaths
from sss_core.recycle import Recycler
from sss_core.spreading_kernels import path_roots, spreading_kernel, surface_shell_kernel

RadianceModel = Literal["paper", "spreading"]

#: The radiance models, the default first.
RADIANCE_MODELS: tuple[RadianceModel, ...] = ("paper", "spreading")


def check_radiance_model(value: object) -> RadianceModel:
    """``value`` as a radiance model name, refused with one sentence otherwise.

    Examples
    --------
    >>> from sss_core.spreading import check_radiance_model
    >>> check_radiance_model("spreading")
    'spreading'
    """
    if not isinstance(value, str) or value not in RADIANCE_MODELS:
        raise SSSInputError(f"Unknown radiance model {value!r}; use one of {', '.join(RADIANCE_MODELS)}.")
    return value  # one of RADIANCE_MODELS, checked above


def lit_face_level(sigma_s_prime: NDArray[np.floating], sigma_a: NDArray[np.floating], *, eta: float
                   ) -> NDArray[np.float64]:
    """F_t · R_d / π: the radiance of a broadly lit face per unit irradiance (part (a) of the module doc).

    Examples
    --------
    >>> import numpy as np
    >>> from sss_core.spreading import lit_face_level
    >>> level = lit_face_level(np.array([2.19]), np.array([0.0021]), eta=1.0)  # index matched: F_t = 1
    >>> round(float(level[0] * np.pi), 4)  # Jensen's R_d for marble red, A = 1
    0.9142
    """
    _, _, albedo = _optical_constants(sigma_s_prime, sigma_a, eta=eta)
    reflectance = total_diffuse_reflectance(albedo, A=boundary_coefficient_a(eta))
    return np.asarray(float(fresnel_transmittance(1.0, eta)) * reflectance / np.pi, dtype=np.float64)


def slab_factor(t: NDArray[np.floating] | float, s0: NDArray[np.floating] | float,
                sb: NDArray[np.floating] | float) -> NDArray[np.float64]:
    """G(t) = T(t) / R_d, capped at 1: light at optical depth t relative to the lit face (part (b)).

    Examples
    --------
    >>> import numpy as np
    >>> from sss_core.spreading import slab_factor
    >>> s0, sb = 0.05, 0.1
    >>> deep = slab_factor(np.array([10.0, 11.0]), s0, sb)
    >>> bool(np.isclose(deep[1] / deep[0], np.exp(-1.0)))  # e^(−t) far from the lit face
    True
    >>> bool(np.isclose(deep[0], np.expm1(2 * (s0 + sb)) * np.exp(-2 * sb - 10.0), rtol=1e-6))
    True
    >>> float(slab_factor(0.0, s0, sb))  # the lit point itself
    1.0
    """
    return np.exp(-_slab_log_loss(np.asarray(t, dtype=np.float64), np.asarray(s0, dtype=np.float64),
                                  np.asarray(sb, dtype=np.float64)))


def surface_factor(t: NDArray[np.floating] | float, s0: NDArray[np.floating] | float,
                   sb: NDArray[np.floating] | float) -> NDArray[np.float64]:
    """F(t): light beside a lit half-plane, t from its edge, relative to the lit face (part (d)).

    Examples
    --------
    >>> import numpy as np
    >>> from sss_core.spreading import surface_factor
    >>> f = surface_factor(np.array([4.0, 5.0]), 0.05, 0.1)
    >>> bool(f[1] / f[0] < np.exp(-1.0))  # faster than the slab's e^(−t)
    True
    """
    with np.errstate(divide="ignore", over="ignore", invalid="ignore"):
        value = np.exp(-_surface_loss(np.asarray(t, dtype=np.float64), np.asarray(s0, dtype=np.float64),
                                      np.asarray(sb, dtype=np.float64)))
    return np.asarray(np.minimum(1.0, value), dtype=np.float64)


def _surface_loss(t: NDArray[np.float64], s0: NDArray[np.float64], sb: NDArray[np.float64]) -> NDArray[np.float64]:
    """−ln F(t), at least 0 (see the module doc, part (d))."""
    real, virtual = s0, s0 + 2.0 * sb
    sources = real * np.exp(-real**2 / (2.0 * t)) + virtual * np.exp(-virtual**2 / (2.0 * t))
    constant = sources / np.sqrt(2.0 * np.pi) * np.exp(s0) / (1.0 + np.exp(-2.0 * sb))
    loss = -np.log(constant) + t + 1.5 * np.log(t) + np.log1p(1.0 / (t + 1.0 / 3.0))
    return np.asarray(np.maximum(loss, 0.0), dtype=np.float64)


def patch_factor(t: NDArray[np.floating] | float, p: NDArray[np.floating] | float) -> NDArray[np.float64]:
    """S(t, p) = 1 − exp(−(√(t² + p²) − t)): a lit disc of optical radius p against the whole plane (part (c)).

    Examples
    --------
    >>> import numpy as np
    >>> from sss_core.spreading import patch_factor
    >>> bool(np.isclose(patch_factor(0.0, 50.0), 1.0)), bool(np.isclose(patch_factor(100.0, 1.0), 1 / 200, rtol=0.01))
    (True, True)
    """
    t = np.asarray(t, dtype=np.float64)
    p = np.asarray(p, dtype=np.float64)
    reach = np.sqrt(t * t + p * p) + t
    q = np.divide(p * p, reach, out=np.zeros(np.broadcast(p, reach).shape), where=reach > 0)  # no patch: no light
    return np.asarray(-np.expm1(-q), dtype=np.float64)


def lit_area(shadow_map: ShadowMap, light: Light) -> float:
    """The lit area the light sees, mm²: its footprint on the plane facing it (directional), or at each hit.

    Examples
    --------
    >>> import numpy as np
    >>> from sss_core.data import load_sphere
    >>> from sss_core.light import Light, render_shadow_map
    >>> from sss_core.spreading import lit_area
    >>> light = Light(direction=(0, 0, 1))
    >>> area = lit_area(render_shadow_map(load_sphere(radius=10.0), light, resolution=256), light)
    >>> bool(abs(area / (np.pi * 100.0) - 1) < 0.01)  # the silhouette, a disc of radius 10 mm
    True
    """
    shadow_map.frame.check_light(light)
    # Only the lit pixels' footprints (and, for a point light, their hits' distances): not the whole set of lit
    # samples, whose directions and fluxes this does not need (5.7 of a frame's spreading step at R=128).
    lit = shadow_map.lit
    if light.kind == "directional":  # every pixel of an orthographic map has the same footprint
        return float(np.count_nonzero(lit)) * float(shadow_map.frame.pixel_footprint(np.zeros(1, np.int64), np.zeros(1, np.int64))[0])
    rows, cols = np.nonzero(lit)
    footprint = shadow_map.frame.pixel_footprint(rows, cols)
    positions = shadow_map.position[rows, cols].astype(np.float64)
    distance2 = np.sum((positions - shadow_map.frame.eye) ** 2, axis=1)
    return float(np.sum(footprint * distance2))


def light_travel(light: Light, points: NDArray[np.floating]) -> NDArray[np.float64]:
    """Unit directions ``(k, 3)`` in which ``light`` travels at ``points`` (mm).

    Examples
    --------
    >>> import numpy as np
    >>> from sss_core.light import Light
    >>> from sss_core.spreading import light_travel
    >>> (light_travel(Light(direction=(0, 0, 2)), np.zeros((1, 3))) + 0.0).tolist()  # away from the light
    [[0.0, 0.0, -1.0]]
    """
    points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    if light.kind == "directional":
        away = -np.broadcast_to(np.asarray(light.direction, dtype=np.float64), points.shape)
    else:
        away = points - np.asarray(light.position, dtype=np.float64)
    length = np.linalg.norm(away, axis=1, keepdims=True)
    return np.asarray(np.divide(away, length, out=np.zeros_like(away), where=length > 0), dtype=np.float64)


def spreading_depth(
    paths: OpticalPaths,
    seed_index: NDArray[np.integer],
    seed_depth: NDArray[np.floating],
    material: MaterialField,
    *,
    eta: float,
    coefficient_mode: CoefficientMode,
    lit_area_mm2: float,
    light_travel: NDArray[np.floating],
    voxels: NDArray[np.integer] | None = None,
) -> NDArray[np.float64]:
    """−ln(L/I) of the spreading model (1), ``(C, nx, ny, nz)``; inf where no light path reaches.

    Parameters
    ----------
    paths : OpticalPaths
        The solve (its D and its tree).
    seed_index, seed_depth : numpy.ndarray
        ``(k,)`` the seeds' voxels and their −ln(E_s / I), as given to the solver.
    material : MaterialField
        σs' and σa, read at the seeds.
    eta : float
        The relative index of refraction of the boundary.
    coefficient_mode : {"transport", "extinction"}
        What κ on the edges was.
    lit_area_mm2 : float
        The lit area (:func:`lit_area`).
    light_travel : numpy.ndarray
        ``(3,)`` or ``(k, 3)``: the direction the light travels at each seed (:func:`light_travel`).
    voxels : numpy.ndarray, optional
        Linear indices of the occupied voxels to shade (others stay inf), such
        as :func:`surface_shell`; by default every occupied voxel.

    Examples
    --------
    >>> from sss_core.pipeline import SceneSettings, run_scene
    >>> scene = run_scene(SceneSettings(model="box", resolution=8, shadow_map_resolution=32,
    ...                                 radiance_model="spreading"))
    >>> bool((scene.radiance <= scene.settings.light.rgb_intensity).all())  # never above the paper's E at a seed
    True
    """
    seed_index = np.asarray(seed_index, dtype=np.int64).reshape(-1)
    seed_depth = np.asarray(seed_depth, dtype=np.float64).reshape(-1)
    n_channels = paths.depth_by_channel.shape[0]
    if material.values is not None:
        sigma_s_prime = np.broadcast_to(material.values[0], (len(seed_index), n_channels))
        sigma_a = np.broadcast_to(material.values[1], (len(seed_index), n_channels))
    else:
        sigma_s_prime = material.sigma_s_prime.reshape(-1, n_channels)[seed_index]
        sigma_a = material.sigma_a.reshape(-1, n_channels)[seed_index]
    if not np.isfinite(lit_area_mm2) or lit_area_mm2 < 0:
        raise SSSInputError(f"The lit area must be a finite, non-negative number of mm²; got {lit_area_mm2!r}.")
    s0, sb, _ = _optical_constants(sigma_s_prime, sigma_a, eta=eta)
    sigma_tr = transport_coefficient(sigma_s_prime, sigma_a)
    kappa = sigma_tr if coefficient_mode == "transport" else sigma_s_prime + sigma_a
    to_transport = np.divide(sigma_tr, kappa, out=np.zeros_like(sigma_tr), where=kappa > 0)
    level_loss = -np.log(lit_face_level(sigma_s_prime, sigma_a, eta=eta))
    patch = sigma_tr * np.sqrt(lit_area_mm2 / np.pi)
    absorbing = np.asarray(s0) > 0
    with np.errstate(divide="ignore"):
        face_loss = seed_depth[:, None] + level_loss - np.where(absorbing, np.log(patch_factor(0.0, patch)), 0.0)
        slab_const = np.where(absorbing, -np.log(np.expm1(2.0 * (s0 + sb))) + 2.0 * sb, -np.inf)
        surface_const = -np.log(np.exp(s0) / (np.sqrt(2.0 * np.pi) * (1.0 + np.exp(-2.0 * sb))))
    travel = np.broadcast_to(np.asarray(light_travel, dtype=np.float64), (len(seed_index), 3))
    travel = np.ascontiguousarray(travel / np.linalg.norm(travel, axis=1, keepdims=True))
    shape = paths.depth_by_channel.shape
    size = int(np.prod(shape[1:]))
    occupied = np.flatnonzero(material.occupancy) if voxels is None else np.asarray(voxels, dtype=np.int64)
    # Recycled (fresh pages were a fifth of a frame's step at R=128): a field last made for these same voxels
    # holds inf everywhere else already, and the seeds' numbers are cleared where the last ones were.
    tag = material.occupancy if voxels is None else voxels
    (out, seed_number), ready = _FIELDS.take([((n_channels, size), np.float64), ((size,), np.int32)], tag=tag)
    if ready:
        out[:, occupied] = np.inf
    else:
        out.fill(np.inf)
    seed_number.fill(-1)
    seed_number[seed_index] = np.arange(len(seed_index))

    def channel_first(values: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.ascontiguousarray(np.broadcast_to(values, (len(seed_index), n_channels)).T)

    depth = paths.depth_by_channel.reshape(n_channels, -1)
    roots = path_roots(depth, paths.predecessor_by_channel.reshape(n_channels, -1), occupied)
    spreading_kernel(
        depth, roots, occupied, seed_number, seed_depth, channel_first(level_loss), channel_first(face_loss),
        channel_first(slab_const), channel_first(np.asarray(sb)), channel_first(to_transport), channel_first(patch),
        channel_first(surface_const), channel_first(np.asarray(s0)), travel, (int(shape[1]), int(shape[2]), int(shape[3])), out,
    )
    return out.reshape(shape)


#: The fields of earlier frames, for reuse once no result holds them (resolution ~160 at most, as the solver's).
_FIELDS = Recycler(keep=3, max_entries=4 * 4_000_000)


def surface_shell(occupancy: NDArray[np.bool_]) -> NDArray[np.int64]:
    """Linear indices of the occupied voxels with an empty voxel among their 26 neighbours.

    These are all the voxels a surface vertex's trilinear shading reads
    (:func:`sss_core.radiance.vertex_radiance`), so a frame shades only them.

    Examples
    --------
    >>> import numpy as np
    >>> from sss_core.spreading import surface_shell
    >>> block = np.zeros((7, 7, 7), bool); block[1:6, 1:6, 1:6] = True
    >>> len(surface_shell(block)) == 5**3 - 3**3
    True
    """
    return surface_shell_kernel(np.ascontiguousarray(occupancy, dtype=np.bool_))


def _optical_constants(sigma_s_prime: NDArray[np.floating], sigma_a: NDArray[np.floating], *, eta: float
                       ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """s0 = σtr/σt', sb = σtr z_b and α' per element (see the module doc)."""
    sigma_s_prime = np.asarray(sigma_s_prime, dtype=np.float64)
    sigma_a = np.asarray(sigma_a, dtype=np.float64)
    sigma_t = sigma_s_prime + sigma_a
    if np.any(~np.isfinite(sigma_t)) or np.any(sigma_t <= 0) or np.any(sigma_a < 0):
        raise SSSInputError("The spreading model needs finite, non-negative coefficients with a positive "
                            "extinction in every channel; choose another material or the paper model.")
    albedo = sigma_s_prime / sigma_t
    s0 = np.sqrt(3.0 * np.clip(1.0 - albedo, 0.0, None))
    sb = (2.0 / 3.0) * boundary_coefficient_a(eta) * s0
    return s0, sb, albedo


def _slab_log_loss(t: NDArray[np.float64], s0: NDArray[np.float64], sb: NDArray[np.float64]) -> NDArray[np.float64]:
    """−ln G(t), computed without overflow for any t ≥ 0 (0 where s0 = 0: no absorption)."""
    x = t + 2.0 * sb
    with np.errstate(divide="ignore", invalid="ignore"):
        loss = -np.log(np.expm1(2.0 * (s0 + sb))) + 2.0 * sb + t + np.log1p(-np.exp(-2.0 * x))
    return np.asarray(np.where((s0 > 0) & (t > 0), np.maximum(loss, 0.0), 0.0), dtype=np.float64)
