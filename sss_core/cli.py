"""The ``sss`` command: ``sss render``, ``sss bench`` and ``sss compare``.

Bad input gives one sentence on stderr and exit code 2, never a traceback.
"""

from __future__ import annotations

import argparse
import re
import sys
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any, NoReturn

from sss_core.errors import SSSInputError

if TYPE_CHECKING:
    from sss_core.camera import Camera
    from sss_core.mesh import Mesh
    from sss_core.pipeline import SceneSettings

EXIT_BAD_INPUT = 2


class _Parser(argparse.ArgumentParser):
    """argparse that reports a usage error in one sentence, like every other bad input.

    It also reads ``--light-dir -1,0,0`` as a value: plain argparse takes only
    single negative numbers for values and would see ``-1,0,0`` as an option.
    """

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = re.compile(r"^-\d*\.?\d+(?:[eE][-+]?\d+)?(?:,-?\d*\.?\d+(?:[eE][-+]?\d+)?)*$")

    def error(self, message: str) -> NoReturn:
        sys.stderr.write(f"sss: {message[0].upper() + message[1:]}; see '{self.prog} --help'.\n")
        raise SystemExit(EXIT_BAD_INPUT)


def _vector(text: str) -> tuple[float, float, float]:
    try:
        parts = tuple(float(p) for p in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not three comma-separated numbers such as -1,0,0") from None
    if len(parts) != 3:
        raise argparse.ArgumentTypeError(f"'{text}' is not three comma-separated numbers such as -1,0,0")
    return parts[0], parts[1], parts[2]


def add_scene_arguments(parser: argparse.ArgumentParser) -> None:
    """The options that describe a scene, shared by render, bench and compare."""
    from sss_core.material import COEFFICIENT_MODES

    scene = parser.add_argument_group("scene")
    scene.add_argument("--model", default="bunny", help="bunny, sphere, box, slab, torus, dragon, buddha, armadillo, or a mesh file")
    scene.add_argument("--resolution", type=int, default=128, help="voxels along the longest side (8-512)")
    scene.add_argument("--material", default="marble", help="a preset (marble, skin1, ...) or layered:A+B / veined:A+B")
    scene.add_argument("--coefficients", choices=COEFFICIENT_MODES, default="transport", help="edge attenuation: sigma_tr or sigma_t'")
    size = scene.add_mutually_exclusive_group()
    size.add_argument("--size-mm", type=float, default=50.0, help="longest bounding-box side in mm (default 50)")
    size.add_argument("--mm-per-unit", type=float, default=None, help="millimetres per mesh unit, instead of --size-mm")
    scene.add_argument("--light", choices=("directional", "point"), default="directional")
    scene.add_argument("--light-dir", type=_vector, default=(-1.0, 0.0, 0.0), help="direction towards a directional light, X,Y,Z")
    scene.add_argument("--light-pos", type=_vector, default=(-150.0, 0.0, 0.0), help="point light position in mm, X,Y,Z")
    scene.add_argument("--intensity", type=float, default=1.0)
    scene.add_argument("--light-colour", type=_vector, default=(1.0, 1.0, 1.0), help="R,G,B scale of the intensity")
    scene.add_argument("--neighbourhood", type=int, choices=(6, 18, 26), default=26)
    scene.add_argument("--shadow-map", type=int, default=512, help="shadow-map pixels per side")
    scene.add_argument("--voxelize", choices=("parity", "occupancy"), default="parity")


def add_camera_arguments(parser: argparse.ArgumentParser) -> None:
    """Image size and camera options."""
    view = parser.add_argument_group("camera")
    view.add_argument("--width", type=int, default=800)
    view.add_argument("--height", type=int, default=600)
    view.add_argument("--azimuth", type=float, default=-60.0, help="degrees around z, from -y towards +x")
    view.add_argument("--elevation", type=float, default=20.0, help="degrees above the xy plane")
    view.add_argument("--zoom", type=float, default=1.0)
    view.add_argument("--view-angle", type=float, default=30.0, help="vertical field of view, degrees")
    view.add_argument("--exposure", type=float, default=0.0, help="stops: the image is scaled by 2**exposure")


def settings_from_args(args: argparse.Namespace) -> SceneSettings:
    """SceneSettings from parsed scene options."""
    from sss_core.light import Light
    from sss_core.material import MaterialSpec
    from sss_core.pipeline import SceneSettings

    MaterialSpec.parse(args.material)  # refuse an unknown material before any heavy work
    light = Light(kind=args.light, direction=args.light_dir, position=args.light_pos, intensity=args.intensity,
                  colour=args.light_colour)
    return SceneSettings(
        model=args.model, size_mm=args.size_mm if args.mm_per_unit is None else 50.0, mm_per_unit=args.mm_per_unit,
        resolution=args.resolution, voxelize_method=args.voxelize, material=args.material,
        coefficient_mode=args.coefficients, light=light, shadow_map_resolution=args.shadow_map,
        neighbourhood=args.neighbourhood,
    )


def camera_from_args(args: argparse.Namespace, mesh: Mesh) -> Camera:
    """The camera the options describe, framing ``mesh``."""
    from sss_core.camera import default_camera

    return default_camera(mesh, azimuth=args.azimuth, elevation=args.elevation, view_angle=args.view_angle, zoom=args.zoom)


def _render(args: argparse.Namespace) -> int:
    from sss_core.io import write_fields, write_json, write_surface
    from sss_core.pipeline import run_scene
    from sss_core.render import render_png

    settings = settings_from_args(args)
    result = run_scene(settings)
    for note in result.mesh.notes:
        print(f"note: {note}", file=sys.stderr)
    written = []
    if args.out:
        camera = camera_from_args(args, result.mesh)
        written.append(render_png(result, args.out, camera=camera, width=args.width, height=args.height,
                                  exposure=args.exposure))
    if args.fields:
        written.append(write_fields(result, args.fields))
    if args.surface:
        written.append(write_surface(result, args.surface))
    stats = result.statistics()
    if args.json:
        written.append(write_json(stats, args.json))
    print(
        f"{result.mesh.name}: grid {'x'.join(map(str, result.grid.shape))}, h = {result.grid.voxel_size:.3f} mm, "
        f"{result.grid.n_occupied} voxels, {len(result.seeds)} seeds, solver {result.paths.algorithm}"
    )
    print("  " + ", ".join(f"{k} {v:.1f} ms" for k, v in result.timings_ms.items()))
    for path in written:
        print(f"  wrote {path}")
    return 0


def _bench(args: argparse.Namespace) -> int:
    from sss_core.bench import format_table, run_benchmarks
    from sss_core.io import write_json

    base = settings_from_args(args)
    rows = run_benchmarks(base, models=args.models.split(","), resolutions=[int(r) for r in args.resolutions.split(",")],
                          repeats=args.repeats, scipy=not args.no_scipy)
    print(format_table(rows))
    if args.json:
        write_json({"machine": rows[0]["machine"] if rows else {}, "results": rows}, args.json)
        print(f"wrote {args.json}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``sss`` command."""
    parser = _Parser(prog="sss", description="Shortest optical paths through translucent objects.")
    commands = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    render = commands.add_parser("render", help="run the method on a scene and write an image, fields, surface, stats")
    add_scene_arguments(render)
    add_camera_arguments(render)
    out = render.add_argument_group("outputs")
    out.add_argument("--out", help="PNG image of the shaded surface")
    out.add_argument("--fields", help="VTK ImageData (.vti) with occupancy, kappa, seed_irradiance, optical_depth, radiance")
    out.add_argument("--surface", help="VTK PolyData (.vtp) with per-vertex radiance")
    out.add_argument("--json", help="run statistics (.json)")
    render.set_defaults(run=_render)

    bench = commands.add_parser("bench", help="per-stage timings next to scipy's dijkstra on the same graph")
    add_scene_arguments(bench)
    bench.add_argument("--models", default="bunny", help="comma-separated models")
    bench.add_argument("--resolutions", default="64,128", help="comma-separated resolutions")
    bench.add_argument("--repeats", type=int, default=5)
    bench.add_argument("--no-scipy", action="store_true", help="skip the scipy baseline")
    bench.add_argument("--json", help="write the figures as JSON")
    bench.set_defaults(run=_bench)

    try:
        from sss_core.compare import add_compare_arguments, run_compare
    except ImportError:
        pass
    else:
        compare = commands.add_parser("compare", help="compare the method with diffusion and path-traced references")
        add_scene_arguments(compare)
        add_camera_arguments(compare)
        add_compare_arguments(compare)
        # Each method's image is small by default: a path-traced reference costs its pixel count times --spp.
        compare.set_defaults(run=run_compare, width=160, height=120)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``sss`` console script."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as stop:  # --help, or a usage error already reported in one sentence
        return int(stop.code or 0)
    try:
        code: int = args.run(args)
    except SSSInputError as error:
        print(f"sss: {error}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except OSError as error:
        print(f"sss: {error.strerror or error} ({getattr(error, 'filename', '') or 'file'}).", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("sss: interrupted.", file=sys.stderr)
        return 130
    return code


if __name__ == "__main__":
    sys.exit(main())

