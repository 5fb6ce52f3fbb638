"""Your lab's motion capture as trials of measured joint angles (layout in :mod:`~.layout`).

:class:`LabDataset` reads a lab folder with its marker set (:mod:`rhubm_qp.datasets.mocap.
markersets`; ``DATA/markerset.toml``, or one given):

* a **cluster** set (technical clusters, landmarks from ``<p>_static``) runs the UE ADL pipeline
  unchanged (:class:`~rhubm_qp.datasets.ue_adl.UEADL`: calibration, pooled SCoRE, the fit),
  with the set's names and TRC/C3D files in place of the Vicon CSVs: on a UE ADL folder
  converted by ``rhubm-qp convert`` it measures the same angles, bit for bit (TRC) or to the
  C3D format's float32 (``docs/lab_data.md``);
* an **anatomical** set (landmarks in every frame) runs
  :func:`~rhubm_qp.datasets.mocap.anatomical.measure_anatomical` per trial, with the height and
  mass of ``participants.csv`` when given.

Every marker is found by its role in the set, never by its name. A left arm is read mirrored,
as a right arm (:mod:`rhubm_qp.datasets.ue_adl.participant`); for an anatomical set the
mirrored pelvis's left and right markers swap roles. Units come from each file (TRC ``Units``,
C3D ``POINT:UNITS``). A marker the set names but a file lacks fails that trial alone (its file
and the markers named); a static trial that lacks one fails that participant's arm.

Measured lab trials are not kept in the measured-trial cache (:meth:`LabDataset.measure_key`
is None): each run measures them from the markers.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from functools import cached_property
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rhubm_qp.body.model import UpperBodyModel
from rhubm_qp.body.subject import Subject
from rhubm_qp.datasets.io import MarkerTrial, read_markers
from rhubm_qp.datasets.mocap import FitWeights
from rhubm_qp.datasets.mocap.anatomical import measure_anatomical
from rhubm_qp.datasets.mocap.fit import ModelFit
from rhubm_qp.datasets.mocap.gaps import MAX_GAP_FRAMES
from rhubm_qp.datasets.mocap.markersets import (
    AnatomicalMarkerSet,
    AnyMarkerSet,
    MarkerSet,
    load_markersets,
)
from rhubm_qp.datasets.mocap.thorax import ThoraxShape
from rhubm_qp.exceptions import DataFormatError, DataWarning

from ..trials import DatasetError, TrialFile
from ..ue_adl.layout import Side, check_side
from ..ue_adl.participant import mirrored
from ..ue_adl.view import LOWPASS_HZ, UEADL
from .layout import MARKERSET_FILE, PARTICIPANTS_FILE, LabLayout, read_participants

Array = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class LabTrial:
    """One trial of an anatomical marker set as measured joint angles (the attributes the
    evaluation reads, as :class:`~rhubm_qp.datasets.trials.UEADLTrial`)."""

    participant: str
    task: str
    number: int
    side: str
    subject: Subject
    model: UpperBodyModel
    time: Array
    q: Array
    flags: NDArray[np.bool_]
    fit: ModelFit
    metadata: Mapping[str, Any]
    path: Path
    angles_path: Path | None = None
    raw: MarkerTrial | None = field(default=None, repr=False)

    @cached_property
    def hand(self) -> Array:
        """(N, 4, 4) hand pose from the forward kinematics of :attr:`q` (base frame)."""
        return self.model.hand_pose(self.q)


class LabDataset(UEADL):
    """A lab-layout folder (module docstring).

    Args:
        folder: The folder.
        markerset: A marker-set file or shipped name (``ue_adl``, ``isb_wu2005_R`` ...), or
            several; None: ``folder/markerset.toml``.
        side, weights, max_gap, lowpass_hz, thorax: As :class:`~rhubm_qp.datasets.UEADL`.

    Raises:
        DatasetError: Not a folder, or no marker set (none given and no ``markerset.toml``).
        MarkerSetError: The marker set is not valid (the file, the key, what was expected).
    """

    _row_source = PARTICIPANTS_FILE

    def __init__(
        self,
        folder: str | Path,
        markerset: str | Path | Sequence[str | Path] | None = None,
        side: Side = "R",
        weights: FitWeights | None = None,
        max_gap: int = MAX_GAP_FRAMES,
        lowpass_hz: float | None = LOWPASS_HZ,
        thorax: ThoraxShape = "trial",
    ) -> None:
        super().__init__(folder, side, weights, max_gap, lowpass_hz, thorax)
        self.layout = LabLayout(folder)  # type: ignore[assignment]
        if markerset is None:
            own = self.folder / MARKERSET_FILE
            if not own.is_file():
                raise DatasetError(
                    f"{self.folder}: no {MARKERSET_FILE}; put one there (see the shipped "
                    "rhubm_qp/data/markersets) or give --markerset FILE|shipped-name"
                )
            markerset = own
        self.markerset_source = (
            str(markerset) if isinstance(markerset, str | Path) else ",".join(map(str, markerset))
        )
        self.markersets: dict[str, AnyMarkerSet] = load_markersets(markerset)
        families = {type(m) for m in self.markersets.values()}
        self.family = "clusters" if families == {MarkerSet} else "anatomical"
        if len(families) > 1:
            raise DatasetError(f"{self.markerset_source}: one family of marker sets per folder")
        self._rows: tuple[Any, dict[str, dict[str, Any]]] | None = None

    # ------------------------------------------------------------------ hooks
    def markerset_for(self, side: str) -> AnyMarkerSet:
        """The marker set of one arm.

        Raises:
            DatasetError: The set describes no such side.
        """
        check_side(side)
        if side not in self.markersets:
            raise DatasetError(
                f"the marker set {self.markerset_source} describes side(s) "
                f"{', '.join(self.markersets)}, not {side}"
            )
        return self.markersets[side]

    def _markerset(self, side: Side) -> Any:
        return self.markerset_for(side)

    def _read(self, path: Path, side: str) -> MarkerTrial:
        try:
            trial = read_markers(path)
        except OSError as exc:
            raise DataFormatError(path, f"cannot be read ({exc.strerror or exc})") from None
        return mirrored(trial, side)

    def _options(self) -> dict[str, Any]:
        return {**super()._options(), "markersets": repr(sorted(self.markersets.items()))}

    def _arm_key(self, participant: str, side: Side, files: list[TrialFile]) -> str | None:
        from rhubm_qp.exceptions import RhubmError

        from ..ue_adl.keys import arm_key

        try:
            static = self.static_path(participant)
            return arm_key(files, static, self.folder / PARTICIPANTS_FILE, self._options())
        except (OSError, RhubmError):
            return None

    def measure_key(
        self, participant: str, task: str, number: int, side: Side | None = None
    ) -> str | None:
        """None: lab trials are measured afresh each run (module docstring)."""
        return None

    def anthropometrics(self, participant: str) -> dict[str, Any]:
        """The participant's ``participants.csv`` row as ``Height`` [m], ``Weight`` [kg] and
        the tapes ``upper_arm_<side>_m``, ``forearm_<side>_m`` [m] ({} if none)."""
        from rhubm_qp._plumbing.fingerprint import file_digest

        path = self.folder / PARTICIPANTS_FILE
        stamp = file_digest(path) if path.is_file() else None
        if self._rows is None or self._rows[0] != stamp:
            self._rows = (stamp, read_participants(path) if path.is_file() else {})
        row = self._rows[1].get(participant)
        if row is None:
            return {}
        out = {"Height": row["height_m"], "Weight": row["mass_kg"]}
        out.update({k: v for k, v in row.items() if k not in ("height_m", "mass_kg")})
        return out

    def static_path(self, participant: str) -> Path:
        """The static trial (cluster sets only; :meth:`LabLayout.static_path`)."""
        return self.layout.static_path(participant)

    # ------------------------------------------------------------------ trials
    def _load(self, tf: TrialFile) -> Any:
        trial: Any
        if self.family == "clusters":
            trial = super()._load(tf)
        else:
            trial = self._load_anatomical(tf)
        meta = dict(trial.metadata)
        meta["markerset"] = self.markerset_for(tf.side).name
        return replace(trial, metadata=MappingProxyType(meta))

    def _load_anatomical(self, tf: TrialFile) -> LabTrial:
        ms = self.markerset_for(tf.side)
        assert isinstance(ms, AnatomicalMarkerSet)
        if tf.side == "L":  # mirrored: the left markers now lie on the right
            left_asis, right_asis, left_psis, right_psis = ms.pelvis
            ms = replace(ms, pelvis=(right_asis, left_asis, right_psis, left_psis))
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", DataWarning)
            raw = self._read(tf.path, tf.side)
        row = self.anthropometrics(tf.participant)
        motion = measure_anatomical(
            raw,
            ms,
            weights=self.weights,
            max_gap=self.max_gap,
            lowpass_hz=self.lowpass_hz,
            height=row.get("Height"),
            mass=row.get("Weight"),
            name=tf.participant,
        )
        info = motion.subject_info
        notes = [str(w.message) for w in caught]
        notes += [line for line in raw.metadata.get("repairs", "").split("\n") if line]
        if not row:
            notes.append(
                f"{tf.participant} has no row in {PARTICIPANTS_FILE} (or the file is absent): "
                "height and mass are estimated"
            )
        notes.extend(info.warnings)
        metadata = {
            "subject_sources": dict(info.sources),
            "notes": tuple(notes),
            "gh_method": "SCoRE (acromion against humerus cluster), per trial",
            "gh_score_rms_m": motion.score.rms,
            "lowpass_hz": self.lowpass_hz,
            "torso": "thorax in pelvis, measured",
            "flag_reasons": (),
        }
        return LabTrial(
            participant=tf.participant,
            task=tf.task,
            number=tf.number,
            side=tf.side,
            subject=info.subject,
            model=motion.model,
            time=motion.time,
            q=motion.q,
            flags=motion.flags,
            fit=motion.fit,
            metadata=MappingProxyType(metadata),
            path=tf.path,
            raw=raw,
        )
