"""A path-traced reference with Mitsuba 3's volumetric path tracer (``volpath``).

The scene is the project's scene, unchanged:

- **Mesh**: the scene mesh in mm, passed to Mitsuba as arrays (no file).
- **Medium**: inside the mesh, σt = σa + σs' and single-scattering albedo
  σs' / σt per channel with an isotropic phase function (the similarity
  relation: the reduced coefficients with g = 0 have the same diffusion limit
  as the measured medium), ``scale`` 1 because lengths are already mm.
  Homogeneous materials give a ``homogeneous`` medium; heterogeneous ones a
  ``heterogeneous`` medium whose σt and albedo are ``gridvolume`` s built from
  the voxel coefficients (empty voxels take their nearest occupied voxel's
  value so that trilinear lookups do not fade at the surface).
- **Boundary**: ``index-matched`` (default) is a ``null`` BSDF, as in the
  method, which has no Fresnel terms. ``dielectric`` is a *rough* dielectric
  (GGX, ``roughness`` 0.05 by default, η from ``eta``, by default the
  material's own, :attr:`sss_core.medium.material.MaterialSpec.eta`).
  A smooth dielectric would be black: the directional and point
  lights are delta lights, which neither a shadow ray through a refracting
  surface nor a sampled refracted path can ever reach.
- **Light**: a directional light becomes Mitsuba's ``directional`` emitter with
  ``irradiance`` I (direction −L: the way the light travels); a point light
  the ``point`` emitter with ``intensity`` I at its position.
- **Camera**: by default every sample of pixel (row, col) is the ray
  ``Camera.rays(width, height)[row, col]`` through the pixel centre, exactly
  the rays of :func:`sss_core.geometry.raster.render_linear_image`, so the reference
  and a rasterized method agree pixel by pixel, silhouette included.
  ``sampling="sensor"`` uses Mitsuba's own ``perspective`` sensor instead
  (``fov`` = view angle, ``fov_axis`` "y", box filter over each pixel: edges
  are anti-aliased); the scalar fallback variant always does this.

Colour. volpath samples distances with one channel's σt and has no spectral
MIS (its documentation says so), which is noisy for media whose σt varies
with colour, as all the presets do. So each RGB channel is rendered on its
own with a grey medium and emitter; in the ``llvm_ad_mono`` variant that costs
about what one RGB render costs.

Depth. Marble's albedo is 0.999: light makes thousands of scattering events
before it leaves a 50 mm object, most of all when back-lit. ``max_depth``
defaults to 4096 and Russian roulette starts only at ``max_depth`` (volpath's
default, depth 5, kills deep paths with probability ≥ 5% per event and leaves
a back-lit image to a few huge-weight samples).

Noise. The image is the mean of independent passes of ``pass_spp`` samples
(each with its own seed; when ``spp`` fits in one pass it is rendered as two
halves, so that there are always two). The variance of the mean per pixel and
channel comes from the spread of the P passes x_k (n_k samples each, N in
all, mean m): var(m) = Σ_k n_k (x_k − m)² / ((P − 1) N), which for two equal
halves a and b is (a − b)² / 4. It is the estimate's ``image_variance``, and
``info["relative_noise"]`` is sqrt(Σ var) / sqrt(Σ image²) over the object's
pixels and the three channels (:func:`sss_core.analysis.metrics.relative_noise`): the
relative RMSE a perfect method would score against this image. It is None
when there was a single pass (``spp`` 1): the noise is unknown, not zero.

Target noise. With ``target_noise`` X, ``spp`` is the pilot: after it the
relative noise R is measured and, since it falls as 1/sqrt(samples), the
render goes on to N · (R / X)² samples (and 10 % more, as R is itself an
estimate), measuring again after each round, until R ≤ X or ``max_spp`` (or
:data:`TARGET_ROUNDS` rounds). ``info`` says how many samples were taken
(``spp``), the pilot's (``pilot_spp``) and whether the target was reached
(``target_noise_reached``).

Vertex radiance. The estimate's ``vertex_radiance`` holds, at each vertex
visible from the camera, the reference pixel it projects to; 0 at hidden
vertices (``info["visible_vertices"]`` says how many). The ``image`` is the
reference; the per-vertex values are for display only.

Halves. The estimate's ``image_halves`` are the sample-weighted means of the
even and of the odd passes (:class:`~plugins.path_traced.passes.PassSums`):
two independent images, whose noise is independent, for the noise-aware
contrast (:func:`sss_core.analysis.metrics.noise_aware_contrast_stops`);
``info["half_spp"]`` gives their samples. None with a single pass.

Results are kept in the project's cache (:mod:`sss_core.cache`, kind
``path-traced``) keyed by a hash of the mesh arrays, the material
coefficients, the light, the camera (``Camera.to_dict()``), the resolved
options and the Mitsuba version and variant; a damaged entry is removed and
rendered again. An entry cached before the halves were kept has the same key:
it is rendered again (the same seeds give the same image) with
``info["cache"]`` ``"outdated"`` and the reason in ``info["cache_outdated"]``.
"""

from __future__ import annotations

import json
import time
from collections.abc import Mapping
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
from numpy.typing import NDArray

from plugins.path_traced.mitsuba_env import mitsuba
from plugins.path_traced.passes import PassSums, next_round, pass_sizes, relative_noise_on_mask
from sss_core.plugins import (
    ETA_RANGE,
    Camera,
    MaterialSpec,
    MethodEstimate,
    ProgressCallback,
    SSSInputError,
    cache,
    check_eta,
    default_camera,
    no_progress,
    option,
    validate_options,
)

if TYPE_CHECKING:
    from sss_core.plugins import SceneResult

CACHE_FORMAT = 3  # 3: the per-pixel variance is stored with the image

#: Rounds of rendering at most when aiming at a target noise (the pilot is the first).
TARGET_ROUNDS = 5


@dataclass(frozen=True)
class PathTracedOptions:
    """The options of the path-traced reference, validated by :func:`sss_core.plugins.validate_options`.

    Parameters
    ----------
    spp : int, default: 64
        Samples per pixel and channel.
    width, height : int, default: 160, 120
    max_depth : int, default: 4096
        Longest path (scattering events plus surface crossings).
    rr_depth : int, optional
        Depth where Russian roulette starts; default ``max_depth`` (none).
    boundary : {"index-matched", "dielectric"}, default: "index-matched"
    eta : float, optional
        Relative index of refraction for ``dielectric``; default the material's own (1.5 for marble, 1.3 for
        the other presets).
    roughness : float, default: 0.05
        GGX roughness of the dielectric boundary.
    pass_spp : int, default: 4
        Samples per pixel in one pass; progress is reported after each pass.
    target_noise : float, optional
        Render until the relative noise is at most this (``spp`` is then the pilot); see the module doc.
    max_spp : int, default: 16384
        The most samples per pixel a ``target_noise`` may take.
    sampling : {"pixel-centre", "sensor"}, default: "pixel-centre"
    medium : {"auto", "grid"}, default: "auto"
        ``grid`` forces the grid medium even for a homogeneous material.
    seed : int, default: 0
    cache : bool, default: True
    """

    spp: int = option(64, minimum=1, maximum=1_000_000, help="samples per pixel and channel")
    width: int = option(160, minimum=1, maximum=8192, help="image width, pixels")
    height: int = option(120, minimum=1, maximum=8192, help="image height, pixels")
    max_depth: int = option(4096, minimum=1, maximum=1_000_000, help="longest path")
    rr_depth: int | None = option(None, minimum=1, maximum=1_000_000, help="Russian roulette from (default max_depth)")
    boundary: Literal["index-matched", "dielectric"] = "index-matched"
    eta: float | None = option(None, minimum=ETA_RANGE[0], maximum=ETA_RANGE[1], help="index of refraction of a dielectric boundary")
    roughness: float = option(0.05, minimum=0.001, maximum=1.0, help="GGX roughness of the dielectric")
    pass_spp: int = option(4, minimum=1, maximum=1_000_000, help="samples per pixel in one pass")
    target_noise: float | None = option(None, above=0.0, maximum=1.0,
                                        help="render until the relative noise is at most this (spp: the pilot)")
    max_spp: int = option(16384, minimum=2, maximum=1_000_000, help="the most samples a target_noise may take")
    sampling: Literal["pixel-centre", "sensor"] = "pixel-centre"
    medium: Literal["auto", "grid"] = "auto"
    seed: int = option(0, minimum=0, maximum=2**31 - 1, help="random seed")
    cache: bool = option(True, help="read and write the image cache")

    @staticmethod
    def from_mapping(options: Mapping[str, Any] | PathTracedOptions | None, *,
                     material: MaterialSpec | str) -> PathTracedOptions:
        """Validate ``options`` and fill in the defaults that depend on the material (its η) or on other options."""
        resolved = validate_options("path-traced", PathTracedOptions, options)
        eta = resolved.eta if resolved.eta is not None else MaterialSpec.coerce(material).eta
        resolved = replace(resolved, eta=check_eta(eta, what="path-traced option eta (the index of refraction)"))
        if resolved.rr_depth is None:
            resolved = replace(resolved, rr_depth=resolved.max_depth)
        return resolved


CACHE_KIND = "path-traced"


def cache_dir() -> Path:
    """Where cached references are kept: ``path-traced`` in :func:`sss_core.cache.cache_root`."""
    return cache.cache_folder(CACHE_KIND)


#: The arrays of a cache entry and their dimensions (``halves`` is checked by :func:`_check_entry`: an entry
#: without it is outdated rather than damaged).
CACHE_ARRAYS = {"image": 3, "variance": 3, "info": 0}


class OutdatedEntry(ValueError):
    """A cache entry from before the half images were kept: rendered again, not reported as damaged."""


#: Why an outdated entry is rendered again, as ``info["cache_outdated"]`` says it.
OUTDATED_REASON = ("it was cached before the reference kept its two half images (for the noise-aware contrast), "
                   "so it was rendered again")


def _check_entry(arrays: dict[str, NDArray[Any]], width: int, height: int) -> None:
    """A cached reference must be the image asked for, finite, its variance and halves too, its info a JSON table."""
    if "halves" not in arrays:
        raise OutdatedEntry(OUTDATED_REASON)
    for name, shape in (("image", (height, width, 3)), ("variance", (height, width, 3)),
                        ("halves", (2, height, width, 3))):
        values = arrays[name]
        if values.shape != shape or not np.issubdtype(values.dtype, np.floating):
            raise ValueError(f"its {name} has shape {values.shape} and type {values.dtype}, not {shape} floats")
        if not np.all(np.isfinite(values)):
            raise ValueError(f"its {name} has NaN or infinite values")
    if np.any(arrays["variance"] < 0):
        raise ValueError("its variance has negative values")
    if not isinstance(json.loads(str(arrays["info"])), dict):
        raise ValueError("its info is not a JSON table")


def _channel_coefficients(scene: SceneResult) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Homogeneous σs' and σa ``(3,)`` from the occupied voxels (they are all equal for a preset)."""
    occupied = scene.grid.occupancy
    if not occupied.any():
        raise SSSInputError(
            "The scene has no occupied voxels, so it has no material to path-trace; raise the resolution."
        )
    return scene.material.sigma_s_prime[occupied][0].astype(np.float64), scene.material.sigma_a[occupied][0].astype(
        np.float64
    )


def scene_key(scene: SceneResult, camera: Camera, options: PathTracedOptions, variant: str, version: str) -> str:
    """The cache key: a hash of everything that changes the rendered image."""
    light = scene.settings.light
    material: dict[str, Any] = {"homogeneous": bool(scene.material.homogeneous) and options.medium == "auto"}
    if material["homogeneous"]:
        sigma_s, sigma_a = _channel_coefficients(scene)
        material.update(sigma_s_prime=sigma_s.tolist(), sigma_a=sigma_a.tolist())
    else:
        material.update(
            arrays=cache.cache_key(scene.material.sigma_s_prime, scene.material.sigma_a, scene.grid.occupancy),
            origin=np.asarray(scene.grid.origin, float).tolist(),
            voxel_size=float(scene.grid.voxel_size),
        )
    description = {
        "format": CACHE_FORMAT,
        "mitsuba": version,
        "variant": variant,
        "mesh": cache.cache_key(scene.mesh.vertices, scene.mesh.faces),
        "material": material,
        "light": {
            "kind": light.kind,
            "direction": np.asarray(
                light.unit_direction if light.kind == "directional" else light.position, float
            ).tolist(),
            "rgb": np.asarray(light.rgb_intensity, float).tolist(),
        },
        "camera": camera.to_dict(),
        "options": {k: v for k, v in asdict(options).items() if k != "cache"},
    }
    return cache.cache_key(description)


def _filled_grid(values: NDArray[np.float64], occupancy: NDArray[np.bool_]) -> NDArray[np.float64]:
    """Copy each empty voxel's nearest occupied value into it, so trilinear lookups near the surface stay inside."""
    from scipy import ndimage

    _, nearest = ndimage.distance_transform_edt(~occupancy, return_indices=True)
    return values[nearest[0], nearest[1], nearest[2]]


class _Scenes:
    """Builds the Mitsuba scene of one colour channel."""

    def __init__(self, mi: Any, scene: SceneResult, camera: Camera, options: PathTracedOptions) -> None:
        self.mi = mi
        self.scene = scene
        self.camera = camera
        self.options = options
        self.grid_medium = (not scene.material.homogeneous) or options.medium == "grid"
        if self.grid_medium:
            occupied = scene.grid.occupancy
            sigma_t = scene.material.sigma_a + scene.material.sigma_s_prime
            albedo = np.divide(scene.material.sigma_s_prime, sigma_t, out=np.zeros_like(sigma_t), where=sigma_t > 0)
            self.sigma_t_grid = _filled_grid(sigma_t, occupied)
            self.albedo_grid = _filled_grid(albedo, occupied)
        else:
            self.sigma_s, self.sigma_a = _channel_coefficients(scene)

    def _medium(self, channel: int) -> Any:
        mi = self.mi
        if not self.grid_medium:
            sigma_t = float(self.sigma_s[channel] + self.sigma_a[channel])
            albedo = float(self.sigma_s[channel] / sigma_t) if sigma_t > 0 else 0.0
            return {
                "type": "homogeneous",
                "sigma_t": sigma_t,
                "albedo": albedo,
                "scale": 1.0,
                "phase": {"type": "isotropic"},
            }
        grid = self.scene.grid
        lower = np.asarray(grid.origin, float) - grid.voxel_size / 2.0
        extent = np.asarray(grid.shape, float) * grid.voxel_size
        to_world = mi.ScalarTransform4f().translate(lower.tolist()).scale(extent.tolist())

        def volume(values: NDArray[np.float64]) -> dict[str, Any]:
            # Mitsuba's grids are indexed [z, y, x, channel]; ours [x, y, z].
            data = np.ascontiguousarray(values[..., channel].transpose(2, 1, 0)[..., None], dtype=np.float32)
            return {"type": "gridvolume", "grid": mi.VolumeGrid(data), "to_world": to_world, "filter_type": "trilinear"}

        return {
            "type": "heterogeneous",
            "sigma_t": volume(self.sigma_t_grid),
            "albedo": volume(self.albedo_grid),
            "scale": 1.0,
            "phase": {"type": "isotropic"},
        }

    def _boundary(self) -> dict[str, Any]:
        if self.options.boundary == "index-matched":
            return {"type": "null"}
        return {
            "type": "roughdielectric",
            "distribution": "ggx",
            "alpha": self.options.roughness,
            "int_ior": self.options.eta,
            "ext_ior": 1.0,
        }

    def _emitter(self, channel: int) -> dict[str, Any]:
        light = self.scene.settings.light
        power = float(light.rgb_intensity[channel])
        if light.kind == "directional":
            return {"type": "directional", "direction": (-light.unit_direction).tolist(), "irradiance": power}
        return {"type": "point", "position": [float(x) for x in light.position], "intensity": power}

    def _sensor(self) -> dict[str, Any]:
        mi, camera, options = self.mi, self.camera, self.options
        return {
            "type": "perspective",
            "fov": float(camera.view_angle),
            "fov_axis": "y",
            "near_clip": 1e-3,
            "far_clip": 1e7,
            "to_world": mi.ScalarTransform4f().look_at(
                origin=list(camera.position), target=list(camera.focal_point), up=list(camera.view_up)
            ),
            "sampler": {"type": "independent", "sample_count": options.pass_spp},
            "film": {
                "type": "hdrfilm",
                "width": options.width,
                "height": options.height,
                "rfilter": {"type": "box"},
                "pixel_format": "luminance" if mi.variant().endswith("mono") else "rgb",
            },
        }

    def build(self, channel: int) -> Any:
        mi = self.mi
        mesh = self.scene.mesh
        props = mi.Properties()
        props["bsdf"] = mi.load_dict(self._boundary())
        props["interior"] = mi.load_dict(self._medium(channel))
        shape = mi.Mesh("object", len(mesh.vertices), len(mesh.faces), props=props)
        params = mi.traverse(shape)
        # The buffers' own types: mi.Float in the JIT variants, Dr.Jit's dynamic scalar arrays in scalar ones.
        for key, values in (
            ("vertex_positions", mesh.vertices.astype(np.float32)),
            ("faces", mesh.faces.astype(np.uint32)),
        ):
            params[key] = type(params[key])(np.ascontiguousarray(values).ravel())
        params.update()
        return mi.load_dict(
            {
                "type": "scene",
                "integrator": {
                    "type": "volpath",
                    "max_depth": self.options.max_depth,
                    "rr_depth": self.options.rr_depth,
                },
                "object": shape,
                "light": self._emitter(channel),
                "sensor": self._sensor(),
            }
        )


def _grey(mi: Any, spectrum: Any) -> NDArray[np.float64]:
    """One value per lane from a mono or (grey) RGB spectrum."""
    array = np.asarray(spectrum if mi.variant().endswith("mono") else spectrum[0], dtype=np.float64)
    return array.reshape(-1)


def _render_pass_rays(mi: Any, scene: Any, rays: NDArray[np.float32], spp: int, seed: int) -> NDArray[np.float64]:
    """Mean over ``spp`` samples of the radiance along each given ray, ``(n,)``."""
    n = len(rays)
    sampler = mi.load_dict({"type": "independent"})
    sampler.seed(seed, n * spp)
    tiled = np.tile(rays, (spp, 1))
    ray = mi.Ray3f(
        mi.Point3f(*(mi.Float(np.ascontiguousarray(tiled[:, k])) for k in range(3))),
        mi.Vector3f(*(mi.Float(np.ascontiguousarray(tiled[:, 3 + k])) for k in range(3))),
    )
    spectrum, _, _ = scene.integrator().sample(scene, sampler, ray, None, True)
    return _grey(mi, spectrum).reshape(spp, n).mean(axis=0)


def _render_pass_sensor(mi: Any, scene: Any, spp: int, seed: int) -> NDArray[np.float64]:
    image = np.asarray(mi.render(scene, spp=spp, seed=seed), dtype=np.float64)
    return image[..., 0].reshape(-1)


def object_mask(mesh: Any, camera: Camera, width: int, height: int) -> NDArray[np.bool_]:
    """Pixels whose centre ray hits the mesh (the raster's mask)."""
    from sss_core.plugins import render_linear_image

    return render_linear_image(mesh, np.zeros(len(mesh.vertices)), camera, width, height)[1]


def project_to_vertices(
    mesh: Any, image: NDArray[np.float64], camera: Camera
) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """Each camera-visible vertex takes the image pixel it projects to; hidden vertices 0."""
    from sss_core.plugins import ray_hit_distances

    height, width = image.shape[:2]
    row, col, _, inside = camera.project(mesh.vertices, width, height)
    eye = np.asarray(camera.position, float)
    offset = mesh.vertices - eye
    distance = np.linalg.norm(offset, axis=1)
    directions = offset / np.maximum(distance, 1e-12)[:, None]
    t_hit = ray_hit_distances(mesh, np.broadcast_to(eye, offset.shape), directions)
    visible = inside & (t_hit >= distance * (1.0 - 1e-3) - 1e-3)
    values = np.zeros((len(mesh.vertices), image.shape[2]))
    values[visible] = image[row[visible], col[visible]]
    return values, visible


class PathTracedMethod:
    """Mitsuba 3 ``volpath`` reference (see the module documentation)."""

    name = "path-traced"
    label = "Path-traced reference (Mitsuba 3)"
    options_type = PathTracedOptions

    def estimate(
        self,
        scene: SceneResult,
        *,
        camera: Camera | None = None,
        options: Mapping[str, Any] | None = None,
        progress: ProgressCallback | None = None,
    ) -> MethodEstimate:
        """Render the reference image of ``scene`` seen by ``camera`` (default: ``default_camera(scene.mesh)``)."""
        start = time.perf_counter()
        report = progress or no_progress
        opts = PathTracedOptions.from_mapping(options, material=scene.settings.material)
        camera = camera if camera is not None else default_camera(scene.mesh)
        mi, variant = mitsuba()
        sampling = "sensor" if variant.startswith("scalar") else opts.sampling
        key = scene_key(scene, camera, opts, variant, str(mi.__version__)) + ("-s" if sampling != opts.sampling else "")
        found = None
        if opts.cache:
            found = cache.read_npz(CACHE_KIND, key, required=CACHE_ARRAYS,
                                   check=lambda arrays: _check_entry(arrays, opts.width, opts.height))
            if found.arrays is not None:
                image = np.asarray(found.arrays["image"], dtype=np.float64)
                variance = np.asarray(found.arrays["variance"], dtype=np.float64)
                halves = np.asarray(found.arrays["halves"], dtype=np.float64)
                info = json.loads(str(found.arrays["info"]))
                report(1.0, "from the cache")
                vertex, visible = project_to_vertices(scene.mesh, image, camera)
                info.update(cache="hit", cache_file=str(found.path), visible_vertices=int(visible.sum()))
                elapsed = (time.perf_counter() - start) * 1000.0
                return MethodEstimate(vertex, image=image, timings_ms={"total": elapsed}, info=info,
                                      image_variance=_known(variance, info), image_halves=_known(halves, info))
        outdated = found is not None and found.status == "damaged" and found.reason.startswith(OutdatedEntry.__name__)
        if outdated:
            report(0.0, "the cached reference lacks its half images: rendering it again")
        image, variance, halves, info, timings = self._render(mi, variant, sampling, scene, camera, opts, report)
        if opts.cache:
            stored = cache.write_npz(CACHE_KIND, key, {"image": image, "variance": variance, "halves": halves,
                                                       "info": np.array(json.dumps(info))},
                                     required=CACHE_ARRAYS, compressed=True,
                                     check=lambda arrays: _check_entry(arrays, opts.width, opts.height))
            if stored.status == "kept":  # another process rendered it first: use its image, as every other one will
                image = np.asarray(stored.arrays["image"], dtype=np.float64)
                variance = np.asarray(stored.arrays["variance"], dtype=np.float64)
                halves = np.asarray(stored.arrays["halves"], dtype=np.float64)
                info = {**json.loads(str(stored.arrays["info"])), "cache_kept": "another process's, stored first"}
            if stored.path is not None:
                info["cache_file"] = str(stored.path)
        info["cache"] = "off" if found is None else found.status  # "miss", or "damaged" (removed, rendered again)
        if outdated:
            info.update(cache="outdated", cache_outdated=OUTDATED_REASON)
        elif found is not None and found.status == "damaged":
            info["cache_damaged"] = found.reason
        vertex, visible = project_to_vertices(scene.mesh, image, camera)
        info["visible_vertices"] = int(visible.sum())
        timings["total"] = (time.perf_counter() - start) * 1000.0
        return MethodEstimate(vertex, image=image, timings_ms=timings, info=info,
                              image_variance=_known(variance, info), image_halves=_known(halves, info))

    def _render(
        self,
        mi: Any,
        variant: str,
        sampling: str,
        scene: SceneResult,
        camera: Camera,
        opts: PathTracedOptions,
        progress: ProgressCallback,
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], dict[str, Any], dict[str, float]]:
        width, height = opts.width, opts.height
        t0 = time.perf_counter()
        builder = _Scenes(mi, scene, camera, opts)
        rays = camera.rays(width, height).reshape(-1, 6).astype(np.float32)
        mask = object_mask(scene.mesh, camera, width, height).reshape(-1)
        t_build = time.perf_counter()
        channel_scenes = [builder.build(channel) for channel in range(3)]
        build_ms = (time.perf_counter() - t_build) * 1000.0
        render_ms = 0.0
        sums = PassSums(height * width)
        target = opts.target_noise
        sizes = pass_sizes(opts.spp, opts.pass_spp)
        # Progress: the pilot is the whole job without a target; with one, each round's share of the planned total.
        planned = opts.spp
        rounds = 0
        noise: float | None = None
        while sizes:
            rounds += 1
            first_pass = sums.passes
            t_render = time.perf_counter()
            for index, spp in enumerate(sizes):
                seed = opts.seed * 1_000_003 + first_pass + index
                for channel in range(3):
                    # The same random numbers in every channel: their noise is correlated, so it shows as grey
                    # speckle rather than colour speckle, and each channel on its own is as unbiased as before.
                    if sampling == "sensor":
                        values = _render_pass_sensor(mi, channel_scenes[channel], spp, seed)
                    else:
                        values = _render_pass_rays(mi, channel_scenes[channel], rays, spp, seed)
                    sums.add(channel, values, spp)
                    what = f"round {rounds}, " if target is not None else ""
                    progress(min((sums.samples + spp * (channel + 1) / 3.0) / planned, 1.0),
                             f"{what}pass {first_pass + index + 1}/{first_pass + len(sizes)}, {'RGB'[channel]} channel")
                sums.count(spp)
            render_ms += (time.perf_counter() - t_render) * 1000.0
            image_flat, variance_flat = sums.mean(), sums.variance_of_mean()
            samples, passes = sums.samples, sums.passes
            noise = relative_noise_on_mask(image_flat, variance_flat, mask, passes)
            sizes = []
            if target is not None and rounds < TARGET_ROUNDS:
                sizes = next_round(samples, noise, target=target, max_spp=opts.max_spp, pass_spp=opts.pass_spp)
                planned = samples + sum(sizes)
        image: NDArray[np.float64] = image_flat.reshape(height, width, 3)
        variance: NDArray[np.float64] = variance_flat.reshape(height, width, 3)
        halves: NDArray[np.float64] = sums.halves().reshape(2, height, width, 3)
        info: dict[str, Any] = {
            "renderer": f"Mitsuba {mi.__version__} volpath",
            "variant": variant,
            "sampling": sampling,
            "spp": samples,
            "passes": passes,
            "width": width,
            "height": height,
            "max_depth": opts.max_depth,
            "rr_depth": opts.rr_depth,
            "boundary": opts.boundary
            if opts.boundary == "index-matched"
            else f"rough dielectric eta {opts.eta} alpha {opts.roughness}",
            "medium": "grid (gridvolume)" if builder.grid_medium else "homogeneous",
            "material": scene.material.description,
            "relative_noise": noise,
            "noise_estimate": "variance of the mean from the spread of the independent passes",
            "half_spp": list(sums.half_samples),
            "vertex_radiance": "reference pixel at camera-visible vertices, 0 at hidden ones",
            "render_s": (time.perf_counter() - t0),
        }
        if target is not None:
            info.update(target_noise=target, pilot_spp=opts.spp, max_spp=opts.max_spp, rounds=rounds,
                        target_noise_reached=noise is not None and noise <= target)
        return image, variance, halves, info, {"build_scene": build_ms, "render": render_ms}


def _known(values: NDArray[np.float64], info: Mapping[str, Any]) -> NDArray[np.float64] | None:
    """The variance (or the halves) where the passes measured it (two or more); None (unknown) for a single pass."""
    return values if int(info.get("passes", 0)) >= 2 else None
