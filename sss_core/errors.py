"""The one error type the core raises for bad input from people.

Every message is a full sentence naming the bad value and what to do, so the
CLI can print it as it is and the GUI can show it in a dialog.
"""

from __future__ import annotations


class SSSInputError(ValueError):
    """Input that a person gave (a file, a number, a name) is not usable."""


class Cancelled(Exception):
    """A computation was stopped on request because its result is no longer wanted."""
