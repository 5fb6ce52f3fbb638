"""Chapter 4 on many measured postures: is the measured arm at an extremum of a criterion along
its own self-motion?

For a measured frame the hand pose is held and the arm swivels through its null space to
either side (:func:`~rhubm_qp.evaluate.analysis.null_space_configurations`, ``count`` configurations
``spacing`` apart each way); the seven criteria are evaluated along that path with the frame's
own direction of motion and the task's payload. The measured posture N *sits at a local
maximum* of a criterion when it is larger there than at both neighbouring configurations (a
local minimum likewise), and its *percentile* is its rank among the configurations of the path
(0: the lowest, 1: the highest).

A smooth criterion sampled along a path has a local extremum at a given sample only by chance
(or because the path's end is near a limit); the baseline is the same test at the *other*
interior configurations of the same paths (postures a person could have taken with the same
hand pose, which nobody measured). If people chose their arm posture to optimise a criterion
(the dissertation's chapter-4 reading of Tables 4.1-4.4), N would be a local maximum (or
minimum) of it far more often than that baseline, and its percentile would crowd 1 (or 0).

:func:`survey_trial` samples the frames of one trial's movement (onset to offset, its phases
from the motion); :func:`summarise` pools them.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rhubm_qp.criteria import CRITERIA, CriterionContext
from rhubm_qp.evaluate.analysis.null_space import null_space_configurations
from rhubm_qp.evaluate.analysis.series import criterion_series
from rhubm_qp.evaluate.analysis.trial_phases import task_payload
from rhubm_qp.exceptions import RhubmError
from rhubm_qp.ik.phases import segment

Array = NDArray[np.float64]


@dataclass(frozen=True)
class FramePath:
    """The criteria along the self-motion of one measured frame.

    Attributes:
        participant, task, number: The trial.
        frame: The frame (0-based, of the trial).
        distance: Signed joint-space path length from N [rad], (K,) (N at 0).
        values: Criterion -> value at each configuration, (K,).
        messages: Why a branch ended early (a joint limit), if it did.
    """

    participant: str
    task: str
    number: int
    frame: int
    distance: Array
    values: dict[str, Array]
    messages: tuple[str, ...] = ()

    @property
    def n_index(self) -> int:
        return int(np.argmin(np.abs(self.distance)))

    def local(self, name: str, i: int) -> int:
        """+1: a local maximum at configuration ``i``, -1: a local minimum, 0: neither or no
        neighbour on one side."""
        f = self.values[name]
        if i <= 0 or i >= f.size - 1:
            return 0
        if f[i] > f[i - 1] and f[i] > f[i + 1]:
            return 1
        if f[i] < f[i - 1] and f[i] < f[i + 1]:
            return -1
        return 0

    def percentile(self, name: str) -> float:
        """Rank of N among the configurations, 0 (lowest) .. 1 (highest)."""
        f = self.values[name]
        if f.size < 2:
            return float("nan")
        below = np.sum(f < f[self.n_index])
        return float(below / (f.size - 1))


@dataclass(frozen=True)
class SurveyJob:
    """One participant's trials (a picklable unit of work)."""

    folder: str
    participant: str
    tasks: tuple[str, ...] | None
    samples: int = 10
    spacing: float = 0.05
    count: int = 8
    side: str = "R"


@dataclass(frozen=True)
class SurveyResult:
    """A job's frame paths (``key`` for the progress bar) or its error."""

    key: str
    paths: tuple[FramePath, ...] = ()
    error: str | None = None


def survey_trial(
    trial: Any,
    *,
    samples: int = 10,
    spacing: float = 0.05,
    count: int = 8,
    criteria: Sequence[str] = tuple(CRITERIA),
) -> list[FramePath]:
    """``samples`` frames evenly over the trial's movement (reliable frames only), each with
    the criteria along ``count`` configurations each side, ``spacing`` [rad] apart."""
    found = segment(trial.task, trial.hand, trial.time)
    payload = task_payload(trial.task)
    rate = 1.0 / float(np.median(np.diff(trial.time)))
    series = criterion_series(trial.model, trial.q, (), payload=payload, rate=rate)
    flags = np.asarray(trial.flags, bool)
    frames = np.unique(np.linspace(found.onset, found.offset, int(samples)).round().astype(int))
    out = []
    for k in frames:
        if flags[k]:
            continue
        direction = np.hstack([series.linear_velocity[k], series.angular_velocity[k]])
        context = CriterionContext(direction=direction, payload=payload)
        try:
            configs = null_space_configurations(
                trial.model,
                trial.q[k],
                context,
                before=count,
                after=count,
                spacing=spacing,
                substep=min(0.025, spacing),
                criteria=criteria,
            )
        except RhubmError:  # e.g. a straight elbow: no swivel there
            continue
        out.append(
            FramePath(
                str(trial.participant),
                str(trial.task),
                int(trial.number),
                int(k),
                configs.distance,
                {n: np.asarray(v) for n, v in configs.criteria.items()},
                configs.messages,
            )
        )
    return out


def run_survey_job(job: SurveyJob) -> list[SurveyResult]:
    """:func:`survey_trial` of each trial of a job; a failure becomes that trial's error."""
    from rhubm_qp.datasets import open_dataset

    dataset = open_dataset(job.folder)
    out = []
    for f in dataset.trial_files([job.participant], job.tasks, side=job.side):
        key = f"{f.participant} {f.task} #{f.number}"
        try:
            trial = dataset.load(f.participant, f.task, f.number, side=job.side)
            paths = survey_trial(trial, samples=job.samples, spacing=job.spacing, count=job.count)
            out.append(SurveyResult(key, tuple(paths)))
        except RhubmError as exc:
            out.append(SurveyResult(key, error=f"{type(exc).__name__}: {exc}"))
    return out


@dataclass(frozen=True)
class CriterionExtrema:
    """Pooled over frames: how often N is a local maximum / minimum of a criterion, and how
    often the other interior configurations of the same paths are (the baseline).

    Attributes:
        name: Criterion.
        frames: Frames with a neighbour on both sides of N.
        at_max, at_min: Fraction of those frames where N is a local maximum / minimum.
        baseline_max, baseline_min: The same fractions over the other interior configurations.
        mean_percentile: Mean rank of N among its path's configurations (0..1; 0.5 by chance).
        percentiles: The per-frame ranks.
    """

    name: str
    frames: int
    at_max: float
    at_min: float
    baseline_max: float
    baseline_min: float
    mean_percentile: float
    percentiles: Array = field(repr=False, default_factory=lambda: np.zeros(0))


def summarise(
    paths: Iterable[FramePath], criteria: Sequence[str] = tuple(CRITERIA)
) -> list[CriterionExtrema]:
    """Pool frame paths per criterion (module docstring)."""
    usable = [p for p in paths if 0 < p.n_index < p.distance.size - 1]
    out = []
    for name in criteria:
        at = np.array([p.local(name, p.n_index) for p in usable])
        others = np.array(
            [
                p.local(name, i)
                for p in usable
                for i in range(1, p.distance.size - 1)
                if i != p.n_index
            ]
        )
        pct = np.array([p.percentile(name) for p in usable])
        out.append(
            CriterionExtrema(
                name,
                len(usable),
                float(np.mean(at == 1)) if at.size else float("nan"),
                float(np.mean(at == -1)) if at.size else float("nan"),
                float(np.mean(others == 1)) if others.size else float("nan"),
                float(np.mean(others == -1)) if others.size else float("nan"),
                float(np.nanmean(pct)) if pct.size else float("nan"),
                pct,
            )
        )
    return out


__all__ = [
    "CriterionExtrema",
    "FramePath",
    "SurveyJob",
    "SurveyResult",
    "run_survey_job",
    "summarise",
    "survey_trial",
]
