"""Start SSS Explorer: ``python -m app`` or ``sss-explorer``.

Opens the window on the built-in bunny. Where no window can open (no X or
Wayland display), it says so on stderr and renders the scene to a PNG instead.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import replace
from pathlib import Path

from app.state import DEFAULT_EXPOSURE


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="sss-explorer",
        description="Explore subsurface light paths: drag the light, pick paths, slice the fields.",
    )
    parser.add_argument("model", nargs="?", default="bunny", help="built-in model name or mesh file (default: bunny)")
    parser.add_argument("--resolution", type=int, default=64, help="voxels along the longest side (default: 64)")
    parser.add_argument("--material", default="marble", help="preset, or layered:A+B / veined:A+B (default: marble)")
    parser.add_argument("--exposure", type=float, default=DEFAULT_EXPOSURE, help=f"exposure in stops (default: {DEFAULT_EXPOSURE})")
    parser.add_argument("--session", type=Path, help="open a saved session (JSON)")
    parser.add_argument(
        "--output", type=Path, default=Path("sss-explorer.png"),
        help="where to write the picture when no display is available (default: ./sss-explorer.png)",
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

    state = AppState(_settings(args))
    state.view.exposure = args.exposure
    camera = None
    if args.session is not None:
        session = read_session(args.session)
        apply_session(state, session)
        camera = session.camera
    result = run_scene(state.settings)
    path = render_scene_png(result, args.output, exposure=state.view.exposure, reflection=state.view.reflection,
                            camera=camera)
    print(f"sss-explorer: wrote {path} ({result.grid.n_occupied} voxels, {result.timings_ms['total']:.0f} ms).",
          file=sys.stderr)
    return 0


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``sss-explorer`` and ``python -m app``."""
    args = build_parser().parse_args(argv)
    from app.display import has_display
    from sss_core.errors import SSSInputError

    try:
        if not has_display():
            print(
                "sss-explorer: no display is available (DISPLAY and WAYLAND_DISPLAY are unset, or Qt's platform is "
                f"offscreen), so no window opens; rendering the scene to {args.output} instead.",
                file=sys.stderr,
            )
            return render_headless(args)
        from qtpy import QtWidgets

        from app.main_window import MainWindow

        app = QtWidgets.QApplication.instance() or QtWidgets.QApplication(sys.argv[:1])
        window = MainWindow(_settings(args), exposure=args.exposure)
        if args.session is not None:
            window.load_session(args.session)
        window.show()
        return int(app.exec())
    except SSSInputError as err:
        print(f"sss-explorer: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
