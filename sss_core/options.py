"""Declared options: a field's default, valid range, choices and help, written once on a dataclass.

A field made with :func:`option` carries its range (``minimum``, ``maximum``,
an exclusive ``above``), its choices (a ``Literal`` type, or ``choices=`` for
numbers), its help text and, for the ``sss`` command, its flag. Everything that
reads or offers such a value reads it from there:

- :func:`check_value` checks one value against its declaration, in one sentence;
- :func:`validate_options` builds a whole dataclass from a mapping (unknown names refused);
- :func:`declared` gives a field's declaration (:class:`Declared`) to a parser or a widget;
- :func:`option_help` gives one line of help per field.

The scene's settings (:class:`sss_core.settings.SceneSettings`, and the light's,
:class:`sss_core.lighting.light.Light`) and every comparison method's options
(:mod:`sss_core.plugins`) are declared this way, so the CLI, a session file and
the window cannot disagree about a default, a range or a choice.
"""

from __future__ import annotations

import dataclasses
import types
import typing
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any, Literal, TypeVar

import numpy as np

from sss_core.errors import SSSInputError

OptionsT = TypeVar("OptionsT")

#: The dataclass default of "no default given" (dataclasses.MISSING), for :func:`option`'s keyword.
_MISSING: Any = dataclasses.MISSING


def option(default: Any = _MISSING, *, default_factory: Callable[[], Any] | None = None,
           minimum: float | None = None, maximum: float | None = None, above: float | None = None,
           choices: tuple[Any, ...] | None = None, non_zero: bool = False, help: str = "",
           flag: str | None = None) -> Any:
    """A declared field of an options dataclass, with its valid range.

    ``minimum``/``maximum`` are inclusive bounds, ``above`` an exclusive lower
    bound (for a vector, of each component). Choices are written in the type, as
    ``Literal["a", "b"]``, or as ``choices`` for numbers; ``X | None`` allows None
    (a default derived elsewhere, e.g. from the material). ``non_zero`` refuses a
    vector of zeros; ``flag`` is the option's name on the ``sss`` command.

    Examples
    --------
    >>> from dataclasses import dataclass
    >>> from sss_core.options import option, validate_options
    >>> @dataclass(frozen=True)
    ... class Options:
    ...     samples: int = option(16, minimum=1, help="samples per pixel")
    >>> validate_options("demo", Options, {"samples": 4})
    Options(samples=4)
    """
    metadata = {"minimum": minimum, "maximum": maximum, "above": above, "choices": choices, "non_zero": non_zero,
                "help": help, "flag": flag}
    if default_factory is not None:
        return field(default_factory=default_factory, metadata=metadata)
    return field(default=default, metadata=metadata)


@dataclass(frozen=True)
class Declared:
    """What a field declares: its default, range, choices, help and flag (see :func:`option`)."""

    name: str
    kind: Any
    default: Any
    minimum: float | None
    maximum: float | None
    above: float | None
    choices: tuple[Any, ...] | None
    non_zero: bool
    help: str
    flag: str | None

    @property
    def range(self) -> tuple[float | None, float | None]:
        """``(low, high)``: the inclusive bounds (``above`` as the low one when given)."""
        return (self.above if self.above is not None else self.minimum, self.maximum)


def _choices_of(kind: Any, meta: Mapping[str, Any]) -> tuple[Any, ...] | None:
    arguments = [a for a in typing.get_args(kind) if a is not type(None)]
    if typing.get_origin(kind) is Literal:
        return tuple(typing.get_args(kind))
    if typing.get_origin(kind) in (typing.Union, types.UnionType) and len(arguments) == 1 \
            and typing.get_origin(arguments[0]) is Literal:
        return tuple(typing.get_args(arguments[0]))
    choices = meta.get("choices")
    return tuple(choices) if choices is not None else None


def declared(schema: type, name: str) -> Declared:
    """The declaration of field ``name`` of the dataclass ``schema``.

    Examples
    --------
    >>> from sss_core.options import declared
    >>> from sss_core.settings import SceneSettings
    >>> resolution = declared(SceneSettings, "resolution")
    >>> resolution.default, resolution.range, resolution.flag
    (128, (8, 512), '--resolution')
    >>> declared(SceneSettings, "radiance_model").choices
    ('paper', 'spreading', 'soft')
    """
    item = {f.name: f for f in dataclasses.fields(schema)}[name]
    kind = typing.get_type_hints(schema)[name]
    if item.default is not dataclasses.MISSING:
        default = item.default
    elif item.default_factory is not dataclasses.MISSING:
        default = item.default_factory()
    else:
        default = None
    meta = item.metadata
    return Declared(name=name, kind=kind, default=default, minimum=meta.get("minimum"), maximum=meta.get("maximum"),
                    above=meta.get("above"), choices=_choices_of(kind, meta), non_zero=bool(meta.get("non_zero")),
                    help=meta.get("help", ""), flag=meta.get("flag"))


def range_text(meta: Mapping[str, Any]) -> str:
    """`` from 8 to 512``, `` above 0``, `` of at least 1`` (with its leading space), or nothing."""
    low, high, above = meta.get("minimum"), meta.get("maximum"), meta.get("above")
    if above is not None:
        return f" above {above:g}" + (f" and at most {high:g}" if high is not None else "")
    if low is not None and high is not None:
        return f" from {low:g} to {high:g}"
    if low is not None:
        return f" of at least {low:g}"
    if high is not None:
        return f" of at most {high:g}"
    return ""


def _number(what: str, whole: bool, meta: Mapping[str, Any], value: Any) -> float | int:
    number_ok = isinstance(value, (int, np.integer)) if whole else isinstance(value, (int, float, np.integer, np.floating))
    if isinstance(value, (bool, np.bool_)) or not number_ok:
        noun = "a whole number" if whole else "a number"
        raise SSSInputError(f"{what} must be {noun}{range_text(meta)}; got {value!r}.")
    number = int(value) if whole else float(value)
    low, high, above = meta.get("minimum"), meta.get("maximum"), meta.get("above")
    if (not np.isfinite(number) or (low is not None and number < low) or (high is not None and number > high)
            or (above is not None and number <= above)):
        noun = "a whole number" if whole else "a finite number"
        raise SSSInputError(f"{what} must be {noun}{range_text(meta)}; got {value!r}.")
    return number


def check_value(what: str, kind: Any, meta: Mapping[str, Any], value: Any) -> Any:
    """``value`` checked against a field's declared type (``kind``) and range (``meta``); one sentence if it does not fit.

    ``what`` begins the sentence ("The setting resolution", "The dipole option eta").
    Whole numbers, numbers, text, true/false, ``Literal`` choices, numbers with
    declared ``choices`` and three-number vectors (``tuple[float, float, float]``)
    are handled; ``X | None`` allows None.

    Examples
    --------
    >>> from sss_core.options import check_value
    >>> check_value("The setting resolution", int, {"minimum": 8, "maximum": 512}, 64)
    64
    >>> check_value("The light's colour", tuple[float, float, float], {"minimum": 0}, [1, 0.5, 0])
    (1.0, 0.5, 0.0)
    """
    arguments = typing.get_args(kind)
    if typing.get_origin(kind) in (typing.Union, types.UnionType) and type(None) in arguments:
        if value is None:
            return None
        (kind,) = [a for a in arguments if a is not type(None)]
        arguments = typing.get_args(kind)
    choices = _choices_of(kind, meta)
    if typing.get_origin(kind) is Literal or (choices is not None and kind in (int, float)):
        wrong_kind = kind is int and not isinstance(value, (int, np.integer))  # 98.0 is not the stencil 98
        if isinstance(value, (bool, np.bool_)) or wrong_kind or value not in choices:  # type: ignore[operator]
            raise SSSInputError(f"{what} must be one of {', '.join(map(str, choices or ()))}; got {value!r}.")
        return int(value) if kind is int else value
    if kind is bool:
        if not isinstance(value, (bool, np.bool_)):
            raise SSSInputError(f"{what} must be true or false; got {value!r}.")
        return bool(value)
    if kind is str:
        if not isinstance(value, str):
            raise SSSInputError(f"{what} must be text; got {value!r}.")
        return value
    if typing.get_origin(kind) is tuple:
        size = len(arguments)
        if (isinstance(value, (str, bytes)) or not hasattr(value, "__len__") or len(value) != size
                or any(isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, float, np.integer, np.floating))
                       for v in value)):
            count = {2: "two", 3: "three", 4: "four"}.get(size, str(size))
            raise SSSInputError(f"{what} must be {count} numbers; got {value!r}.")
        vector = tuple(_number(what + "'s components", False, meta, v) for v in value)
        if meta.get("non_zero") and not any(vector):
            raise SSSInputError(f"{what} must be non-zero (not all zeros); got {value!r}.")
        return vector
    if kind not in (int, float):
        raise TypeError(f"{what} has a type the options model does not handle: {kind!r}")
    return _number(what, kind is int, meta, value)


def check_fields(schema: type, values: Mapping[str, Any], what: Callable[[str], str]) -> dict[str, Any]:
    """Each of ``values`` checked against the declaration of its field of ``schema`` (:func:`check_value`).

    ``what(name)`` begins a refusal's sentence; the names must be fields of
    ``schema`` (the caller refuses unknown ones in its own words).

    Examples
    --------
    >>> from sss_core.lighting.light import Light
    >>> from sss_core.options import check_fields
    >>> check_fields(Light, {"intensity": 2}, lambda name: f"The light's {name}")
    {'intensity': 2.0}
    """
    fields = {f.name: f for f in dataclasses.fields(schema)}
    hints = typing.get_type_hints(schema)
    return {name: check_value(what(name), hints[name], fields[name].metadata, value) for name, value in values.items()}


def validate_options(owner: str, schema: type[OptionsT], options: Mapping[str, Any] | OptionsT | None) -> OptionsT:
    """A plugin's options as its validated dataclass: the one place every option is checked.

    ``options`` may be None (all defaults), a mapping (from ``--method-option``,
    the app or a script) or already an instance of ``schema`` (returned as it
    is). Unknown names, wrong types, NaN or infinite numbers and values out of
    the declared range are refused with one sentence.

    Examples
    --------
    >>> from dataclasses import dataclass
    >>> from typing import Literal
    >>> from sss_core.options import option, validate_options
    >>> @dataclass(frozen=True)
    ... class Options:
    ...     eta: float = option(1.3, minimum=1.0, maximum=3.0)
    ...     boundary: Literal["index-matched", "dielectric"] = "index-matched"
    >>> validate_options("demo", Options, {"eta": 1.5}).eta
    1.5
    >>> validate_options("demo", Options, {"eta": -1})
    Traceback (most recent call last):
    ...
    sss_core.errors.SSSInputError: The demo option eta must be a finite number from 1 to 3; got -1.
    """
    if isinstance(options, schema):
        return options
    if options is not None and not isinstance(options, Mapping):
        raise SSSInputError(f"The {owner} options must be a table of names and values; got {options!r}.")
    values = dict(options or {})
    fields = {f.name: f for f in dataclasses.fields(schema)}  # type: ignore[arg-type]
    unknown = sorted(set(values) - set(fields))
    if unknown:
        raise SSSInputError(f"Unknown {owner} options {unknown}; the known ones are {sorted(fields)}.")
    return schema(**check_fields(schema, values, lambda name: f"The {owner} option {name}"))


def option_help(schema: type) -> list[str]:
    """One line per option of an options dataclass: name, type or choices, default, range, help.

    Examples
    --------
    >>> from dataclasses import dataclass
    >>> from sss_core.options import option, option_help
    >>> @dataclass(frozen=True)
    ... class Options:
    ...     samples: int = option(16, minimum=1, help="samples per pixel")
    >>> option_help(Options)
    ['samples (int, default 16, at least 1): samples per pixel']
    """
    hints = typing.get_type_hints(schema)
    lines = []
    for item in dataclasses.fields(schema):
        kind = hints[item.name]
        arguments = [a for a in typing.get_args(kind) if a is not type(None)]
        choices = _choices_of(kind, item.metadata)
        if choices is not None:
            shown = "|".join(map(str, choices))
        else:
            shown = getattr(arguments[0] if arguments else kind, "__name__", str(kind))
        default = "derived" if item.default is None else repr(item.default).strip("'")
        limits = range_text(item.metadata).strip().removeprefix("of ")
        help_text = item.metadata.get("help", "")
        lines.append(f"{item.name} ({shown}, default {default}{', ' + limits if limits else ''})"
                     + (f": {help_text}" if help_text else ""))
    return lines
