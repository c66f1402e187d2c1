"""A sweep's spec: a TOML file naming the swept scene options and the comparison, checked before anything runs.

::

    [scene]                      # fixed options of every case (any scene option of sss render)
    size_mm = 20

    [axes]                       # each a list of values; their product is the list of cases
    model = ["sphere", "torus"]
    material = ["marble", "skin1"]
    resolution = [8, 12]
    light_dir = [[0, -1, 0], "0.5,-1,0.3"]

    [compare]                    # the comparison of every case
    methods = ["dijkstra", "dipole"]
    reference = "path-traced"    # default
    spp = 16                     # the reference's samples per pixel
    width = 48                   # the reference's image, pixels
    height = 36
    exposure = 0.0               # of the panels, stops

    [compare.options.tet-diffusion]   # options of one method (sss compare --list-methods shows them)
    target_faces = 500

Names. An axis or a ``[scene]`` key is a scene option of ``sss render``, by
its option name without the dashes (``light-dir``) or its argument name
(``light_dir``): model, resolution, material, coefficients, size_mm,
mm_per_unit, light, light_dir, light_pos, intensity, light_colour,
neighbourhood, radiance_model, temperature, shadow_map, voxelize, backend: whatever
``sss render`` has, read from its parser.

Values are read exactly as ``sss render`` reads them (the same argparse
types and choices, then the same settings), so a value that ``sss render``
refuses is refused here, in one sentence naming the axis and the value,
before any case runs. A vector is a TOML list of numbers or the command
line's ``"X,Y,Z"`` text. A model that is neither built in nor an existing
file is refused too (a file's path is made absolute, so that workers started
elsewhere find it).

The scene options are read through a :class:`SceneReader`, which the
``sss`` command builds from its own ``add_scene_arguments`` and
``settings_from_args`` (this package does not import :mod:`sss_core.commands.cli`).
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, NoReturn

from sss_core.errors import SSSInputError

if sys.version_info >= (3, 11):
    import tomllib
else:  # Python 3.10: the same parser, as a package (the sweep extra installs it there)
    import tomli as tomllib

if TYPE_CHECKING:
    from sss_core.settings import SceneSettings

#: The tables a spec may have.
SPEC_TABLES = ("scene", "axes", "compare")
#: The keys of ``[compare]``.
COMPARE_KEYS = ("methods", "reference", "spp", "width", "height", "exposure", "options")
#: The comparison's defaults: a small image, as ``sss compare`` has (a path-traced reference costs pixels x spp).
DEFAULT_REFERENCE, DEFAULT_WIDTH, DEFAULT_HEIGHT, DEFAULT_SPP = "path-traced", 160, 120, 64


class _RaisingParser(argparse.ArgumentParser):
    """argparse that raises its complaint as a sentence instead of printing it and exiting."""

    def error(self, message: str) -> NoReturn:
        raise SSSInputError(message[0].upper() + message[1:])


@dataclass(frozen=True)
class SceneReader:
    """How scene options are read: the ``sss`` command's own functions.

    Parameters
    ----------
    add_arguments : callable
        ``add_arguments(parser)`` adds the scene options (``sss_core.commands.cli.add_scene_arguments``).
    settings_from_args : callable
        ``settings_from_args(namespace)`` makes the :class:`~sss_core.pipeline.SceneSettings`
        (``sss_core.commands.cli.settings_from_args``).
    """

    add_arguments: Callable[[argparse.ArgumentParser], None]
    settings_from_args: Callable[[argparse.Namespace], SceneSettings]

    def parser(self) -> tuple[argparse.ArgumentParser, dict[str, str]]:
        """A parser of the scene options alone, and each option's argument name to its ``--option``."""
        parser = _RaisingParser(prog="sss sweep", add_help=False)
        self.add_arguments(parser)
        options = {action.dest: action.option_strings[0] for action in parser._actions if action.option_strings}
        return parser, options

    def option_names(self) -> dict[str, str]:
        """Argument name (``light_dir``) to option (``--light-dir``) of every scene option."""
        return self.parser()[1]

    def read(self, values: Mapping[str, Any]) -> tuple[dict[str, Any], SceneSettings]:
        """The options as ``sss render`` reads ``values`` (argument name to TOML value), and their settings.

        Returns every scene option's value (the defaults for those not in
        ``values``) and the :class:`~sss_core.pipeline.SceneSettings`; one
        sentence from argparse or the settings for a value they refuse.
        """
        parser, options = self.parser()
        argv = [f"{options[name]}={option_text(name, value)}" for name, value in values.items()]
        namespace = parser.parse_args(argv)
        settings = self.settings_from_args(namespace)
        return {name: getattr(namespace, name) for name in options}, settings


def option_text(name: str, value: Any) -> str:
    """A TOML value as the command line's text: numbers as they are, a list of numbers as ``X,Y,Z``.

    Examples
    --------
    >>> from sss_core.sweep.spec import option_text
    >>> option_text("light_dir", [0, -1, 0.5]), option_text("resolution", 12), option_text("material", "skin1")
    ('0,-1,0.5', '12', 'skin1')
    >>> option_text("resolution", True)
    Traceback (most recent call last):
    ...
    sss_core.errors.SSSInputError: The sweep's resolution = True is not a value of a scene option; give a number, a text or a list of numbers.
    """
    if isinstance(value, str):
        return value
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return repr(value)
    if (isinstance(value, (list, tuple)) and value
            and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)):
        return ",".join(repr(v) for v in value)
    raise SSSInputError(f"The sweep's {name} = {value!r} is not a value of a scene option; give a number, a text "
                        "or a list of numbers.")


@dataclass(frozen=True)
class SweepSpec:
    """A checked spec: what is swept, what is fixed, and the comparison of each case.

    Parameters
    ----------
    axes : dict
        Argument name (``light_dir``) to its values, in the spec's order; the cases are their product.
    scene : dict
        Argument name to the value every case has.
    methods : tuple of str
        The methods compared (the reference among them or not).
    reference : str
    width, height, spp : int
        The reference's image and samples per pixel (a path tracer's; the
        other methods are compared in that image space).
    exposure : float
        Of the panels, stops.
    options : dict
        Options per method, validated by each method's declared options.
    """

    axes: dict[str, tuple[Any, ...]]
    scene: dict[str, Any] = field(default_factory=dict)
    methods: tuple[str, ...] = ("dijkstra",)
    reference: str = DEFAULT_REFERENCE
    width: int = DEFAULT_WIDTH
    height: int = DEFAULT_HEIGHT
    spp: int = DEFAULT_SPP
    exposure: float = 0.0
    options: dict[str, dict[str, Any]] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """Plain values, for the sweep's own JSON."""
        return {"axes": {k: list(v) for k, v in self.axes.items()}, "scene": dict(self.scene),
                "methods": list(self.methods), "reference": self.reference, "width": self.width,
                "height": self.height, "spp": self.spp, "exposure": self.exposure,
                "options": {k: dict(v) for k, v in self.options.items()}}


def _argument_name(key: str, options: Mapping[str, str], where: str) -> str:
    name = key.strip().lstrip("-").replace("-", "_")
    if name in options:
        return name
    comparison = {"spp", "width", "height", "methods", "reference", "exposure"}
    if name in comparison:
        raise SSSInputError(f"'{key}' in [{where}] is a setting of the comparison, not a scene option of sss render; "
                            "put it in [compare].")
    raise SSSInputError(f"'{key}' in [{where}] is not a scene option of sss render; the options are "
                        f"{', '.join(sorted(options))}.")


def _check_model(value: Any, where: str) -> Any:
    """A built-in model, a large one present here, or an existing file (made absolute); one sentence otherwise."""
    from sss_core.geometry.models import BUILTIN_MODELS, LARGE_MODELS, find_large_model

    if not isinstance(value, str) or value in BUILTIN_MODELS:
        return value  # a non-text value is refused by option_text
    if value in LARGE_MODELS:
        if find_large_model(value) is None:
            raise SSSInputError(f"The sweep's {where} model '{value}' is not on this machine; put {value}.ply in a "
                                "folder and set SSS_DATA_DIR to it, or give the path of the mesh file.")
        return value
    path = Path(value).expanduser()
    if not path.is_file():
        raise SSSInputError(f"The sweep's {where} model '{value}' is neither a built-in model "
                            f"({', '.join(BUILTIN_MODELS + LARGE_MODELS)}) nor an existing mesh file; check the name.")
    return str(path.resolve())


def _whole(table: Mapping[str, Any], key: str, default: int, low: int, high: int) -> int:
    value = table.get(key, default)
    if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
        raise SSSInputError(f"[compare] {key} must be a whole number from {low} to {high}; got {value!r}.")
    return value


def _compare_settings(table: Any) -> dict[str, Any]:
    """``[compare]`` checked: methods known, sizes in range, options declared by each method."""
    from sss_core.compare.engine import UNDER_TEST
    from sss_core.plugins import available_methods, get_method, method_options

    if not isinstance(table, dict):
        raise SSSInputError("[compare] must be a table (methods = [...], spp = ..., ...).")
    unknown = sorted(set(table) - set(COMPARE_KEYS))
    if unknown:
        raise SSSInputError(f"[compare] has '{unknown[0]}', which is not one of its keys ({', '.join(COMPARE_KEYS)}).")
    methods = table.get("methods", [UNDER_TEST])
    if isinstance(methods, str):
        methods = [methods]
    if not isinstance(methods, list) or not methods or not all(isinstance(m, str) and m for m in methods):
        raise SSSInputError(f"[compare] methods must be a list of method names; got {methods!r}.")
    reference = table.get("reference", DEFAULT_REFERENCE)
    known = available_methods()
    for name in [*methods, reference]:
        if not isinstance(name, str) or name not in known:
            raise SSSInputError(f"The sweep compares with '{name}', which is not a comparison method here; the known "
                                f"ones are {', '.join(known)}.")
    if len(set(methods)) != len(methods):
        raise SSSInputError(f"[compare] methods names a method twice: {', '.join(methods)}; name each once.")
    from sss_core.outputs.render import MAX_IMAGE_SIDE, MIN_IMAGE_SIDE

    width = _whole(table, "width", DEFAULT_WIDTH, MIN_IMAGE_SIDE, MAX_IMAGE_SIDE)
    height = _whole(table, "height", DEFAULT_HEIGHT, MIN_IMAGE_SIDE, MAX_IMAGE_SIDE)
    spp = _whole(table, "spp", DEFAULT_SPP, 1, 1 << 16)
    exposure = table.get("exposure", 0.0)
    if isinstance(exposure, bool) or not isinstance(exposure, (int, float)) or not math.isfinite(exposure):
        raise SSSInputError(f"[compare] exposure must be a number of stops; got {exposure!r}.")
    options = table.get("options", {})
    if not isinstance(options, dict) or not all(isinstance(v, dict) for v in options.values()):
        raise SSSInputError("[compare.options] must hold one table per method, e.g. [compare.options.tet-diffusion].")
    options = {name: dict(values) for name, values in options.items()}
    for name in options:
        if name not in methods and name != reference:
            raise SSSInputError(f"[compare.options] names '{name}', which is not being compared; add it to methods.")
    if "path-traced" in (*methods, reference):
        traced = options.setdefault("path-traced", {})  # the reference renders the comparison's image itself
        traced.setdefault("width", width)
        traced.setdefault("height", height)
        traced.setdefault("spp", spp)
    for name, values in options.items():  # every option checked by its method's declaration, before any case runs
        method_options(get_method(name), values)
    return {"methods": tuple(methods), "reference": reference, "width": width, "height": height, "spp": spp,
            "exposure": float(exposure), "options": options}


def parse_spec(text: str, reader: SceneReader, *, source: str = "the sweep spec") -> SweepSpec:
    """Read a spec from TOML text and check every axis, value and comparison setting; one sentence for the first wrong.

    Parameters
    ----------
    text : str
        The TOML.
    reader : SceneReader
        How scene options are read (``sss_core.commands.cli`` builds it).
    source : str
        Named in the sentence about a TOML syntax error.

    Returns
    -------
    SweepSpec

    Examples
    --------
    >>> from sss_core.commands.cli import add_scene_arguments, settings_from_args
    >>> from sss_core.sweep.spec import SceneReader, parse_spec
    >>> reader = SceneReader(add_scene_arguments, settings_from_args)
    >>> spec = parse_spec('[axes]\\nresolution = [8, 12]\\n[compare]\\nmethods = ["dijkstra"]\\nreference = "dipole"',
    ...                   reader)
    >>> spec.axes, spec.methods, spec.reference
    ({'resolution': (8, 12)}, ('dijkstra',), 'dipole')
    >>> parse_spec('[axes]\\nresolutoin = [8]', reader)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    sss_core.errors.SSSInputError: 'resolutoin' in [axes] is not a scene option of sss render; the options are ..., resolution, ...
    """
    try:
        document = tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise SSSInputError(f"{source[0].upper() + source[1:]} is not valid TOML ({error}); fix it.") from None
    unknown = sorted(set(document) - set(SPEC_TABLES))
    if unknown:
        raise SSSInputError(f"The sweep spec has '{unknown[0]}', which is not one of its tables "
                            f"([{'], ['.join(SPEC_TABLES)}]).")
    options = reader.option_names()
    scene_table, axes_table = document.get("scene", {}), document.get("axes", {})
    for name, table in (("scene", scene_table), ("axes", axes_table)):
        if not isinstance(table, dict):
            raise SSSInputError(f"[{name}] must be a table of scene options.")
    scene: dict[str, Any] = {}
    for key, value in scene_table.items():
        name = _argument_name(key, options, "scene")
        scene[name] = _check_model(value, "[scene]") if name == "model" else value
    axes: dict[str, tuple[Any, ...]] = {}
    for key, values in axes_table.items():
        name = _argument_name(key, options, "axes")
        if name in scene or name in axes:
            raise SSSInputError(f"The scene option '{name}' is given twice in the sweep spec; give it once, in "
                                "[scene] or in [axes].")
        if not isinstance(values, list) or not values:
            raise SSSInputError(f"The axis {name} must be a non-empty list of values, e.g. {name} = [a, b]; got "
                                f"{values!r}.")
        if name == "model":
            values = [_check_model(value, "[axes]") for value in values]
        texts = [option_text(name, value) for value in values]
        if len(set(texts)) != len(texts):
            raise SSSInputError(f"The axis {name} has a value twice ({', '.join(texts)}); give each once.")
        axes[name] = tuple(values)
    for name, values in axes.items():  # each value alone with the fixed options: the sentence names it
        for value in values:
            try:
                reader.read({**scene, name: value})
            except SSSInputError as error:
                raise SSSInputError(f"The sweep's axis {name} = {value!r} is refused: {error}") from None
    try:
        reader.read(scene)
    except SSSInputError as error:
        raise SSSInputError(f"The sweep's [scene] is refused: {error}") from None
    comparison = _compare_settings(document.get("compare", {}))
    return SweepSpec(axes=axes, scene=scene, **comparison)


def load_spec(path: str | os.PathLike[str], reader: SceneReader) -> SweepSpec:
    """:func:`parse_spec` of a file; one sentence when it cannot be read.

    Examples
    --------
    >>> from sss_core.commands.cli import add_scene_arguments, settings_from_args
    >>> from sss_core.sweep.spec import SceneReader, load_spec
    >>> load_spec("no-such-spec.toml", SceneReader(add_scene_arguments, settings_from_args))
    Traceback (most recent call last):
    ...
    sss_core.errors.SSSInputError: The sweep spec 'no-such-spec.toml' does not exist; check the path.
    """
    target = Path(path)
    if not target.is_file():
        raise SSSInputError(f"The sweep spec '{target}' does not exist; check the path.")
    try:
        text = target.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as error:
        raise SSSInputError(f"The sweep spec '{target}' cannot be read ({error}); check the file.") from None
    return parse_spec(text, reader, source=f"the sweep spec '{target}'")


def axis_values_text(values: Sequence[Any], name: str) -> str:
    """The values of one axis as the command line writes them, comma-separated (for listings)."""
    return ", ".join(option_text(name, value) for value in values)
