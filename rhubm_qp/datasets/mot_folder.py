"""A data set of joint-angle files: ``.mot`` (or ``.sto``) files with a ``subjects.csv``.

Layout (``folder``)::

    subjects.csv                       participant[,side],height,mass[,torso_height,
                                       shoulder_offset,upper_arm,forearm,hand]   (m, kg)
    <participant>_<task>_<n>[_<side>].mot  one trial each, e.g. P01_drink_1.mot or
                                       ADL003_drink_1_L.mot (side R or L; R if absent)
    trials.csv, fit.csv                optional: the list and order of the trials, the flags
                                       and the marker-fit residuals per frame
                                       (:mod:`~.measured`)

Each ``.mot`` holds either the model's joint names (``torso_lateral_flexion`` ...) or OpenSim
Rajagopal coordinates (``lumbar_extension``, ``arm_flex_r`` ...; converted through segment
orientations, :mod:`rhubm_qp.body.conventions`). Angles are read as the file declares
(``inDegrees``), and checked (:func:`~rhubm_qp.datasets.io.mot.check_angle_units`): a file without
an ``inDegrees`` line is refused, since the values cannot tell degrees from radians. A row with a
non-finite angle is flagged; frames missing from the time grid are inserted as flagged rows
(:func:`_regular_frames`); duplicated and swapped rows are repaired on reading
(:func:`~rhubm_qp.datasets.io.read_mot`). Every repair is a note in ``trial.metadata["notes"]``. A
frame ``fit.csv`` flags is flagged too; without ``fit.csv`` the trial's ``fit`` residuals are NaN.

``rhubm-qp measure`` writes such a folder from raw markers (:mod:`~.measured`: every number
exact, so that evaluating it gives the numbers of evaluating the markers); a ``subjects.csv``
with a ``side`` column gives each arm its own subject.
"""

from __future__ import annotations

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

from rhubm_qp.body.conventions import OPENSIM_NAMES, from_opensim
from rhubm_qp.body.model import JOINT_NAMES, UpperBodyModel
from rhubm_qp.body.subject import Subject
from rhubm_qp.datasets.io import check_angle_units, read_mot
from rhubm_qp.exceptions import DataFormatError, DataWarning

from .measured import FrameFit, FrameRecord, read_fit, read_subjects, read_trials, subject_for
from .trials import DatasetError, TrialFile

Array = NDArray[np.float64]
_NAME = re.compile(r"^(?P<pid>[^_]+)_(?P<task>.+)_(?P<n>\d+)(?:_(?P<side>[RL]))?\.(mot|sto)$")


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
    frame_fit: FrameFit | None = None
    #: ``notes``: what reading repaired or inserted (duplicated rows, missing frames);
    #: ``flag_reasons``: why frames were flagged, from ``trials.csv``.
    metadata: Mapping[str, Any] = field(default_factory=dict)

    @cached_property
    def hand(self) -> Array:
        """(N, 4, 4) hand pose from the forward kinematics of ``q``; over rows with a
        non-finite angle ``q`` is interpolated linearly per joint (held at the ends), so a gap
        is no jump of the target (a frame flagged with finite angles keeps them, as in a
        trial measured from markers)."""
        return self.model.hand_pose(_bridge(self.q, ~np.all(np.isfinite(self.q), axis=1)))

    @property
    def fit(self) -> NoFit | FrameFit:
        """The marker-fit residuals per frame (from ``fit.csv``), or NaN."""
        if self.frame_fit is not None:
            return self.frame_fit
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
        self._subjects = read_subjects(path)
        index = self.folder / "trials.csv"
        self._index = read_trials(index) if index.is_file() else None
        self._fit: dict[Any, FrameRecord] | None = None
        self._given: dict[Any, FrameRecord | None] = {}

    @property
    def subjects(self) -> dict[str, Subject]:
        """Participant -> subject (the first arm's, when subjects.csv has a side column)."""
        out: dict[str, Subject] = {}
        for (pid, _), subject in self._subjects.items():
            out.setdefault(pid, subject)
        return out

    @property
    def participants(self) -> tuple[str, ...]:
        return tuple(sorted({f.participant for f in self._files()}))

    @property
    def sides(self) -> tuple[str, ...]:
        """The arms with at least one trial (file names ending ``_R``/``_L``; R if none), right
        first."""
        found = {f.side for f in self._files()}
        return tuple(s for s in ("R", "L") if s in found)

    def _files(self) -> list[TrialFile]:
        """Every trial file, sorted by name; with ``trials.csv``, those it lists in its order
        (it is the folder's list of trials: a stray ``.mot`` beside them is not one)."""
        on_disk: dict[str, TrialFile] = {}
        for path in sorted(self.folder.iterdir()):
            m = _NAME.match(path.name)
            if m is not None:
                side = m["side"] or "R"
                on_disk[path.name] = TrialFile(m["pid"], m["task"], side, int(m["n"]), path, None)
        if self._index is None:
            return list(on_disk.values())
        missing = [row.file for row in self._index if row.file not in on_disk]
        if missing:
            raise DatasetError(
                f"{self.folder / 'trials.csv'} lists {len(missing)} file(s) that are not in the "
                f"folder: {missing[:3]}"
            )
        return [on_disk[row.file] for row in self._index]

    def trial_files(
        self,
        participants: Iterable[str] | None = None,
        tasks: Iterable[str] | None = None,
        side: str | None = None,
    ) -> list[TrialFile]:
        """The trial files (of one arm, or all when ``side`` is None), in the folder's order."""
        wanted_p = None if participants is None else set(participants)
        wanted_t = None if tasks is None else set(tasks)
        return [
            f
            for f in self._files()
            if (wanted_p is None or f.participant in wanted_p)
            and (wanted_t is None or f.task in wanted_t)
            and (side is None or f.side == side)
        ]

    def frame_records(self, idents: Iterable[tuple[str, str, str, int]]) -> tuple[Any, ...]:
        """The ``fit.csv`` rows of the trials ``(participant, side, task, number)``: a
        :class:`~rhubm_qp.datasets.measured.FrameRecord` each, None for a trial the file does
        not list (or no file). The whole file is read once per view."""
        return tuple(self._frame_record(*ident) for ident in idents)

    def give_frame_records(self, records: Iterable[tuple[Any, FrameRecord | None]]) -> None:
        """Take trials' ``fit.csv`` rows read by another process (:meth:`frame_records` there,
        ``(ident, record)`` pairs), so that :meth:`load` of those trials does not read the whole
        file here (0.4 s for the shipped 69,000 rows, in every worker of an evaluation: the
        command's process reads it once and hands each job its trial's rows)."""
        for ident, record in records:
            self._given[(ident[0], ident[1], ident[2], int(ident[3]))] = record

    def _frame_record(self, participant: str, side: str, task: str, number: int) -> Any:
        ident = (participant, side, task, int(number))
        if ident in self._given:
            return self._given[ident]
        if self._fit is None:
            path = self.folder / "fit.csv"
            self._fit = read_fit(path) if path.is_file() else {}
        return self._fit.get((participant, side, task, int(number)))

    def load(self, participant: str, task: str, number: int, side: str | None = None) -> MotTrial:
        side = side or "R"
        files = [f for f in self.trial_files([participant], [task], side) if f.number == number]
        if not files:
            raise DatasetError(
                f"no trial {participant}_{task}_{number} ({side}) .mot in {self.folder}"
            )
        subject = subject_for(self._subjects, participant, side)
        if subject is None:
            raise DatasetError(f"{participant} ({side}) is not in {self.folder / 'subjects.csv'}")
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
        record = self._frame_record(participant, side, task, number)
        frame_fit = None
        if record is not None:
            if record.flags.shape != flags.shape:
                raise DataFormatError(
                    self.folder / "fit.csv",
                    f"{participant} {side} {task} {number}: {record.flags.size} frames, the "
                    f".mot has {flags.size}",
                )
            flags = flags | record.flags
            frame_fit = record.fit
        reasons = next(
            (row.flag_reasons for row in self._index or () if row.file == path.name),
            (),
        )
        return MotTrial(
            participant,
            task,
            number,
            side,
            subject,
            UpperBodyModel(subject),
            time,
            q,
            flags,
            path,
            frame_fit,
            MappingProxyType({"notes": (*table.notes, *inserted), "flag_reasons": reasons}),
        )

    def trials(
        self, participants: Iterable[str] | None = None, tasks: Iterable[str] | None = None
    ) -> Iterator[MotTrial]:
        for f in self.trial_files(participants, tasks):
            yield self.load(f.participant, f.task, f.number, f.side)
