"""The ``sss`` command: ``sss render``, ``sss animate``, ``sss bench``, ``sss compare``, ``sss sweep`` and ``sss teach``.

Bad input gives one sentence on stderr and exit code 2, never a traceback.
"""

from __future__ import annotations

import argparse
import dataclasses
import functools
import math
import os
import re
import sys
import types
import typing
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, NoReturn

from sss_core.commands import arguments as cli_types
from sss_core.errors import SSSInputError, closest_name

if TYPE_CHECKING:
    from sss_core.geometry.camera import Camera
    from sss_core.geometry.mesh import Mesh
    from sss_core.settings import SceneSettings

EXIT_BAD_INPUT = 2
#: A pipe's reader closed it early (128 + SIGPIPE, what a shell reports for a command stopped that way).
EXIT_BROKEN_PIPE = 141
#: What ``sss render --preset`` still takes from the command line: the grid, the image and its outputs.
PRESET_KEEPS = frozenset({"resolution", "width", "height", "exposure", "out", "fields", "surface", "json", "preset", "pick",
                          "list_presets", "help"})
EXIT_INTERNAL_ERROR = 1


class _Parser(argparse.ArgumentParser):
    """argparse that reports a usage error in one sentence, like every other bad input.

    It also reads ``--light-dir -1,0,0`` as a value: plain argparse takes only
    single negative numbers for values and would see ``-1,0,0`` as an option.
    The sentence starts with the program's name (``sss``, or ``sss-explorer``,
    whose command line reads options the same way). A misspelt option or
    choice gets "did you mean" (argparse has it only from Python 3.12, and only
    for choices).

    Examples
    --------
    >>> import contextlib, io
    >>> from sss_core.commands.cli import OneSentenceParser
    >>> parser = OneSentenceParser(prog="demo")
    >>> _ = parser.add_argument("--count", type=int)
    >>> stderr = io.StringIO()
    >>> with contextlib.redirect_stderr(stderr), contextlib.suppress(SystemExit):
    ...     parser.parse_args(["--count", "many"])
    >>> print(stderr.getvalue(), end="")
    demo: Argument --count: invalid int value: 'many'; see 'demo --help'.
    """

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = re.compile(r"^-\d*\.?\d+(?:[eE][-+]?\d+)?(?:,-?\d*\.?\d+(?:[eE][-+]?\d+)?)*$")

    def parse_known_args(self, args: Sequence[str] | None = None,  # type: ignore[override]
                         namespace: argparse.Namespace | None = None) -> tuple[argparse.Namespace, list[str]]:
        parsed, extras = super().parse_known_args(args, namespace)
        # A command's parser sees its own options, so it names the one a misspelt option meant (the top parser,
        # which reports what is left over, knows only --help and --version).
        options = [option[2:] for option in self._option_string_actions if option.startswith("--")]
        for extra in extras:
            if extra.startswith("--"):
                given = extra.split("=", 1)[0]
                close = closest_name(given[2:], options)  # the names alone: every option shares the dashes
                if close is not None:
                    self.error(f"unknown option '{given}'; did you mean '--{close}'?")
        return parsed, extras

    def error(self, message: str) -> NoReturn:
        message = _suggest_choice(message)
        text = message[0].upper() + message[1:]
        program = self.prog.split()[0]
        # After a question ("did you mean ...?") the pointer to --help stays inside the one sentence.
        pointer = f" (see '{self.prog} --help')." if text.endswith("?") else f"; see '{self.prog} --help'."
        sys.stderr.write(f"{program}: {text}{pointer}\n")
        raise SystemExit(EXIT_BAD_INPUT)


#: The parser of the ``sss`` command, for other command lines that should refuse bad options the same way.
OneSentenceParser = _Parser


def _suggest_choice(message: str) -> str:
    """argparse's "invalid choice: 'transprt' (choose from ...)" with the choice it most likely meant.

    Examples
    --------
    >>> from sss_core.commands.cli import _suggest_choice
    >>> _suggest_choice("argument --coefficients: invalid choice: 'transprt' (choose from 'transport', 'extinction')")
    "argument --coefficients: invalid choice: 'transprt'; did you mean 'transport'? (choose from 'transport', 'extinction')"
    """
    found = re.fullmatch(r"(?P<head>argument .+?: invalid choice: )(?P<value>'[^']*'|\S+) \(choose from (?P<choices>.*)\)",
                         message)
    if found is None:
        return message
    value = found["value"].strip("'")
    close = closest_name(value, [choice.strip().strip("'") for choice in found["choices"].split(",")])
    if close is None:
        return message
    return f"{found['head']}'{value}'; did you mean '{close}'? (choose from {found['choices']})"


#: How the CLI names what a vector option's numbers are, and a number's unit, in its refusals.
_VECTOR_WORDS = {"direction": "component", "position": "coordinate (mm)", "colour": "factor"}
_UNITS = {"resolution": " voxels along the longest side", "size_mm": " mm", "shadow_map_resolution": " pixels a side"}


def _declared_argument(group: Any, schema: type, name: str) -> None:
    """One option of the ``sss`` command, made from a declared field: its flag, type, range, choices, default, help."""
    from sss_core.medium.material import MaterialSpec
    from sss_core.options import declared

    field = declared(schema, name)
    kind = field.kind
    arguments = [a for a in typing.get_args(kind) if a is not type(None)]
    if typing.get_origin(kind) in (typing.Union, types.UnionType) and len(arguments) == 1:
        kind = arguments[0]
    options: dict[str, Any] = {"default": field.default, "help": field.help.replace("%", "%%")}
    low, high = field.range
    if isinstance(field.default, MaterialSpec):
        options["default"] = str(field.default)
    elif field.choices is not None:
        options["choices"] = field.choices
        if kind is int:
            options["type"] = int
    elif kind is int:
        options["type"] = cli_types.whole(int(low) if low is not None else -(2**62), int(high) if high is not None else 2**62,
                                          _UNITS.get(name, ""))
    elif kind is float:
        options["type"] = cli_types.real(low if low is not None else -math.inf, high if high is not None else math.inf,
                                         _UNITS.get(name, ""), exclusive_low=field.above is not None)
    elif typing.get_origin(kind) is tuple:
        options["type"] = cli_types.vector_within(float(high if high is not None else math.inf), _VECTOR_WORDS[name],
                                                  non_negative=field.minimum == 0, non_zero=field.non_zero)
    group.add_argument(field.flag, **options)


def add_scene_arguments(parser: argparse.ArgumentParser) -> None:
    """The options that describe a scene, shared by render, bench and compare, made from the settings' declarations.

    Every flag, default, range, choice and help text comes from the fields of
    :class:`~sss_core.settings.SceneSettings` and :class:`~sss_core.lighting.light.Light`
    (:func:`sss_core.options.declared`); ``--size-mm`` and ``--mm-per-unit`` exclude each other.
    """
    from sss_core.lighting.light import Light
    from sss_core.settings import SceneSettings

    scene = parser.add_argument_group("scene")
    for name in ("model", "resolution", "material", "coefficient_mode"):
        _declared_argument(scene, SceneSettings, name)
    size = scene.add_mutually_exclusive_group()
    for name in ("size_mm", "mm_per_unit"):
        _declared_argument(size, SceneSettings, name)
    for name in ("kind", "direction", "position", "intensity", "colour"):
        _declared_argument(scene, Light, name)
    for name in ("neighbourhood", "radiance_model", "temperature", "shadow_map_resolution", "voxelize_method", "backend"):
        _declared_argument(scene, SceneSettings, name)


def _destination(flag: str) -> str:
    return flag.removeprefix("--").replace("-", "_")


def add_camera_arguments(parser: argparse.ArgumentParser) -> None:
    """Image size and camera options; their defaults are the window's view."""
    from sss_core.scenes import defaults
    view = parser.add_argument_group("camera")
    view.add_argument("--width", type=cli_types.image_side, default=800, help="image width in pixels (default 800)")
    view.add_argument("--height", type=cli_types.image_side, default=600, help="image height in pixels (default 600)")
    view.add_argument("--azimuth", type=cli_types.real(-360.0, 360.0, " degrees"), default=defaults.CAMERA_AZIMUTH_DEG,
                      help="degrees around z, from -y towards +x")
    view.add_argument("--elevation", type=cli_types.real(-90.0, 90.0, " degrees"), default=defaults.CAMERA_ELEVATION_DEG,
                      help="degrees above the xy plane")
    view.add_argument("--zoom", type=cli_types.real(cli_types.MIN_ZOOM, cli_types.MAX_ZOOM), default=defaults.CAMERA_ZOOM,
                      help=f"above 1 comes closer, below 1 backs off (default {defaults.CAMERA_ZOOM:.3g}: the object "
                           "fills the view with a margin)")
    view.add_argument("--view-angle", type=cli_types.real(1.0, 170.0, " degrees"), default=defaults.CAMERA_VIEW_ANGLE_DEG,
                      help="vertical field of view, degrees")
    view.add_argument("--exposure", type=cli_types.exposure, default=defaults.EXPOSURE_STOPS,
                      help="stops: the image is scaled by 2**exposure")


def settings_from_args(args: argparse.Namespace) -> SceneSettings:
    """SceneSettings from parsed scene options.

    Examples
    --------
    >>> from sss_core.commands.cli import build_parser, settings_from_args
    >>> args = build_parser().parse_args(["render", "--model", "torus", "--resolution", "64"])
    >>> settings = settings_from_args(args)
    >>> settings.model, settings.resolution, settings.light.kind
    ('torus', 64, 'directional')
    """
    from sss_core.lighting.light import Light
    from sss_core.medium.material import MaterialSpec
    from sss_core.options import declared
    from sss_core.settings import SceneSettings

    def given(schema: type) -> dict[str, Any]:
        flags = {item.name: declared(schema, item.name).flag for item in dataclasses.fields(schema)}
        return {name: getattr(args, _destination(flag)) for name, flag in flags.items() if flag is not None}

    values = given(SceneSettings)
    values["material"] = MaterialSpec.parse(values["material"])  # the one parse, before any heavy work
    if values["mm_per_unit"] is not None:
        values["size_mm"] = declared(SceneSettings, "size_mm").default
    return SceneSettings(**values, light=Light(**given(Light)))


def camera_from_args(args: argparse.Namespace, mesh: Mesh) -> Camera:
    """The camera the options describe, framing ``mesh``.

    Examples
    --------
    >>> from sss_core.commands.cli import build_parser, camera_from_args
    >>> from sss_core.geometry.models import load_box
    >>> camera = camera_from_args(build_parser().parse_args(["render", "--view-angle", "40"]), load_box())
    >>> camera.focal_point, camera.view_angle
    ((0.0, 0.0, 0.0), 40.0)
    """
    from sss_core.geometry.camera import default_camera

    return default_camera(mesh, azimuth=args.azimuth, elevation=args.elevation, view_angle=args.view_angle, zoom=args.zoom)


def _render(args: argparse.Namespace) -> int:
    from sss_core.outputs.io import write_fields, write_json, write_surface
    from sss_core.outputs.render import render_png
    from sss_core.pipeline import run_scene
    from sss_core.scenes.presets import list_presets, preset_with_options

    if args.list_presets:
        print(list_presets())
        return 0
    chosen = None
    if args.preset is not None:
        parser = args.render_parser
        given = [action.option_strings[0] for action in parser._actions
                 if action.option_strings and action.dest not in PRESET_KEEPS
                 and getattr(args, action.dest, None) != parser.get_default(action.dest)]
        chosen = preset_with_options(args.preset, given)
    settings = settings_from_args(args) if chosen is None else chosen.settings_at(args.resolution)
    default_out = not (args.out or args.fields or args.surface or args.json)
    if default_out:  # asked for nothing: the image, named after the model (or preset), in the current folder
        args.out = f"{chosen.name if chosen is not None else Path(args.model).stem or 'image'}.png"
    if args.pick is not None and not args.fields:
        raise SSSInputError("--pick exports the picked voxel's path_density in the fields file; give --fields "
                            "NAME.vti with it.")
    for option, path, suffix in (("--out", args.out, ".png"), ("--fields", args.fields, ".vti"),
                                 ("--surface", args.surface, ".vtp"), ("--json", args.json, ".json")):
        if path:  # a path that cannot be written is refused before the scene is computed
            cli_types.check_output_path(path, suffix, option=option)
    result = run_scene(settings)
    for note in result.mesh.notes:
        print(f"note: {note}", file=sys.stderr)
    written = []
    if args.out:
        camera = camera_from_args(args, result.mesh) if chosen is None else chosen.camera(result.mesh)
        written.append(render_png(result, args.out, camera=camera, width=args.width, height=args.height,
                                  exposure=args.exposure))
    if args.fields:
        density = None
        if args.pick is not None:
            from sss_core.solver.soft_voxels import nearest_occupied_voxel

            density = result.path_density(nearest_occupied_voxel(result.grid, args.pick))
        written.append(write_fields(result, args.fields, path_density=density))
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
    if chosen is not None:
        from sss_core.scenes.presets import scene_caption

        print(f"  preset {chosen.name}: {scene_caption(chosen, result)}")
    for path in written:
        print(f"  wrote {path}" + (" (no output was named, so the image went to the current folder)"
                                   if default_out else ""))
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``sss`` command.

    Examples
    --------
    >>> from sss_core.commands.cli import build_parser
    >>> args = build_parser().parse_args(["bench", "--resolutions", "32,64", "--repeats", "2"])
    >>> args.command, args.resolutions, args.repeats
    ('bench', '32,64', 2)
    """
    parser = _Parser(prog="sss", description="Shortest optical paths through translucent objects.")
    cli_types.add_version_argument(parser)
    commands = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    render = commands.add_parser("render", help="run the method on a scene and write an image, fields, surface, stats")
    add_scene_arguments(render)
    add_camera_arguments(render)
    out = render.add_argument_group("outputs")
    out.add_argument("--out", help="PNG image of the shaded surface (when no output is named: MODEL.png here)")
    out.add_argument("--fields", help="VTK ImageData (.vti) with occupancy, kappa, seed_irradiance, optical_depth, radiance")
    out.add_argument("--surface", help="VTK PolyData (.vtp) with per-vertex radiance")
    out.add_argument("--json", help="run statistics (.json)")
    out.add_argument("--pick", type=cli_types.vector_within(cli_types.MAX_LENGTH_MM, "coordinate (mm)"), default=None,
                     metavar="X,Y,Z",
                     help="a point in mm: the occupied voxel nearest it (as a right-click picks) gets its "
                          "path_density in --fields, how often the paths that bring it light cross each voxel at "
                          "--temperature (at 0: its one best path)")
    presets = render.add_argument_group("scene presets")
    presets.add_argument("--preset", default=None, metavar="NAME",
                         help="a ready scene (its model, material, light and camera) at --resolution; only "
                              "--resolution, the image size, --exposure and the outputs may be given with it")
    presets.add_argument("--list-presets", action="store_true", help="print the scene presets and exit")
    render.set_defaults(run=_render, render_parser=render)

    from sss_core.commands.animate import add_animate_parser
    from sss_core.commands.bench import add_bench_parser

    # Both read the scene and camera options with this module's functions, so neither imports sss_core.commands.cli.
    add_animate_parser(commands, add_scene_arguments=add_scene_arguments, add_camera_arguments=add_camera_arguments,
                       settings_from_args=settings_from_args, camera_from_args=camera_from_args)
    add_bench_parser(commands, add_scene_arguments=add_scene_arguments, settings_from_args=settings_from_args)

    try:
        from sss_core.commands.compare import add_compare_arguments, run_compare
    except ImportError:
        pass
    else:
        compare = commands.add_parser("compare", help="compare the method with diffusion and path-traced references")
        add_scene_arguments(compare)
        add_camera_arguments(compare)
        add_compare_arguments(compare)
        # --width, --height and --resolution are None when not given: one comparison fills in a small image
        # (a path-traced reference costs its pixel count times --spp), a --suite keeps its own sizes.
        # The command gets this module's readers of the scene and camera options, so it never imports sss_core.commands.cli.
        compare.set_defaults(run=functools.partial(run_compare, settings_from_args=settings_from_args,
                                                   camera_from_args=camera_from_args), width=None, height=None,
                             resolution=None)

    from sss_core.commands.sweep import add_sweep_parser

    # The sweep reads its spec's scene options with this module's functions, so it never imports sss_core.commands.cli.
    add_sweep_parser(commands, add_scene_arguments=add_scene_arguments, settings_from_args=settings_from_args)

    from sss_core.commands.teach import add_teach_arguments, run_teach

    teach = commands.add_parser("teach", help="the search step by step: the method's rounds and Dijkstra's order on "
                                              "the paper's six-node graph or a slice of the scene")
    add_scene_arguments(teach)
    add_teach_arguments(teach)
    teach.set_defaults(run=functools.partial(run_teach, settings_from_args=settings_from_args))
    return parser


def _one_line(text: object) -> str:
    """A message as one line: library messages (pymeshlab's, VTK's) may span several."""
    return " ".join(str(text).split())


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``sss`` console script.

    Returns 0 on success, 2 for bad input (one sentence on stderr), 1 for an
    error of the program itself (one line asking for a report; the traceback
    only with ``SSS_DEBUG=1``), 130 when interrupted and 141, silently, when the
    reader of its output closes the pipe (``sss teach | head``).

    Examples
    --------
    >>> import contextlib, io
    >>> from sss_core.commands.cli import main
    >>> stderr = io.StringIO()
    >>> with contextlib.redirect_stderr(stderr):
    ...     code = main(["render", "--exposure", "nan"])
    >>> code, stderr.getvalue().count("\\n")
    (2, 1)
    """
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as stop:  # --help, or a usage error already reported in one sentence
        return stop.code if isinstance(stop.code, int) else EXIT_BAD_INPUT
    try:
        code: int = args.run(args)
        sys.stdout.flush()  # a closed pipe shows here, inside the handlers, not in Python's flush at exit
    except SSSInputError as error:
        print(f"sss: {_one_line(error)}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except ModuleNotFoundError as error:  # an optional part of the core that this machine lacks (issue 28)
        install = _OPTIONAL_PACKAGES.get((error.name or "").partition(".")[0])
        if install is None:
            return _internal_error(error)
        print(f"sss: 'sss {args.command}' needs {install[0]}, which could not be imported here ({_one_line(error)}); "
              f"install with 'pip install {install[1]}'.", file=sys.stderr)
        return EXIT_BAD_INPUT
    except MemoryError:
        print("sss: There was not enough memory for this scene; choose a lower resolution or a smaller shadow map.",
              file=sys.stderr)
        return EXIT_BAD_INPUT
    except BrokenPipeError:
        # The reader went away (``sss teach | head``): nothing more to say, as for any command cut short in a pipe.
        # Standard output is pointed at the null device so Python's own flush at exit does not fail again.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return EXIT_BROKEN_PIPE
    except OSError as error:
        where = getattr(error, "filename", "") or "a file"
        print(f"sss: {_one_line(error.strerror or error)} ({where}).", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("sss: interrupted.", file=sys.stderr)
        return 130
    except (Exception, SystemExit) as error:  # a plugin or a library failing: our fault, not the user's
        return _internal_error(error)
    return code


#: The core's optional parts, by the module a missing one raises for: what it is and what to install. The
#: pipeline and ``sss bench`` on a procedural model need none of them; loading mesh files, the bunny, the blobs,
#: images, movies, fields and the ray-casting voxelizers do.
_OPTIONAL_PACKAGES = {
    "pymeshlab": ("pymeshlab", "pymeshlab"),
    "open3d": ("Open3D", "open3d"),
    "pyvista": ("PyVista and VTK", "pyvista"),
    "vtk": ("PyVista and VTK", "pyvista"),
    "vtkmodules": ("PyVista and VTK", "pyvista"),
    "mitsuba": ("Mitsuba 3", "mitsuba"),
    "drjit": ("Mitsuba 3", "mitsuba"),
    "matplotlib": ("matplotlib", "matplotlib"),
    "PIL": ("Pillow", "pillow"),
    "imageio": ("imageio", "imageio imageio-ffmpeg"),
    "imageio_ffmpeg": ("imageio-ffmpeg", "imageio-ffmpeg"),
    "tqdm": ("tqdm", "tqdm"),
}


def _internal_error(error: BaseException) -> int:
    """One line asking for a report (the traceback only with ``SSS_DEBUG=1``): a failure of ours, not the user's."""
    if os.environ.get("SSS_DEBUG") == "1":
        raise error
    what = _one_line(error) or type(error).__name__
    if isinstance(error, SystemExit):
        what = f"a component stopped the program (SystemExit {error.code!r})"
    print(f"sss: internal error: {type(error).__name__}: {what}; please report it (SSS_DEBUG=1 shows where).",
          file=sys.stderr)
    return EXIT_INTERNAL_ERROR


if __name__ == "__main__":
    sys.exit(main())

