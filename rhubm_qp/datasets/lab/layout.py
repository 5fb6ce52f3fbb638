"""The lab layout: your own motion capture as files, read by every command.

::

    DATA/markerset.toml                      the marker set (or --markerset FILE|shipped-name)
    DATA/participants.csv                    participant,height_m,mass_kg[,tape columns]
    DATA/<p>/<p>_<task>_<side>_<n>.trc|.c3d  movement trials (side R or L, n = 1, 2, ...)
    DATA/<p>/<p>_static.trc|.c3d             the static trial (cluster marker sets only)

**Task names are free** (``drink``, ``cup_to_mouth``): a task with a shipped phase schedule
(:func:`rhubm_qp.ik.phases.available_schedules`) is tracked with it, any other with the
defaults, and the evaluation notes so on every trial of such a task
(:func:`rhubm_qp.evaluate.trial.evaluate_trial`; the note reaches the summary).
A ``.trc`` and a ``.c3d`` of the same trial: the ``.c3d`` is read (sorted, the later wins).

**participants.csv**: ``participant,height_m,mass_kg`` (empty cells allowed: the subject then
takes its defaults, said in the notes), and optionally the tape lengths ``upper_arm_R_m``,
``forearm_R_m``, ``upper_arm_L_m``, ``forearm_L_m`` [m] (the UE ADL ``RUA``/``RLA``...).
A participant without a row is measured with defaults, with a note.

Nothing here reads a marker: file names and the small CSV only.
"""

from __future__ import annotations

import csv
import math
import re
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from rhubm_qp.exceptions import DataFormatError

from ..trials import DatasetError, MissingStaticTrialError, TrialFile
from ..ue_adl.layout import SIDES, TASKS, Side, check_side

#: The lab layout's marker set and participants files.
MARKERSET_FILE = "markerset.toml"
PARTICIPANTS_FILE = "participants.csv"
#: Trial file extensions, in the order of preference (the later wins).
EXTENSIONS = (".trc", ".c3d")
#: Columns of participants.csv: required, then optional.
REQUIRED_COLUMNS = ("participant", "height_m", "mass_kg")
TAPE_COLUMNS = ("upper_arm_R_m", "forearm_R_m", "upper_arm_L_m", "forearm_L_m")
_TAIL = re.compile(r"^_(?P<task>[A-Za-z0-9][A-Za-z0-9_\-]*)_(?P<side>[RL])_(?P<n>\d+)$")


def task_order(task: str) -> tuple[int, str]:
    """The sort key of a task: the UE ADL tasks first, in the database's order (reach_across,
    comb_hair, drink, forward_reach: so that a converted UE ADL folder pools its trials for
    SCoRE in the same order, and measures the same angles to the last bit), then the others
    by name."""
    known = list(TASKS.values())
    return (known.index(task), "") if task in known else (len(known), task)


def looks_like_lab(folder: Path) -> bool:
    """True if ``folder`` has ``markerset.toml`` or ``participants.csv``, or a participant
    folder holding a ``<p>_<task>_<side>_<n>.trc|.c3d`` trial."""
    if (folder / MARKERSET_FILE).is_file() or (folder / PARTICIPANTS_FILE).is_file():
        return True
    try:
        subs = [p for p in folder.iterdir() if p.is_dir()]
    except OSError:
        return False
    return any(parse_trial_name(f, sub.name) for sub in subs for f in sub.iterdir())


def parse_trial_name(path: Path, pid: str) -> tuple[str, Side, int] | None:
    """``(task, side, number)`` of ``<pid>_<task>_<side>_<n>.trc|.c3d``, else None."""
    if path.suffix.lower() not in EXTENSIONS or not path.name.startswith(f"{pid}_"):
        return None
    m = _TAIL.match(path.name[len(pid) : -len(path.suffix)])
    if m is None or m["task"] == "static":
        return None
    return m["task"], check_side(m["side"]), int(m["n"])


class LabLayout:
    """The files of a lab-layout folder (module docstring).

    Raises:
        DatasetError: ``folder`` is not a folder.
    """

    def __init__(self, folder: str | Path) -> None:
        self.folder = Path(folder)
        if not self.folder.is_dir():
            raise DatasetError(f"{self.folder}: not a folder")

    @property
    def participants(self) -> tuple[str, ...]:
        """Participant ids: sub-folders holding at least one movement trial."""
        return tuple(
            sub.name
            for sub in sorted(p for p in self.folder.iterdir() if p.is_dir())
            if any(parse_trial_name(f, sub.name) for f in sub.iterdir())
        )

    @property
    def sides(self) -> tuple[Side, ...]:
        """The arms with at least one movement trial, right first."""
        found = {
            t[1]
            for pid in self.participants
            for f in (self.folder / pid).iterdir()
            if (t := parse_trial_name(f, pid)) is not None
        }
        return tuple(s for s in SIDES if s in found)

    @property
    def tasks(self) -> tuple[str, ...]:
        """Every task name on disk, sorted."""
        return tuple(
            sorted(
                {
                    t[0]
                    for pid in self.participants
                    for f in (self.folder / pid).iterdir()
                    if (t := parse_trial_name(f, pid)) is not None
                }
            )
        )

    def trial_files(
        self, participants: Iterable[str] | None, tasks: Iterable[str] | None, side: Side
    ) -> list[TrialFile]:
        """One side's movement trials, sorted by participant, task (:func:`task_order`) and
        number.

        Raises:
            DatasetError: An unknown participant or task, or a bad side.
        """
        check_side(side)
        known = self.participants
        pids = list(known) if participants is None else list(participants)
        unknown = [p for p in pids if p not in known]
        if unknown:
            raise DatasetError(f"participant(s) {unknown} not in {self.folder}; known: {known}")
        wanted = None if tasks is None else set(tasks)
        if wanted is not None and not wanted <= set(self.tasks):
            raise DatasetError(
                f"unknown task(s) {sorted(wanted - set(self.tasks))} in {self.folder}; "
                f"expected some of {list(self.tasks)}"
            )
        found: dict[tuple[str, str, int], TrialFile] = {}
        for pid in pids:
            # sorted by extension preference: a .c3d replaces a .trc of the same trial
            files = sorted(
                (self.folder / pid).iterdir(),
                key=lambda f: (
                    f.stem,
                    EXTENSIONS.index(f.suffix.lower()) if f.suffix.lower() in EXTENSIONS else -1,
                ),
            )
            for f in files:
                parsed = parse_trial_name(f, pid)
                if parsed is None or parsed[1] != side:
                    continue
                task, s, n = parsed
                if wanted is None or task in wanted:
                    found[(pid, task, n)] = TrialFile(pid, task, s, n, f, None)
        return sorted(found.values(), key=lambda t: (t.participant, task_order(t.task), t.number))

    def static_path(self, participant: str) -> Path:
        """The static trial's file (``.c3d`` preferred over ``.trc``).

        Raises:
            MissingStaticTrialError: Neither ``<p>_static.trc`` nor ``.c3d`` exists.
        """
        base = self.folder / participant / f"{participant}_static"
        for ext in reversed(EXTENSIONS):
            if base.with_name(base.name + ext).is_file():
                return base.with_name(base.name + ext)
        raise MissingStaticTrialError(
            base.with_name(base.name + ".trc"),
            f"participant {participant} has no static trial ({base.name}.trc or .c3d); the "
            "marker set's static-only landmarks exist only there, so no trial can be calibrated",
        )


def read_participants(path: Path) -> dict[str, dict[str, Any]]:
    """``participants.csv`` by participant: ``height``, ``mass`` [m, kg] and the tapes [m]
    (None where a cell is empty).

    Raises:
        DataFormatError: A required column is missing, a number does not parse or is not
            positive, or a participant has two rows (the file, the line and the column named).
    """
    try:
        text = path.read_text(encoding="utf-8-sig")
    except OSError as exc:
        raise DataFormatError(path, f"cannot be read ({exc.strerror or exc})") from None
    except UnicodeDecodeError as exc:
        raise DataFormatError(path, f"not UTF-8 text ({exc.reason})") from None
    rows = list(csv.reader(text.splitlines()))
    if not rows:
        raise DataFormatError(
            path, f"empty; expected the header {','.join(REQUIRED_COLUMNS)}", line=1
        )
    header = [h.strip() for h in rows[0]]
    missing = [c for c in REQUIRED_COLUMNS if c not in header]
    if missing:
        raise DataFormatError(
            path,
            f"column(s) {', '.join(missing)} missing; expected {','.join(REQUIRED_COLUMNS)} "
            f"(optional: {', '.join(TAPE_COLUMNS)}), got {','.join(header)}",
            line=1,
        )
    out: dict[str, dict[str, Any]] = {}
    for line, row in enumerate(rows[1:], start=2):
        if not any(cell.strip() for cell in row):
            continue
        record = dict(zip(header, (c.strip() for c in row), strict=False))
        pid = record.get("participant", "")
        if not pid:
            raise DataFormatError(path, "empty participant id", line=line)
        if pid in out:
            raise DataFormatError(path, f"participant {pid} has two rows; keep one", line=line)
        values: dict[str, Any] = {}
        for column in (*REQUIRED_COLUMNS[1:], *TAPE_COLUMNS):
            cell = record.get(column, "")
            if not cell:
                values[column] = None
                continue
            try:
                value = float(cell)
            except ValueError:
                value = math.nan
            if not (math.isfinite(value) and value > 0):
                raise DataFormatError(
                    path, f"{column} of {pid} is {cell!r}; expected a positive number", line=line
                )
            values[column] = value
        out[pid] = values
    return out
