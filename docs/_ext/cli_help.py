"""A ``cli-help`` directive: a command's ``--help`` text, read from its own argument parser when the docs build.

The options of ``sss`` and ``sss-explorer`` are declared once, on their parsers; the docs show what ``--help``
prints instead of restating it, so a new option appears here without anyone editing a page::

    ```{cli-help} sss_core.commands.cli:build_parser render
    ```

The argument is ``module:function`` (a function returning an :class:`argparse.ArgumentParser`), then the
sub-command names to walk down, if any.
"""

from __future__ import annotations

import argparse
import importlib
import os

from docutils import nodes
from docutils.parsers.rst import Directive
from sphinx.application import Sphinx
from sphinx.util.typing import ExtensionMetadata


def _sub_parser(parser: argparse.ArgumentParser, name: str) -> argparse.ArgumentParser:
    for action in parser._actions:  # argparse keeps sub-parsers only on its private action list
        if isinstance(action, argparse._SubParsersAction) and name in action.choices:
            return action.choices[name]
    raise ValueError(f"{parser.prog} has no sub-command {name!r}")


def help_text(target: str, *commands: str) -> str:
    """The ``--help`` text of ``module:function`` and, below it, of the named sub-commands.

    Examples
    --------
    >>> help_text("sss_core.commands.cli:build_parser", "teach").startswith("usage: sss teach")
    True
    """
    module_name, _, function_name = target.partition(":")
    parser = getattr(importlib.import_module(module_name), function_name)()
    for name in commands:
        parser = _sub_parser(parser, name)
    # A fixed width, so the page does not depend on the terminal the docs were built in.
    previous = os.environ.get("COLUMNS")
    os.environ["COLUMNS"] = "100"
    try:
        return parser.format_help()
    finally:
        if previous is None:
            del os.environ["COLUMNS"]
        else:
            os.environ["COLUMNS"] = previous


class CliHelp(Directive):
    """The directive: a literal block with the help text."""

    required_arguments = 1
    optional_arguments = 3

    def run(self) -> list[nodes.Node]:
        text = help_text(*self.arguments)
        block = nodes.literal_block(text, text)
        block["language"] = "text"
        return [block]


def setup(app: Sphinx) -> ExtensionMetadata:
    app.add_directive("cli-help", CliHelp)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
