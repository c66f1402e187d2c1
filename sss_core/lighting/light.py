"""Lights and the reflective shadow map seen from them.

The reflective shadow map is a ``(H, W, 4)`` image seen from the light, one
ray per pixel centre: channels 0-2 hold the world position (mm) of the first
surface hit, channel 3 holds N·L with the face normal (0 where nothing is hit
or the surface faces away). A directional light uses an orthographic map
covering the object's bounding sphere; a point light a perspective map whose
cone just holds it.

The first hits are found by rasterizing the triangles into a depth buffer
(``method="raster"``, the default; the kernels are in
:mod:`sss_core.lighting.shadow_raster`): a pixel centre belongs to a triangle by the
same edge functions and tie rule as the ``scan`` voxelizer, so a ray through
a shared edge hits exactly one of its triangles, and the nearest triangle
wins. That is the first hit of the pixel's ray, as Open3D's
``RaycastingScene.cast_rays`` (``method="rays"``) finds it, in float64 rather
than float32, and ten times faster. Both use the same rays, positions and N·L.

The seeds the map gives are made in :mod:`sss_core.lighting.seeds`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, fields
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from sss_core.errors import SSSInputError
from sss_core.geometry.mesh import Mesh
from sss_core.geometry.voxelize import o3d_tensor
from sss_core.lighting.shadow_raster import _rasterize_nearest, _shade_shadow_map
from sss_core.options import check_fields, option

LightKind = Literal["directional", "point"]
ShadowMapMethod = Literal["raster", "rays"]

#: Where the default light comes from (towards the light), degrees: azimuth in the xy plane from +x towards +y,
#: elevation towards +z. The default camera looks along +y, so a light at azimuth 75° sits behind the object.
DEFAULT_LIGHT_AZIMUTH_DEG = 75.0
DEFAULT_LIGHT_ELEVATION_DEG = 25.0
#: A point light's default distance from the object's centre, mm.
POINT_LIGHT_DISTANCE_MM = 150.0
#: The largest light coordinate, direction component, intensity and colour factor a scene may ask for.
MAX_COORDINATE_MM, MAX_INTENSITY, MAX_COLOUR = 1e6, 1e6, 1e3


def light_direction(azimuth_deg: float, elevation_deg: float) -> tuple[float, float, float]:
    """Unit vector towards the light from azimuth (xy plane, from +x towards +y) and elevation (towards +z).

    Examples
    --------
    >>> from sss_core.lighting.light import light_direction
    >>> [round(c, 6) + 0.0 for c in light_direction(180.0, 0.0)]
    [-1.0, 0.0, 0.0]
    """
    az, el = math.radians(azimuth_deg), math.radians(elevation_deg)
    return (math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el))


#: Towards the default light: from behind and a little above.
DEFAULT_LIGHT_DIRECTION = light_direction(DEFAULT_LIGHT_AZIMUTH_DEG, DEFAULT_LIGHT_ELEVATION_DEG)
#: A point light's default position: the default direction, ``POINT_LIGHT_DISTANCE_MM`` away.
DEFAULT_LIGHT_POSITION: tuple[float, float, float] = (POINT_LIGHT_DISTANCE_MM * DEFAULT_LIGHT_DIRECTION[0],
                                                      POINT_LIGHT_DISTANCE_MM * DEFAULT_LIGHT_DIRECTION[1],
                                                      POINT_LIGHT_DISTANCE_MM * DEFAULT_LIGHT_DIRECTION[2])


def _unit(vector: tuple[float, float, float] | NDArray[np.floating], what: str) -> NDArray[np.float64]:
    v = np.asarray(vector, dtype=np.float64).reshape(3)
    length = float(np.linalg.norm(v))
    if not np.isfinite(length) or length == 0.0:
        raise SSSInputError(f"The {what} must be a non-zero finite vector; got {tuple(v.tolist())}.")
    return v / length


@dataclass(frozen=True)
class Light:
    """A directional or point light.

    Parameters
    ----------
    kind : {"directional", "point"}, default: "directional"
    direction : tuple of float, default: :data:`DEFAULT_LIGHT_DIRECTION`
        For a directional light, the direction from the object *towards* the
        light (the L of N·L); the default is from behind and a little above
        (azimuth 75°, elevation 25°); (-1, 0, 0) lights the object from the left.
    position : tuple of float, default: :data:`DEFAULT_LIGHT_POSITION`
        For a point light, its position in mm (the default direction, 150 mm away).
    intensity : float, default: 1.0
        Irradiance on a surface facing a directional light, or radiant
        intensity (per steradian) of a point light; r is in mm.
    colour : tuple of float, default: (1, 1, 1)
        RGB scale of the intensity.
    """

    kind: LightKind = option("directional", flag="--light",
                             help="directional: parallel light from --light-dir (default); point: a lamp at --light-pos")
    direction: tuple[float, float, float] = option(DEFAULT_LIGHT_DIRECTION, minimum=-MAX_COORDINATE_MM,
                                                   maximum=MAX_COORDINATE_MM, non_zero=True, flag="--light-dir",
                                                   help="direction towards a directional light, X,Y,Z (default: from "
                                                        "behind, a little above)")
    position: tuple[float, float, float] = option(DEFAULT_LIGHT_POSITION, minimum=-MAX_COORDINATE_MM,
                                                  maximum=MAX_COORDINATE_MM, flag="--light-pos",
                                                  help="point light position in mm, X,Y,Z (default: the default "
                                                       "direction, 150 mm away)")
    intensity: float = option(1.0, above=0.0, maximum=MAX_INTENSITY, flag="--intensity",
                              help="I: the irradiance on a face turned to a directional light, or a point light's "
                                   "radiant intensity per steradian, r in mm (default 1)")
    colour: tuple[float, float, float] = option((1.0, 1.0, 1.0), minimum=0.0, maximum=MAX_COLOUR, non_zero=True,
                                                flag="--light-colour", help="R,G,B scale of the intensity")

    @staticmethod
    def from_dict(values: object) -> Light:
        """A light from a table (a session file's), every value checked against its declaration; one sentence if not.

        Examples
        --------
        >>> from sss_core.lighting.light import Light
        >>> Light.from_dict({"kind": "point", "position": [0, -100, 0]}).position
        (0.0, -100.0, 0.0)
        """
        if not isinstance(values, Mapping):
            raise SSSInputError(f"The light must be a table with kind, direction, position, intensity and colour; got "
                                f"{type(values).__name__}.")
        declared = {item.name: item for item in fields(Light)}
        unknown = sorted(str(key) for key in values if key not in declared)
        if unknown:
            raise SSSInputError(f"Unknown light settings {unknown}; known ones are {sorted(declared)}.")
        return Light(**check_fields(Light, values, lambda name: f"The light's {name}"))

    def __post_init__(self) -> None:
        if self.kind not in ("directional", "point"):
            raise SSSInputError(f"Unknown light kind '{self.kind}'; use 'directional' or 'point'.")
        if self.kind == "directional":
            _unit(self.direction, "light direction")
        if not np.all(np.isfinite(self.position)):
            raise SSSInputError(f"The light position must be finite; got {self.position}.")
        if not np.isfinite(self.intensity) or self.intensity <= 0:
            raise SSSInputError(f"The light intensity must be a positive number; got {self.intensity}.")
        colour = np.asarray(self.colour, dtype=np.float64)
        if colour.shape != (3,) or not np.all(np.isfinite(colour)) or np.any(colour < 0) or not colour.any():
            raise SSSInputError(f"The light colour must be three non-negative numbers, not all zero; got {self.colour}.")

    @property
    def rgb_intensity(self) -> NDArray[np.float64]:
        """I per channel: intensity times colour, ``(3,)``."""
        return float(self.intensity) * np.asarray(self.colour, dtype=np.float64)

    @property
    def unit_direction(self) -> NDArray[np.float64]:
        """Unit vector towards a directional light."""
        return _unit(self.direction, "light direction")

    def direct_irradiance(self, points: NDArray[np.floating], normals: NDArray[np.floating]) -> NDArray[np.float64]:
        """Unshadowed Lambertian irradiance I · max(0, N·L) (÷ r² for a point light) at points, ``(n, 3)``.

        The direct term a picture may add to the method's radiance (a view's
        ``reflection``); ``normals`` are unit normals at ``points`` (mm).

        Examples
        --------
        >>> import numpy as np
        >>> from sss_core.lighting.light import Light
        >>> light = Light(direction=(0.0, 0.0, 1.0), intensity=2.0)
        >>> light.direct_irradiance(np.zeros((2, 3)), np.array([[0.0, 0.0, 1.0], [0.0, 0.0, -1.0]]))
        array([[2., 2., 2.],
               [0., 0., 0.]])
        """
        points = np.asarray(points, dtype=np.float64)
        if self.kind == "directional":
            towards = np.broadcast_to(self.unit_direction, points.shape)
            falloff = np.ones(len(points))
        else:
            offset = np.asarray(self.position, dtype=np.float64) - points
            r2 = np.maximum(np.sum(offset**2, axis=1), 1e-12)
            towards = offset / np.sqrt(r2)[:, None]
            falloff = 1.0 / r2
        n_dot_l = np.maximum(np.einsum("ij,ij->i", np.asarray(normals, dtype=np.float64), towards), 0.0)
        return np.asarray((n_dot_l * falloff)[:, None] * self.rgb_intensity[None, :], dtype=np.float64)


@dataclass(frozen=True, eq=False)
class ShadowMapFrame:
    """Where a shadow map looks from and how its pixels lie: what every user of the map needs to know.

    Pixel (row, col) has map coordinates px = (col + ½)/n · 2 − 1 and
    py = 1 − (row + ½)/n · 2 in [−1, 1] (row 0 at the top). A directional
    light's map is orthographic: the pixel's ray starts at
    ``eye + scale (px u + py v)`` on the plane perpendicular to the light and
    runs along ``w``, and the pixel covers a square of ``(2 scale / n)²`` mm²
    of that plane. A point light's map is a perspective one from
    ``eye`` (the light): the ray runs along ``w + scale (px u + py v)``, and
    the pixel covers the solid angle of its square on the plane at unit
    distance along ``w``, exactly (:meth:`pixel_footprint`).

    Parameters
    ----------
    kind : {"directional", "point"}
    centre : numpy.ndarray
        ``(3,)`` centre of the sphere the map covers, mm.
    radius : float
        Its radius, mm.
    eye : numpy.ndarray
        ``(3,)`` the centre of the map's plane (directional, 1.5 radii from the
        centre towards the light) or the light's position (point), mm.
    u, v : numpy.ndarray
        ``(3,)`` unit vectors along the map's columns and up its rows.
    w : numpy.ndarray
        ``(3,)`` unit vector the rays travel along (the map's axis): −L for a
        directional light, from the light towards the centre for a point light.
    scale : float
        Half the map's width: in mm on the plane (directional) or the tangent
        of the half-angle of its cone (point).
    resolution : int
        Pixels per side, n.
    """

    kind: LightKind
    centre: NDArray[np.float64]
    radius: float
    eye: NDArray[np.float64]
    u: NDArray[np.float64]
    v: NDArray[np.float64]
    w: NDArray[np.float64]
    scale: float
    resolution: int

    def pixel_footprint(self, rows: NDArray[np.integer], cols: NDArray[np.integer]) -> NDArray[np.float64]:
        """Each given pixel's measure: mm² of the plane facing the light, or steradians seen from a point light.

        The solid angle of the pixel's rectangle [x₀, x₁] × [y₀, y₁] on the
        plane at unit distance is F(x₁, y₁) − F(x₀, y₁) − F(x₁, y₀) + F(x₀, y₀)
        with F(x, y) = atan(x y / sqrt(1 + x² + y²)), so the pixels of a map
        add up to the solid angle of its whole square, to rounding.

        Examples
        --------
        >>> import numpy as np
        >>> from sss_core.geometry.models import load_sphere
        >>> from sss_core.lighting.light import Light, render_shadow_map
        >>> frame = render_shadow_map(load_sphere(), Light(kind="point", position=(0, 0, 5)), resolution=8).frame
        >>> rows, cols = np.divmod(np.arange(64), 8)
        >>> whole = 4 * np.arcsin(frame.scale**2 / (1 + frame.scale**2))  # a square of half-width scale at distance 1
        >>> bool(np.isclose(frame.pixel_footprint(rows, cols).sum(), whole, rtol=1e-12))
        True
        """
        rows = np.asarray(rows, dtype=np.int64)
        cols = np.asarray(cols, dtype=np.int64)
        pitch = 2.0 * self.scale / self.resolution
        if self.kind == "directional":
            return np.full(rows.shape, pitch * pitch)
        x0 = np.asarray(cols * pitch - self.scale, dtype=np.float64)
        y0 = np.asarray(self.scale - (rows + 1) * pitch, dtype=np.float64)
        x1, y1 = x0 + pitch, y0 + pitch

        def corner(x: NDArray[np.float64], y: NDArray[np.float64]) -> NDArray[np.float64]:
            return np.asarray(np.arctan(x * y / np.sqrt(1.0 + x * x + y * y)), dtype=np.float64)

        solid_angle = corner(x1, y1) - corner(x0, y1) - corner(x1, y0) + corner(x0, y0)
        return np.asarray(solid_angle, dtype=np.float64)

    def check_light(self, light: Light) -> None:
        """Refuse, with one sentence, a light whose geometry is not the one this map was traced from."""
        if light.kind == self.kind:
            if light.kind == "directional" and np.allclose(-self.w, light.unit_direction, rtol=0.0, atol=1e-12):
                return
            if light.kind == "point" and np.allclose(self.eye, light.position, rtol=1e-12, atol=1e-12):
                return
        where = tuple(light.direction) if light.kind == "directional" else tuple(light.position)
        raise SSSInputError(
            f"The shadow map was traced from another light than the {light.kind} light at {where}; "
            "trace it again for this light."
        )


@dataclass(frozen=True, eq=False)
class ShadowMap:
    """A reflective shadow map.

    Parameters
    ----------
    data : numpy.ndarray
        ``(H, W, 4)`` float32: world position (mm, NaN where no hit) and N·L.
    distance : numpy.ndarray
        ``(H, W)`` float32 distance from the light plane or point to the hit (inf where none).
    frame : ShadowMapFrame
        Where the map looks from and what each pixel covers.
    """

    data: NDArray[np.float32]
    distance: NDArray[np.float32]
    frame: ShadowMapFrame

    @property
    def position(self) -> NDArray[np.float32]:
        """World position channels, ``(H, W, 3)``."""
        return self.data[..., :3]

    @property
    def n_dot_l(self) -> NDArray[np.float32]:
        """N·L channel, ``(H, W)``."""
        return self.data[..., 3]

    @property
    def lit(self) -> NDArray[np.bool_]:
        """Pixels whose hit faces the light, ``(H, W)``."""
        return self.data[..., 3] > 0


def embedded_shadow_map(light: Light, mesh: Mesh) -> ShadowMap:
    """The map of a point light inside the object: one pixel with no hit, framed at the light.

    Nothing is traced: the light is its own seed (:func:`~sss_core.lighting.seeds.seeds_at_light`),
    so the map carries only the frame (the light's position, for
    :meth:`ShadowMapFrame.check_light`), and no pixel is lit.

    Examples
    --------
    >>> from sss_core.geometry.models import load_sphere
    >>> from sss_core.lighting.light import Light, embedded_shadow_map
    >>> rsm = embedded_shadow_map(Light(kind="point", position=(0, 0, 0)), load_sphere())
    >>> rsm.data.shape, bool(rsm.lit.any())
    ((1, 1, 4), False)
    """
    centre, radius = bounding_sphere(mesh)
    eye = np.asarray(light.position, dtype=np.float64)
    w = np.array([0.0, 0.0, 1.0])
    u, v = _basis(-w)
    frame = ShadowMapFrame("point", centre, radius, eye, u, v, w, 1.0, 1)
    data = np.full((1, 1, 4), np.nan, dtype=np.float32)
    data[..., 3] = 0.0
    return ShadowMap(data, np.full((1, 1), np.inf, dtype=np.float32), frame)


def _basis(axis: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    helper = np.array([0.0, 0.0, 1.0]) if abs(axis[2]) < 0.9 else np.array([0.0, 1.0, 0.0])
    u = np.cross(helper, axis)
    u /= np.linalg.norm(u)
    return u, np.cross(axis, u)


def bounding_sphere(mesh: Mesh) -> tuple[NDArray[np.float64], float]:
    """The sphere the shadow map covers: centre of the bounding box and the farthest vertex from it, in mm.

    The radius has 0.1 % to spare, so no vertex falls on the map's border.
    Worked out once per mesh (every light change frames its map by it).
    """

    def compute(mesh: Mesh) -> tuple[NDArray[np.float64], float]:
        lower, upper = mesh.bounds
        centre = (lower + upper) / 2.0
        return centre, float(np.linalg.norm(mesh.vertices - centre, axis=1).max()) * 1.001

    return mesh.derived("bounding sphere", compute)


def shadow_map_resolution_for(
    voxel_size: float, radius: float, *, pixels_per_voxel: float = 3.0, multiple: int = 32
) -> int:
    """Shadow-map pixels per side that put ``pixels_per_voxel`` pixels across a voxel (for a directional light).

    The orthographic map spans the bounding sphere's diameter, so this is
    ``pixels_per_voxel · 2 radius / voxel_size`` rounded up to a multiple of
    ``multiple``, and clipped to the 16 to 8192 that :func:`render_shadow_map`
    takes. A point light's perspective map spreads the same pixels over the
    same sphere seen from closer, so it is at least as fine on the lit side.

    Why 3: a seed is an occupied voxel that some lit hit falls in (or next
    to), so the seed set fills in as the map gets finer. On the bunny,
    against a map of 12 pixels per voxel, 2 pixels per voxel miss 7 % of the
    seed irradiance (mostly seeds one voxel deeper than their neighbours) and
    move the mean vertex radiance by up to 0.7 %; 3 pixels miss 3 % and move
    it by under 0.1 %, as the fixed 512² map does at R = 128 (3 px/voxel
    there, but 1.5 at R = 256, where it misses 11 %).

    Parameters
    ----------
    voxel_size : float
        The grid's voxel edge length h in mm.
    radius : float
        The mesh's bounding-sphere radius in mm (:func:`bounding_sphere`).
    pixels_per_voxel : float, default: 3.0
        Map pixels per voxel edge.
    multiple : int, default: 32
        Round the side up to a multiple of this.

    Examples
    --------
    >>> from sss_core.lighting.light import shadow_map_resolution_for
    >>> shadow_map_resolution_for(50.0 / 128, 33.5)
    544
    """
    if not np.isfinite(voxel_size) or voxel_size <= 0 or not np.isfinite(radius) or radius <= 0:
        raise SSSInputError(
            f"The voxel size and bounding radius must be positive millimetres; got {voxel_size} and {radius}."
        )
    if not pixels_per_voxel > 0 or multiple < 1:
        raise SSSInputError(
            f"pixels_per_voxel must be positive and multiple at least 1; got {pixels_per_voxel} and {multiple}."
        )
    side = pixels_per_voxel * 2.0 * radius / voxel_size
    rounded = int(np.ceil(side / multiple - 1e-9)) * multiple
    return int(min(max(rounded, 16), 8192))


def shadow_map_frame(
    mesh: Mesh, light: Light, resolution: int, *, sphere: tuple[NDArray[np.floating], float] | None = None
) -> ShadowMapFrame:
    """The one framing rule of the shadow map: the map just covers a sphere around the mesh.

    A directional light's orthographic map is the sphere's square of side
    2 radius, on a plane 1.5 radii from the centre towards the light; a point
    light's perspective map is the square cone from the light that just holds
    the sphere (the light must be outside it).

    Parameters
    ----------
    mesh : Mesh
    light : Light
    resolution : int
        Pixels per side.
    sphere : (centre, radius), optional
        The sphere to cover, in mm; default :func:`bounding_sphere`. It must
        hold every vertex.

    Examples
    --------
    >>> from sss_core.geometry.models import load_sphere
    >>> from sss_core.lighting.light import Light, shadow_map_frame
    >>> frame = shadow_map_frame(load_sphere(radius=10.0), Light(direction=(0, 0, 1)), 64)
    >>> frame.w.tolist(), round(frame.scale, 2)
    ([-0.0, -0.0, -1.0], 10.01)
    """
    if sphere is None:
        centre, radius = bounding_sphere(mesh)
    else:
        centre, radius = np.asarray(sphere[0], dtype=np.float64).reshape(3), float(sphere[1])
        farthest = float(np.linalg.norm(mesh.vertices - centre, axis=1).max())
        if not (np.all(np.isfinite(centre)) and np.isfinite(radius) and farthest < radius):
            raise SSSInputError(
                f"The shadow map's sphere (radius {radius} mm around {tuple(np.round(centre, 3).tolist())}) must "
                f"hold the whole mesh, whose farthest vertex is {farthest:.3f} mm from that centre; make it larger."
            )
    if light.kind == "directional":
        towards = light.unit_direction
        u, v = _basis(towards)
        return ShadowMapFrame("directional", centre, radius, centre + towards * (radius * 1.5), u, v, -towards,
                              radius, int(resolution))
    eye = np.asarray(light.position, dtype=np.float64)
    to_centre = centre - eye
    dist = float(np.linalg.norm(to_centre))
    if dist <= radius:
        raise SSSInputError(
            f"The point light at ({', '.join(f'{c:g}' for c in light.position)}) mm is inside the object's bounding "
            f"sphere (radius {radius:.1f} mm around ({', '.join(f'{c:.1f}' for c in centre)})); move it further out, "
            f"or into the object itself (a light there is its own seed)."
        )
    w = to_centre / dist
    u, v = _basis(-w)
    return ShadowMapFrame("point", centre, radius, eye, u, v, w, float(np.tan(np.arcsin(radius / dist))),
                          int(resolution))


def render_shadow_map(
    mesh: Mesh, light: Light, *, resolution: int = 512, scene: object | None = None,
    method: ShadowMapMethod = "raster", cull_back_faces: bool = False,
    sphere: tuple[NDArray[np.floating], float] | None = None,
) -> ShadowMap:
    """Trace the reflective shadow map of a mesh from a light.

    Parameters
    ----------
    mesh : Mesh
        The object in mm.
    light : Light
    resolution : int, default: 512
        Pixels along each side of the map (:func:`shadow_map_resolution_for`
        gives one that follows the voxel size).
    scene : open3d.t.geometry.RaycastingScene, optional
        For ``method="rays"``: a scene already holding the mesh, to skip rebuilding its BVH.
    method : {"raster", "rays"}, default: "raster"
        Rasterize the triangles into a depth buffer (numba), or cast the
        pixels' rays with Open3D (see the module doc); the same first hits.
    cull_back_faces : bool, default: False
        For ``method="raster"``: draw only the faces turned towards the light,
        half the work. The same map for a closed, outward-oriented mesh (what
        :func:`~sss_core.geometry.mesh.check_and_repair` gives), whose first hit seen
        from outside is always a face turned towards the viewer; a pixel can
        only differ where a face and the back face meeting it at the outline
        are at one depth to rounding, which then gives a lit hit with N·L ≈ 0
        instead of an unlit one. Leave it off for an open or inside-out mesh.
    sphere : (centre, radius), optional
        The sphere (mm) the map covers, which must hold the mesh; default
        :func:`bounding_sphere` (see :func:`shadow_map_frame`).

    Examples
    --------
    >>> from sss_core.geometry.models import load_sphere
    >>> from sss_core.lighting.light import Light, render_shadow_map
    >>> from sss_core.geometry.mesh import scale_to_mm
    >>> rsm = render_shadow_map(scale_to_mm(load_sphere(), size_mm=20), Light(direction=(0, 0, 1)), resolution=64)
    >>> rsm.data.shape, bool(rsm.n_dot_l.max() > 0.99)
    ((64, 64, 4), True)
    """

    if not 4 <= int(resolution) <= 8192:
        raise SSSInputError(f"The shadow-map resolution must be 4 to 8192 pixels; got {resolution}.")
    if method not in ("raster", "rays"):
        raise SSSInputError(f"Unknown shadow-map method '{method}'; use 'raster' or 'rays'.")
    frame = shadow_map_frame(mesh, light, int(resolution), sphere=sphere)
    n, eye, u, v, w, scale = frame.resolution, frame.eye, frame.u, frame.v, frame.w, frame.scale
    if method == "rays":
        return _shadow_map_by_rays(mesh, scene, frame)
    relative = mesh.vertices - (eye if light.kind == "point" else frame.centre)
    along_u, along_v, along_w = relative @ u, relative @ v, relative @ w
    if light.kind == "directional":
        px, py = along_u / scale, along_v / scale
        key = 1.5 * frame.radius + along_w  # the distance from the ray's start on the map plane
    else:
        # Every vertex is in front of the light (it is outside the bounding sphere), so along_w > 0.
        px, py = along_u / (along_w * scale), along_v / (along_w * scale)
        key = -1.0 / along_w  # 1/depth is affine in screen space; nearest is largest
    screen = np.empty((len(mesh.vertices), 2))
    screen[:, 0] = (px + 1.0) * (n / 2.0) - 0.5
    screen[:, 1] = (n - 1) - ((py + 1.0) * (n / 2.0) - 0.5)
    nearest = np.full((n, n), np.inf)
    face_of = np.full((n, n), -1, dtype=np.int64)
    faces = mesh.faces  # C-ordered int64 already (Mesh makes it so)
    # Face normals, not smoothed vertex normals: a smoothed box would light its sides through its edges.
    normals = mesh.face_normals()
    if not cull_back_faces:
        drawn = np.ones(len(faces), dtype=np.bool_)
    elif light.kind == "directional":
        drawn = normals @ w < 0.0
    else:
        drawn = np.einsum("ij,ij->i", relative[faces[:, 0]], normals) < 0.0  # the light on the face's outer side
    _rasterize_nearest(screen, np.ascontiguousarray(key), faces, drawn, nearest, face_of)
    data = np.empty((n, n, 4), dtype=np.float32)
    distance = np.empty((n, n), dtype=np.float32)
    _shade_shadow_map(face_of, nearest, normals, light.kind == "point", eye, u, v, w, scale, data, distance)
    return ShadowMap(data, distance, frame)


def _shadow_map_by_rays(mesh: Mesh, scene: object | None, frame: ShadowMapFrame) -> ShadowMap:
    """The map by Open3D ray casting, the same rays as :func:`~sss_core.lighting.shadow_raster._shade_shadow_map`."""
    n, eye, u, v, w, scale = frame.resolution, frame.eye, frame.u, frame.v, frame.w, frame.scale
    if scene is None:
        from sss_core.geometry.voxelize import _raycasting_scene

        scene = _raycasting_scene(mesh)
    pixel = (np.arange(n) + 0.5) / n * 2.0 - 1.0
    px, py = np.meshgrid(pixel, pixel[::-1], indexing="xy")
    if frame.kind == "directional":
        origins = eye + scale * (px[..., None] * u + py[..., None] * v)
        directions = np.broadcast_to(w, origins.shape)
    else:
        directions = w + scale * (px[..., None] * u + py[..., None] * v)
        directions = directions / np.linalg.norm(directions, axis=-1, keepdims=True)
        origins = np.broadcast_to(eye, directions.shape)
    rays = np.concatenate([origins, directions], axis=-1).reshape(-1, 6).astype(np.float32)
    hit = scene.cast_rays(o3d_tensor(rays))  # type: ignore[attr-defined]
    t_hit = hit["t_hit"].numpy().reshape(n, n)
    found = np.isfinite(t_hit)
    normals = hit["primitive_normals"].numpy().reshape(n, n, 3).astype(np.float64)
    data = np.full((n, n, 4), np.nan, dtype=np.float32)
    position = origins + directions * np.where(found, t_hit, 0.0)[..., None]
    data[found, :3] = position[found]
    n_dot_l = -np.einsum("ijk,ijk->ij", normals, directions)
    data[..., 3] = np.where(found, np.maximum(n_dot_l, 0.0), 0.0)
    return ShadowMap(data, np.where(found, t_hit, np.inf).astype(np.float32), frame)

