"""Shared helpers of the text readers: open, split into lines, find and parse a numeric block.

Every reader goes through these, so the handling of gzip, byte-order marks, line endings, empty
cells and cut rows is the same for Vicon CSV, TRC, MOT/STO and angle CSV files.
"""

from __future__ import annotations

import gzip
import io
import zlib
from collections.abc import Collection, Sequence
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from rhubm_qp.exceptions import DataFormatError

FloatArray = NDArray[np.float64]
PathLike = str | Path

GZIP_MAGIC = b"\x1f\x8b"
#: A gzipped file may decompress to at most this many times its own size (or
#: :data:`MIN_DECOMPRESSED_CAP`, whichever is larger): the shipped trials decompress to 1.9-2.4
#: times theirs; a gzip bomb (8.7 MB -> 2 GB, 230 times) is stopped there, naming the file,
#: before it fills the memory.
MAX_GZIP_RATIO = 100
#: The least decompressed size allowed whatever the file's size [bytes].
MIN_DECOMPRESSED_CAP = 64 * 1024 * 1024


def read_bytes(path: PathLike) -> bytes:
    """Return a file's bytes, decompressed when they start with the gzip magic bytes.

    The file name is not consulted: a gzipped file without ``.gz`` and a plain file named
    ``.gz`` are both read correctly. Only a regular file is read
    (:func:`~rhubm_qp._plumbing.fingerprint.open_regular`: a FIFO, a device or a socket is refused,
    never waited on or read without end), and a gzipped one is decompressed to at most
    :data:`MAX_GZIP_RATIO` times its size (at least :data:`MIN_DECOMPRESSED_CAP`).

    Raises:
        OSError: The file cannot be opened (missing, a directory, no permission), or it is no
            regular file.
        DataFormatError: The gzip stream is corrupt or truncated, or decompresses to more
            than the cap.
    """
    from rhubm_qp._plumbing.fingerprint import read_regular

    if not isinstance(path, str | Path):
        raise DataFormatError(
            path, f"expected a file path (str or Path), got {type(path).__name__}"
        )
    raw = read_regular(path)
    if raw[:2] == GZIP_MAGIC:
        cap = max(MAX_GZIP_RATIO * len(raw), MIN_DECOMPRESSED_CAP)
        try:
            with gzip.GzipFile(fileobj=io.BytesIO(raw)) as stream:
                data = stream.read(cap + 1)
        except (OSError, EOFError, zlib.error) as exc:
            raise DataFormatError(path, f"corrupt or truncated gzip data ({exc})") from None
        if len(data) > cap:
            raise DataFormatError(
                path,
                f"gzip data decompress to more than {cap} bytes ({MAX_GZIP_RATIO} times the "
                f"file's {len(raw)} bytes, or {MIN_DECOMPRESSED_CAP} at least): refused (a "
                "gzip bomb?)",
            )
        return data
    return raw


def read_lines(path: PathLike) -> list[str]:
    """Return a text file's lines: gzip-aware, BOM stripped, ``\\r\\n``/``\\r`` line ends accepted.

    Text is decoded as UTF-8 (with or without BOM), falling back to Latin-1. A final empty line
    (the newline that ends the file) is dropped; line ``k`` of the file is ``lines[k - 1]``.

    Raises:
        DataFormatError: The file holds binary data.
    """
    raw = read_bytes(path)
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError:
        text = raw.decode("latin-1")
    del raw  # one copy of the file at a time (long trials)
    if "\x00" in text:
        raise DataFormatError(path, "binary content, expected a text file")
    if "\r" in text:
        text = text.replace("\r\n", "\n").replace("\r", "\n")
    lines = text.split("\n")
    del text
    if lines and lines[-1] == "":
        lines.pop()
    return lines


def fields(line: str, delimiter: str) -> list[str]:
    """Split one line and strip the cells; trailing empty cells are removed."""
    cells = [cell.strip() for cell in line.split(delimiter)]
    while cells and not cells[-1]:
        cells.pop()
    return cells


def is_blank(line: str) -> bool:
    """True for a line holding nothing but whitespace and delimiters (``",,,"`` included)."""
    return not line.strip(" \t,;")


def data_block(
    lines: Sequence[str],
    start: int,
    path: PathLike,
    next_sections: Collection[str] = (),
) -> list[str]:
    """Return the data rows from ``lines[start]`` up to the first blank line.

    Blank lines at the end of the file are fine. After a blank line, the file may go on only
    with another section whose first cell is one of ``next_sections`` (Vicon Nexus puts
    ``Devices``/``Joints``/... blocks there); anything else is an error.

    Raises:
        DataFormatError: Non-blank content follows a blank line inside the data.
    """
    stop = start
    while stop < len(lines) and not is_blank(lines[stop]):
        stop += 1
    rest = stop
    while rest < len(lines) and is_blank(lines[rest]):
        rest += 1
    if rest < len(lines):
        first = lines[rest].split(",")[0].split("\t")[0].strip()
        if first not in next_sections:
            expected = "the end of the file" + (
                f" or a new section ({', '.join(sorted(next_sections))})" if next_sections else ""
            )
            raise DataFormatError(
                path,
                f"data resume after the blank line {stop + 1}; expected {expected}, "
                f"got {lines[rest][:40]!r}",
                line=rest + 1,
            )
    return list(lines[start:stop])


def parse_block(
    rows: Sequence[str],
    first_line: int,
    n_cols: int,
    delimiter: str,
    path: PathLike,
    expected: str,
) -> FloatArray:
    """Parse delimited numeric rows into an ``(n_rows, n_cols)`` array; empty cells become NaN.

    Extra cells past ``n_cols`` are accepted when empty (trailing delimiters). Fast path: fill
    the empty cells with ``nan`` by string replacement and hand the block to ``np.loadtxt``;
    only when that fails are the rows parsed one by one, to name the offending line.

    Args:
        rows: Consecutive lines of the file, the first being line ``first_line`` (1-based).
        first_line: Line number of ``rows[0]`` in the file.
        n_cols: Number of columns the header announces.
        delimiter: ``","`` or ``"\\t"``.
        path: The file, for error messages.
        expected: What a row holds, for error messages (``"Frame, Sub Frame, 49 x X/Y/Z"``).

    Raises:
        DataFormatError: A row has fewer cells than the header (a file cut mid-row), extra
            non-empty cells, or a cell that is not a number.
    """
    rows = list(rows)
    for i, row in enumerate(rows):
        n = row.count(delimiter) + 1
        if n == n_cols:
            continue
        where = first_line + i
        if n < n_cols:
            cut = " (the file looks cut in the middle of this row)" if i == len(rows) - 1 else ""
            raise DataFormatError(
                path, f"row has {n} cells, expected {n_cols} ({expected}){cut}", line=where
            )
        cells = row.split(delimiter)
        if any(cell.strip() for cell in cells[n_cols:]):
            raise DataFormatError(
                path,
                f"row has {n} cells, expected {n_cols} ({expected}); the extra cells are not empty",
                line=where,
            )
        rows[i] = delimiter.join(cells[:n_cols])
    if not rows:
        return np.empty((0, n_cols))
    out = np.empty((len(rows), n_cols))
    # In chunks of rows: the text handed to np.loadtxt (a StringIO holds 4 bytes a character)
    # stays O(chunk), whatever the file's length (a 100k-frame Vicon file took 1 GB at once).
    for first in range(0, len(rows), PARSE_CHUNK_ROWS):
        part = rows[first : first + PARSE_CHUNK_ROWS]
        out[first : first + len(part)] = _parse_chunk(
            part, first_line + first, n_cols, delimiter, path, expected
        )
    return out


#: Rows parsed together by :func:`parse_block` (its memory is O(chunk)).
PARSE_CHUNK_ROWS = 8192


def _parse_chunk(
    rows: Sequence[str],
    first_line: int,
    n_cols: int,
    delimiter: str,
    path: PathLike,
    expected: str,
) -> FloatArray:
    d = delimiter
    # Wrap every row in delimiters so that leading/trailing empty cells become ",," as well;
    # two passes fill any run of empty cells (a replacement cannot create a new ",,").
    text = d + "\n".join(rows).replace("\n", d + "\n" + d) + d
    text = text.replace(d + d, d + "nan" + d).replace(d + d, d + "nan" + d)
    text = text.replace(d + "\n" + d, "\n")[1:-1]
    try:
        values = np.loadtxt(
            io.StringIO(text), delimiter=d, comments=None, dtype=np.float64, ndmin=2
        )
    except ValueError:
        return _parse_rows_one_by_one(rows, first_line, n_cols, delimiter, path, expected)
    if values.shape != (len(rows), n_cols):  # pragma: no cover - defensive, loadtxt is strict
        return _parse_rows_one_by_one(rows, first_line, n_cols, delimiter, path, expected)
    return values


def _parse_rows_one_by_one(
    rows: Sequence[str],
    first_line: int,
    n_cols: int,
    delimiter: str,
    path: PathLike,
    expected: str,
) -> FloatArray:
    """Slow path of :func:`parse_block`: whitespace-only cells are NaN, garbage names its line."""
    out = np.full((len(rows), n_cols), np.nan)
    for i, row in enumerate(rows):
        for j, cell in enumerate(row.split(delimiter)[:n_cols]):
            text = cell.strip()
            if not text:
                continue
            try:
                out[i, j] = float(text)
            except ValueError:
                raise DataFormatError(
                    path,
                    f"cell {j + 1} is {text[:30]!r}, expected a number ({expected})",
                    line=first_line + i,
                ) from None
    return out
