"""Reading the UE ADL database's ``ADLinfo.xlsx`` (participant anthropometrics)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from rhubm_qp.exceptions import DataFormatError, InvalidSubjectError


def read_adlinfo(path: str | Path) -> dict[str, dict[str, Any]]:
    """All rows of ``ADLinfo.xlsx`` keyed by participant id; header names are stripped.

    Raises:
        DataFormatError: Not a workbook, no ``Participant`` column, or a participant in two
            rows (both named: which one holds the right height and mass is not ours to guess).
    """
    import openpyxl

    path = Path(path)
    try:
        workbook = openpyxl.load_workbook(path, read_only=True, data_only=True)
    except Exception as exc:  # openpyxl raises many kinds (zipfile, KeyError, OSError)
        raise DataFormatError(path, f"cannot open as an .xlsx workbook ({exc})") from None
    try:
        sheet = workbook.worksheets[0]
        rows = list(sheet.iter_rows(values_only=True))
    finally:
        workbook.close()
    if not rows:
        raise DataFormatError(path, "empty workbook", line=1)
    header = [str(h).strip() if h is not None else "" for h in rows[0]]
    if "Participant" not in header:
        raise DataFormatError(path, f"no 'Participant' column in the header {header}", line=1)
    table: dict[str, dict[str, Any]] = {}
    first: dict[str, int] = {}
    for line, row in enumerate(rows[1:], start=2):
        record = dict(zip(header, row, strict=False))
        pid = record.get("Participant")
        if pid:
            key = str(pid).strip()
            if key in first:
                raise DataFormatError(
                    path,
                    f"participant {key} has two rows ({first[key]} and {line}); keep one",
                    line=line,
                )
            first[key] = line
            table[key] = record
    return table


def read_adlinfo_row(path: str | Path, participant: str) -> dict[str, Any]:
    """One participant's row; raises InvalidSubjectError if absent."""
    table = read_adlinfo(path)
    if participant not in table:
        raise InvalidSubjectError(
            "Participant",
            f"{participant!r} not in {Path(path).name}; known: {sorted(table)[:8]}...",
        )
    return table[participant]
