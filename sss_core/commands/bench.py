"""``sss bench``: its options (--model and --models are one thing, as are the resolutions and stencils) and its run."""

from __future__ import annotations

import argparse
import functools
from collections.abc import Callable
from typing import Any

from sss_core.commands import arguments as cli_types
from sss_core.commands.animate import add_motion_arguments, check_amplitude_option
from sss_core.errors import SSSInputError


def _bench_grid(args: argparse.Namespace) -> tuple[list[str], list[int]]:
    """Models and resolutions of ``sss bench``: --model/--resolution are the one-item forms of --models/--resolutions."""
    for one, many in (("model", "models"), ("resolution", "resolutions")):
        if getattr(args, one) is not None and getattr(args, many) is not None:
            raise SSSInputError(f"Give --{one} or --{many} to sss bench, not both (--{one} X is --{many} X).")
    models = [m for m in (args.models or args.model or "bunny").split(",") if m]
    text = args.resolutions or (str(args.resolution) if args.resolution is not None else "64,128")
    try:
        resolutions = [cli_types.resolution(r) for r in text.split(",")]
    except argparse.ArgumentTypeError as error:
        raise SSSInputError(f"--resolutions must be comma-separated whole numbers such as 64,128: each {error}.") from None
    if not models:
        raise SSSInputError("--models must name at least one model.")
    return models, resolutions


def _bench_stencils(args: argparse.Namespace) -> list[int]:
    """Stencils of ``sss bench``: --neighbourhood N is the one-item form of --neighbourhoods."""
    from sss_core.solver.graph import NEIGHBOURHOODS

    if args.neighbourhoods is None:
        return [26 if args.neighbourhood is None else args.neighbourhood]
    if args.neighbourhood is not None:
        raise SSSInputError("Give --neighbourhood or --neighbourhoods to sss bench, not both (--neighbourhood N is "
                            "--neighbourhoods N).")
    stencils = []
    for text in args.neighbourhoods.split(","):
        if text.strip() not in {str(n) for n in NEIGHBOURHOODS}:
            raise SSSInputError(f"--neighbourhoods must be comma-separated stencils from "
                                f"{', '.join(map(str, NEIGHBOURHOODS))}, such as 26,98; {text!r} is not one.")
        stencils.append(int(text))
    return stencils


def run_bench(args: argparse.Namespace, *, settings_from_args: Callable[[argparse.Namespace], Any]) -> int:
    """``sss bench``: per-stage figures beside scipy's, or per-frame ones with --deform."""
    from sss_core.outputs.io import write_json

    models, resolutions = _bench_grid(args)
    stencils = _bench_stencils(args)
    args.neighbourhood = stencils[0]
    if args.json:
        cli_types.check_output_path(args.json, ".json", option="--json")  # before minutes of benchmarks
    if args.deform is None and (args.amplitude is not None or args.speed is not None):
        raise SSSInputError("--amplitude and --speed describe a deformer; give them with --deform.")
    check_amplitude_option(args)
    args.model, args.resolution = models[0], resolutions[0]
    base = settings_from_args(args)
    if args.deform is not None:
        if len(stencils) > 1:
            raise SSSInputError("sss bench --deform times one stencil; give --neighbourhood N instead of "
                                "--neighbourhoods.")
        from dataclasses import replace

        from sss_core.scenes.animation import AnimationSpec, benchmark_animation, format_benchmark

        specs = [AnimationSpec(model=model, deformer=args.deform, amplitude=args.amplitude, speed=args.speed,
                               n_frames=args.frames) for model in models]  # every spec is checked before any run
        rows = [benchmark_animation(replace(base, resolution=resolution), spec)
                for spec in specs for resolution in resolutions]
        print(format_benchmark(rows))
        if args.json:
            from sss_core.analysis.benchmark import machine_info

            write_json({"machine": machine_info(), "animations": rows}, args.json)
            print(f"wrote {args.json}")
        return 0
    from sss_core.analysis.benchmark import format_table, run_benchmarks

    rows = run_benchmarks(base, models=models, resolutions=resolutions, repeats=args.repeats, scipy=not args.no_scipy,
                          neighbourhoods=stencils)
    print(format_table(rows))
    if args.json:
        write_json({"machine": rows[0]["machine"] if rows else {}, "results": rows}, args.json)
        print(f"wrote {args.json}")
    return 0


def add_bench_parser(commands: Any, *, add_scene_arguments: Callable[[argparse.ArgumentParser], None],
                     settings_from_args: Callable[[argparse.Namespace], Any]) -> None:
    """Register ``sss bench`` on the ``sss`` command's subparsers."""
    bench = commands.add_parser("bench", help="per-stage timings next to scipy's dijkstra on the same graph")
    add_scene_arguments(bench)
    bench.add_argument("--models", default=None, help="comma-separated models (default bunny; --model X is --models X)")
    bench.add_argument("--resolutions", default=None,
                       help="comma-separated resolutions (default 64,128; --resolution R is --resolutions R)")
    bench.add_argument("--neighbourhoods", default=None,
                       help="comma-separated stencils timed side by side in one run, such as 26,98,290 (default 26; "
                            "--neighbourhood N is --neighbourhoods N)")
    bench.add_argument("--repeats", type=cli_types.whole(1, cli_types.MAX_REPEATS), default=5,
                       help="times each stage is run; the median is reported (default 5)")
    bench.add_argument("--no-scipy", action="store_true", help="skip the scipy baseline")
    bench.add_argument("--json", help="write the figures as JSON")
    add_motion_arguments(bench, frames_default=24)
    # None tells "not given" from the defaults, so --model and --models together can be refused.
    bench.set_defaults(run=functools.partial(run_bench, settings_from_args=settings_from_args), model=None,
                       resolution=None, neighbourhood=None)
