"""Results of an evaluation: per method, per trial, and all trials."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rhubm_qp.evaluate.specs import MethodSpec

Array = NDArray[np.float64]


@dataclass(frozen=True)
class TrialKey:
    """Which trial: participant, task, trial number, side."""

    participant: str
    task: str
    number: int
    side: str = "R"

    def __str__(self) -> str:
        return f"{self.participant} {self.task} #{self.number} ({self.side})"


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


@dataclass(frozen=True)
class FitSummary:
    """How far the measured angles can be trusted (the marker fit of the model)."""

    elbow_median_mm: float
    wrist_median_mm: float
    hand_angle_median_deg: float
    flagged_frames: int
    frames: int


@dataclass(frozen=True)
class TrialOutcome:
    """All methods on one trial, or the error that stopped it."""

    key: TrialKey
    time: Array = field(default_factory=lambda: np.zeros(0))
    q_measured: Array = field(default_factory=lambda: np.zeros((0, 10)))
    measured_flags: NDArray[np.bool_] = field(default_factory=lambda: np.zeros(0, bool))
    fit: FitSummary | None = None
    methods: tuple[MethodOutcome, ...] = ()
    error: str | None = None

    @property
    def ok(self) -> bool:
        return self.error is None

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

    @property
    def failed(self) -> list[TrialOutcome]:
        return [o for o in self.outcomes if not o.ok]

    def rms_rows(self) -> list[dict[str, Any]]:
        """Rows ``participant, task, trial, method, joint, rms_deg``."""
        rows = []
        for o in self.outcomes:
            for m in o.methods:
                for j, name in enumerate(self.joint_names):
                    rows.append(
                        {
                            "participant": o.key.participant,
                            "task": o.key.task,
                            "trial": o.key.number,
                            "method": m.label,
                            "joint": name,
                            "rms_deg": float(m.rms_deg[j]),
                        }
                    )
        return rows

    def table(self, task: str | None = None) -> dict[str, tuple[Array, Array, int]]:
        """Mean and st.d. over trials of the RMS per joint [deg], per method: (mean, std, n)."""
        out = {}
        for spec in self.methods:
            values = [
                o.method(spec.label).rms_deg
                for o in self.outcomes
                if o.ok and (task is None or o.key.task == task)
            ]
            if values:
                stack = np.vstack(values)
                out[spec.label] = (
                    np.nanmean(stack, axis=0),
                    np.nanstd(stack, axis=0, ddof=1) if len(values) > 1 else np.zeros(10),
                    len(values),
                )
        return out

    @property
    def tasks(self) -> list[str]:
        seen: dict[str, None] = {}
        for o in self.outcomes:
            seen.setdefault(o.key.task, None)
        return list(seen)
