"""The one check of a refusal's message that every refusal test uses: one sentence, no traceback, the option, the value.

A refusal (bad input to the ``sss`` command, a ``ValueError``/``SSSInputError``
of the core shown in the window) must tell a person what was wrong, which
value, and what to do, in one sentence. A test that only looks for a common
word ("must", "mesh") passes for almost any sentence; this helper asserts
what such a test claims: that the sentence names the option (or setting) and
echoes the value as it was given.
"""

from __future__ import annotations

import re
from collections.abc import Iterable

#: A sentence ends at ., ! or ? followed by a space and a capital letter (so "12.5", "x.png" and "e.g. a" do not).
_SENTENCE_END = re.compile(r"[.!?][\"')\]]?\s+(?=[A-Z])")
#: The program's name before the sentence on stderr: ``sss: `` or ``sss-explorer: ``.
_PROGRAM = re.compile(r"^(sss|sss-explorer): ")


def one_sentence(message: str) -> str:
    """``message`` without the program's name (``sss:``) and the final newline, after checking it is one sentence.

    Raises ``AssertionError`` for a traceback, a warning printed before the sentence, more than one line, an empty
    message, or two sentences.
    """
    assert "Traceback" not in message, f"a traceback instead of one sentence: {message!r}"
    assert "Warning" not in message, f"a warning came with the sentence: {message!r}"
    text = message.removesuffix("\n")
    assert "\n" not in text, f"more than one line: {message!r}"
    text = _PROGRAM.sub("", text).strip()
    assert text, "an empty message"
    assert text[-1] in ".!?", f"the sentence does not end: {message!r}"
    boundaries = _SENTENCE_END.findall(text)
    assert not boundaries, f"more than one sentence: {message!r}"
    return text


def assert_one_sentence_refusal(message: str, *, names: str | Iterable[str] = (), value: str | None = None) -> str:
    """Assert ``message`` is one sentence that names every one of ``names`` and echoes ``value`` as given.

    Parameters
    ----------
    message : str
        What the user was shown: stderr of the command (``sss: ...\\n``) or an exception's text.
    names : str or iterable of str
        The option(s) or setting(s) the sentence must name, e.g. ``"--resolution"``.
    value : str, optional
        The bad value exactly as the user gave it; an empty value must be shown as ``''``.

    Returns
    -------
    str
        The sentence, for further checks.
    """
    text = one_sentence(message)
    for name in [names] if isinstance(names, str) else list(names):
        assert name in text, f"the sentence does not name {name!r}: {message!r}"
    if value is not None:
        shown = value if value else "''"
        assert shown in text, f"the sentence does not echo the value {shown!r}: {message!r}"
    return text
