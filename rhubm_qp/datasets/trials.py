"""What a data set hands out: its errors, trial files, participant setups and trials."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rhubm_qp.body.model import UpperBodyModel
from rhubm_qp.body.subject import Subject
from rhubm_qp.body.subject_from_data import SubjectFromData
from rhubm_qp.datasets.io import AngleTable, MarkerTrial, read_angles_csv
from rhubm_qp.datasets.mocap import Calibration, MeasuredMotion, ModelFit
from rhubm_qp.exceptions import DatasetError as DatasetError  # re-exported (defined there)
from rhubm_qp.exceptions import MissingStaticTrialError as MissingStaticTrialError

from .processed import Alignment, elbow_correlation

Array = NDArray[np.float64]


@dataclass(frozen=True)
class TrialFile:
    """One movement trial on disk."""

    participant: str
    task: str
    side: str
    number: int
    path: Path
    angles_path: Path | None


@dataclass(frozen=True, eq=False)
class ParticipantSetup:
    """The cached per-participant calibration, subject and model.

    Attributes:
        calibration: Static calibration with the pooled SCoRE GH centre.
        subject_info: The subject and where its numbers came from.
        model: The subject's model (default limits).
        notes: Warnings (SCoRE fallback, tape differences, defaults).
    """

    calibration: Calibration
    subject_info: SubjectFromData
    model: UpperBodyModel
    notes: tuple[str, ...]


@dataclass(frozen=True, eq=False)
class UEADLTrial:
    """One trial as measured joint angles.

    Attributes:
        participant: e.g. ``"ADL003"``.
        task: ``"reach_across"``, ``"comb_hair"``, ``"drink"`` or ``"forward_reach"``.
        number: Trial number.
        side: ``"R"`` or ``"L"``.
        subject: The participant's subject.
        model: The participant's model.
        motion: The full measurement (tracking, base frame, fit).
        metadata: Where the numbers came from (subject sources, warnings, methods, caps).
        path: The raw marker file.
        angles_path: The processed angles file, if present.
        raw: The marker trial as read (mirrored for a left arm).
    """

    participant: str
    task: str
    number: int
    side: str
    subject: Subject
    model: UpperBodyModel
    motion: MeasuredMotion
    metadata: Mapping[str, Any]
    path: Path
    angles_path: Path | None = None
    raw: MarkerTrial | None = field(default=None, repr=False)

    @property
    def time(self) -> Array:
        """(N,) time [s] (frame 1 of the capture at 0)."""
        return self.motion.time

    @property
    def q(self) -> Array:
        """(N, 10) measured joint angles [rad]."""
        return self.motion.q

    @property
    def flags(self) -> NDArray[np.bool_]:
        """(N,) True where the frame is unreliable."""
        return self.motion.flags

    @property
    def fit(self) -> ModelFit:
        """Residuals per frame (``elbow_error``, ``wrist_error``, ``hand_angle_error``, ...)."""
        return self.motion.fit

    @cached_property
    def hand(self) -> Array:
        """(N, 4, 4) hand pose from the forward kinematics of :attr:`q` (base frame)."""
        return self.model.hand_pose(self.q)

    def processed_angles(self) -> AngleTable | None:
        """The database's own processed angles (degrees converted to rad), or None."""
        if self.angles_path is None:
            return None
        return read_angles_csv(self.angles_path, rate=100.0)

    def elbow_correlation(self) -> tuple[float, Alignment] | None:
        """r between our elbow flexion and the processed elbow angle (aligned), or None (no
        processed angles, or no fingertip in the marker set: the fingertip marker is found by
        its role, ``metadata["fingertip_marker"]``)."""
        table = self.processed_angles()
        tip = self.metadata.get("fingertip_marker")
        if table is None or self.raw is None or not tip:
            return None
        return elbow_correlation(self.q, self.raw, table, marker=tip)
