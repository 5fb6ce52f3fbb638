"""The UE ADL database as trials of measured joint angles, either arm.

Per participant and side, once (kept in the view, and in the measured-trial cache under the arm's
key: :mod:`rhubm_qp.datasets.trial_cache`): :func:`~.participant.build_setup` (calibration, pooled
SCoRE centre, subject). Per trial: :func:`~rhubm_qp.datasets.mocap.pipeline.measure_motion`. A left
arm is read mirrored, as a right arm (:mod:`~.participant`).

**Torso joints.** No trunk marker but the sternum: the torso joints are fitted with a weak prior
(0.05 m/rad) toward the thorax cluster's rotation since the trial's start
(:mod:`rhubm_qp.datasets.mocap.base`; the thorax cluster's shape is the trial's own,
:mod:`rhubm_qp.datasets.mocap.thorax`), so that they carry the shoulder toward the girdle-displaced
GH centre. Measured on the 64 right-arm trials shipped first (8 participants x 4 tasks x 2;
medians over trials of the per-trial median elbow/wrist error, worst trial in brackets):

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
weighting of :mod:`rhubm_qp.datasets.mocap.residuals` (positions instead of segment vectors): it
fits the positions better but bends the arm's angles to absorb the girdle's displacement. The left
arms (64 trials) fit alike: 5.5 / 9.7 mm.

**Timing.** The first trial of a participant's arm reads all of that arm's trials and fits
their acromion and upper-arm clusters for SCoRE (about 0.5 s; the files read are kept for
their own load); then a trial loads in about 0.1-0.6 s (the model fit takes about 0.35 s per
1000 frames).
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from pathlib import Path
from types import MappingProxyType
from typing import Any

from rhubm_qp.datasets.io import MarkerTrial
from rhubm_qp.datasets.mocap import FitWeights, measure_motion
from rhubm_qp.datasets.mocap.gaps import MAX_GAP_FRAMES
from rhubm_qp.datasets.mocap.thorax import ThoraxShape
from rhubm_qp.exceptions import DataWarning, RhubmError

from ..trials import DatasetError, ParticipantSetup, TrialFile, UEADLTrial
from .keys import setup_key
from .layout import Layout, Side, check_side
from .participant import build_setup, read_trial

#: Default marker low-pass cut-off [Hz] (the database's processing used 10 Hz).
LOWPASS_HZ = 10.0


class UEADL:
    """The UE ADL database in ``folder`` (module docstring; layout in :mod:`~.layout`).

    Args:
        folder: The folder holding ``ADLinfo.xlsx`` and the participant folders.
        side: Default arm, ``"R"`` or ``"L"``; every method also takes ``side``.
        weights: Fit weights (default :class:`~rhubm_qp.datasets.mocap.residuals.FitWeights`).
        max_gap: Gap-filling cap [frames].
        lowpass_hz: Marker low-pass cut-off [Hz]; default 10 Hz, the database's own filter
            (:mod:`rhubm_qp.datasets.mocap.filtering`); None for raw markers.
        thorax: The thorax cluster's shape, ``"trial"`` (default) or ``"static"`` (the former
            behaviour; :mod:`rhubm_qp.datasets.mocap.thorax`).

    Raises:
        DatasetError: Not a folder, or an unknown side.
    """

    def __init__(
        self,
        folder: str | Path,
        side: Side = "R",
        weights: FitWeights | None = None,
        max_gap: int = MAX_GAP_FRAMES,
        lowpass_hz: float | None = LOWPASS_HZ,
        thorax: ThoraxShape = "trial",
    ) -> None:
        self.layout = Layout(folder)
        self.folder = self.layout.folder
        self.side: Side = check_side(side)
        if thorax not in ("trial", "static"):
            raise DatasetError(f"thorax: expected 'trial' or 'static', got {thorax!r}")
        self.weights = weights
        self.max_gap = max_gap
        self.lowpass_hz = lowpass_hz
        self.thorax: ThoraxShape = thorax
        self._setups: dict[tuple[str, str, str | None], ParticipantSetup] = {}
        #: The measured-trial cache folder that keeps the arms' setups (None: each view
        #: calibrates its arms itself); set by :func:`~rhubm_qp.datasets.trial_cache.
        #: load_trial` for a trial it keeps there.
        self.setup_store: str | None = None
        self._kept: set[tuple[str, str]] = set()
        self._read_ahead: dict[Path, MarkerTrial] = {}
        self._info: tuple[str | None, dict[str, dict[str, Any]]] | None = None

    # ---------------------------------------------------------------- the layout
    @property
    def participants(self) -> tuple[str, ...]:
        """Participant ids: sub-folders holding at least one movement trial."""
        return self.layout.participants

    @property
    def sides(self) -> tuple[Side, ...]:
        """The arms with at least one movement trial in the folder, right first."""
        return self.layout.sides

    def trial_files(
        self,
        participants: Iterable[str] | None = None,
        tasks: Iterable[str] | None = None,
        side: Side | None = None,
    ) -> list[TrialFile]:
        """One arm's movement-trial files (default: :attr:`side`), sorted by participant, task
        letter and number.

        Raises:
            DatasetError: An unknown participant, task name or side.
        """
        return self.layout.trial_files(participants, tasks, side or self.side)

    def static_path(self, participant: str) -> Path:
        """The static trial's file (:meth:`Layout.static_path`)."""
        return self.layout.static_path(participant)

    # ------------------------------------------------------------ participants
    def anthropometrics(self, participant: str) -> dict[str, Any]:
        """The participant's ``ADLinfo.xlsx`` row ({} if the file or the row is absent)."""
        from rhubm_qp._plumbing.fingerprint import file_digest

        path = self.folder / "ADLinfo.xlsx"
        stamp = file_digest(path) if path.is_file() else None  # read again when it changed
        if self._info is None or self._info[0] != stamp:
            from rhubm_qp.body.adlinfo import read_adlinfo

            self._info = (stamp, read_adlinfo(path) if path.is_file() else {})
        return dict(self._info[1].get(participant, {}))

    def setup(self, participant: str, side: Side | None = None) -> ParticipantSetup:
        """The calibration, subject and model of a participant's arm, cached in this view by
        the content of the files it reads (:func:`~.keys.arm_key`): an edited file gives a new
        setup, never the old one."""
        side = check_side(side or self.side)
        files = self.trial_files([participant], side=side)
        key = (participant, side, self._arm_key(participant, side, files))
        if key not in self._setups:
            # the files read ahead for another arm's setup and not loaded here: let them go,
            # so that a worker holds the raw trials of one arm at most
            self._read_ahead.clear()
            arm = key[2]
            setup = self._stored_setup(participant, side, arm)
            if setup is None:
                setup = build_setup(
                    participant,
                    side,
                    self.static_path(participant),
                    files,
                    self.anthropometrics(participant),
                    cache=self._read_ahead,
                    markerset=self._markerset(side),
                    read=self._read,
                    row_source=self._row_source,
                )
            elif self.setup_store is not None and arm is not None:
                self._kept.add((self.setup_store, arm))  # read from there: not written again
            self._setups[key] = setup
        if self.setup_store is not None and key[2] is not None:
            self._keep_setup(key[2], self._setups[key])
        return self._setups[key]

    def _keep_setup(self, arm: str, setup: ParticipantSetup) -> None:
        """Keep an arm's setup in :attr:`setup_store`, once per store and arm in this view,
        unless it was read from there."""
        from ..trial_cache import TrialCache

        assert self.setup_store is not None
        if (self.setup_store, arm) in self._kept:
            return
        TrialCache(self.setup_store).put_setup(setup_key(arm), setup)
        self._kept.add((self.setup_store, arm))

    def _stored_setup(
        self, participant: str, side: Side, arm: str | None
    ) -> ParticipantSetup | None:
        """The arm's setup kept in :attr:`setup_store` under its key (:func:`~.keys.
        setup_key`), or None: none kept, or one not usable (a :class:`~rhubm_qp.exceptions.
        DataWarning` says why, and the arm is calibrated afresh and kept again)."""
        if self.setup_store is None or arm is None:
            return None
        import warnings

        from rhubm_qp.datasets.mocap import ue_adl_markerset

        from ..trial_cache import TrialCache

        store = TrialCache(self.setup_store)
        key = setup_key(arm)
        markerset = self._markerset(side)
        markerset = ue_adl_markerset(side) if markerset is None else markerset
        found, why = store.lookup_setup(key, participant, side, markerset)
        if why is not None:
            warnings.warn(
                f"{participant} arm {side}: measured-trial cache entry {store.setup_path(key)} of "
                f"the arm's setup not used ({why}); calibrated afresh",
                DataWarning,
                stacklevel=3,
            )
        return found

    # the hooks of a view of another layout (rhubm_qp.datasets.lab): the marker set, the reader
    _row_source = "ADLinfo.xlsx"

    def _markerset(self, side: Side) -> Any:
        """The arm's marker set; None: the shipped UE ADL set of ``side``."""
        return None

    def _read(self, path: Path, side: str) -> MarkerTrial:
        """A marker file as a right arm (:func:`~.participant.read_trial`)."""
        return read_trial(path, side)

    def _options(self) -> dict[str, Any]:
        return {
            "weights": self.weights,
            "max_gap": self.max_gap,
            "lowpass_hz": self.lowpass_hz,
            "thorax": self.thorax,
        }

    def _arm_key(self, participant: str, side: Side, files: list[TrialFile]) -> str | None:
        """:func:`~.keys.arm_key` of the arm, or None when a file cannot be read (the setup
        then fails with the reason, and nothing is cached)."""
        from .keys import arm_key

        try:
            static = self.static_path(participant)
            return arm_key(files, static, self.folder / "ADLinfo.xlsx", self._options())
        except (OSError, RhubmError):  # no static trial, an unreadable file
            return None

    def measure_key(
        self, participant: str, task: str, number: int, side: Side | None = None
    ) -> str | None:
        """The key of a trial's measurement in the measured-trial cache (:mod:`~.keys`): a
        hash of the files it reads (by content), the options and the code. None when a file
        cannot be read (loading the trial then says why).

        Raises:
            DatasetError: The trial is not in the folder.
        """
        from .keys import measure_key

        side = check_side(side or self.side)
        arm = self.trial_files([participant], side=side)
        found = [t for t in arm if t.task == task and t.number == number]
        if not found:
            raise DatasetError(
                f"no trial {participant} {task} {side}{number} in {self.folder / participant}"
            )
        key = self._arm_key(participant, side, arm)
        return None if key is None else measure_key(found[0], key)

    # ------------------------------------------------------------------ trials
    def load(
        self, participant: str, task: str, number: int, side: Side | None = None
    ) -> UEADLTrial:
        """Load one trial.

        Raises:
            DatasetError: The trial is not in the folder.
            MissingStaticTrialError: The participant has no static trial.
            ClusterTrackingError: A cluster the measurement needs is never tracked (names the
                trial's file and the cluster).
        """
        side = check_side(side or self.side)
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
        """Yield one arm's trials (default: :attr:`side`), optionally filtered."""
        for tf in self.trial_files(participants, tasks, side):
            yield self._load(tf)

    def _load(self, tf: TrialFile) -> UEADLTrial:
        setup = self.setup(tf.participant, tf.side)  # type: ignore[arg-type]
        raw = self._read_ahead.pop(tf.path, None) or self._read(tf.path, tf.side)
        motion = measure_motion(
            raw,
            setup.calibration,
            setup.model,
            weights=self.weights,
            max_gap=self.max_gap,
            lowpass_hz=self.lowpass_hz,
            thorax=self.thorax,
        )
        cal = setup.calibration
        info = setup.subject_info
        filled = int(motion.kinematics.filled.sum())
        own = [line for line in raw.metadata.get("repairs", "").split("\n") if line]
        if filled:
            own.append(
                f"{filled} marker samples bridged by gap filling (gaps up to "
                f"{motion.kinematics.max_gap} frames)"
            )
        metadata = {
            "subject_sources": dict(info.sources),
            "tape_m": dict(info.tape),
            "tape_minus_static_m": dict(info.tape_minus_static),
            # the participant's (calibration, anthropometrics), then this trial's own
            "notes": (*setup.notes, *own),
            "gh_method": cal.gh_method,
            "gh_score_rms_m": cal.score.rms if cal.score else None,
            "up_source": cal.up_source,
            "max_gap_frames": motion.kinematics.max_gap,
            "lowpass_hz": self.lowpass_hz,
            "filled_samples": filled,
            "thorax_shape": self.thorax,
            "flag_reasons": tuple(motion.flag_reasons()),
            "torso": "fitted with a prior toward the thorax cluster's rotation since the start",
            "static": cal.source,
            # the fingertip by its role in the set, never by a name
            "fingertip_marker": cal.markerset.landmarks.get("fingertip"),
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
