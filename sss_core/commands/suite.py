"""``sss compare --suite NAME --out FOLDER``: the accuracy suite from parsed arguments.

The suite picks its own scenes (:mod:`sss_core.compare.suite`), so the scene
and camera options that would change them are refused with it, in one
sentence; ``--resolution``, ``--spp``, ``--target-noise``, ``--width``, ``--height``, ``--method``
(a subset of the suite's methods), ``--method-option`` and ``--exposure``
(of the panels) apply.
"""

from __future__ import annotations

import argparse
import sys
from typing import Any

from sss_core.compare.console import ProgressPrinter, parse_method_options, sigterm_as_interrupt
from sss_core.compare.suite import REFERENCE, SUITE_METHODS, get_suite, resized, run_suite
from sss_core.compare.suite_table import format_summary, format_table, summarize_rows
from sss_core.errors import SSSInputError, closest_name

#: Options that describe a scene or its camera, which a suite fixes itself.
FIXED_BY_SUITE: tuple[str, ...] = (
    "model", "material", "coefficients", "size_mm", "mm_per_unit", "light", "light_dir", "light_pos", "intensity",
    "light_colour", "neighbourhood", "shadow_map", "voxelize", "azimuth", "elevation", "zoom", "view_angle",
)


def _option_name(parser: argparse.ArgumentParser | None, dest: str) -> str:
    for action in parser._actions if parser is not None else []:
        if action.dest == dest and action.option_strings:
            return str(action.option_strings[0])
    return f"--{dest.replace('_', '-')}"


def suite_overrides(args: argparse.Namespace) -> dict[str, Any]:
    """The sizes given on the command line for the suite; one sentence for an option a suite fixes itself.

    Examples
    --------
    >>> from sss_core.commands.cli import build_parser
    >>> from sss_core.commands.suite import suite_overrides
    >>> suite_overrides(build_parser().parse_args(["compare", "--suite", "quick", "--resolution", "16"]))
    {'resolution': 16}
    """
    parser = getattr(args, "compare_parser", None)
    for dest in FIXED_BY_SUITE:
        if parser is not None and hasattr(args, dest) and getattr(args, dest) != parser.get_default(dest):
            raise SSSInputError(f"{_option_name(parser, dest)} cannot be given with --suite, which fixes its own "
                                "scenes, materials, lights and cameras; leave it out, or compare one scene without "
                                "--suite.")
    overrides = {dest: getattr(args, dest) for dest in ("resolution", "width", "height", "spp", "target_noise")
                 if getattr(args, dest, None) is not None}
    if "spp" in overrides and overrides["spp"] < 1:
        raise SSSInputError(f"--spp must be at least 1 sample per pixel; got {overrides['spp']}.")
    return overrides


def run_suite_command(args: argparse.Namespace) -> int:
    """Run ``sss compare --suite`` from parsed arguments; returns the exit code."""
    suite = get_suite(args.suite)
    if not args.out:
        raise SSSInputError("--suite writes a folder of results (the table and a panel per scene); name it with "
                            "--out FOLDER.")
    if getattr(args, "json", None):
        raise SSSInputError("--json cannot be given with --suite: the suite writes its table as suite.json and "
                            "suite.csv in the --out folder.")
    if args.reference is not None and args.reference != REFERENCE:
        raise SSSInputError(f"The suite measures every method against {REFERENCE}; leave out --reference "
                            f"{args.reference}.")
    methods = None
    if args.method:
        methods = [name.strip() for item in args.method for name in item.split(",") if name.strip()]
        unknown = [name for name in methods if name not in SUITE_METHODS]
        if unknown:
            close = closest_name(unknown[0], SUITE_METHODS)
            raise SSSInputError(f"The suite compares {', '.join(SUITE_METHODS)}; --method '{unknown[0]}' is not one "
                                "of them" + (f"; did you mean '{close}'?" if close else "."))
    sized = resized(suite, **suite_overrides(args))
    options = parse_method_options(args.method_option)
    progress = ProgressPrinter()
    with sigterm_as_interrupt():
        run = run_suite(sized, args.out, methods=methods, options=options, exposure=args.exposure,
                        progress=progress, note=lambda text: print(f"note: {text}", file=sys.stderr))
    samples = (f"{sized.spp} spp" if sized.target_noise is None else
               f"to relative noise {sized.target_noise:g} from a {sized.spp}-spp pilot")
    print(f"suite {sized.name}: resolution {sized.resolution}, {sized.width}x{sized.height} pixels, "
          f"reference rendered {samples}, against {REFERENCE}")
    if sized.smoke_test:
        print(f"  a smoke test: it shows that every method runs; against a {sized.spp}-spp reference at "
              f"{sized.width}x{sized.height} pixels these figures measure no accuracy (sss compare --suite standard "
              "does)")
    print(format_table(run.rows))
    print()
    print(format_summary(summarize_rows(run.rows)))
    print(f"  computed {len(run.computed)} scene(s), read back {len(run.reused)}; wrote {run.csv_path} and "
          f"{run.json_path}")
    return 0
