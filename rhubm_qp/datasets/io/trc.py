"""Reader of TRC marker files (tab-separated, or the comma-separated variant), plain or gzipped.

Layout (1-based lines)::

    1  PathFileType  4  (X/Y/Z)  name.trc
    2  DataRate  CameraRate  NumFrames  NumMarkers  Units  OrigDataRate  ...
    3  100       100         652        51          mm     100           ...
    4  Frame#  Time  ASISl        ASISr ...      one name per X/Y/Z triple
    5              X1  Y1  Z1  X2  Y2  Z2 ...
    6  (often blank)
       1  0  733.70  80.98  191.87 ...         data; an empty cell is a gap
"""

from __future__ import annotations

import numpy as np

from rhubm_qp.exceptions import DataFormatError

from ._text import PathLike, data_block, fields, is_blank, parse_block, read_lines
from ._time import fill_missing_frames, order_rows
from .trial import MarkerTrial, make_trial


def read_trc(
    path: PathLike, *, expected_units: str | None = None, check_units: bool = True
) -> MarkerTrial:
    """Read a TRC file.

    The frames actually present are read; the header's ``NumFrames``/``NumMarkers`` are kept
    in ``metadata`` as declared (a file may claim more frames than it holds). ``time`` is the
    file's Time column.

    Args:
        path: The ``.trc`` file (gzip detected by its magic bytes).
        expected_units: If given (e.g. ``"mm"``), the unit the file must declare.
        check_units: Check that the values are plausible for the declared unit.

    Raises:
        DataFormatError: Wrong first line, malformed header, a row cut short or holding
            garbage (the message names the line).
        UnitError: Unknown unit, not ``expected_units``, or implausible values.
        OSError: The file cannot be opened.
    """
    lines = read_lines(path)
    if not lines or not lines[0].startswith("PathFileType"):
        got = repr(lines[0][:40]) if lines else "an empty file"
        raise DataFormatError(path, f"expected 'PathFileType' on line 1 (TRC), got {got}", line=1)
    delimiter = "\t" if "\t" in lines[0] else ","
    if len(lines) < 5:
        raise DataFormatError(
            path,
            f"the header ends after {len(lines)} line(s); expected 5 (PathFileType, keys, "
            "values, Frame#/Time/names, X1/Y1/Z1...)",
            line=len(lines),
        )
    keys = fields(lines[1], delimiter)
    values = fields(lines[2], delimiter)
    if len(values) < len(keys):
        raise DataFormatError(
            path, f"{len(values)} header values for {len(keys)} keys on line 2", line=3
        )
    header = dict(zip(keys, values, strict=False))
    rate = _header_number(header, ("DataRate", "CameraRate"), path)
    units = header.get("Units", "")
    if not units:
        raise DataFormatError(path, "the header has no 'Units' value; expected mm or m", line=3)

    labels = lines[3].split(delimiter)
    if [c.strip() for c in labels[:2]] != ["Frame#", "Time"]:
        raise DataFormatError(
            path, f"expected 'Frame#' and 'Time' on line 4, got {lines[3][:40]!r}", line=4
        )
    named = [(j, c.strip()) for j, c in enumerate(labels) if j >= 2 and c.strip()]
    misplaced = [j + 1 for j, (col, _) in enumerate(named) if col != 2 + 3 * j]
    if not named or misplaced:
        raise DataFormatError(
            path, "expected one marker name every third column from column 3", line=4
        )
    full_names = [name for _, name in named]
    n_markers = len(full_names)
    n_cols = 2 + 3 * n_markers

    start = 5
    while start < len(lines) and is_blank(lines[start]):
        start += 1
    rows = data_block(lines, start, path)
    if not rows:
        raise DataFormatError(path, "no data rows after the header", line=start + 1)
    table = parse_block(
        rows, start + 1, n_cols, delimiter, path, f"Frame#, Time and X/Y/Z of {n_markers} markers"
    )
    index = table[:, :2]
    bad = np.flatnonzero(~np.isfinite(index).all(axis=1) | (index[:, 0] != np.round(index[:, 0])))
    if bad.size:
        raise DataFormatError(
            path, "expected an integer Frame# and a Time [s]", line=start + 1 + int(bad[0])
        )
    metadata = {"format": "trc", **header, "frames_read": str(len(rows))}
    kept, notes = order_rows(table[:, 0], table[:, 1:], path, start + 1, what="frame")
    if notes:
        table = table[kept]
    frames, at, missing = fill_missing_frames(table[:, 0].astype(np.int64), path, start + 1)
    positions = table[:, 2:].reshape(table.shape[0], n_markers, 3)
    time = table[:, 1]
    if missing:  # the frames that are not in the file: gaps of every marker, time on the grid
        holes = np.full((frames.size, n_markers, 3), np.nan)
        holes[at] = positions
        positions = holes
        time = time[0] + (frames - frames[0]) / rate
        time[at] = table[:, 1]
    if notes or missing:
        metadata["repairs"] = "\n".join([*notes, *missing])
    return make_trial(
        positions,
        full_names,
        rate=rate,
        units=units,
        frames=frames,
        time=time,
        source=path,
        metadata=metadata,
        expected_units=expected_units,
        check_units=check_units,
    )


def _header_number(header: dict[str, str], keys: tuple[str, ...], path: PathLike) -> float:
    for key in keys:
        if key in header:
            try:
                value = float(header[key])
            except ValueError:
                raise DataFormatError(
                    path, f"{key} is {header[key]!r}, expected a rate [Hz]", line=3
                ) from None
            if np.isfinite(value) and value > 0:
                return value
            raise DataFormatError(path, f"{key} must be positive [Hz], got {value}", line=3)
    raise DataFormatError(path, f"the header has none of {', '.join(keys)}", line=2)
