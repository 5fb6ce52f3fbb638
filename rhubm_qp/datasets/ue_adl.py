"""A view of the UE ADL database layout: participants, tasks, trials; each trial as measured q.

Layout (``folder``): ``ADLinfo.xlsx`` and one folder per participant holding
``<PID><A|C|D|F><R|L><n>.csv.gz`` (or ``.csv``) movement trials, the static trial
``<PID>_static.csv.gz`` and the processed ``<PID><X><R|L><n>angles.csv.gz``. Tasks: A reach
across, C comb hair, D drink, F forward reach.

Per participant and side, once (cached): the static calibration
(:func:`~rhubm_qp.mocap.calibration.calibrate`), the SCoRE GH centre pooled over all the
participant's movement trials of that side (prior only, with a warning, if SCoRE cannot run),
and the subject (:func:`~rhubm_qp.subject_from_data.subject_from_static`: landmark lengths win,
tapes and defaults reported). Per trial: :func:`~rhubm_qp.mocap.pipeline.measure_motion`.

A left arm (``side="L"``) is mirrored through the lab's x = 0 plane before anything else, so
that it is processed as a right arm by the right-arm model (a reflection changes no distance
and no angle magnitude; the marker roles are those of the left set).

**Torso joints.** No trunk marker but the sternum: the torso joints are fitted with a weak prior
(0.05 m/rad) toward the thorax cluster's rotation since the trial's start
(:mod:`rhubm_qp.mocap.base`), so that they carry the shoulder toward the girdle-displaced GH
centre. Measured on the 64 shipped trials (right arm, 8 participants x 4 tasks x 2; medians over
trials of the per-trial median elbow/wrist error, worst trial in brackets):

============================================  ======================  =====================
torso joints                                  elbow / wrist [mm]      elbow r, lowest
============================================  ======================  =====================
weak prior toward the thorax (default)        5 / 9 (14 / 24)         0.92 (2 trials < 0.95)
prior 0.2 m/rad                               7 / 11 (16 / 24)        same
prior 1.0 m/rad                               21 / 23 (62 / 64)       same
held at the measured thorax angles            25 / 27 (79 / 81)       same
held at zero                                  26 / 29 (82 / 83)       same
(absolute-position fit, weak prior)           5 / 4 (14 / 13)         0.70 (8 trials < 0.95)
============================================  ======================  =====================

The fitted torso angles stay within 0.75 degrees (median) of the thorax-cluster angles: a small
turn about the lumbar base moves the shoulder by centimetres. The last row is the alternative
weighting of :mod:`rhubm_qp.mocap.fit` (positions instead of segment vectors): it fits the
positions better but bends the arm's angles to absorb the girdle's displacement.

**Timing.** The first trial of a participant reads and fits all of that participant's trials
for SCoRE (about 0.5 s); then a trial loads in about 0.3-0.6 s (the fit takes about 0.35 s per
1000 frames).
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import replace
from pathlib import Path
from types import MappingProxyType
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from rhubm_qp.exceptions import DataFormatError
from rhubm_qp.io import MarkerTrial, read_vicon_csv
from rhubm_qp.mocap import (
    FitWeights,
    calibrate,
    cluster_fits,
    functional_shoulder,
    measure_motion,
    ue_adl_markerset,
)
from rhubm_qp.mocap.gaps import MAX_GAP_FRAMES
from rhubm_qp.model import UpperBodyModel
from rhubm_qp.subject_from_data import subject_from_static

from .trials import (
    DatasetError,
    MissingStaticTrialError,
    ParticipantSetup,
    TrialFile,
    UEADLTrial,
)

Array = NDArray[np.float64]
Side = Literal["R", "L"]

#: Task letter -> task name.
TASKS: Mapping[str, str] = MappingProxyType(
    {"A": "reach_across", "C": "comb_hair", "D": "drink", "F": "forward_reach"}
)
_LETTER = {v: k for k, v in TASKS.items()}
#: Default marker low-pass cut-off [Hz] (the database's processing used 10 Hz).
LOWPASS_HZ = 10.0
_TRIAL = re.compile(r"^(?P<pid>.+?)(?P<task>[ACDF])(?P<side>[RL])(?P<n>\d+)\.csv(\.gz)?$")


class UEADL:
    """The UE ADL database in ``folder`` (module docstring).

    Args:
        folder: The folder holding ``ADLinfo.xlsx`` and the participant folders.
        side: Default arm, ``"R"`` or ``"L"``.
        weights: Fit weights (default :class:`~rhubm_qp.mocap.fit.FitWeights`).
        max_gap: Gap-filling cap [frames].
        lowpass_hz: Marker low-pass cut-off [Hz]; default 10 Hz, the database's own filter
            (:mod:`rhubm_qp.mocap.filtering`); None for raw markers.
    """

    def __init__(
        self,
        folder: str | Path,
        side: Side = "R",
        weights: FitWeights | None = None,
        max_gap: int = MAX_GAP_FRAMES,
        lowpass_hz: float | None = LOWPASS_HZ,
    ) -> None:
        self.folder = Path(folder)
        if not self.folder.is_dir():
            raise DatasetError(f"{self.folder}: not a folder")
        if side not in ("R", "L"):
            raise DatasetError(f"side: expected 'R' or 'L', got {side!r}")
        self.side: Side = side
        self.weights = weights
        self.max_gap = max_gap
        self.lowpass_hz = lowpass_hz
        self._setups: dict[tuple[str, str], ParticipantSetup] = {}
        self._info: dict[str, dict[str, Any]] | None = None

    # ---------------------------------------------------------------- the layout
    @property
    def participants(self) -> tuple[str, ...]:
        """Participant ids: sub-folders holding at least one movement trial."""
        out = []
        for sub in sorted(p for p in self.folder.iterdir() if p.is_dir()):
            if any(self._parse(f, sub.name) for f in sub.iterdir()):
                out.append(sub.name)
        return tuple(out)

    def _parse(self, path: Path, pid: str) -> TrialFile | None:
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
        participants: Iterable[str] | None = None,
        tasks: Iterable[str] | None = None,
        side: Side | None = None,
    ) -> list[TrialFile]:
        """The movement-trial files, sorted by participant, task letter and number.

        Raises:
            DatasetError: An unknown participant or task name.
        """
        side = side or self.side
        known = self.participants
        pids = list(known) if participants is None else list(participants)
        unknown = [p for p in pids if p not in known]
        if unknown:
            raise DatasetError(f"participant(s) {unknown} not in {self.folder}; known: {known}")
        wanted = None if tasks is None else set(tasks)
        if wanted is not None and not wanted <= set(_LETTER):
            raise DatasetError(
                f"unknown task(s) {sorted(wanted - set(_LETTER))}; expected some of {list(_LETTER)}"
            )
        found: dict[tuple[str, str, int], TrialFile] = {}
        for pid in pids:
            # sorted: "x.csv" < "x.csv.gz", so a gzipped copy replaces the plain one.
            for f in sorted((self.folder / pid).iterdir()):
                tf = self._parse(f, pid)
                if tf and tf.side == side and (wanted is None or tf.task in wanted):
                    found[(tf.participant, tf.task, tf.number)] = tf
        return sorted(found.values(), key=lambda t: (t.participant, _LETTER[t.task], t.number))

    # ------------------------------------------------------------ participants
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

    def anthropometrics(self, participant: str) -> dict[str, Any]:
        """The participant's ``ADLinfo.xlsx`` row ({} if the file or the row is absent)."""
        if self._info is None:
            from rhubm_qp._adlinfo import read_adlinfo

            path = self.folder / "ADLinfo.xlsx"
            self._info = read_adlinfo(path) if path.is_file() else {}
        return dict(self._info.get(participant, {}))

    def setup(self, participant: str, side: Side | None = None) -> ParticipantSetup:
        """The cached calibration, subject and model of a participant's arm."""
        side = side or self.side
        key = (participant, side)
        if key not in self._setups:
            self._setups[key] = self._build_setup(participant, side)
        return self._setups[key]

    def _read(self, path: Path, side: str) -> MarkerTrial:
        trial = read_vicon_csv(path, expected_units=None)
        if side == "L":
            pos = trial.positions.copy()
            pos[..., 0] *= -1.0
            trial = replace(trial, positions=pos)
        return trial

    def _build_setup(self, participant: str, side: Side) -> ParticipantSetup:
        markerset = ue_adl_markerset(side)
        static = self._read(self.static_path(participant), side)
        cal = calibrate(static, markerset)
        notes: list[str] = []
        fits = []
        for tf in self.trial_files([participant], side=side):
            try:
                trial = self._read(tf.path, side)
            except DataFormatError as exc:
                # One unreadable trial must not stop the participant's other trials: SCoRE
                # pools the ones that read (that trial itself still fails when loaded).
                notes.append(f"{tf.path.name} left out of SCoRE: {exc}")
                continue
            fits.append(cluster_fits(trial.positions, trial.names, cal))
        try:
            cal = cal.with_score(functional_shoulder(cal, fits))
        except DataFormatError as exc:
            notes.append(f"SCoRE not possible ({exc}); GH centre from the tubercle prior")
        row = self.anthropometrics(participant)
        info = subject_from_static(
            cal.static_lengths,
            height=row.get("Height"),
            mass=row.get("Weight"),
            tape_upper_arm=_mm(row.get(f"{side}UA")),
            tape_forearm=_mm(row.get(f"{side}LA")),
            name=participant,
        )
        if not row:
            notes.append(f"{participant} not in ADLinfo.xlsx: height and mass are defaults")
        notes.extend(info.warnings)
        return ParticipantSetup(cal, info, UpperBodyModel(info.subject), tuple(notes))

    # ------------------------------------------------------------------ trials
    def load(
        self, participant: str, task: str, number: int, side: Side | None = None
    ) -> UEADLTrial:
        """Load one trial.

        Raises:
            DatasetError: The trial is not in the folder.
            MissingStaticTrialError: The participant has no static trial.
        """
        side = side or self.side
        files = [
            t for t in self.trial_files([participant], [task], side=side) if t.number == number
        ]
        if not files:
            raise DatasetError(
                f"no trial {participant} {task} {side}{number} in {self.folder / participant}"
            )
        return self._load(files[0])

    def trials(
        self,
        participants: Iterable[str] | None = None,
        tasks: Iterable[str] | None = None,
        side: Side | None = None,
    ) -> Iterator[UEADLTrial]:
        """Yield the trials (right arm unless ``side``), optionally filtered."""
        for tf in self.trial_files(participants, tasks, side):
            yield self._load(tf)

    def _load(self, tf: TrialFile) -> UEADLTrial:
        setup = self.setup(tf.participant, tf.side)  # type: ignore[arg-type]
        raw = self._read(tf.path, tf.side)
        motion = measure_motion(
            raw,
            setup.calibration,
            setup.model,
            weights=self.weights,
            max_gap=self.max_gap,
            lowpass_hz=self.lowpass_hz,
        )
        cal = setup.calibration
        info = setup.subject_info
        metadata = {
            "subject_sources": dict(info.sources),
            "tape_m": dict(info.tape),
            "tape_minus_static_m": dict(info.tape_minus_static),
            "notes": setup.notes,
            "gh_method": cal.gh_method,
            "gh_score_rms_m": cal.score.rms if cal.score else None,
            "up_source": cal.up_source,
            "max_gap_frames": motion.kinematics.max_gap,
            "lowpass_hz": self.lowpass_hz,
            "filled_samples": int(motion.kinematics.filled.sum()),
            "torso": "fitted with a prior toward the thorax cluster's rotation since the start",
            "static": cal.source,
        }
        return UEADLTrial(
            participant=tf.participant,
            task=tf.task,
            number=tf.number,
            side=tf.side,
            subject=info.subject,
            model=setup.model,
            motion=motion,
            metadata=MappingProxyType(metadata),
            path=tf.path,
            angles_path=tf.angles_path,
            raw=raw,
        )


def _mm(value: Any) -> float | None:
    try:
        return float(value) / 1000.0
    except (TypeError, ValueError):
        return None
