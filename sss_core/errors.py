"""The one error type the core raises for bad input from people.

Every message is a full sentence naming the bad value and what to do, so the
CLI can print it as it is and the GUI can show it in a dialog.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable


class SSSInputError(ValueError):
    """Input that a person gave (a file, a number, a name) is not usable."""


class Cancelled(BaseException):
    """A computation was stopped on request because its result is no longer wanted.

    The one cancellation mechanism of the pipeline (``should_stop(stage)``)
    and of comparisons (``should_stop(method)``, checked at every progress report of
    a method). A ``BaseException``, as ``asyncio.CancelledError`` is, so that
    code which turns any ``Exception`` into a failure (a plugin's own
    ``except Exception``, the comparison's handling of a crashing method) lets
    it through and the computation really stops.
    """


def closest_name(given: object, choices: Iterable[object]) -> str | None:
    """The choice a misspelt ``given`` most likely meant, or None when none is close (difflib's ratio 0.6 and up).

    Examples
    --------
    >>> from sss_core.errors import closest_name
    >>> closest_name("dipol", ["dijkstra", "dipole", "path-traced"]), closest_name("teapot", ["bunny", "sphere"])
    ('dipole', None)
    """
    names = [str(choice) for choice in choices]
    close = difflib.get_close_matches(str(given), names, n=1, cutoff=0.6)
    return close[0] if close else None


def unknown_name(head: str, given: object, choices: Iterable[object], listing: str) -> str:
    """A refusal of a name that is not one of ``choices``, in one sentence: with "did you mean" where one is close.

    ``head`` says what is unknown, ``listing`` what the choices are (no final full stop).

    Examples
    --------
    >>> from sss_core.errors import unknown_name
    >>> methods = ["dijkstra", "dipole", "path-traced"]
    >>> unknown_name("Unknown method 'dipol'", "dipol", methods, "choices: " + ", ".join(methods))
    "Unknown method 'dipol'; did you mean 'dipole'? (choices: dijkstra, dipole, path-traced)."
    >>> unknown_name("Unknown method 'nope'", "nope", methods, "choices: " + ", ".join(methods))
    "Unknown method 'nope'; choices: dijkstra, dipole, path-traced."
    """
    close = closest_name(given, choices)
    return f"{head}; did you mean '{close}'? ({listing})." if close is not None else f"{head}; {listing}."
