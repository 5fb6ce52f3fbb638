"""A data set of joint-angle files: ``.mot`` (or ``.sto``) files with a ``subjects.csv``.

Layout (``folder``)::

    subjects.csv                       participant,height,mass[,torso_height,shoulder_offset,
                                       upper_arm,forearm,hand]   (m, kg)
    <participant>_<task>_<n>.mot       one trial each, e.g. P01_drink_1.mot

Each ``.mot`` holds either the model's joint names (``torso_lateral_flexion`` ...) or OpenSim
Rajagopal coordinates (``lumbar_extension``, ``arm_flex_r`` ...; converted through segment
orientations, :mod:`rhubm_qp.conventions`). Angles are read as the file declares
(``inDegrees``), and checked (:func:`~rhubm_qp.io.mot.check_angle_units`): a file without an
``inDegrees`` line is refused, since the values cannot tell degrees from radians. A row with a
non-finite angle is flagged; frames missing from the time grid are inserted as flagged rows
(:func:`_regular_frames`); duplicated and swapped rows are repaired on reading
(:func:`~rhubm_qp.io.read_mot`). Every repair is a note in ``trial.metadata["notes"]``. There
is no marker fit, so the trial's ``fit`` residuals are NaN.
"""

from __future__ import annotations

import csv
import re
import warnings
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rhubm_qp.conventions import OPENSIM_NAMES, from_opensim
from rhubm_qp.exceptions import DataFormatError, DataWarning
from rhubm_qp.io import check_angle_units, read_mot
from rhubm_qp.model import JOINT_NAMES, UpperBodyModel
from rhubm_qp.subject import LENGTH_FIELDS, Subject

from .trials import DatasetError, TrialFile

Array = NDArray[np.float64]
_NAME = re.compile(r"^(?P<pid>[^_]+)_(?P<task>.+)_(?P<n>\d+)\.(mot|sto)$")


@dataclass(frozen=True)
class NoFit:
    """Marker-fit residuals of a trial that has none: NaN per frame."""

    elbow_error: Array
    wrist_error: Array
    hand_angle_error: Array


@dataclass(frozen=True, eq=False)
class MotTrial:
    """One trial of joint angles (same attributes as the UE ADL trials)."""

    participant: str
    task: str
    number: int
    side: str
    subject: Subject
    model: UpperBodyModel
    time: Array
    q: Array
    flags: NDArray[np.bool_]
    path: Path
    #: ``notes``: what reading repaired or inserted (duplicated rows, missing frames).
    metadata: Mapping[str, Any] = field(default_factory=dict)

    @cached_property
    def hand(self) -> Array:
        """(N, 4, 4) hand pose from the forward kinematics of ``q``; over flagged rows ``q`` is
        interpolated linearly per joint (held at the ends), so a gap is no jump of the target."""
        return self.model.hand_pose(_bridge(self.q, self.flags))

    @property
    def fit(self) -> NoFit:
        nan = np.full(self.q.shape[0], np.nan)
        return NoFit(nan, nan, nan)


#: A time step within this share of a whole number of frame steps counts as that many frames.
STEP_TOLERANCE = 0.05
#: Most missing frames inserted, as a multiple of the frames present (a file that leaves its
#: flagged frames out may miss more than it holds; a typo in a time must not allocate millions).
MAX_MISSING_SHARE = 10


def _regular_frames(
    time: Array, q: Array, path: Path, header_lines: Mapping[str, int]
) -> tuple[Array, Array, list[str]]:
    """Frames missing from a trial's time grid inserted as flagged rows (NaN angles).

    The frame step is the median time step. A step of k frame steps (within
    :data:`STEP_TOLERANCE`) inserts k - 1 rows, with a :class:`DataWarning` and a note; they
    are flagged frames like any unmeasured row. A step that is no whole number of frames, or
    more than :data:`MAX_MISSING_SHARE` times as many missing frames as present, is refused.

    Raises:
        DataFormatError: Naming the line of the step.
    """
    n = time.shape[0]
    if n < 3:
        return time, q, []
    steps = np.diff(time)
    dt = float(np.median(steps))
    ratio = steps / dt
    whole = np.rint(ratio)
    first_row = header_lines.get("endheader", 0) + 2  # the line of row 0 (labels in between)
    bad = np.flatnonzero((whole < 1) | (np.abs(ratio - whole) > STEP_TOLERANCE))
    if bad.size:
        k = int(bad[0])
        raise DataFormatError(
            path,
            f"time step {steps[k]:.6g} s after t = {time[k]:.6g} s is not a whole number of "
            f"frames of {dt:.6g} s (the median step); expected a constant frame rate",
            line=first_row + k + 1,
        )
    if bool(np.all(whole == 1)):
        return time, q, []
    missing = int(np.sum(whole - 1))
    if missing > MAX_MISSING_SHARE * n:
        raise DataFormatError(
            path,
            f"{missing} frames would be missing, more than {MAX_MISSING_SHARE} times the {n} "
            f"present (time jumps by "
            f"{float(steps.max()):.6g} s); expected a constant frame rate",
            line=first_row + int(np.argmax(steps)) + 1,
        )
    at = np.concatenate([[0], np.cumsum(whole).astype(np.intp)])
    full_q = np.full((int(at[-1]) + 1, q.shape[1]), np.nan)
    full_q[at] = q
    full_t = time[0] + dt * np.arange(full_q.shape[0])
    full_t[at] = time
    holes = np.flatnonzero(whole > 1)
    note = (
        f"{missing} missing frame(s) inserted as flagged frames (time skips after line "
        f"{', '.join(str(first_row + int(h)) for h in holes[:3])}"
        f"{' ...' if holes.size > 3 else ''})"
    )
    warnings.warn(f"{path}: {note}", DataWarning, stacklevel=3)
    return full_t, full_q, [note]


def _bridge(q: Array, flags: NDArray[np.bool_]) -> Array:
    """``q`` with the flagged rows interpolated from the good ones (needs one good row)."""
    good = ~flags
    if not good.any():
        return np.zeros_like(q)
    if good.all():
        return q
    frames = np.arange(q.shape[0])
    return np.column_stack([np.interp(frames, frames[good], q[good, j]) for j in range(q.shape[1])])


class MotFolder:
    """A folder of ``.mot`` joint-angle trials with ``subjects.csv`` (module docstring)."""

    def __init__(self, folder: str | Path) -> None:
        self.folder = Path(folder)
        path = self.folder / "subjects.csv"
        if not path.is_file():
            raise DatasetError(f"{self.folder}: no subjects.csv beside the .mot files")
        self.subjects = self._read_subjects(path)

    @staticmethod
    def _read_subjects(path: Path) -> dict[str, Subject]:
        with path.open(newline="") as handle:
            rows = list(csv.DictReader(handle))
        if not rows or not {"participant", "height", "mass"} <= set(rows[0]):
            raise DataFormatError(path, "expected columns participant,height,mass[,lengths]", 1)
        out = {}
        for line, row in enumerate(rows, start=2):
            try:
                lengths: dict[str, Any] = {
                    k: float(row[k]) for k in LENGTH_FIELDS if row.get(k) not in (None, "")
                }
                out[row["participant"]] = Subject(
                    height=float(row["height"]),
                    mass=float(row["mass"]),
                    name=row["participant"],
                    **lengths,
                )
            except ValueError as exc:
                raise DataFormatError(path, str(exc), line) from None
        return out

    @property
    def participants(self) -> tuple[str, ...]:
        return tuple(sorted({f.participant for f in self.trial_files()}))

    @property
    def sides(self) -> tuple[str, ...]:
        """``("R",)``: the angles are those of the model's (right) arm."""
        return ("R",)

    def trial_files(
        self,
        participants: Iterable[str] | None = None,
        tasks: Iterable[str] | None = None,
        side: str | None = None,
    ) -> list[TrialFile]:
        wanted_p = None if participants is None else set(participants)
        wanted_t = None if tasks is None else set(tasks)
        out: list[TrialFile] = []
        if side not in (None, "R"):
            return out
        for path in sorted(self.folder.iterdir()):
            m = _NAME.match(path.name)
            if m is None:
                continue
            if wanted_p is not None and m["pid"] not in wanted_p:
                continue
            if wanted_t is not None and m["task"] not in wanted_t:
                continue
            out.append(TrialFile(m["pid"], m["task"], "R", int(m["n"]), path, None))
        return out

    def load(self, participant: str, task: str, number: int, side: str | None = None) -> MotTrial:
        files = [f for f in self.trial_files([participant], [task]) if f.number == number]
        if not files:
            raise DatasetError(f"no trial {participant}_{task}_{number}.mot in {self.folder}")
        if participant not in self.subjects:
            raise DatasetError(f"{participant} is not in {self.folder / 'subjects.csv'}")
        path = files[0].path
        table = read_mot(path)
        names = list(table.names)
        check_angle_units(table, [*JOINT_NAMES, *OPENSIM_NAMES])
        if set(JOINT_NAMES) <= set(names):
            q = table.values[:, [names.index(n) for n in JOINT_NAMES]]
        elif set(OPENSIM_NAMES) & set(names):
            missing = [n for n in OPENSIM_NAMES if n not in names]
            if missing:
                raise DataFormatError(
                    path,
                    f"OpenSim coordinates {missing} are missing (all ten are needed: "
                    f"{list(OPENSIM_NAMES)}); found {names}",
                )
            angles = {n: table.values[:, names.index(n)] for n in OPENSIM_NAMES if n in names}
            finite = np.all(np.isfinite(np.column_stack(list(angles.values()))), axis=1)
            q = np.full((table.values.shape[0], 10), np.nan)
            q[finite] = from_opensim({k: v[finite] for k, v in angles.items()})
        else:
            raise DataFormatError(
                path, f"no model joint names nor OpenSim coordinates among columns {names}"
            )
        time, q, inserted = _regular_frames(table.time, q, path, table.header_lines)
        flags = ~np.all(np.isfinite(q), axis=1)
        subject = self.subjects[participant]
        return MotTrial(
            participant,
            task,
            number,
            "R",
            subject,
            UpperBodyModel(subject),
            time,
            q,
            flags,
            path,
            MappingProxyType({"notes": (*table.notes, *inserted)}),
        )

    def trials(
        self, participants: Iterable[str] | None = None, tasks: Iterable[str] | None = None
    ) -> Iterator[MotTrial]:
        for f in self.trial_files(participants, tasks):
            yield self.load(f.participant, f.task, f.number)
