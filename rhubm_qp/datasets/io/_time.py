"""Time checks of the readers: duplicated, out-of-order and missing frames, found on reading.

One rule for every reader (:func:`order_rows` for the ``.mot``/``.sto`` time column and the
frame numbers of Vicon CSV files, :func:`fill_missing_frames` for frame numbers):

- **duplicated rows** (the same time or frame number *and* the same values as an earlier row):
  the copies are dropped, with a note naming their lines;
- **the same time or frame with other values**: refused, :class:`DataFormatError` naming both
  lines (which of the two is right cannot be told);
- **rows out of order** (time going back, e.g. two rows swapped): the rows are put in time
  order, with a note naming the first line where time goes back;
- **missing frames** (frame numbers that skip, Vicon CSV): the missing frames are inserted as
  gaps (every marker missing), with a note; the marker pipeline then bridges them like any
  other gap (up to its cap) or flags them. A jump of more than :data:`MAX_INSERTED_SHARE` times
  the frames present is refused (a typo in a frame number must not allocate millions of rows).

Each repair is returned as a note (the readers keep them on the table or trial and issue a
:class:`~rhubm_qp.exceptions.DataWarning`), so that a report can list them per trial.
"""

from __future__ import annotations

import warnings

import numpy as np
from numpy.typing import NDArray

from rhubm_qp.exceptions import DataFormatError, DataWarning

from ._text import PathLike

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]

#: Most missing frames inserted, as a share of the frames present (1: doubling the trial).
MAX_INSERTED_SHARE = 1.0


def _lines(rows: IntArray, first_line: int, limit: int = 3) -> str:
    shown = ", ".join(str(first_line + int(r)) for r in rows[:limit])
    more = f" (+{rows.size - limit} more)" if rows.size > limit else ""
    return f"line{'s' if rows.size > 1 else ''} {shown}{more}"


def order_rows(
    key: FloatArray,
    values: FloatArray,
    path: PathLike,
    first_line: int,
    what: str = "time",
) -> tuple[IntArray, list[str]]:
    """The rows to keep, in order, and the notes of what was repaired (module docstring).

    Args:
        key: (N,) time [s] or frame numbers, finite.
        values: (N, K) the rest of each row (NaN compares equal to NaN here).
        path: The file, for the messages.
        first_line: The file's line number of row 0.
        what: ``"time"`` or ``"frame"``, for the messages.

    Returns:
        Row indices (sorted by ``key``, duplicates dropped) and the notes.

    Raises:
        DataFormatError: Two rows with the same ``key`` and different values.
    """
    n = key.shape[0]
    notes: list[str] = []
    if n < 2 or bool(np.all(np.diff(key) > 0)):
        return np.arange(n), notes
    order = np.argsort(key, kind="stable")
    sorted_key = key[order]
    same = np.flatnonzero(sorted_key[1:] == sorted_key[:-1]) + 1  # positions in ``order``
    keep = np.ones(n, dtype=bool)
    if same.size:
        a, b = values[order[same - 1]], values[order[same]]
        equal = np.all((a == b) | (np.isnan(a) & np.isnan(b)), axis=1)
        if not equal.all():
            k = int(same[np.argmin(equal)])
            first, second = sorted((int(order[k - 1]), int(order[k])))
            raise DataFormatError(
                path,
                f"{what} {key[first]:.10g} appears on lines {first_line + first} and "
                f"{first_line + second} with different values; expected one row per {what}",
                line=first_line + second,
            )
        keep[order[same]] = False
        dropped = np.sort(order[same])
        notes.append(
            f"{dropped.size} duplicated row(s) dropped ({_lines(dropped, first_line)}: the same "
            f"{what} and values as an earlier row)"
        )
    back = np.flatnonzero(np.diff(key) < 0)
    if back.size:
        notes.append(
            f"rows out of {what} order put in order ({what} goes back at "
            f"{_lines(back + 1, first_line)})"
        )
    kept = order[keep[order]]
    for note in notes:
        warnings.warn(f"{path}: {note}", DataWarning, stacklevel=3)
    return kept, notes


def fill_missing_frames(
    frames: NDArray[np.int64], path: PathLike, first_line: int
) -> tuple[NDArray[np.int64], IntArray, list[str]]:
    """Every frame from the first to the last, where each row goes, and the note.

    Args:
        frames: (N,) strictly increasing frame numbers.
        path: The file, for the messages.
        first_line: The line of the first row (for the message of a refused jump).

    Returns:
        ``(all_frames, at, notes)``: the complete frame numbers, the index in it of each row
        read, and a note when frames were missing (they are to be inserted as gaps).

    Raises:
        DataFormatError: More frames missing than :data:`MAX_INSERTED_SHARE` of those present.
    """
    n = frames.shape[0]
    if n < 2:
        return frames, np.arange(n), []
    steps = np.diff(frames)
    if bool(np.all(steps == 1)):
        return frames, np.arange(n), []
    missing = int(np.sum(steps - 1))
    if missing > MAX_INSERTED_SHARE * n:
        k = int(np.argmax(steps))
        raise DataFormatError(
            path,
            f"frame numbers jump from {int(frames[k])} to {int(frames[k + 1])}; {missing} frames "
            f"would be missing, more than the {n} present: expected consecutive frame numbers",
            line=first_line + k + 1,
        )
    full = np.arange(int(frames[0]), int(frames[-1]) + 1, dtype=np.int64)
    at = (frames - frames[0]).astype(np.intp)
    holes = np.flatnonzero(steps > 1)
    note = (
        f"{missing} missing frame(s) inserted as gaps (frame numbers skip after "
        f"{_lines(holes, first_line)})"
    )
    warnings.warn(f"{path}: {note}", DataWarning, stacklevel=3)
    return full, at, [note]
