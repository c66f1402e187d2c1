"""The ``spreading`` radiance model: every seed's light, summed with diffusion's profile, on the same voxels.

The ``paper`` model gives a voxel L(v) = I·exp(−D(v)) = E_s·exp(−τ(s → v)),
the light of its best seed s attenuated along one path. Against the
path-traced reference (issue 10) that is 5–17× too bright, and too flat:
the lit surface leaves with its irradiance E instead of a diffuse exitance,
a path's light never spreads out, and the light of the many seeds around the
best one is never added. ``spreading`` keeps the same voxels, seeds and solve
(the light-path view shows the same best path; a voxel no path reaches stays
dark) and gives each reached voxel the light that diffusion brings it from
every seed::

    L(v) = (F_t / π) · Σ_s F_t Φ_s · R_d(|x_v − x_s|),   at most the brightest seed's lit face,     (1)

**The profile.** A point of a lit surface where the flux Φ enters sends
out, at a distance r along the surface, the exitance Φ·R_d(r), the dipole's
diffuse reflectance profile (Jensen, Marschner, Levoy and Hanrahan 2001,
eq. 4; :func:`sss_core.medium.optics.dipole_profile`): two point sources, the real
one at z_r = 1/σt' under the surface and its image at z_v = z_r(1 + 4A/3)
above it, A from the boundary's Fresnel reflection
(:func:`sss_core.medium.optics.boundary_coefficient_a`). Diffuse exitance M leaves
as the radiance M/π, F_t(η) of it through the boundary.

**The flux.** Φ_s is the seed's shadow-map hits times their pixels' measure
(:func:`seed_flux`: mm² facing a directional light, sr of a point light),
F_t at normal incidence of it entering: the light the seed's surface takes in.

**(a) Level at the lit surface.** Over a broadly lit face, (1) is
∫ R_d dA = R_d, Jensen's total diffuse reflectance (eq. 14):

    L_lit = F_t² · R_d · E / π,   R_d = (α'/2) (e^(−s0) + e^(−s0 − 2sb)),

with α' = σs'/σt', s0 = sqrt(3(1 − α')) and sb = (2/3) A s0
(:func:`lit_face_level`). This is the level the paper model lacks (its lit
face shows E itself), and no voxel is brighter than the brightest seed's.

**(b) Spreading and the sum over seeds.** Far from a lit patch each source
falls as e^(−σtr d)/d² (Farrell, Patterson and Wilson 1992): the light
spreads out as well as being absorbed, and the voxel adds up every seed's,
which is what gives the reference's contrast. A single best path cannot:
issue 10 measured that no function of one path's length matches it.

**The sum** is a convolution of the seeds' flux with R_d, computed in a few
milliseconds at R=128 (:mod:`sss_core.shading.seed_sum`: an exact table within three
voxels and a sum of Gaussians on a pyramid beyond). The distance is the
straight line: issue 10's experiment found the path length through the
voxels no better on the suite's shapes. It assumes each seed's surface is a
half-space: light summed over a thick slab's lit face reaches its back face
as e^(−t)/t (t the optical thickness) instead of the 1-D slab's e^(−t). The
medium is the seeds' (their flux-weighted mean for a heterogeneous material).

**Following the medium** (issue 23, item 4). A seed lights only its own
connected part (:func:`~sss_core.shading.between_parts.connected_parts`); light crosses a narrow gap of air
between parts from face to face (:func:`~sss_core.shading.between_parts.across_air`: a facing voxel of the
other part takes the exitance as a new seed, to and fro). On the ``gap``
model against the path tracer this brought the debiased rRMSE from 0.318
(the straight line through the air) to 0.285; each part on its own, with
nothing across, was 0.372. Inside one part a cluster of seeds lights a voxel
at the length of its route through the medium where that is longer than the
straight line (:mod:`sss_core.shading.routes`: one route search per cluster
on a coarse grid), and a voxel that lost at least 5 % of its light so takes
what crosses its own part's air from face to face, as between parts. On the
side-lit ``ushape`` (its arms 0.7 mm apart) at R=96 the debiased rRMSE went
from 0.320 to 0.283 (the dipole 0.314); a convex part is unchanged bit for
bit (docs/benchmarks.md). A channel without absorption (σtr = 0) spreads
without loss.

References: H. W. Jensen, S. R. Marschner, M. Levoy, P. Hanrahan, "A
practical model for subsurface light transport", SIGGRAPH 2001; T. J.
Farrell, M. S. Patterson, B. Wilson, "A diffusion theory model of spatially
resolved, steady-state diffuse reflectance", Med. Phys. 19 (1992); E. d'Eon,
D. Luebke, E. Enderton, "Efficient rendering of human skin", EGSR 2007.
"""

from __future__ import annotations

from typing import Literal

import numba
import numpy as np
from numpy.typing import NDArray

from sss_core.errors import SSSInputError
from sss_core.lighting.light import Light, ShadowMap
from sss_core.medium.material import MaterialField
from sss_core.medium.optics import (
    boundary_coefficient_a,
    fresnel_transmittance,
    total_diffuse_reflectance,
)
from sss_core.shading.between_parts import connected_parts, sum_by_parts
from sss_core.shading.seed_sum import dipole_seed_sum
from sss_core.solver.paths import OpticalPaths
from sss_core.solver.recycle import Recycler

RadianceModel = Literal["paper", "spreading", "soft"]

#: The radiance models, the default first.
RADIANCE_MODELS: tuple[RadianceModel, ...] = ("paper", "spreading", "soft")


def check_radiance_model(value: object) -> RadianceModel:
    """``value`` as a radiance model name, refused with one sentence otherwise.

    Examples
    --------
    >>> from sss_core.shading.spreading import check_radiance_model
    >>> check_radiance_model("spreading")
    'spreading'
    """
    if not isinstance(value, str) or value not in RADIANCE_MODELS:
        raise SSSInputError(f"Unknown radiance model {value!r}; use one of {', '.join(RADIANCE_MODELS)}.")
    return value  # one of RADIANCE_MODELS, checked above


def lit_face_level(sigma_s_prime: NDArray[np.floating], sigma_a: NDArray[np.floating], *, eta: float
                   ) -> NDArray[np.float64]:
    """F_t² · R_d / π: the radiance of a broadly lit face per unit irradiance (part (a) of the module doc).

    Examples
    --------
    >>> import numpy as np
    >>> from sss_core.shading.spreading import lit_face_level
    >>> level = lit_face_level(np.array([2.19]), np.array([0.0021]), eta=1.0)  # index matched: F_t = 1
    >>> round(float(level[0] * np.pi), 4)  # Jensen's R_d for marble red, A = 1
    0.9142
    """
    albedo = _albedo(sigma_s_prime, sigma_a)
    reflectance = total_diffuse_reflectance(albedo, A=boundary_coefficient_a(eta))
    return np.asarray(float(fresnel_transmittance(1.0, eta)) ** 2 * reflectance / np.pi, dtype=np.float64)


def seed_flux(shadow_map: ShadowMap, light: Light, hits: NDArray[np.integer]) -> NDArray[np.float64]:
    """Φ_s / I per seed: the light's flux into each seed voxel per unit intensity (mm², or sr for a point light).

    Each shadow-map hit carries its pixel's measure (:meth:`~sss_core.lighting.light.ShadowFrame.pixel_footprint`);
    a seed gets its hits times the lit pixels' mean measure (exact for a
    directional light, whose pixels all have the same footprint).

    Examples
    --------
    >>> import numpy as np
    >>> from sss_core.geometry.models import load_sphere
    >>> from sss_core.lighting.light import Light, render_shadow_map
    >>> from sss_core.shading.spreading import seed_flux
    >>> light = Light(direction=(0, 0, 1))
    >>> shadow_map = render_shadow_map(load_sphere(radius=10.0), light, resolution=256)
    >>> total = seed_flux(shadow_map, light, np.array([int(shadow_map.lit.sum())]))[0]
    >>> bool(abs(total / (np.pi * 100.0) - 1) < 0.01)  # all of it: the silhouette, a disc of radius 10 mm
    True
    """
    shadow_map.frame.check_light(light)
    lit = shadow_map.lit
    count = int(np.count_nonzero(lit))
    if count == 0:
        return np.zeros(len(hits))
    if light.kind == "directional":
        measure = float(shadow_map.frame.pixel_footprint(np.zeros(1, np.int64), np.zeros(1, np.int64))[0])
    else:
        rows, cols = np.nonzero(lit)
        measure = float(np.mean(shadow_map.frame.pixel_footprint(rows, cols)))
    return np.asarray(hits, dtype=np.float64) * measure


def spreading_depth(
    paths: OpticalPaths,
    seed_index: NDArray[np.integer],
    seed_depth: NDArray[np.floating],
    material: MaterialField,
    *,
    eta: float,
    seed_flux: NDArray[np.floating],
    voxel_size: float,
    voxels: NDArray[np.integer] | None = None,
    neighbourhood: int = 26,
    follow_medium: bool = True,
) -> NDArray[np.float64]:
    """−ln(L/I) of the spreading model (1), ``(C, nx, ny, nz)``; inf where no light path reaches.

    Parameters
    ----------
    paths : OpticalPaths
        The solve: where its D is finite, light reaches through the medium.
    seed_index, seed_depth : numpy.ndarray
        ``(k,)`` the seeds' voxels and their −ln(E_s / I), as given to the solver.
    material : MaterialField
        σs' and σa, read at the seeds.
    eta : float
        The relative index of refraction of the boundary.
    seed_flux : numpy.ndarray
        ``(k,)`` Φ_s / I, the flux entering each seed per unit intensity (:func:`seed_flux`).
    voxel_size : float
        The grid's voxel size, mm.
    voxels : numpy.ndarray, optional
        Linear indices of the occupied voxels to shade (others stay inf), such
        as :func:`surface_shell`; by default every occupied voxel.
    neighbourhood : int, default: 26
        The solver's stencil, which says which voxels touch (:func:`~sss_core.shading.between_parts.connected_parts`).
    follow_medium : bool, default: True
        Seeds light only their own connected part, along their routes through
        it where a straight line would cross its air (:mod:`sss_core.shading.routes`),
        and light crosses a narrow gap of air only from face to face
        (:func:`~sss_core.shading.between_parts.across_air`). False: the
        straight-line sum over every seed, through the air too (the model
        before issue 23, item 4); on a convex body the two agree bit for bit.

    Examples
    --------
    >>> from sss_core.pipeline import run_scene
    >>> from sss_core.settings import SceneSettings
    >>> scene = run_scene(SceneSettings(model="box", resolution=8, shadow_map_resolution=32,
    ...                                 radiance_model="spreading"))
    >>> bool((scene.radiance <= scene.settings.light.rgb_intensity).all())  # never above the paper's E at a seed
    True
    """
    seed_index = np.asarray(seed_index, dtype=np.int64).reshape(-1)
    seed_depth = np.asarray(seed_depth, dtype=np.float64).reshape(-1)
    flux = np.asarray(seed_flux, dtype=np.float64).reshape(-1)
    if flux.shape != seed_index.shape or not np.all(np.isfinite(flux)) or np.any(flux < 0):
        raise SSSInputError(f"Each of the {len(seed_index)} seeds needs a finite, non-negative flux; "
                            f"got {flux.size} values.")
    occupied = np.flatnonzero(material.occupancy) if voxels is None else np.asarray(voxels, dtype=np.int64)
    # The gpu backend's paths answer these on the device, with no copy of D (sss_core.backends.gpu.solver).
    reached_at = getattr(paths, "reached_at", None)
    seed_sum = getattr(paths, "seed_sum", dipole_seed_sum)
    if reached_at is not None:
        reached = reached_at(occupied)
    else:
        depth = paths.depth_by_channel
        reached = np.isfinite(depth.reshape(depth.shape[0], -1)[:, occupied])
    n_channels = int(reached.shape[0])
    if material.values is not None:
        sigma_s_prime = np.broadcast_to(material.values[0], (len(seed_index), n_channels))
        sigma_a = np.broadcast_to(material.values[1], (len(seed_index), n_channels))
    else:
        sigma_s_prime = material.sigma_s_prime.reshape(-1, n_channels)[seed_index]
        sigma_a = material.sigma_a.reshape(-1, n_channels)[seed_index]
    level_loss = -np.log(lit_face_level(sigma_s_prime, sigma_a, eta=eta))  # checks the coefficients too
    shape = (n_channels, *material.occupancy.shape)
    size = int(np.prod(shape[1:]))
    # Recycled (fresh pages were a fifth of a frame's step at R=128): a field last made for these same voxels
    # holds inf everywhere else already.
    tag = material.occupancy if voxels is None else voxels
    (out,), ready, written = _FIELDS.take([((n_channels, size), np.float64)], tag=tag, written=occupied)
    if not ready:  # inf again where the field's last use wrote (another shape), or everywhere (new memory)
        out[:, slice(None) if written is None else written] = np.inf
    weight = flux / max(float(flux.sum()), 1e-300)
    mean_s, mean_a = weight @ sigma_s_prime, weight @ sigma_a  # one profile: the seeds' flux-weighted mean medium
    transmitted = float(fresnel_transmittance(1.0, eta))
    grid = (int(shape[1]), int(shape[2]), int(shape[3]))
    A = boundary_coefficient_a(eta)
    labels = connected_parts(material.occupancy, neighbourhood) if follow_medium and len(seed_index) else None
    if follow_medium and len(seed_index) and labels is None:  # one part: its routes may still go round a bend
        labels = material.occupancy.reshape(-1).astype(np.int32)
    if labels is None:
        summed = seed_sum(grid, voxel_size, seed_index, flux * transmitted, occupied, mean_s, mean_a, A=A)
    else:  # each part's seeds light that part only, and what crosses the air between parts is exchanged
        summed = sum_by_parts(labels, material.occupancy, seed_index, flux * transmitted, occupied, voxel_size,
                              transmitted, seed_sum, mean_s, mean_a, A=A)
    brightest = np.min(seed_depth[:, None] + level_loss, axis=0)[:, None] if len(seed_index) else 0.0
    with np.errstate(divide="ignore"):
        loss = np.maximum(-np.log(np.maximum(summed, 0.0) * (transmitted / np.pi)), brightest)
    out[:, occupied] = np.where(reached, loss, np.inf)
    return out.reshape(shape)


#: The fields of earlier frames, for reuse once no result holds them (resolution ~160 at most, as the solver's).
_FIELDS = Recycler(keep=3, max_entries=4 * 4_000_000)


def surface_shell(occupancy: NDArray[np.bool_]) -> NDArray[np.int64]:
    """Linear indices of the occupied voxels with an empty voxel among their 26 neighbours.

    These are all the voxels a surface vertex's trilinear shading reads
    (:func:`sss_core.shading.radiance.vertex_radiance`), so a frame shades only them.

    Examples
    --------
    >>> import numpy as np
    >>> from sss_core.shading.spreading import surface_shell
    >>> block = np.zeros((7, 7, 7), bool); block[1:6, 1:6, 1:6] = True
    >>> len(surface_shell(block)) == 5**3 - 3**3
    True
    """
    return surface_shell_kernel(np.ascontiguousarray(occupancy, dtype=np.bool_))


def _albedo(sigma_s_prime: NDArray[np.floating], sigma_a: NDArray[np.floating]) -> NDArray[np.float64]:
    """α' = σs'/σt' per element, refused in one sentence for coefficients the model cannot use."""
    sigma_s_prime = np.asarray(sigma_s_prime, dtype=np.float64)
    sigma_a = np.asarray(sigma_a, dtype=np.float64)
    sigma_t = sigma_s_prime + sigma_a
    if np.any(~np.isfinite(sigma_t)) or np.any(sigma_t <= 0) or np.any(sigma_a < 0):
        raise SSSInputError("The spreading model needs finite, non-negative coefficients with a positive "
                            "extinction in every channel; choose another material or the paper model.")
    return np.asarray(sigma_s_prime / sigma_t, dtype=np.float64)


# The numba kernel: the voxels a surface vertex reads (occupied voxels with an empty one among their 26 neighbours).


@numba.njit(cache=True, nogil=True)
def surface_shell_kernel(occupancy: NDArray[np.bool_]) -> NDArray[np.int64]:
    """Linear indices of the occupied voxels with an empty one among their 26 neighbours."""
    nx, ny, nz = occupancy.shape
    found = np.empty(occupancy.size, dtype=np.int64)
    count = 0
    for i in range(1, nx - 1):
        for j in range(1, ny - 1):
            for k in range(1, nz - 1):
                if not occupancy[i, j, k]:
                    continue
                edge = False
                for a in range(i - 1, i + 2):
                    for b in range(j - 1, j + 2):
                        for c in range(k - 1, k + 2):
                            if not occupancy[a, b, c]:
                                edge = True
                if edge:
                    found[count] = (i * ny + j) * nz + k
                    count += 1
    return found[:count].copy()
