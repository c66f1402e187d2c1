"""What the ``sss compare`` commands share at the console: progress on stderr, SIGTERM as Ctrl-C, method options.

Both :mod:`sss_core.commands.compare` (one comparison) and
:mod:`sss_core.commands.suite` (the suite) use these, so neither
imports the other's module for them.
"""

from __future__ import annotations

import contextlib
import json
import signal
import sys
import threading
from collections.abc import Iterator, Sequence
from typing import Any

from sss_core.errors import SSSInputError


class Terminated(KeyboardInterrupt):
    """SIGTERM during ``sss compare``, raised like Ctrl-C so that every clean-up (a child process, a temporary file) runs."""


def parse_method_options(items: Sequence[str] | None) -> dict[str, dict[str, Any]]:
    """``["tet-diffusion.edge_length_fac=0.02", ...]`` as ``{"tet-diffusion": {"edge_length_fac": 0.02}}``.

    Values are read as JSON where they parse (numbers, true/false, null) and
    kept as text otherwise; each method's declared options then check them
    (:func:`sss_core.plugins.validate_options`).

    Examples
    --------
    >>> from sss_core.compare import parse_method_options
    >>> parse_method_options(["tet-diffusion.edge_length_fac=0.02", "tet-diffusion.solver=amg"])
    {'tet-diffusion': {'edge_length_fac': 0.02, 'solver': 'amg'}}
    """
    parsed: dict[str, dict[str, Any]] = {}
    for item in items or []:
        key, equals, text = item.partition("=")
        method, dot, option = key.partition(".")
        if not equals or not dot or not method or not option:
            raise SSSInputError(f"'{item}' is not a method option; write METHOD.OPTION=VALUE, e.g. tet-diffusion.eta=1.3.")
        try:
            # NaN and Infinity are not JSON numbers: kept as typed, so the option's check echoes what was given.
            value: Any = json.loads(text, parse_constant=str)
        except json.JSONDecodeError:
            value = text
        if option in parsed.get(method, {}):
            raise SSSInputError(f"The option {method}.{option} is given twice; give it once.")
        parsed.setdefault(method, {})[option] = value
    return parsed


class ProgressPrinter:
    """Progress on stderr, one line per new message."""

    def __init__(self) -> None:
        self._last = ""

    def __call__(self, fraction: float, message: str) -> None:
        if message != self._last:
            self._last = message
            print(f"  [{100.0 * fraction:5.1f}%] {message}", file=sys.stderr, flush=True)


@contextlib.contextmanager
def sigterm_as_interrupt() -> Iterator[None]:
    """While the block runs, SIGTERM raises :class:`Terminated` (only the main thread may set signal handlers)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def terminate(signum: int, frame: Any) -> None:
        raise Terminated("terminated")

    previous = signal.signal(signal.SIGTERM, terminate)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)
