"""Tables as CSV text and files: the project's one CSV writer.

The accuracy suite's table, ``sss compare --csv``, the window's comparison
table (copied as tab-separated text or saved) and the line probe's samples
all go through :func:`format_csv`; files are written whole or not at all
(:func:`sss_core.atomic.write_text`).

Numbers are written in full (Python's shortest round-trip form) unless
``significant`` asks for fewer digits, so reading a file back gives the
same floats; a missing value (None, NaN) is an empty cell.
"""

from __future__ import annotations

import csv
import io
import math
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from sss_core.atomic import write_text
from sss_core.errors import SSSInputError


def _cell(value: Any, significant: int | None) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        if not math.isfinite(value):
            return ""
        return repr(value) if significant is None else f"{value:.{significant}g}"
    return str(value)


def format_csv(rows: Sequence[Mapping[str, Any]], columns: Sequence[str], *, delimiter: str = ",",
               significant: int | None = None) -> str:
    """``rows`` as CSV text: a header of ``columns``, then one line per row (missing keys are empty cells).

    Examples
    --------
    >>> from sss_core.outputs.tables import format_csv
    >>> print(format_csv([{"a": 0.1, "b": float("nan")}, {"a": 2, "b": "x"}], ("a", "b")), end="")
    a,b
    0.1,
    2,x
    >>> format_csv([{"a": 0.123456}], ("a",), delimiter="\\t", significant=3).splitlines()[1]
    '0.123'
    """
    if len(delimiter) != 1:
        raise ValueError(f"delimiter must be one character; got {delimiter!r}")
    buffer = io.StringIO()
    writer = csv.writer(buffer, delimiter=delimiter, lineterminator="\n")
    writer.writerow(columns)
    for row in rows:
        writer.writerow([_cell(row.get(column), significant) for column in columns])
    return buffer.getvalue()


def write_csv(path: str | os.PathLike[str], rows: Sequence[Mapping[str, Any]], columns: Sequence[str], *,
              significant: int | None = None) -> Path:
    """Write :func:`format_csv` to ``path`` (a ``.csv``), whole or not at all; returns the path.

    Examples
    --------
    >>> import csv, tempfile
    >>> from pathlib import Path
    >>> from sss_core.outputs.tables import write_csv
    >>> path = write_csv(Path(tempfile.mkdtemp()) / "t.csv", [{"x": 1.5}], ("x",))
    >>> list(csv.DictReader(path.open()))
    [{'x': '1.5'}]
    """
    target = Path(path)
    if target.suffix.lower() != ".csv":
        raise SSSInputError(f"A table is written as .csv; '{target}' has another suffix, so name a file ending in .csv.")
    return write_text(target, format_csv(rows, columns, significant=significant))
