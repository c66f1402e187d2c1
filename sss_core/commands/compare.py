"""``sss compare``: its options and its run, from parsed arguments.

This module does not import :mod:`sss_core.commands.cli`; the ``sss`` command adds the
scene and camera options and passes the functions that read them
(``settings_from_args``, ``camera_from_args``) to :func:`run_compare`, so the
dependency goes one way only.
"""

from __future__ import annotations

import argparse
import sys
import time
import warnings
from collections.abc import Callable
from typing import TYPE_CHECKING

from sss_core.commands import arguments as cli_types
from sss_core.compare.console import ProgressPrinter, parse_method_options, sigterm_as_interrupt
from sss_core.compare.engine import DEFAULT_METHOD, compare
from sss_core.compare.report import check_output_path, format_comparison, write_comparison_json, write_panel
from sss_core.compare.suite_table import TABLE_COLUMNS, comparison_table
from sss_core.errors import SSSInputError
from sss_core.outputs.tables import write_csv
from sss_core.plugins import (
    available_methods,
    check_method_name,
    get_method,
    method_for_radiance_model,
    method_options,
    option_help,
)
from sss_core.warnings import SSSWarning

if TYPE_CHECKING:
    from sss_core.geometry.camera import Camera
    from sss_core.geometry.mesh import Mesh
    from sss_core.settings import SceneSettings


#: The image of one comparison, pixels: small, since a path-traced reference costs its pixel count times --spp.
COMPARE_WIDTH, COMPARE_HEIGHT = 160, 120


def add_compare_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``sss compare`` beyond the scene and camera ones (which ``sss_core.commands.cli`` adds)."""
    group = parser.add_argument_group("comparison")
    group.add_argument("--method", action="append", default=None, metavar="NAME[,NAME]",
                       help=f"method(s) to compare with dijkstra (default {DEFAULT_METHOD}); repeat or comma-separate")
    group.add_argument("--reference", default=None, help="the method the others are measured against "
                       "(default: the first --method)")
    group.add_argument("--method-option", action="append", default=None, metavar="METHOD.OPTION=VALUE",
                       help="an option for one method, e.g. tet-diffusion.edge_length_fac=0.02; repeatable "
                            "(--list-methods shows each method's options)")
    group.add_argument("--spp", type=int, default=None,
                       help="samples per pixel of the path-traced reference (its image is --width x --height)")
    group.add_argument("--target-noise", type=cli_types.real(0.0, 1.0, exclusive_low=True), default=None,
                       metavar="X", help="render the path-traced reference until its relative noise (the relative "
                       "RMSE a perfect method would score) is at most X, e.g. 0.05; --spp is then the pilot's "
                       "samples (with --suite, the suite's own: 0.05 for standard)")
    group.add_argument("--list-methods", action="store_true", help="print the available methods and their options")
    group.add_argument("--suite", default=None, metavar="NAME",
                       help="run a fixed list of scenes against path-traced and write one table and the panels "
                            "into the --out FOLDER (standard, or quick for CI); --resolution, --spp, --width, "
                            "--height and --method override the suite's; finished scenes are not recomputed")
    # The suite has its own scenes: a scene option given with it is refused, which needs the options' defaults.
    parser.set_defaults(compare_parser=parser)
    for option, side in (("--width", COMPARE_WIDTH), ("--height", COMPARE_HEIGHT)):
        if option in parser._option_string_actions:  # the camera options' help gives sss render's image size
            what = "width" if option == "--width" else "height"
            parser._option_string_actions[option].help = (f"image {what} in pixels of each method (default {side}; "
                                                          "with --suite, the suite's own)")
    if "--out" not in parser._option_string_actions:
        group.add_argument("--out", help="PNG panel: each method on the surface and the difference maps, "
                           "each tile --width x --height pixels; with --suite, the folder of results")
    if "--json" not in parser._option_string_actions:
        group.add_argument("--json", help="metrics, timings and settings as JSON (.json)")
    group.add_argument("--csv", default=None, help="the metrics table as CSV (.csv): one row per method, the "
                       "columns of the window's table and the suite's")


def describe_methods() -> str:
    """Every method's name, and for those that declare them, their options (one line each)."""
    lines = []
    for name in available_methods():
        lines.append(name)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # a broken plugin is listed; it fails, with its warning, when used
            try:
                schema = getattr(get_method(name), "options_type", None)
            except SSSInputError:
                lines.append("    (its plugin does not load)")
                continue
        if schema is not None:
            lines.extend(f"    {line}" for line in option_help(schema))
    return "\n".join(lines)


def run_compare(
    args: argparse.Namespace,
    *,
    settings_from_args: Callable[[argparse.Namespace], SceneSettings],
    camera_from_args: Callable[[argparse.Namespace, Mesh], Camera],
) -> int:
    """Run ``sss compare`` from parsed arguments; returns the exit code.

    ``settings_from_args`` and ``camera_from_args`` read the scene and camera
    options (``sss_core.commands.cli`` passes its own).
    """
    from sss_core.pipeline import STAGES, Pipeline

    if getattr(args, "list_methods", False):
        print(describe_methods())
        return 0
    if getattr(args, "suite", None) is not None:
        if getattr(args, "csv", None):
            raise SSSInputError("A suite writes its table as suite.csv in the --out folder; give --csv without "
                                "--suite.")
        from sss_core.commands.suite import run_suite_command

        return run_suite_command(args)
    # None means "not given" (the suite has sizes of its own); one comparison gets these.
    from sss_core.settings import DEFAULT_RESOLUTION

    for dest, value in (("width", COMPARE_WIDTH), ("height", COMPARE_HEIGHT), ("resolution", DEFAULT_RESOLUTION)):
        if getattr(args, dest, None) is None:
            setattr(args, dest, value)
    requested = [name.strip() for item in (args.method or [DEFAULT_METHOD]) for name in item.split(",") if name.strip()]
    # The method under test is the project's own, with the radiance model the scene options chose.
    under_test = method_for_radiance_model(getattr(args, "radiance_model", "paper"))
    methods = requested if under_test in requested else [*requested, under_test]
    for name in [*methods, *([args.reference] if args.reference else [])]:
        check_method_name(name)  # a misspelt name is refused before any progress line, with what it may have meant
    options = parse_method_options(args.method_option)
    if "path-traced" in methods or args.reference == "path-traced":
        # The reference renders the camera's image itself: its size and samples come from the command line
        # unless --method-option path-traced.* says otherwise.
        traced = options.setdefault("path-traced", {})
        traced.setdefault("width", args.width)
        traced.setdefault("height", args.height)
        if args.spp is not None:
            if args.spp < 1:
                raise SSSInputError(f"--spp must be at least 1 sample per pixel; got {args.spp}.")
            traced.setdefault("spp", args.spp)
        if getattr(args, "target_noise", None) is not None:
            traced.setdefault("target_noise", args.target_noise)
    elif getattr(args, "target_noise", None) is not None:
        raise SSSInputError(f"--target-noise {args.target_noise:g} sets how long the path-traced reference renders, "
                            "and no path-traced method is compared; add --method path-traced or leave it out.")
    if args.out:
        check_output_path(args.out, ".png", "The comparison panel", "--out")
    if args.json:
        check_output_path(args.json, ".json", "The comparison report", "--json")
    if args.csv:
        check_output_path(args.csv, ".csv", "The comparison table", "--csv")
    for name in options:  # every option is checked before minutes of work, by the method's own declaration
        if name not in methods and name != args.reference:
            raise SSSInputError(f"--method-option names '{name}', which is not being compared; add it with --method.")
        method_options(get_method(name), options[name])
    with sigterm_as_interrupt():
        start_all = time.perf_counter()
        settings = settings_from_args(args)
        progress = ProgressPrinter()

        def scene_progress(stage: str) -> bool:
            # Said once the mesh has loaded, so that an unknown model or a missing file is refused on its own line.
            if stage != STAGES[0]:
                progress(0.0, "scene: voxel graph and shortest paths")
            return False

        start = time.perf_counter()
        scene = Pipeline().update(settings, should_stop=scene_progress)
        scene_ms = (time.perf_counter() - start) * 1000.0
        for note in scene.mesh.notes:
            print(f"note: {note}", file=sys.stderr)
        camera = camera_from_args(args, scene.mesh)
        # A method that cannot model this scene (the dipole and a veined material) is left out with its reason,
        # said once on stderr as a line of its own (not Python's warning format) and in the table.
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", SSSWarning)
            comparison = compare(scene, methods, reference=args.reference, camera=camera, options=options,
                                 progress=progress, skip_refusals=True)
        for warning in caught:
            if issubclass(warning.category, SSSWarning):
                print(f"warning: {warning.message}", file=sys.stderr)
            else:
                warnings.warn_explicit(warning.message, warning.category, warning.filename, warning.lineno)
        extra = {"scene": scene_ms, **{f"scene_{k}": v for k, v in scene.timings_ms.items() if k != "total"}}
        if args.out:
            start = time.perf_counter()
            write_panel(comparison, args.out, width=args.width, height=args.height, exposure=args.exposure)
            extra["panel"] = (time.perf_counter() - start) * 1000.0
        extra["total"] = (time.perf_counter() - start_all) * 1000.0
        comparison.timings_ms.update(extra)
        if args.json:
            write_comparison_json(comparison, args.json)
        if args.csv:
            write_csv(args.csv, comparison_table(comparison), TABLE_COLUMNS)
    print(format_comparison(comparison))
    for path in (args.out, args.json, args.csv):
        if path:
            print(f"  wrote {path}")
    return 0
