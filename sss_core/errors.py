"""The one error type the core raises for bad input from people.

Every message is a full sentence naming the bad value and what to do, so the
CLI can print it as it is and the GUI can show it in a dialog.
"""

from __future__ import annotations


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
