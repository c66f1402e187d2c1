"""Start SSS Explorer: ``python -m app`` or ``sss-explorer``.

Opens the window on the built-in bunny. Where no window can open (no X or
Wayland display), it says so on stderr and renders the scene to a PNG instead
(``--output``; its folder is made when missing). A mesh file that cannot be
opened gives one sentence: in the window, which then shows the default scene;
without a display, on stderr with exit code 2.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import replace
from pathlib import Path

from app.pictures import EXPOSURE_RANGE, picture_path
from app.state import DEFAULT_EXPOSURE
from sss_core.atomic import describe_os_error
from sss_core.commands import arguments as cli_types
from sss_core.errors import SSSInputError

#: The window's exposure range, read on the command line as the View panel reads it.
_exposure = cli_types.real(*EXPOSURE_RANGE, " stops")


def build_parser() -> argparse.ArgumentParser:
    from sss_core.commands.cli import OneSentenceParser

    # A bad option is one sentence and exit code 2, as from the sss command (not argparse's usage and error lines).
    parser = OneSentenceParser(
        prog="sss-explorer",
        description="Explore subsurface light paths: drag the light, pick paths, slice the fields.",
    )
    cli_types.add_version_argument(parser)
    parser.add_argument("model", nargs="?", default="bunny", help="built-in model name or mesh file (default: bunny)")
    parser.add_argument("--resolution", type=cli_types.resolution, default=64, help="voxels along the longest side (default: 64)")
    parser.add_argument("--material", default="marble", help="preset, or layered:A+B / veined:A+B (default: marble)")
    parser.add_argument("--exposure", type=_exposure, default=DEFAULT_EXPOSURE, help=f"exposure in stops (default: {DEFAULT_EXPOSURE})")
    parser.add_argument("--session", type=Path, help="open a saved session (JSON)")
    parser.add_argument(
        "--output", type=Path, default=Path("sss-explorer.png"),
        help="where to write the picture when no display is available; a missing folder is made "
             "(default: ./sss-explorer.png)",
    )
    return parser


def _settings(args: argparse.Namespace):  # type: ignore[no-untyped-def]
    from app.state import default_settings

    settings = default_settings(args.resolution)
    return replace(settings, model=args.model, material=args.material)


def render_headless(args: argparse.Namespace) -> int:
    """No window possible: compute the scene and save a PNG (a bad session is one sentence, before computing)."""
    from app.render.offscreen import render_scene_png
    from app.state import AppState
    from app.state.session import apply_session, read_session
    from sss_core.pipeline import run_scene

    output = picture_path(args.output)  # before any work
    state = AppState(_settings(args))
    state.view.exposure = args.exposure
    camera = None
    if args.session is not None:
        session = read_session(args.session)
        apply_session(state, session)
        camera = session.camera
    try:
        output.parent.mkdir(parents=True, exist_ok=True)  # before the work too: a folder that cannot be made
    except OSError as err:
        raise SSSInputError(describe_os_error(err, output)) from None
    result = run_scene(state.settings)
    path = render_scene_png(result, output, exposure=state.view.exposure, reflection=state.view.reflection,
                            camera=camera)  # written atomically
    print(f"sss-explorer: wrote {path} ({result.grid.n_occupied} voxels, {result.timings_ms['total']:.0f} ms).",
          file=sys.stderr)
    return 0


def build_window(args: argparse.Namespace):  # type: ignore[no-untyped-def]
    """The main window for the command line's scene (a QApplication must exist); not shown yet.

    A model that cannot be computed (a missing or corrupt file) opens the default scene at the same resolution
    instead, with a message.
    """
    from app.main_window import MainWindow
    from app.state import default_settings

    window = MainWindow(_settings(args), exposure=args.exposure, fallback=default_settings(args.resolution))
    if args.session is not None:
        window.load_session(args.session)
    return window


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``sss-explorer`` and ``python -m app``."""
    args = build_parser().parse_args(argv)
    from app.display import has_display

    try:
        if not has_display():
            picture_path(args.output)  # a name no picture can have is refused before anything is said or done
            print(
                "sss-explorer: no display is available (DISPLAY and WAYLAND_DISPLAY are unset, or Qt's platform is "
                f"offscreen), so no window opens; rendering the scene to {args.output} instead.",
                file=sys.stderr,
            )
            return render_headless(args)
        from qtpy import QtWidgets

        app = QtWidgets.QApplication.instance() or QtWidgets.QApplication(sys.argv[:1])
        window = build_window(args)
        window.show()
        return int(app.exec())
    except SSSInputError as err:
        print(f"sss-explorer: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
