"""Reader of Vicon Nexus "Trajectories" CSV exports, plain or gzipped.

Layout (1-based lines; the file may start with a UTF-8 BOM)::

    1  Trajectories
    2  100                                  rate [Hz]
    3  ,,ADL003:RSHO1,,,ADL003:RSHO2,,,...  one name per X/Y/Z triple
    4  Frame,Sub Frame,X,Y,Z,X,Y,Z,...
    5  ,,mm,mm,mm,...                       units
    6  1,0,133.16,-251.62,368.14,...        data; an empty cell is a gap

Trailing empty columns and trailing blank lines are ignored. A full Nexus export may hold other
sections (``Devices``, ``Joints``, ``Model Outputs``, ``Segments``) before or after, each
separated by a blank line: the ``Trajectories`` section is found and the others are skipped.
"""

from __future__ import annotations

import numpy as np

from rhubm_qp.exceptions import DataFormatError

from ._text import PathLike, data_block, fields, is_blank, parse_block, read_lines
from ._time import fill_missing_frames, order_rows
from .trial import MarkerTrial, make_trial

SECTION = "Trajectories"
#: Sections of a Nexus CSV export that may precede or follow the trajectories.
NEXUS_SECTIONS = frozenset({"Devices", "Joints", "Model Outputs", "Segments", SECTION})


def read_vicon_csv(
    path: PathLike, *, expected_units: str | None = None, check_units: bool = True
) -> MarkerTrial:
    """Read a Vicon Nexus "Trajectories" CSV export (gzip detected by its magic bytes).

    ``time = (frame - 1) / rate`` [s], so frame 1 of the capture is t = 0 whatever frame
    the export starts at (static trials often start later). Frame numbers are checked
    (:mod:`rhubm_qp.datasets.io._time`): duplicated rows dropped, rows out of order put in order,
    missing frames inserted as gaps, each with a :class:`~rhubm_qp.exceptions.DataWarning`
    and a line in ``metadata["repairs"]``; a frame number on two rows with different values
    is refused.

    Args:
        path: The ``.csv`` or ``.csv.gz`` file.
        expected_units: If given (e.g. ``"mm"``), the unit the file must declare.
        check_units: Check that the values are plausible for the declared unit.

    Returns:
        The trial in metres, prefixes such as ``ADL003:`` stripped from the names.

    Raises:
        DataFormatError: Wrong first line, missing or malformed header lines, a non-numeric
            rate, a row cut short or holding garbage; the message names the line.
        UnitError: Unknown unit, not ``expected_units``, or values implausible for the unit
            (e.g. millimetres declared as ``m``).
        OSError: The file cannot be opened.
    """
    lines = read_lines(path)
    top = _section_start(lines, path)
    if len(lines) < top + 5:
        raise DataFormatError(
            path,
            f"the header ends after {len(lines) - top} line(s); expected 5 lines "
            "(Trajectories, rate, marker names, Frame/Sub Frame/X/Y/Z, units) before the data",
            line=len(lines) or None,
        )
    rate_text = fields(lines[top + 1], ",")
    try:
        rate = float(rate_text[0])
    except (IndexError, ValueError):
        raise DataFormatError(
            path, f"expected the frame rate [Hz], got {lines[top + 1][:40]!r}", line=top + 2
        ) from None
    if not (np.isfinite(rate) and rate > 0):
        raise DataFormatError(path, f"frame rate must be positive [Hz], got {rate}", line=top + 2)

    names_cells = fields(lines[top + 2], ",")
    axes = fields(lines[top + 3], ",")
    if not axes or axes[0] != "Frame":
        raise DataFormatError(
            path,
            f"expected the column line 'Frame,Sub Frame,X,Y,Z,...', got {lines[top + 3][:40]!r}",
            line=top + 4,
        )
    x_cols = [j for j, cell in enumerate(axes) if cell == "X"]
    lead = x_cols[0] if x_cols else len(axes)
    n_markers = len(x_cols)
    n_cols = lead + 3 * n_markers
    xyz = [cell for j in range(n_markers) for cell in ("X", "Y", "Z")]
    if n_markers == 0 or axes[lead:] != xyz:
        raise DataFormatError(
            path, "expected X,Y,Z column triples after 'Frame,Sub Frame'", line=top + 4
        )
    full_names = [names_cells[j] if j < len(names_cells) else "" for j in x_cols]
    stray = [j + 1 for j, cell in enumerate(names_cells) if cell and j not in x_cols and j >= lead]
    if "" in full_names or stray:
        raise DataFormatError(
            path,
            "expected one marker name above each X column"
            + (f"; names in columns {stray[:5]} sit over Y/Z" if stray else ""),
            line=top + 3,
        )

    unit_cells = fields(lines[top + 4], ",")[lead:n_cols]
    declared = sorted(set(unit_cells) - {""})
    if len(declared) != 1 or len(unit_cells) != 3 * n_markers:
        raise DataFormatError(
            path,
            f"expected one length unit under every X/Y/Z column (e.g. 'mm'), got {declared}",
            line=top + 5,
        )
    units = declared[0]

    start = top + 5
    rows = data_block(lines, start, path, NEXUS_SECTIONS)
    if not rows:
        raise DataFormatError(path, "no data rows after the 5 header lines", line=start + 1)
    expected = f"Frame, Sub Frame and X/Y/Z of {n_markers} markers"
    table = parse_block(rows, start + 1, n_cols, ",", path, expected)
    del lines, rows  # the text, once parsed (long trials: O(chunk) beyond the numbers)
    frame_col = table[:, 0]
    bad = np.flatnonzero(~np.isfinite(frame_col) | (frame_col != np.round(frame_col)))
    if bad.size:
        raise DataFormatError(
            path, "the Frame cell must hold an integer frame number", line=start + 1 + int(bad[0])
        )
    kept, notes = order_rows(frame_col, table[:, 1:], path, start + 1, what="frame")
    if notes:
        table = table[kept]
    frames, at, missing = fill_missing_frames(table[:, 0].astype(np.int64), path, start + 1)
    positions = table[:, lead:].reshape(table.shape[0], n_markers, 3)
    if missing:  # the frames that are not in the file: gaps of every marker
        holes = np.full((frames.size, n_markers, 3), np.nan)
        holes[at] = positions
        positions = holes
    metadata = {"format": "vicon_csv", "section_line": str(top + 1)}
    if notes or missing:
        metadata["repairs"] = "\n".join([*notes, *missing])
    return make_trial(
        positions,
        full_names,
        rate=rate,
        units=units,
        frames=frames,
        time=(frames - 1) / rate,
        source=path,
        metadata=metadata,
        expected_units=expected_units,
        check_units=check_units,
    )


def _section_start(lines: list[str], path: PathLike) -> int:
    """Index of the ``Trajectories`` line: line 1, or after another Nexus section."""
    if not lines:
        raise DataFormatError(path, "empty file; expected 'Trajectories' on line 1", line=1)
    first = fields(lines[0], ",")
    head = first[0] if first else ""
    if head == SECTION:
        return 0
    if head in NEXUS_SECTIONS:
        for i in range(1, len(lines)):
            if is_blank(lines[i - 1]) and fields(lines[i], ",")[:1] == [SECTION]:
                return i
        raise DataFormatError(
            path, f"Nexus export with a {head!r} section but no 'Trajectories' section", line=1
        )
    raise DataFormatError(
        path,
        f"expected 'Trajectories' on line 1 (a Vicon Nexus export), got {lines[0][:40]!r}",
        line=1,
    )
