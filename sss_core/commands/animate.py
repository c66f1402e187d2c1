"""``sss animate``: its options (the motion group is shared with ``sss bench --deform``) and its run."""

from __future__ import annotations

import argparse
import functools
import sys
from collections.abc import Callable
from typing import Any

from sss_core.commands import arguments as cli_types
from sss_core.errors import SSSInputError


def add_motion_arguments(parser: argparse.ArgumentParser, *, frames_default: int | None) -> None:
    """The motion options: --deform, --amplitude, --speed, --frames."""
    from sss_core.geometry.deform import DEFORMERS

    motion = parser.add_argument_group("motion")
    # Checked by AnimationSpec, not argparse: one message for the CLI and the app alike.
    motion.add_argument("--deform", default=None, metavar="|".join(DEFORMERS),
                        help="deform the model: " + "; ".join(f"{d.name}: amplitude = {d.amplitude_meaning} "
                                                              f"(default {d.default_amplitude}, at most "
                                                              f"{d.max_amplitude})" for d in DEFORMERS.values()))
    motion.add_argument("--amplitude", type=cli_types.amplitude, default=None, help="the deformer's amplitude (see --deform)")
    motion.add_argument("--speed", type=cli_types.speed, default=None,
                        help="cycles per second of a deformer or the blobs (default: one cycle over the frames)")
    motion.add_argument("--frames", type=cli_types.frames, default=frames_default,
                        help=f"number of frames (default {frames_default or 'a sequence: one per file, else 48'})")


def check_amplitude_option(args: argparse.Namespace) -> None:
    """Refuse an --amplitude beyond the range of the chosen --deform, in a sentence that names both options.

    The options' type keeps any amplitude within the largest deformer's range; each deformer has its own.
    """
    from sss_core.geometry.deform import DEFORMERS

    deformer = DEFORMERS.get(args.deform) if args.deform is not None else None
    if deformer is not None and args.amplitude is not None and abs(args.amplitude) > deformer.max_amplitude:
        raise SSSInputError(f"--amplitude for --deform {deformer.name} must be from -{deformer.max_amplitude:g} to "
                            f"{deformer.max_amplitude:g} ({deformer.amplitude_meaning}), so the mesh stays closed "
                            f"and outward; got {args.amplitude:g}.")


def _animation_spec(args: argparse.Namespace) -> Any:
    """The AnimationSpec that ``sss animate`` options describe; one sentence for a mix that says nothing clear."""
    from sss_core.scenes.animation import AnimationSpec

    check_amplitude_option(args)
    if args.sequence is not None:
        if args.model is not None or args.deform is not None:
            raise SSSInputError("A sequence brings its own meshes; give --sequence without --model or --deform.")
        return AnimationSpec(kind="sequence", path=args.sequence, speed=args.speed, amplitude=args.amplitude,
                             n_frames=args.frames, fps=args.fps)
    if args.model == "blobs":
        if args.deform is not None:
            raise SSSInputError("The blobs move on their own; give --model blobs without --deform.")
        return AnimationSpec(kind="blobs", speed=args.speed, amplitude=args.amplitude, n_frames=args.frames,
                             fps=args.fps)
    if args.deform is None:
        raise SSSInputError(
            "Say what moves: --deform twist|bend|squash|wave with a --model, --model blobs, or --sequence FOLDER_OR_PVD."
        )
    return AnimationSpec(kind="deform", model=args.model or "bunny", deformer=args.deform, amplitude=args.amplitude,
                         speed=args.speed, n_frames=args.frames, fps=args.fps)


def default_movie_name(spec: Any, args: argparse.Namespace) -> str:
    """The name of the movie when none is given: the model's (or the sequence's, or ``blobs``), without a folder.

    Examples
    --------
    >>> import argparse
    >>> from sss_core.scenes.animation import AnimationSpec
    >>> from sss_core.commands.animate import default_movie_name
    >>> default_movie_name(AnimationSpec(kind="deform", model="meshes/horse.ply", deformer="twist"), argparse.Namespace())
    'horse'
    >>> default_movie_name(AnimationSpec(kind="blobs"), argparse.Namespace())
    'blobs'
    """
    from pathlib import Path

    if spec.kind == "deform":
        return Path(spec.model).stem or "movie"
    if spec.kind == "sequence":
        return Path(str(spec.path).rstrip("/\\")).stem or "movie"
    return str(spec.kind)


def run_animate(args: argparse.Namespace, *, settings_from_args: Callable[[argparse.Namespace], Any],
                camera_from_args: Callable[[argparse.Namespace, Any], Any]) -> int:
    """``sss animate``: every frame of a moving object in full, as a movie, with per-frame figures."""
    import contextlib
    import statistics
    import time

    from tqdm import tqdm

    from sss_core.outputs.io import write_json
    from sss_core.outputs.movie import MovieWriter
    from sss_core.outputs.render import FrameRenderer
    from sss_core.pipeline import Pipeline
    from sss_core.scenes.animation import Animation, frame_statistics, summarize, update_frame, warm_up

    spec = _animation_spec(args)
    args.model = spec.model if spec.kind == "deform" else spec.kind  # the frames replace it; the material is checked
    settings = settings_from_args(args)
    if args.json:
        cli_types.check_output_path(args.json, ".json", option="--json")  # refuse a bad path before minutes of frames
    default_out = not (args.out or args.json)
    if default_out:  # asked for nothing: the movie, named after what moves, in the current folder (as sss render does)
        args.out = f"{default_movie_name(spec, args)}.mp4"
    # Opened before any frame is computed, so an output it cannot write is refused at once.
    movie = MovieWriter(args.out, fps=spec.fps) if args.out else None
    with movie if movie is not None else contextlib.nullcontext(), contextlib.ExitStack() as drawing:
        animation = Animation.from_settings(spec, settings)
        for note in animation.rest_mesh.notes:
            print(f"note: {note}", file=sys.stderr)
        camera = camera_from_args(args, animation.framing_box())  # fixed over the animation, framed on the rest pose
        # One plotter for every frame: opening one costs more than drawing a frame. Closed before the movie is.
        renderer = drawing.enter_context(FrameRenderer(camera=camera, width=args.width, height=args.height,
                                                       exposure=args.exposure, antialias=args.antialias)
                                         ) if movie is not None else None
        warm_up(animation, settings)  # so that frame_ms holds no compile time
        pipeline = Pipeline()
        frames, render_ms = [], []
        with tqdm(total=animation.n_frames, file=sys.stderr, unit="frame", disable=None if args.progress else True,
                  desc=spec.description) as progress:
            for index in range(animation.n_frames):
                frame = animation.frame(index)
                result = update_frame(pipeline, settings, frame)
                frames.append(frame_statistics(frame, result))
                if movie is not None and renderer is not None:
                    start = time.perf_counter()
                    movie.append(renderer.render(result))
                    render_ms.append((time.perf_counter() - start) * 1000.0)
                progress.set_postfix_str(f"{frames[-1].frame_ms:.0f} ms, {frames[-1].components} part(s)")
                progress.update()
    figures = summarize(frames)
    report = {
        "kind": spec.kind,
        "model": spec.description if spec.kind != "deform" else spec.model,
        "deformer": spec.deformer if spec.kind == "deform" else None,
        "amplitude": animation.deformation.amplitude if animation.deformation else None,
        "speed": animation.speed,
        "fps": animation.fps,
        "resolution": settings.resolution,
        "voxel_size_mm": animation.rest_mesh.longest_side / settings.resolution,
        "material": str(settings.material),
        **figures,
        "render_ms": render_ms,
        "antialias": args.antialias if movie is not None else None,
        "settings": settings.to_dict(),
    }
    print(f"{spec.description}: {figures['frames']} frames at resolution {settings.resolution}, full recompute per "
          f"frame median {figures['median_frame_ms']:.0f} ms (min {figures['min_frame_ms']:.0f}, max "
          f"{figures['max_frame_ms']:.0f}), components per frame {sorted(set(figures['components']))}")
    if render_ms:
        print(f"  computing {sum(figures['frame_ms']) / 1000.0:.1f} s in all; drawing and encoding the movie "
              f"{sum(render_ms) / 1000.0:.1f} s in all, median {statistics.median(render_ms):.0f} ms a frame "
              f"(anti-aliasing {args.antialias})")
    if movie is not None:
        print(f"  wrote {movie.path}" + ("/" if movie.kind == "png" else "")
              + (" (no output was named, so the movie went to the current folder)" if default_out else ""))
    if args.json:
        print(f"  wrote {write_json(report, args.json)}")
    return 0


def add_animate_parser(commands: Any, *, add_scene_arguments: Callable[[argparse.ArgumentParser], None],
                       add_camera_arguments: Callable[[argparse.ArgumentParser], None],
                       settings_from_args: Callable[[argparse.Namespace], Any],
                       camera_from_args: Callable[[argparse.Namespace, Any], Any]) -> None:
    """Register ``sss animate`` on the ``sss`` command's subparsers."""
    from sss_core.outputs.render import ANTIALIAS, MOVIE_ANTIALIAS

    animate = commands.add_parser(
        "animate", help="an object that moves (a deformer, the merging blobs, or mesh files), every frame in full, "
                        "as a movie")
    add_scene_arguments(animate)
    add_camera_arguments(animate)
    add_motion_arguments(animate, frames_default=None)
    animate.add_argument("--sequence", help="a folder of PLY/OBJ/STL/OFF frames (natural order) or a ParaView .pvd")
    animate.add_argument("--fps", type=cli_types.frame_rate, default=24.0, help="frames per second (default 24)")
    out = animate.add_argument_group("outputs")
    out.add_argument("--out", help="X.mp4 (H.264), X.gif, or a folder (ending in /) for PNG frames (when neither "
                                   "--out nor --json is named: MODEL.mp4 here)")
    out.add_argument("--antialias", choices=tuple(ANTIALIAS), default=MOVIE_ANTIALIAS,
                     help="how the movie's edges are smoothed: " + "; ".join(
                         f"{name}: {meaning}" for name, meaning in ANTIALIAS.items())
                          + f" (default {MOVIE_ANTIALIAS}; msaa gives the pictures of earlier versions)")
    out.add_argument("--json", help="per-frame figures (.json): frames, frame_ms, components, render_ms (drawing "
                                    "and encoding each frame), ...")
    out.add_argument("--no-progress", dest="progress", action="store_false", help="no progress bar on stderr")
    # No default model: --model names what a deformer moves, and a sequence brings its own meshes.
    animate.set_defaults(run=functools.partial(run_animate, settings_from_args=settings_from_args,
                                               camera_from_args=camera_from_args), model=None)
