"""Reader and writer of OpenSim ``.mot``/``.sto`` tables (tab-, comma- or space-separated).

Layout::

    Coordinates            name (optional)
    version=1
    nRows=250
    nColumns=26
    inDegrees=yes
    endheader
    time  thorax_tilt  ...  thorax_tx  ...
    1.56  -27.908      ...  -0.6126    ...

The comma variant writes the header lines as CSV rows (``version=1,,,,``); it is read too.
Which columns are converted from degrees is decided by
:func:`rhubm_qp.datasets.io.angles.is_rotational`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from rhubm_qp.exceptions import DataFormatError, InvalidConfigurationError, UnitError

from ._text import PathLike, data_block, is_blank, parse_block, read_lines
from ._time import order_rows
from .angles import AngleTable, is_rotational, make_angle_table

_YES_NO = {"yes": True, "true": True, "no": False, "false": False}


def read_mot(path: PathLike) -> AngleTable:
    """Read an OpenSim ``.mot`` or ``.sto`` file.

    ``inDegrees=yes`` converts the rotational columns to radians (translations such as
    ``thorax_tx`` or ``box_transX`` stay in metres); ``inDegrees=no`` converts nothing; a file
    without ``inDegrees`` is taken as not in degrees and ``in_degrees`` is None. The header's
    ``nRows``/``nColumns`` are kept as declared in ``header``; the rows present are read.
    Time is checked (:mod:`rhubm_qp.datasets.io._time`): duplicated rows are dropped and rows out of
    order put in order (each with a :class:`~rhubm_qp.exceptions.DataWarning` and a note in
    ``notes``); the same time with other values is refused. Whether joint angles are in the
    declared unit is checked by :func:`check_angle_units` (the data sets call it).

    Args:
        path: The file (gzip detected by its magic bytes).

    Returns:
        The table; ``header`` holds the ``key=value`` lines, plus ``name`` (first line) and
        ``comment`` (other free-text lines) when present.

    Raises:
        DataFormatError: No ``endheader``, no ``time`` column, a bad ``inDegrees`` value, a
            row cut short or holding garbage, or one time on two rows with different values
            (the message names the line).
        OSError: The file cannot be opened.
    """
    lines = read_lines(path)
    end = next((i for i, line in enumerate(lines) if _cell(line).lower() == "endheader"), None)
    if end is None:
        raise DataFormatError(
            path, "no 'endheader' line; expected an OpenSim .mot/.sto header", line=None
        )
    header: dict[str, str] = {}
    header_lines: dict[str, int] = {}
    comments: list[str] = []
    for i, line in enumerate(lines[:end]):
        text = line.strip().rstrip(",\t ").strip()
        if "=" in text:
            key, _, value = text.partition("=")
            header[key.strip()] = value.strip()
            header_lines[key.strip()] = i + 1
        elif i == 0 and text:
            header["name"] = text
        elif text:
            comments.append(text)
    if comments:
        header["comment"] = "\n".join(comments)

    label_at = end + 1
    while label_at < len(lines) and is_blank(lines[label_at]):
        label_at += 1
    if label_at >= len(lines):
        raise DataFormatError(path, "no column labels after 'endheader'", line=end + 1)
    label_line = lines[label_at]
    delimiter = "\t" if "\t" in label_line else "," if "," in label_line else None
    raw = label_line.split(delimiter)
    labels = [c.strip() for c in raw]
    while labels and not labels[-1]:
        labels.pop()
    if not labels or labels[0].lower() != "time":
        raise DataFormatError(
            path,
            f"expected 'time' as the first column label, got {label_line[:40]!r}",
            line=label_at + 1,
        )
    if "" in labels:
        raise DataFormatError(path, "empty column label", line=label_at + 1)

    start = label_at + 1
    rows = data_block(lines, start, path)
    if delimiter is None:  # old whitespace-separated files: normalise to tabs
        rows = ["\t".join(row.split()) for row in rows]
    table = parse_block(
        rows, start + 1, len(labels), delimiter or "\t", path, f"{len(labels)} columns"
    )
    bad = np.flatnonzero(~np.isfinite(table[:, 0]))
    if bad.size:
        raise DataFormatError(
            path, "the time cell is empty or not finite", line=start + 1 + int(bad[0])
        )

    flag = header.get("inDegrees")
    if flag is not None and flag.lower() not in _YES_NO:
        raise DataFormatError(
            path,
            f"inDegrees is {flag!r}, expected 'yes' or 'no'",
            line=header_lines.get("inDegrees"),
        )
    in_degrees = None if flag is None else _YES_NO[flag.lower()]
    rows_kept, notes = order_rows(table[:, 0], table[:, 1:], path, start + 1)
    if notes:
        table = table[rows_kept]
    return make_angle_table(
        table[:, 0],
        labels[1:],
        table[:, 1:],
        in_degrees=in_degrees,
        source=path,
        header=header,
        notes=notes,
        header_lines={**header_lines, "endheader": end + 1},
    )


#: A joint-angle file declared in degrees whose every angle stays within this [deg] holds
#: radians: no arm motion keeps all its joints within +-pi degrees (the elbow's range alone
#: starts at 15 deg).
RADIANS_AS_DEGREES_MAX_DEG = math.pi


def check_angle_units(table: AngleTable, columns: Sequence[str]) -> None:
    """Refuse a table whose joint angles cannot be in the unit its header declares.

    The rule (``columns``: the names that are joint angles, e.g. a model's joint names or the
    Rajagopal coordinates; moments or other columns are not judged):

    - ``inDegrees=no``: an angle beyond :data:`~rhubm_qp.body.validation.MAX_RADIANS` (4 pi) can
      only be degrees: refused;
    - ``inDegrees=yes``: every angle within :data:`RADIANS_AS_DEGREES_MAX_DEG` (+-3.14 deg),
      some non-zero: radians declared as degrees: refused;
    - **no inDegrees line**: refused whatever the values. The values cannot tell the unit
      (an elbow at 10 deg reads as 10 rad = 573 deg: inside 4 pi, so no value check can catch
      it), OpenSim's readers and writers differ on the default, and a silent guess changes every
      angle. The message says to add ``inDegrees=yes`` or ``inDegrees=no`` to the header.

    Raises:
        UnitError: Naming the file and the header line (``inDegrees``, or ``endheader`` where
            the line is missing).
    """
    from rhubm_qp.body.validation import MAX_RADIANS

    cols = [table.names.index(c) for c in columns if c in table.names]
    if not cols:
        return
    values = table.values[:, cols]
    finite = np.abs(values[np.isfinite(values)])
    largest = float(finite.max()) if finite.size else 0.0
    line = table.header_lines.get("inDegrees")
    if table.in_degrees is None:
        raise UnitError(
            table.source,
            "the header has no inDegrees line, so the unit of the angles is unknown (values "
            f"up to {largest:.4g}); add 'inDegrees=yes' (degrees) or 'inDegrees=no' (radians) "
            "before endheader",
            line=table.header_lines.get("endheader"),
        )
    if table.in_degrees is False and largest > MAX_RADIANS:
        raise UnitError(
            table.source,
            f"inDegrees=no but angles reach {largest:.4g}, beyond {MAX_RADIANS:.2f} rad (4 pi): "
            "the values look like degrees; expected 'inDegrees=yes'",
            line=line,
        )
    if table.in_degrees is True and 0.0 < np.degrees(largest) <= RADIANS_AS_DEGREES_MAX_DEG:
        raise UnitError(
            table.source,
            f"inDegrees=yes but every angle stays within +-{np.degrees(largest):.3g} deg: the "
            "values look like radians; expected 'inDegrees=no'",
            line=line,
        )


def mot_header_text(text: str) -> str:
    """``text`` as one line of a ``.mot`` header that no reader takes for a setting: line
    breaks and runs of white space as one space, ``%`` as ``%25`` and ``=`` as ``%3D`` (URL
    style, so that the text can be told back), and ``endheader`` alone as ``%65ndheader``.
    For what :func:`write_mot` writes of names it was given (a participant ``ADL=3``, a file
    name): such a name is written escaped instead of failing the whole report."""
    line = " ".join(str(text).split()).replace("%", "%25").replace("=", "%3D")
    return "%65ndheader" if line.lower() == "endheader" else line


def write_mot(
    path: PathLike,
    time: ArrayLike,
    q: ArrayLike,
    names: Sequence[str],
    in_degrees: bool = True,
    name: str = "rhubm_qp",
    comments: Sequence[str] = (),
    digits: int | None = 12,
) -> Path:
    """Write a tab-separated ``.mot`` file that OpenSim reads (e.g. ``TimeSeriesTable``).

    Args:
        path: The file to write.
        time: (N,) strictly increasing time [s].
        q: (N, K) coordinates: rotational columns [rad], translational ones [m] (the rule of
            :func:`~rhubm_qp.datasets.io.angles.is_rotational` decides which is which).
        names: K coordinate names (OpenSim coordinate names, e.g. ``elbow_flexion``).
        in_degrees: Write the rotational columns in degrees with ``inDegrees=yes`` (OpenSim's
            usual choice); otherwise radians with ``inDegrees=no``.
        name: The name written on line 1 (through :func:`mot_header_text`: a name holding
            ``=`` or a line break is written escaped).
        comments: Free-text header lines written before ``endheader`` (OpenSim's readers and
            :func:`read_mot` skip them; :func:`read_mot` keeps them as ``header["comment"]``);
            pass text of others (names, paths) through :func:`mot_header_text` first.
        digits: Significant digits of every value (``%.<digits>g``); None: the shortest text
            that reads back as the same float64, bit for bit (``repr``), e.g. for a table that
            is computed on (``rhubm-qp measure``).

    Returns:
        The path written.

    Raises:
        InvalidConfigurationError: Shapes do not match, names are empty/duplicated/contain
            whitespace, or time is not finite and strictly increasing.
    """
    try:
        t = np.asarray(time, dtype=np.float64)
        values = np.array(q, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InvalidConfigurationError(f"write_mot: time and q must be numeric ({exc})") from None
    labels = [str(n) for n in names]
    if t.ndim != 1 or values.ndim != 2 or values.shape != (t.size, len(labels)):
        raise InvalidConfigurationError(
            f"write_mot: time {t.shape}, q {values.shape} and {len(labels)} names do not match; "
            "expected (N,), (N, K) and K"
        )
    bad = [n for n in labels if not n or n != "".join(n.split()) or n.lower() == "time"]
    if bad or len(set(labels)) != len(labels):
        raise InvalidConfigurationError(
            f"write_mot: names must be unique, non-empty, without whitespace and not 'time'; "
            f"got {bad or sorted({n for n in labels if labels.count(n) > 1})}"
        )
    if not np.isfinite(t).all() or np.any(np.diff(t) <= 0):
        raise InvalidConfigurationError("write_mot: time must be finite and strictly increasing")
    notes = [str(c).strip() for c in comments]
    bad_notes = [c for c in notes if "=" in c or "\n" in c or "\r" in c or c.lower() == "endheader"]
    if bad_notes:
        raise InvalidConfigurationError(
            f"write_mot: comment lines must be one line without '=' (not 'endheader'); got "
            f"{bad_notes[0]!r}"
        )
    if in_degrees:
        cols = np.array([is_rotational(n) for n in labels], dtype=bool)
        values[:, cols] = np.degrees(values[:, cols])
    first_line = mot_header_text(name) or "rhubm_qp"
    head = (
        f"{first_line}\nversion=1\nnRows={t.size}\nnColumns={len(labels) + 1}\n"
        f"inDegrees={'yes' if in_degrees else 'no'}\n"
        + "".join(f"{c}\n" for c in notes if c)
        + "endheader\n"
        + "\t".join(["time", *labels])
        + "\n"
    )
    body = np.column_stack([t, values])
    text = _format_rows(body, digits)
    out = Path(path)
    out.write_text(head + text + ("\n" if text else ""), encoding="utf-8")
    return out


def _format_rows(body: np.ndarray, digits: int | None) -> str:
    """Tab-separated rows of ``body``: one ``%`` formatting of the whole table (the same text
    as formatting each value, and many times faster), or ``repr`` of each value."""
    if body.size == 0:
        return ""
    if digits is None:
        return "\n".join("\t".join(map(repr, row)) for row in body.tolist())
    row = "\t".join([f"%.{int(digits)}g"] * body.shape[1])
    return "\n".join([row] * body.shape[0]) % tuple(body.ravel().tolist())


def _cell(line: str) -> str:
    """First cell of a line, for tab, comma or space separated headers."""
    return line.strip().split(",")[0].split("\t")[0].strip()
