"""The UE ADL folder layout: which participants, sides, tasks and trials are on disk.

``folder`` holds ``ADLinfo.xlsx`` (optional) and one folder per participant with
``<PID><A|C|D|F><R|L><n>.csv.gz`` (or ``.csv``) movement trials, the static trial
``<PID>_static.csv.gz`` and the processed ``<PID><X><R|L><n>angles.csv.gz``. Tasks: A reach
across, C comb hair, D drink, F forward reach; R right arm, L left arm. Nothing here reads a
marker: this is file names only.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Mapping
from pathlib import Path
from types import MappingProxyType
from typing import Literal

from ..trials import DatasetError, MissingStaticTrialError, TrialFile

Side = Literal["R", "L"]
#: The arms, in the order they are listed and evaluated.
SIDES: tuple[Side, ...] = ("R", "L")

#: Task letter -> task name.
TASKS: Mapping[str, str] = MappingProxyType(
    {"A": "reach_across", "C": "comb_hair", "D": "drink", "F": "forward_reach"}
)
LETTER = {v: k for k, v in TASKS.items()}
_TRIAL = re.compile(r"^(?P<pid>.+?)(?P<task>[ACDF])(?P<side>[RL])(?P<n>\d+)\.csv(\.gz)?$")


def check_side(side: object) -> Side:
    """``side`` if it is ``"R"`` or ``"L"``.

    Raises:
        DatasetError: Anything else.
    """
    if side == "R" or side == "L":
        return side
    raise DatasetError(f"side: expected 'R' or 'L', got {side!r}")


class Layout:
    """The files of a UE ADL folder (module docstring).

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
        out = []
        for sub in sorted(p for p in self.folder.iterdir() if p.is_dir()):
            if any(self.parse(f, sub.name) for f in sub.iterdir()):
                out.append(sub.name)
        return tuple(out)

    @property
    def sides(self) -> tuple[Side, ...]:
        """The arms with at least one movement trial, right first."""
        found = {
            tf.side
            for pid in self.participants
            for f in (self.folder / pid).iterdir()
            if (tf := self.parse(f, pid)) is not None
        }
        return tuple(s for s in SIDES if s in found)

    def parse(self, path: Path, pid: str) -> TrialFile | None:
        """The trial a file holds, or None if it is not a movement trial of ``pid``."""
        m = _TRIAL.match(path.name)
        if m is None or m["pid"] != pid or "angles" in path.name:
            return None
        stem = f"{pid}{m['task']}{m['side']}{m['n']}angles"
        angles = next(
            (
                path.parent / f"{stem}{ext}"
                for ext in (".csv.gz", ".csv")
                if (path.parent / f"{stem}{ext}").is_file()
            ),
            None,
        )
        return TrialFile(pid, TASKS[m["task"]], m["side"], int(m["n"]), path, angles)

    def trial_files(
        self,
        participants: Iterable[str] | None,
        tasks: Iterable[str] | None,
        side: Side,
    ) -> list[TrialFile]:
        """One side's movement-trial files, sorted by participant, task letter and number.

        Raises:
            DatasetError: An unknown participant, task name or side.
        """
        check_side(side)
        known = self.participants
        pids = list(known) if participants is None else list(participants)
        unknown = [p for p in pids if p not in known]
        if unknown:
            raise DatasetError(f"participant(s) {unknown} not in {self.folder}; known: {known}")
        wanted = None if tasks is None else set(tasks)
        if wanted is not None and not wanted <= set(LETTER):
            raise DatasetError(
                f"unknown task(s) {sorted(wanted - set(LETTER))}; expected some of {list(LETTER)}"
            )
        found: dict[tuple[str, str, int], TrialFile] = {}
        for pid in pids:
            # sorted: "x.csv" < "x.csv.gz", so a gzipped copy replaces the plain one.
            for f in sorted((self.folder / pid).iterdir()):
                tf = self.parse(f, pid)
                if tf and tf.side == side and (wanted is None or tf.task in wanted):
                    found[(tf.participant, tf.task, tf.number)] = tf
        return sorted(found.values(), key=lambda t: (t.participant, LETTER[t.task], t.number))

    def static_path(self, participant: str) -> Path:
        """The static trial's file.

        Raises:
            MissingStaticTrialError: Neither ``<PID>_static.csv.gz`` nor ``.csv`` exists.
        """
        base = self.folder / participant / f"{participant}_static"
        for ext in (".csv.gz", ".csv"):
            if base.with_name(base.name + ext).is_file():
                return base.with_name(base.name + ext)
        raise MissingStaticTrialError(
            base.with_name(base.name + ".csv.gz"),
            f"participant {participant} has no static trial ({base.name}.csv.gz or .csv); "
            "the anatomical landmarks exist only there, so no trial can be calibrated",
        )
