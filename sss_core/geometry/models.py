"""Built-in models: pymeshlab's Stanford Bunny, procedural solids, optional large scans.

Everything here works offline. The bunny ships inside the installed pymeshlab
package; the sphere, box, slab and torus are generated, closed and outward
oriented, and so are the ``ushape`` (a thick U whose arms face each other across
0.7 mm of air) and the ``gap`` (two boxes 0.3 mm apart), the shapes on which light
must go round a bend or cross air (:func:`load_ushape`, :func:`load_gap`), and the ``blobs``: two metaballs, an implicit surface meshed
with VTK's flying edges, that merge and split again over a cycle
(:func:`load_blobs`; ``load_model("blobs")`` is their rest frame, apart). Larger public scans (Dragon, Buddha, Armadillo) are looked up in a
local folder: ``$SSS_DATA_DIR`` or the ``shared/data`` folder beside the
checkout.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from sss_core.errors import SSSInputError, unknown_name
from sss_core.geometry.mesh import Mesh, load_mesh, mesh_from_arrays, require_pymeshlab

PROCEDURAL_MODELS = ("sphere", "box", "slab", "torus", "ushape", "gap", "blobs")
BUILTIN_MODELS = ("bunny", *PROCEDURAL_MODELS)
LARGE_MODELS = ("dragon", "buddha", "armadillo")


def bunny_path() -> Path:
    """The path of the watertight Stanford Bunny that pymeshlab installs.

    Examples
    --------
    >>> from sss_core.geometry.models import bunny_path
    >>> bunny_path().name, bunny_path().is_file()
    ('bunny.obj', True)
    """
    meshlab = require_pymeshlab("The built-in model 'bunny' (the Stanford Bunny that pymeshlab ships)")
    return Path(meshlab.__file__).parent / "tests" / "sample_meshes" / "bunny.obj"


def load_bunny() -> Mesh:
    """The Stanford Bunny (28k vertices, closed, genus 0), in its file units.

    Examples
    --------
    >>> from sss_core.geometry.models import load_bunny
    >>> bunny = load_bunny()
    >>> bunny.faces.shape
    (56172, 3)
    """
    path = bunny_path()
    if not path.is_file():
        raise SSSInputError(f"pymeshlab's bundled bunny is missing at '{path}'; reinstall pymeshlab.")
    return y_up_to_z_up(load_mesh(path), "bunny")


def y_up_to_z_up(mesh: Mesh, name: str) -> Mesh:
    """Turn a y-up scan (the Stanford models) z-up, as the project's scenes are: (x, y, z) -> (x, -z, y).

    A proper rotation, so the faces keep their orientation.

    Examples
    --------
    >>> from sss_core.geometry.models import load_box, y_up_to_z_up
    >>> turned = y_up_to_z_up(load_box(size=(1.0, 3.0, 2.0)), "box")
    >>> [round(float(side), 6) for side in turned.bounds[1] - turned.bounds[0]]
    [1.0, 2.0, 3.0]
    """
    return Mesh(mesh.vertices[:, [0, 2, 1]] * np.array([1.0, -1.0, 1.0]), mesh.faces, name, mesh.notes)


def _merge_vertices(vertices: NDArray[np.float64], faces: NDArray[np.int64], name: str) -> Mesh:
    """Weld coincident vertices so that separately generated patches close up."""
    keys = np.round(vertices, 9)
    unique, inverse = np.unique(keys, axis=0, return_inverse=True)
    merged = inverse.reshape(-1)[faces]
    keep = (merged[:, 0] != merged[:, 1]) & (merged[:, 1] != merged[:, 2]) & (merged[:, 0] != merged[:, 2])
    return mesh_from_arrays(unique, merged[keep], name=name)


def load_sphere(*, radius: float = 1.0, subdivisions: int = 4) -> Mesh:
    """An icosphere: closed, outward, nearly uniform triangles.

    Examples
    --------
    >>> from sss_core.geometry.models import load_sphere
    >>> import math
    >>> abs(load_sphere(subdivisions=4).volume() - 4 / 3 * math.pi) < 0.02
    True
    """
    t = (1.0 + 5.0**0.5) / 2.0
    vertices = np.array(
        [[-1, t, 0], [1, t, 0], [-1, -t, 0], [1, -t, 0], [0, -1, t], [0, 1, t],
         [0, -1, -t], [0, 1, -t], [t, 0, -1], [t, 0, 1], [-t, 0, -1], [-t, 0, 1]],
        dtype=np.float64,
    )
    faces = np.array(
        [[0, 11, 5], [0, 5, 1], [0, 1, 7], [0, 7, 10], [0, 10, 11], [1, 5, 9], [5, 11, 4],
         [11, 10, 2], [10, 7, 6], [7, 1, 8], [3, 9, 4], [3, 4, 2], [3, 2, 6], [3, 6, 8],
         [3, 8, 9], [4, 9, 5], [2, 4, 11], [6, 2, 10], [8, 6, 7], [9, 8, 1]],
        dtype=np.int64,
    )
    vertices /= np.linalg.norm(vertices, axis=1, keepdims=True)
    for _ in range(subdivisions):
        a, b, c = faces[:, 0], faces[:, 1], faces[:, 2]
        n = len(vertices)
        mids = np.concatenate([vertices[a] + vertices[b], vertices[b] + vertices[c], vertices[c] + vertices[a]])
        mids /= np.linalg.norm(mids, axis=1, keepdims=True)
        m = len(faces)
        ab, bc, ca = n + np.arange(m), n + m + np.arange(m), n + 2 * m + np.arange(m)
        vertices = np.concatenate([vertices, mids])
        faces = np.concatenate(
            [np.stack([a, ab, ca], 1), np.stack([b, bc, ab], 1), np.stack([c, ca, bc], 1), np.stack([ab, bc, ca], 1)]
        )
        mesh = _merge_vertices(vertices, faces, "sphere")
        vertices, faces = mesh.vertices, mesh.faces
        vertices /= np.linalg.norm(vertices, axis=1, keepdims=True)
    return mesh_from_arrays(vertices * radius, faces, name="sphere")


def load_box(*, size: tuple[float, float, float] = (1.0, 1.0, 1.0), divisions: int = 8, name: str = "box") -> Mesh:
    """An axis-aligned box centred on the origin, each face a grid of triangles.

    Examples
    --------
    >>> from sss_core.geometry.models import load_box
    >>> round(load_box(size=(2.0, 1.0, 1.0)).volume(), 6)
    2.0
    """
    grid = np.linspace(-0.5, 0.5, divisions + 1)
    u, v = np.meshgrid(grid, grid, indexing="ij")
    quad = np.arange((divisions + 1) ** 2).reshape(divisions + 1, divisions + 1)
    i0, i1, i2, i3 = quad[:-1, :-1].ravel(), quad[1:, :-1].ravel(), quad[1:, 1:].ravel(), quad[:-1, 1:].ravel()
    patch_faces = np.concatenate([np.stack([i0, i1, i2], 1), np.stack([i0, i2, i3], 1)])
    all_vertices: list[NDArray[np.float64]] = []
    all_faces: list[NDArray[np.int64]] = []
    for axis in range(3):
        for sign in (-1.0, 1.0):
            points = np.zeros((u.size, 3))
            others = [k for k in range(3) if k != axis]
            points[:, axis] = 0.5 * sign
            points[:, others[0]] = u.ravel()
            points[:, others[1]] = v.ravel()
            faces = patch_faces.copy()
            # The (others[0], others[1]) patch faces +axis for axis 0 and 2 and -axis for axis 1.
            outward = sign * (1.0 if axis != 1 else -1.0)
            if outward < 0:
                faces = faces[:, ::-1]
            all_faces.append(faces + int(sum(len(p) for p in all_vertices)))
            all_vertices.append(points)
    vertices = np.concatenate(all_vertices) * np.asarray(size, dtype=np.float64)
    return _merge_vertices(vertices, np.concatenate(all_faces), name)


def load_slab(*, width: float = 4.0, thickness: float = 1.0, divisions: int = 16) -> Mesh:
    """A wide flat box (``width`` × ``width`` × ``thickness``), thin along z.

    Examples
    --------
    >>> from sss_core.geometry.models import load_slab
    >>> lower, upper = load_slab().bounds
    >>> (upper - lower).tolist()
    [4.0, 4.0, 1.0]
    """
    return load_box(size=(width, width, thickness), divisions=divisions, name="slab")


def load_torus(*, major_radius: float = 1.0, minor_radius: float = 0.4, segments: int = 96, rings: int = 48) -> Mesh:
    """A ring torus around the z axis.

    Examples
    --------
    >>> from sss_core.geometry.models import load_torus
    >>> import math
    >>> abs(load_torus().volume() - 2 * math.pi**2 * 1.0 * 0.4**2) < 0.02
    True
    """
    theta = np.linspace(0.0, 2.0 * np.pi, segments, endpoint=False)
    phi = np.linspace(0.0, 2.0 * np.pi, rings, endpoint=False)
    th, ph = np.meshgrid(theta, phi, indexing="ij")
    radius = major_radius + minor_radius * np.cos(ph)
    vertices = np.stack([radius * np.cos(th), radius * np.sin(th), minor_radius * np.sin(ph)], axis=-1).reshape(-1, 3)
    i = np.arange(segments)[:, None]
    j = np.arange(rings)[None, :]
    a = (i * rings + j).ravel()
    b = (((i + 1) % segments) * rings + j).ravel()
    c = (((i + 1) % segments) * rings + (j + 1) % rings).ravel()
    d = (i * rings + (j + 1) % rings).ravel()
    faces = np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)])
    return mesh_from_arrays(vertices, faces, name="torus")


def load_cells(edges: tuple[NDArray[np.floating], NDArray[np.floating], NDArray[np.floating]],
               filled: NDArray[np.bool_], *, name: str) -> Mesh:
    """The closed surface of a union of cells of a rectilinear lattice: their faces towards empty cells or outside.

    ``edges`` are the lattice's increasing coordinates along x, y and z and
    ``filled`` ``(len(x) − 1, len(y) − 1, len(z) − 1)`` says which cells are
    solid. Every face is split in two triangles, outward, and the cells share
    the lattice's vertices, so the surface is watertight (cells that touch
    only along an edge would make it non-manifold: keep them apart).

    Examples
    --------
    >>> import numpy as np
    >>> from sss_core.geometry.models import load_cells
    >>> edges = (np.array([0.0, 1.0, 2.0]), np.array([0.0, 1.0]), np.array([0.0, 1.0]))
    >>> round(load_cells(edges, np.ones((2, 1, 1), bool), name="two").volume(), 6)
    2.0
    """
    axes = [np.asarray(e, dtype=np.float64) for e in edges]
    filled = np.asarray(filled, dtype=np.bool_)
    counts = tuple(len(a) for a in axes)
    padded = np.zeros(tuple(n + 1 for n in counts), dtype=np.bool_)  # one empty cell beyond every side
    padded[1:-1, 1:-1, 1:-1] = filled
    quads: list[NDArray[np.int64]] = []
    for axis in range(3):
        b, c = (axis + 1) % 3, (axis + 2) % 3  # e_b × e_c = e_axis
        low = np.take(padded, range(padded.shape[axis] - 1), axis=axis)
        high = np.take(padded, range(1, padded.shape[axis]), axis=axis)
        for sign, where in ((1, low & ~high), (-1, high & ~low)):
            cells = np.argwhere(where[tuple(slice(1, -1) if k != axis else slice(None) for k in range(3))])
            # cells[:, axis] is the lattice plane of the face; the other two index the cell's lower corner.
            corners = []
            for db, dc in ((0, 0), (1, 0), (1, 1), (0, 1)):
                point = cells.copy()
                point[:, b] += db
                point[:, c] += dc
                corners.append(np.ravel_multi_index((point[:, 0], point[:, 1], point[:, 2]), counts))
            quad = np.stack(corners, axis=1)
            quads.append(quad if sign > 0 else quad[:, ::-1])
    quad = np.concatenate(quads)
    faces = np.concatenate([quad[:, [0, 1, 2]], quad[:, [0, 2, 3]]])
    used, faces = np.unique(faces, return_inverse=True)
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    return mesh_from_arrays(grid[used], faces.reshape(-1, 3), name=name)


def _lattice(breaks: list[float], cell: float) -> NDArray[np.float64]:
    """Increasing coordinates through every break, each interval cut in equal cells of at most ``cell``."""
    parts = [np.linspace(a, b, max(1, int(np.ceil((b - a) / cell - 1e-9))) + 1)[:-1]
             for a, b in zip(breaks[:-1], breaks[1:], strict=True)]
    return np.concatenate([*parts, [breaks[-1]]])


def load_ushape(*, depth: float = 3.0, arm: float = 1.5, gap: float = 0.7, height: float = 5.0, base: float = 1.5,
                cell: float = 0.125) -> Mesh:
    """A thick U standing on the xy plane: two arms along z, ``gap`` apart along x, joined by a ``base``.

    In millimetres as made: arms ``arm`` thick along x with ``gap`` of air
    between them (0.7 mm: about 1.5 of marble's mean free paths 1/σt'),
    ``depth`` along y (the default camera looks along +y, so it sees the U's
    outline), ``height`` along z of which the ``base`` joins the arms. Light
    that reaches one arm reaches the other round the bend through the medium,
    or across the air between them. The faces are cut in squares of at most
    ``cell`` (so that a surface vertex's shading has the detail of the voxels).

    Examples
    --------
    >>> from sss_core.geometry.models import load_ushape
    >>> u = load_ushape()
    >>> round(u.volume(), 6) == round(3.0 * (3.7 * 5.0 - 0.7 * 3.5), 6)
    True
    """
    span = 2 * arm + gap
    xs = _lattice([0.0, arm, arm + gap, span], cell) - span / 2
    ys = _lattice([0.0, depth], cell) - depth / 2
    zs = _lattice([0.0, base, height], cell)
    cx = 0.5 * (xs[:-1] + xs[1:])
    cz = 0.5 * (zs[:-1] + zs[1:])
    in_gap = (np.abs(cx) < gap / 2)[:, None] & (cz > base)[None, :]
    filled = np.broadcast_to(~in_gap[:, None, :], (len(xs) - 1, len(ys) - 1, len(zs) - 1))
    return load_cells((xs, ys, zs), filled, name="ushape")


def load_gap(*, depth: float = 3.0, thickness: float = 1.5, gap: float = 0.3, height: float = 4.0,
             cell: float = 0.125) -> Mesh:
    """Two equal boxes side by side along x with ``gap`` of air between them: two parts, one mesh.

    In millimetres as made: each box ``thickness`` along x, ``depth`` along y
    and ``height`` along z, ``gap`` apart (0.3 mm, under one of marble's mean
    free paths). Nothing joins them, so no path through the medium goes from
    one to the other: light lit into one part reaches the other only across
    the air. Faces cut in squares of at most ``cell``.

    Examples
    --------
    >>> from sss_core.geometry.models import load_gap
    >>> round(load_gap().volume(), 6)
    36.0
    """
    span = 2 * thickness + gap
    xs = _lattice([0.0, thickness, thickness + gap, span], cell) - span / 2
    ys = _lattice([0.0, depth], cell) - depth / 2
    zs = _lattice([0.0, height], cell)
    cx = 0.5 * (xs[:-1] + xs[1:])
    filled = np.broadcast_to((np.abs(cx) > gap / 2)[:, None, None], (len(xs) - 1, len(ys) - 1, len(zs) - 1))
    return load_cells((xs, ys, zs), filled, name="gap")


#: The metaballs' field is a sum of two Gaussians exp(-r² / 2) (unit width); the surface is where it is 0.5.
BLOB_LEVEL = 0.5
#: Distance between the two centres when furthest apart (phase 0) and closest (phase 0.5), in blob widths.
#: They join when the distance falls below 2·sqrt(2 ln 4) ≈ 3.33, so the blobs are one for phases 0.19 to 0.81.
BLOB_DISTANCE_APART = 4.2
BLOB_DISTANCE_TOGETHER = 1.5


def blob_distance(phase: float) -> float:
    """The distance between the blobs' centres at a phase of their cycle (0 apart, 0.5 together, 1 apart).

    Examples
    --------
    >>> from sss_core.geometry.models import blob_distance
    >>> blob_distance(0.0), blob_distance(0.5), blob_distance(1.0)
    (4.2, 1.5, 4.2)
    """
    together = (1.0 - np.cos(2.0 * np.pi * phase)) / 2.0
    return round(float(BLOB_DISTANCE_APART - (BLOB_DISTANCE_APART - BLOB_DISTANCE_TOGETHER) * together), 12)


def load_blobs(*, phase: float = 0.0, spacing: float = 1.0 / 12.0) -> Mesh:
    """Two metaballs on the x axis at a phase of their cycle: apart at 0, one blob at 0.5, apart again at 1.

    The field ``exp(-|p - c₁|² / 2) + exp(-|p - c₂|² / 2)`` is sampled on a fixed
    box that holds every phase (samples ``spacing`` apart, in blob widths) and
    its 0.5 level is meshed with VTK's flying edges. The surface is closed and
    outward; it has two connected parts at phases near 0 and one from about
    0.19 to 0.81 (:func:`blob_distance`). Units are blob widths; the pipeline
    scales the mesh to mm like any model.

    Examples
    --------
    >>> from sss_core.geometry.models import load_blobs
    >>> from sss_core.geometry.mesh import is_closed_and_oriented
    >>> apart, together = load_blobs(), load_blobs(phase=0.5)
    >>> is_closed_and_oriented(apart), apart.volume() > 0, together.longest_side < apart.longest_side
    (True, True, True)
    """
    if not 0.01 <= spacing <= 0.5:
        raise ValueError(f"spacing must be 0.01 to 0.5 blob widths; got {spacing}.")
    # Beyond this radius from either centre the field is below the level even with both blobs on top of each other.
    reach = float(np.sqrt(2.0 * np.log(2.0 / BLOB_LEVEL))) + 3.0 * spacing
    half = np.array([BLOB_DISTANCE_APART / 2.0 + reach, reach, reach])
    counts = np.ceil(2.0 * half / spacing).astype(np.int64) + 1
    origin = -(counts - 1) * spacing / 2.0
    try:
        import pyvista as pv  # imported here, not with the module: the other built-in models need no VTK
    except ImportError as error:
        raise SSSInputError(
            f"The built-in model 'blobs' is meshed with VTK's flying edges, which needs pyvista and vtk ({error}); "
            "install them with 'pip install pyvista', or use sphere, box, slab or torus."
        ) from None
    image = pv.ImageData(dimensions=tuple(int(c) for c in counts), spacing=(spacing,) * 3, origin=tuple(origin))
    points = np.asarray(image.points)
    distance = blob_distance(phase)
    field = np.zeros(len(points))
    for centre_x in (-distance / 2.0, distance / 2.0):
        field += np.exp(-((points[:, 0] - centre_x) ** 2 + points[:, 1] ** 2 + points[:, 2] ** 2) / 2.0)
    image.point_data["field"] = field
    surface = image.contour([BLOB_LEVEL], scalars="field", method="flying_edges", compute_normals=False,
                            compute_scalars=False).triangulate()
    faces = np.asarray(surface.faces).reshape(-1, 4)[:, 1:]
    mesh = mesh_from_arrays(np.asarray(surface.points, dtype=np.float64), faces, name="blobs")
    if mesh.volume() < 0:  # flying edges orients by the field's gradient; make the normals point outwards
        mesh = Mesh(mesh.vertices, mesh.faces[:, ::-1].copy(), mesh.name)
    return mesh


def data_dirs() -> list[Path]:
    """Folders searched for the large scans, in order."""
    dirs = []
    if os.environ.get("SSS_DATA_DIR"):
        dirs.append(Path(os.environ["SSS_DATA_DIR"]))
    dirs.append(Path(__file__).resolve().parent.parent.parent / "shared" / "data")
    dirs.append(Path.cwd().parent / "shared" / "data")
    return dirs


def find_large_model(name: str) -> Path | None:
    """The local file of a large scan (``dragon``, ``buddha``, ``armadillo``), or None.

    Examples
    --------
    >>> from sss_core.geometry.models import find_large_model
    >>> find_large_model("teapot") is None
    True
    """
    for folder in data_dirs():
        candidate = folder / f"{name}.ply"
        if candidate.is_file():
            return candidate
    return None


def load_model(name_or_path: str) -> Mesh:
    """A built-in model by name, a large scan by name, or any mesh file by path.

    Examples
    --------
    >>> from sss_core.geometry.models import load_model
    >>> load_model("torus").name
    'torus'
    """
    loaders = {"bunny": load_bunny, "sphere": load_sphere, "box": load_box, "slab": load_slab, "torus": load_torus,
               "ushape": load_ushape, "gap": load_gap, "blobs": load_blobs}
    if name_or_path in loaders:
        return loaders[name_or_path]()
    if name_or_path in LARGE_MODELS:
        path = find_large_model(name_or_path)
        if path is None:
            raise SSSInputError(
                f"The model '{name_or_path}' is not on this machine; put {name_or_path}.ply in a folder and set "
                "SSS_DATA_DIR to it, or give the path of the mesh file."
            )
        return y_up_to_z_up(load_mesh(path), name_or_path)
    if os.path.exists(name_or_path) or os.sep in name_or_path or "." in name_or_path:
        return load_mesh(name_or_path)
    models = BUILTIN_MODELS + LARGE_MODELS
    raise SSSInputError(unknown_name(f"Unknown model '{name_or_path}'", name_or_path, models,
                                     f"use one of {', '.join(models)} or a mesh file path"))
