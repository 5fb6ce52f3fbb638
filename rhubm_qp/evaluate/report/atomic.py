"""Writing a report folder atomically: into a temporary folder beside it, then moved into place.

The rule (``rhubm-qp evaluate``, ``demo``; :func:`write_report_atomically`):

- The target is checked **before any work** (:func:`check_report_target`): a file there, a
  non-empty folder without ``overwrite``, a folder that holds something other than a rhubm-qp
  report (even with ``overwrite``: it is never deleted), or no writable parent are refused
  with a :class:`~rhubm_qp.exceptions.RhubmError` saying what to do. Nothing is created.
- The report is written into a fresh hidden folder beside the target (``.NAME.XXXX.tmp``,
  same file system, so the move is a rename). Only when everything is written is it moved into
  place: a previous report is renamed aside, the new one renamed in, the old one deleted. A
  run that fails on the way removes its temporary folder and leaves the previous report as it
  was, never a mix of the two.
"""

from __future__ import annotations

import contextlib
import secrets
import shutil
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from rhubm_qp.body.validation import check_can_create
from rhubm_qp.exceptions import RhubmError

#: Files one of which a folder must hold to be replaced as a previous report (``--overwrite``).
REPORT_MARKERS = ("summary.md", "rms.csv", "model.xml")


def check_report_target(out: str | Path, *, overwrite: bool = False, what: str = "--out") -> Path:
    """Check, without writing anything, that a report can be written to ``out`` (module
    docstring); returns ``out`` as a :class:`Path`.

    Raises:
        RhubmError: ``out`` is a file; a non-empty folder and ``overwrite`` is False; a
            non-empty folder that is no rhubm-qp report (no ``summary.md``, ``rms.csv`` or
            ``model.xml``); or its nearest existing parent is not a writable folder.
    """
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise RhubmError(f"{what} {out}: is a file; expected a folder for the report")
    if out.is_dir() and any(out.iterdir()):
        if not overwrite:
            raise RhubmError(
                f"{what} {out}: the folder exists and is not empty (a previous report?); pass "
                "--overwrite to replace it, or choose another folder"
            )
        if not any((out / marker).exists() for marker in REPORT_MARKERS):
            raise RhubmError(
                f"{what} {out}: the folder holds files but no rhubm-qp report (no "
                f"{', '.join(REPORT_MARKERS)}); it is not replaced even with --overwrite: "
                "choose an empty or new folder"
            )
    check_can_create(out, what)
    return out


@contextlib.contextmanager
def atomic_folder(out: str | Path, *, overwrite: bool = False) -> Iterator[Path]:
    """A temporary folder beside ``out`` to write into; moved to ``out`` when the block ends
    without an error, removed otherwise (module docstring).

    Raises:
        RhubmError: As :func:`check_report_target` (checked again: the folder may have
            changed since), or the move failed (the previous report is then put back).
    """
    out = check_report_target(out, overwrite=overwrite)
    out.parent.mkdir(parents=True, exist_ok=True)
    staging = _fresh(out, "tmp")
    staging.mkdir()  # (not mkdtemp: its mode 0700 would become the report's)
    try:
        yield staging
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
    _move_into_place(staging, out)


def _fresh(out: Path, suffix: str) -> Path:
    """A name beside ``out`` that does not exist: ``.NAME.<random>.<suffix>``."""
    while True:
        path = out.parent / f".{out.name}.{secrets.token_hex(4)}.{suffix}"
        if not path.exists():
            return path


def _move_into_place(staging: Path, out: Path) -> None:
    aside: Path | None = None
    try:
        if out.exists():
            aside = _fresh(out, "old")
            out.rename(aside)
        staging.rename(out)
    except OSError as exc:
        if aside is not None and not out.exists():
            aside.rename(out)  # the previous report back where it was
            aside = None
        shutil.rmtree(staging, ignore_errors=True)
        raise RhubmError(f"--out {out}: the report could not be moved into place ({exc})") from None
    if aside is not None:
        shutil.rmtree(aside, ignore_errors=True)


def write_report_atomically(
    evaluation: Any, out: str | Path, *, overwrite: bool = False, **options: Any
) -> Path:
    """:func:`~rhubm_qp.evaluate.report.write_report` into a temporary folder, then moved to ``out``
    (module docstring); returns the path of ``out/summary.md``.

    Args:
        evaluation: The evaluation.
        out: The report folder.
        overwrite: Replace a previous report in ``out``.
        **options: Passed to :func:`~rhubm_qp.evaluate.report.write_report` (``figures``,
        ``title``...).

    Raises:
        RhubmError: As :func:`check_report_target`; nothing is then written.
    """
    from rhubm_qp.evaluate.report.writers import write_report

    with atomic_folder(out, overwrite=overwrite) as staging:
        summary = write_report(evaluation, staging, **options)
    return Path(out) / summary.relative_to(staging)
