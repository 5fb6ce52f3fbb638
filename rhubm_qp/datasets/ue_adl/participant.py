"""One participant's arm, once: the static calibration, the pooled SCoRE shoulder centre and
the subject, from trials read as a right arm.

**A left arm as a right arm.** A left-arm recording (``side="L"``) is mirrored through the
lab's x = 0 plane as it is read (:func:`read_trial`), so that the right-arm model and its
conventions process it unchanged: a reflection changes no distance and no angle magnitude, and
the marker roles are those of the left set. Joint angles of a left arm are therefore in the
same anatomical sense as a right arm's (flexion, abduction, pronation positive alike).

**Setup** (:func:`build_setup`): calibrate the static trial
(:func:`~rhubm_qp.datasets.mocap.calibration.calibrate`), pool the SCoRE GH centre over all the
participant's movement trials of that side (prior only, with a note, if SCoRE cannot run;
a trial that cannot be read or fitted, or whose markers are implausible for pooling, e.g. in
another unit or with a spike,
:func:`~rhubm_qp.datasets.mocap.calibration.implausible_for_pooling`, is left out of the
pool, and every trial of the arm carries the note saying so),
and build the subject (:func:`~rhubm_qp.body.subject_from_data.subject_from_static`: landmark
lengths win, tapes and defaults reported).
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Mapping
from dataclasses import replace
from pathlib import Path
from typing import Any

from rhubm_qp.body.model import UpperBodyModel
from rhubm_qp.body.subject_from_data import subject_from_static
from rhubm_qp.datasets.io import MarkerTrial, read_vicon_csv
from rhubm_qp.datasets.mocap import (
    MarkerSet,
    calibrate,
    cluster_fits,
    functional_shoulder,
    implausible_for_pooling,
    ue_adl_markerset,
)
from rhubm_qp.exceptions import DataFormatError, DataWarning, RhubmError

from ..trials import ParticipantSetup, TrialFile
from .layout import Side

#: The clusters SCoRE needs (fitting only these keeps a participant's setup cheap).
_SCORE_CLUSTERS = ("acromion", "humerus")


def read_trial(path: Path, side: str) -> MarkerTrial:
    """A Vicon CSV as a right arm: x negated for ``side="L"`` (module docstring).

    Raises:
        DataFormatError: The file cannot be read as a Vicon CSV, or cannot be opened at all (a
            folder, no permission: the OS's reason, naming the file).
    """
    try:
        trial = read_vicon_csv(path, expected_units=None)
    except OSError as exc:
        raise DataFormatError(path, f"cannot be read ({exc.strerror or exc})") from None
    return mirrored(trial, side)


def mirrored(trial: MarkerTrial, side: str) -> MarkerTrial:
    """``trial`` as a right arm: x negated for ``side="L"`` (module docstring), else itself."""
    if side == "L":
        pos = trial.positions.copy()
        pos[..., 0] *= -1.0
        trial = replace(trial, positions=pos)
    return trial


def build_setup(
    participant: str,
    side: Side,
    static_path: Path,
    files: list[TrialFile],
    anthropometrics: Mapping[str, Any],
    cache: dict[Path, MarkerTrial] | None = None,
    markerset: MarkerSet | None = None,
    read: Callable[[Path, str], MarkerTrial] = read_trial,
    row_source: str = "ADLinfo.xlsx",
) -> ParticipantSetup:
    """The calibration, subject and model of one participant's arm (module docstring).

    Args:
        participant: The participant id.
        side: ``"R"`` or ``"L"``.
        static_path: The static trial.
        files: The participant's movement trials of that side (pooled for SCoRE).
        anthropometrics: The participant's ``ADLinfo.xlsx`` row ({} if none).
        cache: If given, every movement trial read is put here by path, so that loading it
            next does not read the file again.
        markerset: The arm's marker set (default: :func:`ue_adl_markerset` of ``side``).
        read: ``read(path, side)``: a marker file as a right arm (default :func:`read_trial`,
            a Vicon CSV); the lab layout reads TRC and C3D.

    ``anthropometrics`` holds ``Height`` [m], ``Weight`` [kg] and the tapes ``<side>UA``,
    ``<side>LA`` [mm] (an ``ADLinfo.xlsx`` row), or ``upper_arm_<side>_m``/``forearm_<side>_m``
    [m] (a lab's ``participants.csv``), which win.

    Raises:
        MissingMarkerError: A marker of the set is missing from the static trial.
        DataFormatError: The static trial cannot be read or calibrated.
    """
    markerset = ue_adl_markerset(side) if markerset is None else markerset
    static = read(static_path, side)
    cal = calibrate(static, markerset)
    notes: list[str] = []
    fits = []
    prefixes: dict[str, list[str]] = {}  # subject prefix of the movement trials -> their files
    for tf in files:
        # One bad trial file must not stop the participant's other trials, whatever its fault
        # (unreadable, a marker missing, a folder in its place): SCoRE pools the trials that
        # read and fit, and the note says which were left out. That trial itself still fails,
        # alone, when it is loaded (with the reader's error naming its file).
        try:
            with warnings.catch_warnings():  # a repair is that trial's note, told at its load
                warnings.simplefilter("ignore", DataWarning)
                trial = read(tf.path, side)
            fit = cluster_fits(trial.positions, trial.names, cal, _SCORE_CLUSTERS)
        except Exception as exc:  # any fault of one file stays with that file
            notes.append(f"{tf.path.name} left out of SCoRE: {type(exc).__name__}: {exc}")
            continue
        if trial.subject_prefix:
            prefixes.setdefault(trial.subject_prefix, []).append(tf.path.name)
        # Nor may implausible markers (another unit, a spike) move the other trials' centre.
        why = implausible_for_pooling(trial.positions, trial.names, cal, fit)
        if why is not None:
            notes.append(f"{tf.path.name} left out of SCoRE: {why}")
            continue
        if cache is not None:
            cache[tf.path] = trial
        fits.append(fit)
    _check_static_prefix(static_path, static.subject_prefix, prefixes)
    if not fits:
        notes.append(
            "SCoRE not possible (no movement trial could be read); GH centre from the "
            "tubercle prior"
        )
    else:
        try:
            cal = cal.with_score(functional_shoulder(cal, fits))
        except (RhubmError, ValueError) as exc:
            notes.append(f"SCoRE not possible ({exc}); GH centre from the tubercle prior")
    row = dict(anthropometrics)
    info = subject_from_static(
        cal.static_lengths,
        height=row.get("Height"),
        mass=row.get("Weight"),
        tape_upper_arm=_tape(row, "upper_arm", "UA", side),
        tape_forearm=_tape(row, "forearm", "LA", side),
        name=participant,
        source="ADLinfo" if row_source == "ADLinfo.xlsx" else row_source,
    )
    if not row:
        notes.append(
            f"{participant} has no row in {row_source} (or the file is absent): height, mass "
            "and arm tapes are estimated (below)"
        )
    notes.extend(info.warnings)
    return ParticipantSetup(cal, info, UpperBodyModel(info.subject), tuple(notes))


def _check_static_prefix(path: Path, static: str | None, moving: dict[str, list[str]]) -> None:
    """Refuse a static trial whose markers carry another subject prefix than every movement
    trial of the arm (``ADL005:`` in ADL003's folder): another participant's static trial would
    calibrate this participant's every trial, wrongly and silently. The folder's own name is
    not compared (a renamed copy of a participant keeps its prefixes).

    **No geometric check** (segment lengths, or where the static trial puts the landmarks in
    the clusters, against the movement trials) is made: measured on the shipped data with every
    participant's static trial swapped into every other's arms
    (``benchmarks/static_trial_swap.py``: 16 own arms, 112 foreign), no statistic separates
    the two. The static trial's upper-arm and forearm lengths against those between the
    movement trials' SCoRE centres differ by up to 34.5 / 24.7 mm on a person's own static
    trial and by as little as 0.5 / 0.6 mm on a foreign one (people's arms are alike); the
    metacarpal marker that the static trial fixes in the hand cluster misses its measured place
    by 1.8-17.7 mm (own) and 2.7-50.7 mm (foreign), the elbow centre carried by the upper-arm
    and by the forearm cluster 9.8-29.4 against 10.6-79.0 mm. The best combination of four
    statistics, its threshold chosen leave-one-participant-out, still flags one of the 16 own
    arms and misses 3 of the 112 foreign static trials, so any threshold would either refuse
    a participant's real static trial or let foreign ones through.

    Raises:
        DataFormatError: The prefixes differ (both named).
    """
    if not static or not moving or static in moving:
        return
    found = "; ".join(f"{p}: in {', '.join(names)}" for p, names in sorted(moving.items()))
    raise DataFormatError(
        path,
        f"its markers carry the subject prefix {static}:, the movement trials' another ({found}):"
        " the static trial of another participant? (no trial of this arm is calibrated with it)",
    )


def _tape(row: Mapping[str, Any], segment: str, letters: str, side: str) -> float | None:
    """A tape length [m]: ``<segment>_<side>_m`` [m] if the row has it, else ``<side><letters>``
    [mm]."""
    key = f"{segment}_{side}_m"
    return row[key] if key in row else _mm(row.get(f"{side}{letters}"))


def _mm(value: Any) -> float | None:
    try:
        return float(value) / 1000.0
    except (TypeError, ValueError):
        return None
