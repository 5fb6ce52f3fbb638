"""Results of an evaluation: per method, per trial, and all trials.

**Which trials a mean is over.** A trial is *included* in every mean when it ran and at least
:data:`MIN_RELIABLE_SHARE` (80 %) of its measured frames are reliable (not flagged by the marker
pipeline). A trial below that share would be scored on whatever frames are left (one such trial
scored 1.6 deg, the best of its set, on 6 of 609 frames), so it is left out of the means, kept
in ``rms.csv`` with ``included = 0`` and listed in the summary with the reason. Within an
included trial the RMS is over its reliable frames; frames a method did not converge on stay
in it (they are the method's output).

**A misfit trial counts in no mean either**: one whose marker fit misses the shoulder, the
elbow and the wrist centres by more than :data:`MISFIT_MEDIAN_MM` (30 mm) in the median over
its frames, each of the three (the trial's :class:`FitSummary`; the criterion and its
threshold from the shipped data: :mod:`rhubm_qp.datasets.mocap.pipeline`). It is kept in ``rms.csv``
with ``included = 0`` and the summary gives the three medians.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from rhubm_qp.evaluate.specs import MethodSpec

#: The median marker-fit miss [mm] at the shoulder, elbow and wrist at once above which a trial
#: is a misfit and counts in no mean (module docstring; the same as
#: :data:`rhubm_qp.datasets.mocap.pipeline.MISFIT_MEDIAN_M`, which flags its frames).
MISFIT_MEDIAN_MM = 30.0


def misfit_text(fit: Any) -> str | None:
    """Why a trial's fit (a :class:`FitSummary`) makes it a misfit, or None."""
    if fit is None:
        return None
    medians = (
        getattr(fit, "shoulder_median_mm", math.nan),
        fit.elbow_median_mm,
        fit.wrist_median_mm,
    )
    if not all(m > MISFIT_MEDIAN_MM for m in medians):  # NaN (unmeasured) is no misfit
        return None
    return (
        "marker fit misses the shoulder, elbow and wrist by a median "
        + " / ".join(f"{m:.0f}" for m in medians)
        + f" mm (over {MISFIT_MEDIAN_MM:.0f} mm at all three): not a measurement"
    )


Array = NDArray[np.float64]

#: Least share of reliable measured frames for a trial to count in the means.
MIN_RELIABLE_SHARE = 0.8


@dataclass(frozen=True)
class TrialKey:
    """Which trial: participant, task, trial number, side."""

    participant: str
    task: str
    number: int
    side: str = "R"

    def __str__(self) -> str:
        return f"{self.participant} {self.task} #{self.number} ({self.side})"

    @property
    def stem(self) -> str:
        """``<participant>_<task>_<n>_<side>``: the trial's part of report file names."""
        return f"{self.participant}_{self.task}_{self.number}_{self.side}"


@dataclass(frozen=True)
class MethodOutcome:
    """One method tracked on one trial.

    Attributes:
        label: The method's label.
        rms_deg: RMS error per joint [deg] (10,) (eq. 6.21) over the reliable frames.
        q: Predicted joint angles [rad] (N, 10).
        converged, flags: Per frame (N,) bool.
        position_error: [m] (N,); angle_error: [rad] (N,); iterations: (N,) int.
        weights: Per-frame weight components (N, 3, 10) (link, joint limit, gradient) or NaN.
        seconds: Wall time of the tracking [s].
        start_violations: Messages for joints of the start posture outside the limits.
        schedule: The phase schedule tracked with (its file, or its name; "" for none).
        segmentation: The trial's phases from its motion when the schedule has a
            segmentation rule (trial frame numbers), else None.
        elbow_rms_mm: Elbow-position RMS error [mm] over the reliable frames
            (:mod:`rhubm_qp.evaluate.measures`).
        swivel_rms_deg: Swivel-angle RMS error [deg] over the reliable frames.
        wrist_rms_mm: Wrist-position RMS error [mm] over the reliable frames.
        humerus_orientation_deg, forearm_orientation_deg, hand_orientation_deg: RMS over the
            reliable frames of the geodesic orientation error [deg] of each segment relative
            to the thorax (:func:`rhubm_qp.evaluate.measures.segment_errors`).
        joint_change_deg: Per frame (N,), the largest joint change from the previous frame
            [deg] (NaN where not tracked), or None.
        speed_ratio: Per frame (N,), the largest joint speed over its velocity limit, or None.
        velocity_limits_deg_s: The velocity limits of ``speed_ratio`` (10,) [deg/s]: the
            method's own, else the human limits.
        outside_limits: Per frame (N,), the posture is outside the method's joint limits (its
            own, else the model's), or None.
        training_participants: The people the method learned from (a posture prior), () for
            methods that learn nothing.
        personal_trials: The ``(participant, side, task)`` a personal prior was adapted on
            (:mod:`rhubm_qp.prior.personal`; ``<method>+personal``), () for the others.
        tracks_hand: False for a method that does not track the hand (``lookup``).
        limits: Which joint limits the method holds (and ``outside_limits`` counts against):
            ``"Table 3.8"``, ``"anatomical"`` or ``"subject"`` (Table 3.8 widened to the
            person's other trials), or another :attr:`JointRanges.source
            <rhubm_qp.body.joint_ranges.JointRanges.source>`.
        limit_ranges: Those limits (a :class:`~rhubm_qp.body.joint_ranges.JointRanges`), or None.
        rajagopal_hand_deg, rajagopal_forearm_deg: (median, max) over the tracked frames of the
            hand-orientation and forearm-direction errors [deg] that ``Rajagopal2016.osim``'s
            clamping and locked wrist cause (:func:`rhubm_qp.evaluate.measures.
            rajagopal_clamp_errors`).
    """

    label: str
    rms_deg: Array
    q: Array
    converged: NDArray[np.bool_]
    flags: NDArray[np.bool_]
    position_error: Array
    angle_error: Array
    iterations: NDArray[np.int_]
    weights: Array
    seconds: float
    start_violations: tuple[str, ...] = ()
    schedule: str = ""
    segmentation: Any = None
    elbow_rms_mm: float = math.nan
    swivel_rms_deg: float = math.nan
    wrist_rms_mm: float = math.nan
    humerus_orientation_deg: float = math.nan
    forearm_orientation_deg: float = math.nan
    hand_orientation_deg: float = math.nan
    joint_change_deg: Array | None = None
    speed_ratio: Array | None = None
    velocity_limits_deg_s: tuple[float, ...] = ()
    outside_limits: NDArray[np.bool_] | None = None
    training_participants: tuple[str, ...] = ()
    personal_trials: tuple[tuple[str, str, str], ...] = ()
    tracks_hand: bool = True
    limits: str = ""
    limit_ranges: Any = None
    rajagopal_hand_deg: tuple[float, float] = (math.nan, math.nan)
    rajagopal_forearm_deg: tuple[float, float] = (math.nan, math.nan)

    @property
    def arm_rms_deg(self) -> float:
        """Mean over the 7 arm joints of :attr:`rms_deg`."""
        return float(np.nanmean(self.rms_deg[3:]))

    def learned_from(self, key: TrialKey) -> bool:
        """True if the method learned from the trial ``key``'s data: its participant is one of
        :attr:`training_participants`, or its participant, side and task are among
        :attr:`personal_trials` (a personal prior adapted on that task of that arm)."""
        if key.participant in self.training_participants:
            return True
        return (key.participant, key.side, key.task) in self.personal_trials


@dataclass(frozen=True)
class FitSummary:
    """How far the measured angles can be trusted (the marker fit of the model)."""

    elbow_median_mm: float
    wrist_median_mm: float
    hand_angle_median_deg: float
    flagged_frames: int
    frames: int
    shoulder_median_mm: float = math.nan


class MeanRMS(NamedTuple):
    """Mean and st.d. over trials of the RMS per joint [deg] (10,), and what they are over."""

    mean: Array
    std: Array
    trials: int
    frames: int


@dataclass(frozen=True)
class TrialOutcome:
    """All methods on one trial, or the error that stopped it (``model``: the
    :class:`~rhubm_qp.body.model.UpperBodyModel` tracked with, None for a failed trial)."""

    key: TrialKey
    time: Array = field(default_factory=lambda: np.zeros(0))
    q_measured: Array = field(default_factory=lambda: np.zeros((0, 10)))
    measured_flags: NDArray[np.bool_] = field(default_factory=lambda: np.zeros(0, bool))
    fit: FitSummary | None = None
    methods: tuple[MethodOutcome, ...] = ()
    error: str | None = None
    #: The model the methods tracked with (the subject and the limits used), for the exports.
    model: Any = None
    scored_frames: int = 0
    flag_reasons: tuple[str, ...] = ()
    #: What the pipeline estimated, repaired or replaced for this trial (anthropometrics,
    #: bridged gaps, repaired rows, start postures moved into the limits, warnings), one
    #: sentence each; listed per trial in the summary and on stderr by the CLI.
    notes: tuple[str, ...] = ()

    @property
    def ok(self) -> bool:
        return self.error is None

    @property
    def reliable_share(self) -> float:
        """Share of the trial's measured frames not flagged by the marker pipeline."""
        n = self.measured_flags.size
        return float(np.count_nonzero(~self.measured_flags) / n) if n else 0.0

    def method(self, label: str) -> MethodOutcome:
        for m in self.methods:
            if m.label == label:
                return m
        raise KeyError(label)


def rms_per_joint(q_sim: Array, q_meas: Array, valid: NDArray[np.bool_] | None = None) -> Array:
    """RMS difference per joint [rad] (eq. 6.21) over the frames where ``valid`` is True."""
    diff = np.asarray(q_sim, float) - np.asarray(q_meas, float)
    if valid is not None:
        diff = diff[np.asarray(valid, bool)]
    if diff.shape[0] == 0:
        return np.full(diff.shape[1], np.nan)
    return np.sqrt(np.mean(diff**2, axis=0))


def _row_key(outcome: TrialOutcome, method: MethodOutcome) -> dict[str, Any]:
    """The cells that name a row of ``rms.csv`` and ``measures.csv``: which trial, which method."""
    key = outcome.key
    return {
        "participant": key.participant,
        "side": key.side,
        "task": key.task,
        "trial": key.number,
        "method": method.label,
    }


@dataclass(frozen=True)
class Evaluation:
    """Outcomes of all trials, in the order of the trial list."""

    outcomes: tuple[TrialOutcome, ...]
    methods: tuple[MethodSpec, ...]
    joint_names: tuple[str, ...]
    seconds: float = math.nan
    tol_mm: float = 1.0
    tol_deg: float = 1.0
    limits: str = "table"
    min_reliable: float = MIN_RELIABLE_SHARE
    #: With ``personalise``: one line per personal prior made (who, arm, task, the choice).
    personal_notes: tuple[str, ...] = ()

    @property
    def failed(self) -> list[TrialOutcome]:
        return [o for o in self.outcomes if not o.ok]

    def included(self, outcome: TrialOutcome) -> bool:
        """True if the trial counts in the means (module docstring)."""
        return (
            outcome.ok
            and outcome.reliable_share >= self.min_reliable
            and misfit_text(outcome.fit) is None
        )

    def included_outcomes(
        self, task: str | None = None, side: str | None = None
    ) -> list[TrialOutcome]:
        """The trials that count in the means (:meth:`included`), of a task and a side (None:
        every one), in the evaluation's order."""
        return [
            o
            for o in self.outcomes
            if self.included(o)
            and (task is None or o.key.task == task)
            and (side is None or o.key.side == side)
        ]

    @property
    def excluded(self) -> list[TrialOutcome]:
        """Trials that ran but are left out of every mean (too few reliable frames)."""
        return [o for o in self.outcomes if o.ok and not self.included(o)]

    def exclusion_reason(self, outcome: TrialOutcome) -> str | None:
        """Why a trial that ran is left out of the means (None if it is not)."""
        if not outcome.ok or self.included(outcome):
            return None
        misfit = misfit_text(outcome.fit)
        if misfit is not None:
            return misfit
        n = outcome.measured_flags.size
        text = (
            f"{n - int(outcome.measured_flags.sum())} of {n} measured frames reliable "
            f"({outcome.reliable_share:.0%} < {self.min_reliable:.0%})"
        )
        return text + (": " + "; ".join(outcome.flag_reasons) if outcome.flag_reasons else "")

    def rms_rows(self) -> list[dict[str, Any]]:
        """Rows ``participant, side, task, trial, method, joint, rms_deg, training_data,
        included`` (``training_data`` 1 when the participant is one the method learned from)."""
        rows = []
        for o in self.outcomes:
            included = int(self.included(o))
            for m in o.methods:
                training = int(m.learned_from(o.key))
                for j, name in enumerate(self.joint_names):
                    rows.append(
                        {
                            **_row_key(o, m),
                            "joint": name,
                            "rms_deg": float(m.rms_deg[j]),
                            "training_data": training,
                            "included": included,
                        }
                    )
        return rows

    def measure_rows(self) -> list[dict[str, Any]]:
        """Per trial and method (``measures.csv``): ``participant, side, task, trial, method,
        arm_rms_deg, elbow_rms_mm, swivel_rms_deg, wrist_rms_mm, humerus_orientation_deg,
        forearm_orientation_deg, hand_orientation_deg, largest_joint_change_deg,
        largest_change_joint, largest_change_frame, frames_over_speed, frames_outside_limits,
        frames_not_converged, frames, rajagopal_hand_median_deg, rajagopal_hand_max_deg,
        rajagopal_forearm_median_deg, rajagopal_forearm_max_deg, limits, training_data,
        included`` (frames: those tracked; ``training_data`` 1 when the participant is one the
        method learned from)."""
        from rhubm_qp.evaluate.measures import largest_change, over_speed

        rows = []
        for o in self.outcomes:
            included = int(self.included(o))
            for m in o.methods:
                tracked = np.isfinite(m.position_error)
                change, joint, frame = largest_change(m.q)
                outside = m.outside_limits
                rows.append(
                    {
                        **_row_key(o, m),
                        "arm_rms_deg": m.arm_rms_deg,
                        "elbow_rms_mm": m.elbow_rms_mm,
                        "swivel_rms_deg": m.swivel_rms_deg,
                        "wrist_rms_mm": m.wrist_rms_mm,
                        "humerus_orientation_deg": m.humerus_orientation_deg,
                        "forearm_orientation_deg": m.forearm_orientation_deg,
                        "hand_orientation_deg": m.hand_orientation_deg,
                        "largest_joint_change_deg": change,
                        "largest_change_joint": self.joint_names[joint] if joint >= 0 else "",
                        "largest_change_frame": frame,
                        "frames_over_speed": (
                            over_speed(m.speed_ratio) if m.speed_ratio is not None else -1
                        ),
                        "frames_outside_limits": (
                            int(np.count_nonzero(outside[tracked])) if outside is not None else -1
                        ),
                        "frames_not_converged": int(np.count_nonzero(~m.converged[tracked])),
                        "frames": int(np.count_nonzero(tracked)),
                        "rajagopal_hand_median_deg": m.rajagopal_hand_deg[0],
                        "rajagopal_hand_max_deg": m.rajagopal_hand_deg[1],
                        "rajagopal_forearm_median_deg": m.rajagopal_forearm_deg[0],
                        "rajagopal_forearm_max_deg": m.rajagopal_forearm_deg[1],
                        "limits": m.limits,
                        "training_data": int(m.learned_from(o.key)),
                        "included": included,
                    }
                )
        return rows

    def trained_on(self, label: str) -> tuple[str, ...]:
        """The participants of this evaluation that the method ``label`` learned from."""
        seen: set[str] = set()
        for o in self.outcomes:
            if o.ok:
                m = o.method(label)
                if m.learned_from(o.key):
                    seen.add(o.key.participant)
        return tuple(sorted(seen))

    def table(self, task: str | None = None, side: str | None = None) -> dict[str, MeanRMS]:
        """Mean and st.d. over the included trials (of a task, a side; None: all) of the RMS
        per joint [deg], per method, with the number of trials and of scored frames."""
        out = {}
        chosen = self.included_outcomes(task, side)
        frames = sum(o.scored_frames for o in chosen)
        for spec in self.methods:
            values = [o.method(spec.label).rms_deg for o in chosen]
            if values:
                stack = np.vstack(values)
                out[spec.label] = MeanRMS(
                    np.nanmean(stack, axis=0),
                    np.nanstd(stack, axis=0, ddof=1) if len(values) > 1 else np.zeros(10),
                    len(values),
                    frames,
                )
        return out

    @property
    def tasks(self) -> list[str]:
        """The tasks evaluated, in trial order."""
        return list(dict.fromkeys(o.key.task for o in self.outcomes))

    @property
    def sides(self) -> list[str]:
        """The sides evaluated, in trial order (right first)."""
        return list(dict.fromkeys(o.key.side for o in self.outcomes))
