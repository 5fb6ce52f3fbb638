"""Reader of plain CSV tables of joint angles (one header row of names), plain or gzipped.

The UE ADL processed files (``ADL003AR1angles.csv.gz``) are of this kind: one header row of
names with spaces, no time column, degrees, 100 Hz::

    Finger Velocity,Scap_X,...,elbow flexion-extension,...
    0.6196,-13.41,...,62.56,...
"""

from __future__ import annotations

import numpy as np

from rhubm_qp.exceptions import DataFormatError

from ._text import PathLike, data_block, is_blank, parse_block, read_lines
from .angles import AngleTable, make_angle_table

#: Column names (case-insensitive) taken as the time column [s].
TIME_NAMES = ("time", "t")


def read_angles_csv(
    path: PathLike, *, rate: float | None = None, degrees: bool = True
) -> AngleTable:
    """Read a CSV of joint angles.

    The delimiter is a comma, or a tab/semicolon when the header row has those and no comma.
    A column named ``time`` or ``t`` gives the time [s]; without one, ``rate`` is required and
    ``time = k / rate`` for row ``k`` (0-based). Columns are classified by
    :func:`~rhubm_qp.datasets.io.angles.is_rotational`: with ``degrees=True`` the rotational ones
    are converted to radians, the others (``Finger Velocity``, translations) are kept as written.

    Args:
        path: The ``.csv`` or ``.csv.gz`` file (gzip detected by its magic bytes).
        rate: Sampling rate [Hz], used only when there is no time column (UE ADL: 100).
        degrees: Whether the file's angles are in degrees (UE ADL: True).

    Returns:
        The table, ``in_degrees`` = ``degrees``.

    Raises:
        DataFormatError: No header row, empty or duplicated names, no time column and no
            ``rate``, a row cut short or holding garbage (the message names the line).
        OSError: The file cannot be opened.
    """
    lines = read_lines(path)
    top = 0
    while top < len(lines) and is_blank(lines[top]):
        top += 1
    if top == len(lines):
        raise DataFormatError(path, "empty file; expected a header row of column names", line=1)
    header_line = lines[top]
    delimiter = ","
    if "," not in header_line:
        delimiter = "\t" if "\t" in header_line else ";" if ";" in header_line else ","
    names = [cell.strip() for cell in header_line.split(delimiter)]
    while names and not names[-1]:
        names.pop()
    if "" in names:
        raise DataFormatError(path, f"empty column name in column {names.index('') + 1}", top + 1)
    if all(_is_number(n) for n in names):
        raise DataFormatError(
            path,
            f"expected a header row of column names, got numbers {header_line[:40]!r}",
            line=top + 1,
        )

    start = top + 1
    rows = data_block(lines, start, path)
    table = parse_block(rows, start + 1, len(names), delimiter, path, f"{len(names)} columns")
    time_col = next((j for j, n in enumerate(names) if n.lower() in TIME_NAMES), None)
    if time_col is not None:
        time = table[:, time_col]
        bad = np.flatnonzero(~np.isfinite(time))
        if bad.size:
            raise DataFormatError(
                path, f"the {names[time_col]!r} cell is empty", line=start + 1 + int(bad[0])
            )
        keep = [j for j in range(len(names)) if j != time_col]
    else:
        if rate is None or not (np.isfinite(rate) and rate > 0):
            raise DataFormatError(
                path,
                f"no time column (one of {', '.join(TIME_NAMES)}) and no valid rate "
                f"(got {rate}); pass rate=... [Hz]",
            )
        time = np.arange(len(rows)) / float(rate)
        keep = list(range(len(names)))
    header = {"format": "angles_csv", "delimiter": delimiter}
    if time_col is None:
        header["rate"] = f"{rate:g}"
    return make_angle_table(
        time,
        [names[j] for j in keep],
        table[:, keep],
        in_degrees=degrees,
        source=path,
        header=header,
    )


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True
