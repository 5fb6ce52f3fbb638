"""Each measured trial's phases and criteria: the input of the chapter-5 analysis on a data set.

For one loaded trial (:func:`phase_trial`): its phases from the motion
(:func:`rhubm_qp.ik.phases.segment`, the task's rule) and the seven criteria along its measured
angles (:func:`~rhubm_qp.evaluate.analysis.criterion_series`, the task's payload, the direction of
motion from the hand's finite differences), kept over the movement only (onset to offset), where
:func:`~rhubm_qp.evaluate.analysis.phase_dominance` time-normalises each phase.

:func:`collect_phase_trials` does this for every trial of a data-set folder, one participant
per worker process (the participant's calibration is made once per process).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rhubm_qp._plumbing.parallel import failure_message
from rhubm_qp.criteria import CRITERIA
from rhubm_qp.evaluate.analysis.series import criterion_series
from rhubm_qp.exceptions import RhubmError
from rhubm_qp.ik.phases import Segmentation, hand_kinematics, segment

Array = NDArray[np.float64]


@dataclass(frozen=True)
class PhaseTrial:
    """One trial's phases and criteria (module docstring), or the error that stopped it.

    Attributes:
        participant, task, number, side: Which trial.
        segmentation: Its phases (None if the trial failed).
        time: (N,) [s].
        speed: (N,) smoothed palm-centre speed [m/s] (what the rule read).
        height: (N,) palm-centre height above its start [m].
        criteria: Criterion -> values over the movement, frames ``onset .. offset`` (M,).
        payload: Mass in the hand for GL [kg].
        error: Why the trial could not be used, else None.
    """

    participant: str
    task: str
    number: int
    side: str = "R"
    segmentation: Segmentation | None = None
    time: Array = field(default_factory=lambda: np.zeros(0))
    speed: Array = field(default_factory=lambda: np.zeros(0))
    height: Array = field(default_factory=lambda: np.zeros(0))
    criteria: Mapping[str, Array] = field(default_factory=dict)
    payload: float = 0.0
    error: str | None = None

    @property
    def key(self) -> str:
        return f"{self.participant} {self.task} #{self.number} ({self.side})"

    @property
    def ok(self) -> bool:
        return self.error is None


def task_payload(task: str) -> float:
    """The payload [kg] of the shipped schedule of ``task`` (0 if there is none)."""
    from rhubm_qp.ik.phases import available_schedules, load_schedule

    return load_schedule(task).payload_kg if task in available_schedules() else 0.0


def phase_trial(
    trial: Any,
    *,
    rule: str | None = None,
    payload: float | None = None,
    criteria: Sequence[str] = tuple(CRITERIA),
) -> PhaseTrial:
    """Phases and criteria of one loaded trial (``.participant .task .number .model .q .hand
    .time``, e.g. from :mod:`rhubm_qp.datasets`).

    Args:
        rule: Segmentation rule (default: the trial's task).
        payload: Mass in the hand [kg] (default: :func:`task_payload`).
        criteria: The criteria to compute.

    Raises:
        ScheduleError: No rule for the task, or unusable times.
    """
    found = segment(rule or trial.task, trial.hand, trial.time)
    kin = hand_kinematics(trial.hand, trial.time)
    mass = task_payload(trial.task) if payload is None else float(payload)
    window = slice(found.onset, found.offset + 1)
    series = criterion_series(
        trial.model, np.asarray(trial.q)[window], criteria, payload=mass, rate=kin.rate
    )
    return PhaseTrial(
        participant=str(trial.participant),
        task=str(trial.task),
        number=int(trial.number),
        side=str(getattr(trial, "side", "R")),
        segmentation=found,
        time=np.asarray(trial.time, float),
        speed=kin.speed,
        height=kin.height,
        criteria={k: np.asarray(v) for k, v in series.values.items()},
        payload=mass,
    )


@dataclass(frozen=True)
class PhaseJob:
    """One participant's trials (a picklable unit of work)."""

    folder: str
    participant: str
    tasks: tuple[str, ...] | None
    side: str = "R"
    cache: str | None = None  # the measured-trial cache folder (rhubm_qp.datasets.trial_cache)


def run_phase_job(job: PhaseJob) -> list[PhaseTrial]:
    """:func:`phase_trial` of each trial of a job; a failure becomes that trial's ``error``."""
    from rhubm_qp.datasets import open_dataset

    dataset = open_dataset(job.folder)
    out = []
    for f in dataset.trial_files([job.participant], job.tasks, side=job.side):
        try:
            from rhubm_qp.datasets.trial_cache import load_trial

            trial = load_trial(dataset, f.participant, f.task, f.number, job.side, job.cache)
            out.append(phase_trial(trial))
        except Exception as exc:  # a bug must not stop the other trials either
            out.append(_failed(f, job.side, failure_message(exc)))
    return out


def _failed(f: Any, side: str, message: str) -> PhaseTrial:
    return PhaseTrial(f.participant, f.task, int(f.number), side, error=message)


def collect_phase_trials(
    folder: str | Path,
    *,
    participants: Iterable[str] | None = None,
    tasks: Iterable[str] | None = None,
    side: str = "R",
    jobs: int = 1,
    progress: bool | Callable[[int, int, Any], None] = False,
    cache: bool | str | Path | None = None,
) -> list[PhaseTrial]:
    """:func:`phase_trial` of every trial of a data-set folder, in the data set's trial order.

    ``cache``: the measured-trial cache (:mod:`rhubm_qp.datasets.trial_cache`; None the default
    folder, False none, or a folder): trials found there are not measured again, and those measured
    are kept there, so that a later pass (cross-validation's tracking) need not read the
    markers again.

    Raises:
        DatasetError: Unknown participants or tasks, or no trial matches.
        RhubmError: ``jobs`` not an integer >= 1.
    """
    from rhubm_qp._plumbing.parallel import run_in_parallel
    from rhubm_qp.datasets import open_dataset

    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise RhubmError(f"jobs: expected an integer >= 1, got {jobs!r}")
    dataset = open_dataset(folder)
    wanted = None if tasks is None else tuple(tasks)
    files = dataset.trial_files(
        None if participants is None else list(participants), wanted, side=side
    )
    if not files:
        raise RhubmError(f"no trial in {folder} matches participants={participants} tasks={tasks}")
    order = list(dict.fromkeys(f.participant for f in files))
    from rhubm_qp.datasets.trial_cache import resolve_cache

    keep = resolve_cache(cache)
    job_list = [PhaseJob(str(folder), p, wanted, side, keep) for p in order]
    return run_in_parallel(run_phase_job, job_list, len(files), jobs, None, progress, "phases")


__all__ = [
    "PhaseJob",
    "PhaseTrial",
    "collect_phase_trials",
    "phase_trial",
    "run_phase_job",
    "task_payload",
]
