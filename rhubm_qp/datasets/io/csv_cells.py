"""Cells of the CSV tables the package writes, safe to open in a spreadsheet.

A spreadsheet runs a cell that begins with ``=``, ``+``, ``-`` or ``@`` (or a tab or carriage
return before one) as a formula: a participant folder named ``=HYPERLINK("...")`` would become
a link, or worse, in ``rms.csv``. So every writer of a table (``rms.csv``, ``frames.csv``,
``measures.csv``, ``fit.csv``, ``trials.csv``, ``subjects.csv`` and the analyses' tables) passes
its **text** cells through :func:`safe_cell`, which prefixes such a cell with a ``'`` (OWASP,
"CSV Injection"). Numbers stay numbers: a cell that is a number (``-0.5``, ``-1e-3``, ``nan``;
a float or an int, or their text) is written as it is. A text cell that begins with ``'``
followed by one of those characters (or another ``'``) gets one more ``'``, so that
:func:`unescape_cell` (used by the package's own readers of these tables) gives back exactly
the text that was written. Commas, quotes and line breaks inside a cell are the ``csv``
module's to quote.
"""

from __future__ import annotations

import csv
import re
from collections.abc import Iterable
from pathlib import Path
from typing import Any

#: The first characters that make a spreadsheet read a cell as a formula.
FORMULA_START = ("=", "+", "-", "@", "\t", "\r")
_NUMBER = re.compile(r"[+-]?(\d+(\.\d*)?|\.\d+)([eE][+-]?\d+)?|[+-]?(inf|nan)", re.IGNORECASE)


def safe_cell(value: Any) -> Any:
    """``value`` as a cell no spreadsheet runs (module docstring); not text: unchanged."""
    if not isinstance(value, str) or not value:
        return value
    if value.startswith(FORMULA_START) and _NUMBER.fullmatch(value) is None:
        return "'" + value
    if value[0] == "'" and value[1:2] in (*FORMULA_START, "'"):
        return "'" + value
    return value


def unescape_cell(text: str) -> str:
    """The text :func:`safe_cell` was given for the cell ``text``."""
    if text[:1] == "'" and text[1:2] in (*FORMULA_START, "'"):
        return text[1:]
    return text


def safe_row(row: Iterable[Any]) -> list[Any]:
    """:func:`safe_cell` of every cell."""
    return [safe_cell(cell) for cell in row]


def write_csv(path: Path, header: Iterable[Any], rows: Iterable[Iterable[Any]]) -> None:
    """A table of ``header`` and ``rows``, every cell through :func:`safe_cell`."""
    with path.open("w", newline="") as handle:
        writer = csv.writer(handle, lineterminator="\n")
        writer.writerow(safe_row(header))
        writer.writerows(safe_row(row) for row in rows)


__all__ = ["FORMULA_START", "safe_cell", "safe_row", "unescape_cell", "write_csv"]
