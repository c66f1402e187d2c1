"""Types of the ``sss`` command's options: numbers that are finite and in range, vectors, output paths, ``--version``.

Every numeric option is parsed by one of these, so a value that is not a
number, not finite or out of range is refused while the options are read,
in one sentence, before a mesh is loaded; the ranges keep the arithmetic far
from overflow, so no numpy warning comes before (or instead of) the
sentence. Where a range belongs to a core function (the resolution, the
image size, the exposure, the number of frames) it is read from there.
"""

from __future__ import annotations

import argparse
import math
import os
from collections.abc import Callable
from pathlib import Path

from sss_core.errors import SSSInputError

#: Any coordinate given in mm (a light's position): within a km, as a scene's size (sss_core.geometry.mesh.MAX_SIZE_MM).
MAX_LENGTH_MM = 1e6
#: A light's intensity (irradiance, or radiant intensity of a point light) and each factor of its colour.
MAX_INTENSITY, MAX_COLOUR = 1e6, 1e3
#: The camera's zoom factor.
MIN_ZOOM, MAX_ZOOM = 0.01, 100.0
MAX_REPEATS = 1000


def _number_text(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not a number") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"'{text}' is not a finite number")
    return value


def real(low: float, high: float, unit: str = "", *, exclusive_low: bool = False) -> Callable[[str], float]:
    """An argparse type: a finite number from ``low`` to ``high`` (above ``low`` when ``exclusive_low``).

    Examples
    --------
    >>> from sss_core.commands.arguments import real
    >>> real(0.01, 100.0)("2.5")
    2.5
    >>> real(0.01, 100.0)("nan")
    Traceback (most recent call last):
    ...
    argparse.ArgumentTypeError: 'nan' is not a finite number
    """

    def parse(text: str) -> float:
        value = _number_text(text)
        if value > high or value < low or (exclusive_low and value == low):
            span = f"above {low:g} and at most {high:g}" if exclusive_low else f"from {low:g} to {high:g}"
            raise argparse.ArgumentTypeError(f"must be a number {span}{unit}; got '{text}'")
        return value

    return parse


def finite(text: str) -> float:
    """An argparse type: any finite number (its range is checked where the value is used, in one sentence)."""
    return _number_text(text)


def whole(low: int, high: int, unit: str = "") -> Callable[[str], int]:
    """An argparse type: a whole number from ``low`` to ``high``.

    Examples
    --------
    >>> from sss_core.commands.arguments import whole
    >>> whole(8, 512, " voxels")("1e9")
    Traceback (most recent call last):
    ...
    argparse.ArgumentTypeError: must be a whole number from 8 to 512 voxels; got '1e9'
    """

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            value = None
        if value is None or not low <= value <= high:
            raise argparse.ArgumentTypeError(f"must be a whole number from {low} to {high}{unit}; got '{text}'")
        return value

    return parse


def resolution(text: str) -> int:
    from sss_core.geometry.voxelize import MAX_RESOLUTION, MIN_RESOLUTION

    return whole(MIN_RESOLUTION, MAX_RESOLUTION, " voxels along the longest side")(text)


def image_side(text: str) -> int:
    from sss_core.outputs.render import MAX_IMAGE_SIDE, MIN_IMAGE_SIDE

    return whole(MIN_IMAGE_SIDE, MAX_IMAGE_SIDE, " pixels")(text)


def exposure(text: str) -> float:
    from sss_core.outputs.render import MAX_EXPOSURE_STOPS

    return real(-MAX_EXPOSURE_STOPS, MAX_EXPOSURE_STOPS, " stops")(text)


def frames(text: str) -> int:
    from sss_core.scenes.animation import MAX_FRAMES

    return whole(1, MAX_FRAMES, " (the number of frames)")(text)


def frame_rate(text: str) -> float:
    from sss_core.outputs.movie import MAX_FPS

    return real(0.0, MAX_FPS, " frames per second", exclusive_low=True)(text)


def speed(text: str) -> float:
    from sss_core.scenes.animation import MAX_SPEED

    return real(0.0, MAX_SPEED, " cycles per second")(text)


def amplitude(text: str) -> float:
    """Any deformer's amplitude: within the largest range; the chosen deformer's own is checked with --deform."""
    from sss_core.geometry.deform import DEFORMERS

    largest = max(deformer.max_amplitude for deformer in DEFORMERS.values())
    return real(-largest, largest, " (see --deform for each deformer's range)")(text)


#: The sizes :func:`sss_core.lighting.light.render_shadow_map` accepts.
shadow_map_side = whole(4, 8192, " pixels a side")


def _triple(text: str) -> tuple[float, float, float]:
    parts = text.split(",")
    if len(parts) != 3:
        raise argparse.ArgumentTypeError(f"'{text}' is not three comma-separated numbers such as -1,0,0")
    try:
        values = tuple(float(p) for p in parts)
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not three comma-separated numbers such as -1,0,0") from None
    if not all(math.isfinite(v) for v in values):
        raise argparse.ArgumentTypeError(f"'{text}' holds a number that is not finite")
    return values[0], values[1], values[2]


def vector_within(limit: float, what: str, *, non_negative: bool = False,
                  non_zero: bool = False) -> Callable[[str], tuple[float, float, float]]:
    """An argparse type: three finite numbers, each within ±``limit`` (within 0 to ``limit`` when ``non_negative``).

    With ``non_zero`` they must not all be zero (a direction, a colour), refused here so that the sentence names
    the option and echoes the text as typed.

    Examples
    --------
    >>> from sss_core.commands.arguments import vector_within
    >>> vector_within(1e6, "coordinate")("-1,0,2e3")
    (-1.0, 0.0, 2000.0)
    >>> vector_within(1e3, "factor", non_negative=True, non_zero=True)("0,0,0")
    Traceback (most recent call last):
    ...
    argparse.ArgumentTypeError: each factor must be from 0 to 1000, not all zero; got '0,0,0'
    """

    def parse(text: str) -> tuple[float, float, float]:
        values = _triple(text)
        if any(abs(v) > limit or (non_negative and v < 0) for v in values) or (non_zero and not any(values)):
            span = f"from 0 to {limit:g}" if non_negative else f"within ±{limit:g}"
            raise argparse.ArgumentTypeError(f"each {what} must be {span}{', not all zero' if non_zero else ''}; "
                                             f"got '{text}'")
        return values

    return parse


def check_output_path(path: str, suffix: str, *, option: str) -> Path:
    """Refuse an output path before any work: the wrong suffix, a folder, or a folder that does not exist.

    Examples
    --------
    >>> from sss_core.commands.arguments import check_output_path
    >>> check_output_path("stats.txt", ".json", option="--json")
    Traceback (most recent call last):
    ...
    sss_core.errors.SSSInputError: --json names 'stats.txt', which should end in .json.
    """
    target = Path(path)
    if target.suffix.lower() != suffix:
        raise SSSInputError(f"{option} names '{target}', which should end in {suffix}.")
    if target.is_dir():
        raise SSSInputError(f"{option} names '{target}', which is a folder; give a file name ending in {suffix}.")
    folder = target.parent if str(target.parent) else Path(".")
    if not folder.is_dir():
        raise SSSInputError(f"{option} names '{target}', whose folder '{folder}' does not exist; create it or "
                            f"choose another path.")
    if not os.access(folder, os.W_OK):
        raise SSSInputError(f"{option} names '{target}', in '{folder}', where there is no permission to write; "
                            f"choose another folder.")
    return target


def add_version_argument(parser: argparse.ArgumentParser) -> None:
    """``--version``: the program's name and the installed package's version, then exit 0.

    Examples
    --------
    >>> import argparse, contextlib, io, sss_core
    >>> parser = argparse.ArgumentParser(prog="sss")
    >>> from sss_core.commands.arguments import add_version_argument
    >>> add_version_argument(parser)
    >>> out = io.StringIO()
    >>> with contextlib.redirect_stdout(out):
    ...     try:
    ...         parser.parse_args(["--version"])
    ...     except SystemExit as stop:
    ...         code = stop.code
    >>> code, out.getvalue() == f"sss {sss_core.__version__}\\n"
    (0, True)
    """
    from sss_core import __version__

    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}",
                        help="print the version and exit")
