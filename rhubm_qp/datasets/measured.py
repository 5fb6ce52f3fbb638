"""The files of a measured data set: what ``rhubm-qp measure`` writes and
:class:`~rhubm_qp.datasets.MotFolder` reads back.

Layout (``folder``)::

    subjects.csv                        participant,side,height,mass,torso_height,
                                        shoulder_offset,upper_arm,forearm,hand   (m, kg)
    trials.csv                          participant,side,task,trial,file,frames,
                                        flagged_frames,flag_reasons,source
    fit.csv                             participant,side,task,trial,frame,flagged,
                                        elbow_error_m,wrist_error_m,shoulder_error_m,
                                        hand_angle_error_rad       (one row per frame)
    <participant>_<task>_<n>_<side>.mot measured joint angles [rad] (inDegrees=no), the
                                        model's joint names

Every number is written as the shortest text that reads back as the same float64 (``repr``),
so that evaluating the folder gives the numbers of evaluating the raw markers, bit for bit:
the measured angles, the subject (hence the model and the hand trajectory), the flags (a
flagged frame keeps its measured angles, as in the raw-marker trial) and the fit residuals.
``trials.csv`` also orders the trials (as the raw data set lists them) and keeps the pipeline's
reasons for flagging frames (``flag_reasons``, `` | ``-separated).
"""

from __future__ import annotations

import csv
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rhubm_qp.body.subject import LENGTH_FIELDS, Subject
from rhubm_qp.exceptions import DataFormatError

Array = NDArray[np.float64]

SUBJECT_COLUMNS = ("participant", "side", "height", "mass", *LENGTH_FIELDS)
TRIAL_COLUMNS = (
    "participant",
    "side",
    "task",
    "trial",
    "file",
    "frames",
    "flagged_frames",
    "flag_reasons",
    "source",
)
FIT_COLUMNS = (
    "participant",
    "side",
    "task",
    "trial",
    "frame",
    "flagged",
    "elbow_error_m",
    "wrist_error_m",
    "shoulder_error_m",
    "hand_angle_error_rad",
)
#: fit.csv column -> the residual's name on a trial's ``fit``.
FIT_FIELDS = {
    "elbow_error_m": "elbow_error",
    "wrist_error_m": "wrist_error",
    "shoulder_error_m": "shoulder_error",
    "hand_angle_error_rad": "hand_angle_error",
}
REASON_SEPARATOR = " | "

TrialId = tuple[str, str, str, int]  # participant, side, task, trial


@dataclass(frozen=True)
class FrameFit:
    """Marker-fit residuals per frame, as read from ``fit.csv`` (the names of a trial's ``fit``).

    Attributes:
        elbow_error, wrist_error, shoulder_error: (N,) [m]; hand_angle_error: (N,) [rad].
    """

    elbow_error: Array
    wrist_error: Array
    shoulder_error: Array
    hand_angle_error: Array


@dataclass(frozen=True)
class TrialRow:
    """One row of ``trials.csv``."""

    participant: str
    side: str
    task: str
    number: int
    file: str
    flag_reasons: tuple[str, ...] = ()
    source: str = ""


@dataclass(frozen=True)
class FrameRecord:
    """One trial's rows of ``fit.csv``: the flags and the residuals per frame."""

    flags: NDArray[np.bool_]
    fit: FrameFit


def trial_file_name(participant: str, task: str, number: int, side: str) -> str:
    """``<participant>_<task>_<n>_<side>.mot``."""
    return f"{participant}_{task}_{int(number)}_{side}.mot"


def _text(value: Any) -> str:
    return repr(float(value))


# ------------------------------------------------------------------------------- writing
@dataclass
class MeasuredWriter:
    """Writes a measured data set trial by trial (:meth:`add`), the tables at :meth:`close`."""

    folder: Path
    subjects: dict[tuple[str, str], Subject] = field(default_factory=dict)
    trials: list[list[str]] = field(default_factory=list)
    fit_rows: list[list[str]] = field(default_factory=list)

    def add(self, trial: Any, source: str = "") -> Path:
        """Write one trial's ``.mot`` and keep its rows; returns the ``.mot`` path.

        ``trial``: a measured trial (``participant``, ``task``, ``number``, ``side``,
        ``subject``, ``time``, ``q``, ``flags``, ``fit``, ``metadata``).
        """
        from rhubm_qp.body.model import JOINT_NAMES
        from rhubm_qp.datasets.io import mot_header_text, write_mot

        side = str(getattr(trial, "side", "R"))
        ident = (str(trial.participant), side, str(trial.task), int(trial.number))
        name = trial_file_name(ident[0], ident[2], ident[3], side)
        self.subjects[(ident[0], side)] = trial.subject
        flags = np.asarray(trial.flags, bool)
        reasons = tuple(getattr(trial, "metadata", {}).get("flag_reasons", ()) or ())
        bad = [r for r in reasons if "\n" in r]
        if bad:
            raise DataFormatError(Path(name), f"a flag reason holds a line break: {bad[0]!r}")
        self.trials.append(
            [
                *ident[:3],
                str(ident[3]),
                name,
                str(flags.size),
                str(int(flags.sum())),
                REASON_SEPARATOR.join(reasons),
                source,
            ]
        )
        fit = trial.fit
        columns = [
            np.broadcast_to(np.asarray(getattr(fit, FIT_FIELDS[c], math.nan), float), flags.shape)
            for c in FIT_COLUMNS[6:]
        ]
        head = [ident[0], side, ident[2], str(ident[3])]
        for k in range(flags.size):
            self.fit_rows.append(
                [*head, str(k), str(int(flags[k])), *(_text(col[k]) for col in columns)]
            )
        self.folder.mkdir(parents=True, exist_ok=True)
        return write_mot(
            self.folder / name,
            trial.time,
            trial.q,
            list(JOINT_NAMES),
            in_degrees=False,
            name=name[:-4],
            comments=[
                "rhubm-qp measured joint angles [rad] from the markers"
                + (f" of {mot_header_text(source)}" if source else ""),
                "flags and marker-fit residuals per frame: fit.csv; subject: subjects.csv",
            ],
            digits=None,
        )

    def close(self) -> None:
        """Write ``subjects.csv``, ``trials.csv`` and ``fit.csv``."""
        self.folder.mkdir(parents=True, exist_ok=True)
        _write(
            self.folder / "subjects.csv",
            SUBJECT_COLUMNS,
            (
                [pid, side, *(_text(getattr(s, n)) for n in SUBJECT_COLUMNS[2:])]
                for (pid, side), s in self.subjects.items()
            ),
        )
        _write(self.folder / "trials.csv", TRIAL_COLUMNS, self.trials)
        _write(self.folder / "fit.csv", FIT_COLUMNS, self.fit_rows)


def _write(path: Path, header: Iterable[str], rows: Iterable[Iterable[str]]) -> None:
    """A table, its text cells escaped for spreadsheets (:mod:`rhubm_qp.datasets.io.csv_cells`; read
    back by :func:`_rows`)."""
    from rhubm_qp.datasets.io.csv_cells import write_csv

    write_csv(path, header, rows)


# ------------------------------------------------------------------------------- reading
def _rows(path: Path, required: Iterable[str]) -> list[dict[str, str]]:
    with path.open(newline="") as handle:
        reader = csv.DictReader(handle)
        missing = [c for c in required if c not in (reader.fieldnames or [])]
        if missing:
            raise DataFormatError(path, f"missing column(s) {missing}", 1)
        from rhubm_qp.datasets.io.csv_cells import unescape_cell

        rows = list(reader)
    # only a cell starting with "'" can be escaped (a fit.csv holds ~10^6 plain numbers)
    for row in rows:
        for key, value in row.items():
            if isinstance(value, str) and value[:1] == "'":
                row[key] = unescape_cell(value)
    return rows


def _unescape(value: Any) -> Any:
    from rhubm_qp.datasets.io.csv_cells import unescape_cell

    return unescape_cell(value) if isinstance(value, str) else value


def read_subjects(path: Path) -> dict[tuple[str, str | None], Subject]:
    """``subjects.csv``: (participant, side or None when the file has no side column) ->
    Subject.

    Raises:
        DataFormatError: A missing column or a bad number (names the line).
    """
    rows = _rows(path, ("participant", "height", "mass"))
    out: dict[tuple[str, str | None], Subject] = {}
    for line, row in enumerate(rows, start=2):
        try:
            lengths: dict[str, Any] = {
                k: float(row[k]) for k in LENGTH_FIELDS if row.get(k) not in (None, "")
            }
            subject = Subject(
                height=float(row["height"]),
                mass=float(row["mass"]),
                name=row["participant"],
                **lengths,
            )
        except ValueError as exc:
            raise DataFormatError(path, str(exc), line) from None
        side = (row.get("side") or "").strip().upper() or None
        out[(row["participant"], side)] = subject
    return out


def read_trials(path: Path) -> list[TrialRow]:
    """``trials.csv`` in its order.

    Raises:
        DataFormatError: A missing column, a bad trial number, or two rows of one trial (the
            same file, or the same participant, side, task and number: it would be evaluated
            and averaged twice; both lines named).
    """
    out = []
    seen: dict[Any, int] = {}
    for line, row in enumerate(_rows(path, ("participant", "side", "task", "trial", "file")), 2):
        try:
            number = int(row["trial"])
        except ValueError:
            raise DataFormatError(path, f"trial {row['trial']!r} is not a number", line) from None
        side = row["side"].strip().upper() or "R"
        for ident in (("file", row["file"]), (row["participant"], side, row["task"], number)):
            if ident in seen:
                raise DataFormatError(
                    path,
                    f"lines {seen[ident]} and {line} list the same trial ({row['participant']} "
                    f"{row['task']} {side}{number}, {row['file']}); keep one",
                    line,
                )
            seen[ident] = line
        reasons = tuple(r for r in (row.get("flag_reasons") or "").split(REASON_SEPARATOR) if r)
        out.append(
            TrialRow(
                row["participant"],
                side,
                row["task"],
                number,
                row["file"],
                reasons,
                row.get("source") or "",
            )
        )
    return out


def read_fit(path: Path) -> dict[TrialId, FrameRecord]:
    """``fit.csv``: per trial, the flags and residuals of its frames (in frame order).

    Read by columns (a data set's file has one row per frame of every trial, 69,000 for the
    shipped one, and every worker of an evaluation reads it): each column converted at once,
    its cells unescaped (:func:`_unescape`) only when one of them is escaped. A bad cell falls
    back to the trial-by-trial conversion, which names the trial's first line.

    Raises:
        DataFormatError: A missing column, a short row, a bad number, or frames out of order
            (names the line).
    """
    with path.open(newline="") as handle:
        reader = csv.reader(handle)
        header = [_unescape(name) for name in next(reader, [])]
        missing = [c for c in FIT_COLUMNS if c not in header]
        if missing:
            raise DataFormatError(path, f"missing column(s) {missing}", 1)
        index = {name: header.index(name) for name in FIT_COLUMNS}
        width = max(index.values()) + 1
        rows: list[list[str]] = list(reader)
        numbers_of_lines: Sequence[int] = range(2, len(rows) + 2)  # each row's line
        # one line a record (no blank line, no cell over lines) and no short row: row i is on
        # line i + 2; otherwise read again, line by line, for the blank lines and the numbers
        if not (reader.line_num == len(rows) + 1 and (not rows or min(map(len, rows)) >= width)):
            handle.seek(0)
            reader = csv.reader(handle)
            next(reader, [])
            rows, lines = [], []
            for row in reader:
                if not row:  # a blank line, skipped as csv.DictReader skips it
                    continue
                if len(row) < width:
                    text = f"{len(row)} cells, expected {len(header)} (the header's)"
                    raise DataFormatError(path, text, reader.line_num)
                rows.append(row)
                lines.append(reader.line_num)
            numbers_of_lines = lines

    def column(name: str) -> list[str]:
        j = index[name]
        cells = [row[j] for row in rows]
        if "\n'" in "\n" + "\n".join(cells):  # a cell starts with ' (a few false alarms: fine)
            cells = [_unescape(cell) for cell in cells]
        return cells

    trials = column("trial")
    numbers: dict[str, int] = {}
    for line, text in zip(numbers_of_lines, trials, strict=True):
        if text not in numbers:
            try:
                numbers[text] = int(text)
            except ValueError:
                raise DataFormatError(path, f"trial {text!r} is not a number", line) from None
    groups: dict[TrialId, list[int]] = {}
    idents = zip(
        column("participant"), column("side"), column("task"), [numbers[t] for t in trials],
        strict=True,
    )  # fmt: skip
    for i, ident in enumerate(idents):
        groups.setdefault(ident, []).append(i)
    frames_text = column("frame")
    flagged_text = column("flagged")
    values_text = {name: column(c) for c, name in FIT_FIELDS.items()}
    try:
        frames_all = np.array(frames_text, dtype=np.int64) if rows else np.zeros(0, np.int64)
        values_all = {
            name: np.array(cells, dtype=float) if rows else np.zeros(0)
            for name, cells in values_text.items()
        }
    except (ValueError, OverflowError):
        frames_all = None
    flags_all = np.array([cell not in ("0", "") for cell in flagged_text], bool)
    out = {}
    for ident, items in groups.items():
        first_line = numbers_of_lines[items[0]]
        if frames_all is None:  # a bad cell somewhere: this trial's, named, or none here
            try:
                frames = np.array([int(frames_text[i]) for i in items], dtype=np.int64)
                values = {
                    name: np.array([float(cells[i]) for i in items])
                    for name, cells in values_text.items()
                }
            except (ValueError, OverflowError) as exc:
                raise DataFormatError(path, f"{ident}: {exc}", first_line) from None
        else:
            take = np.asarray(items)
            frames = frames_all[take]
            values = {name: cells[take] for name, cells in values_all.items()}
        if not np.array_equal(frames, np.arange(len(items))):
            raise DataFormatError(
                path, f"{ident}: frames are not 0, 1, 2, ... in order", first_line
            )
        out[ident] = FrameRecord(flags_all[np.asarray(items)], FrameFit(**values))
    return out


def subject_for(
    subjects: Mapping[tuple[str, str | None], Subject], participant: str, side: str
) -> Subject | None:
    """The participant's subject for that arm (or for any arm when the file has no side)."""
    return subjects.get((participant, side)) or subjects.get((participant, None))


__all__ = [
    "FIT_COLUMNS",
    "SUBJECT_COLUMNS",
    "TRIAL_COLUMNS",
    "FrameFit",
    "FrameRecord",
    "MeasuredWriter",
    "TrialRow",
    "read_fit",
    "read_subjects",
    "read_trials",
    "subject_for",
    "trial_file_name",
]
