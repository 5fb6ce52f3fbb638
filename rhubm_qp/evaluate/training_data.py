"""Measured trials of a data set as training data for a posture prior (``rhubm-qp fit``,
``rhubm-qp crossval --learn prior``).

One picklable job per participant and arm reads its trials (in this process, worker processes
or on dask, as the evaluation does) into :class:`~rhubm_qp.prior.TrainingTrial` s: the model,
the measured angles, the reliable frames (not flagged by the marker pipeline), the times, task,
side and number. A person's two arms are the same cross-validation group (their participant
id); a left arm is read mirrored into the right-arm model, as the data sets do. A trial that
cannot be read is reported, not trained on. With ``cache`` (the measured-trial cache,
:mod:`rhubm_qp.datasets.trial_cache`) a trial measured before with the same raw files, code and
options is read from there, and a trial measured here is kept there for the tracking pass.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from rhubm_qp._plumbing.parallel import failure_message
from rhubm_qp.exceptions import RhubmError


@dataclass(frozen=True)
class TrainingJob:
    """One participant's arm (a picklable unit of work)."""

    folder: str
    participant: str
    tasks: tuple[str, ...] | None
    side: str
    cache: str | None = None


@dataclass(frozen=True)
class LoadedTrial:
    """A trial read (``trial``) or the reason it could not be (``error``); ``key`` names it."""

    key: str
    trial: Any = None
    error: str | None = None


def run_training_job(job: TrainingJob) -> list[LoadedTrial]:
    """Read the job's trials as training trials; a failure becomes that trial's ``error``."""
    from rhubm_qp.datasets import open_dataset
    from rhubm_qp.datasets.trial_cache import load_trial
    from rhubm_qp.prior import TrainingTrial

    dataset = open_dataset(job.folder)
    out = []
    for f in dataset.trial_files([job.participant], job.tasks, side=job.side):
        key = f"{f.participant} {f.task} #{f.number} ({job.side})"
        try:
            trial = load_trial(dataset, f.participant, f.task, f.number, job.side, job.cache)
            out.append(
                LoadedTrial(
                    key,
                    TrainingTrial(
                        participant=str(trial.participant),
                        model=trial.model,
                        q=np.asarray(trial.q, float),
                        task=str(trial.task),
                        valid=~np.asarray(trial.flags, bool),
                        time=np.asarray(trial.time, float),
                        side=job.side,
                        number=int(trial.number),
                    ),
                )
            )
        except Exception as exc:  # a bug must not stop the other trials either
            out.append(LoadedTrial(key, error=failure_message(exc)))
    return out


def collect_training_trials(
    folder: str | Path,
    *,
    participants: Iterable[str] | None = None,
    tasks: Iterable[str] | None = None,
    sides: str | Iterable[str] | None = None,
    jobs: int = 1,
    scheduler: Any = None,
    progress: bool | Callable[[int, int, Any], None] = False,
    cache: bool | str | Path | None = None,
    workers: Any = None,
) -> tuple[list[Any], list[str]]:
    """``(training trials, messages of the trials that could not be read)`` of a data set.

    ``cache``: the measured-trial cache, as :func:`~rhubm_qp.evaluate.evaluate` reads it (None
    or True the default folder, False none, or a folder). ``workers``: a
    :class:`rhubm_qp._plumbing.parallel.Workers` to read on (e.g. the cross-validation's, which
    tracks on them after), instead of new ones from ``jobs``/``scheduler``.

    Raises:
        RhubmError: Bad sides or jobs; no trial matches.
    """
    from rhubm_qp._plumbing.parallel import run_in_parallel
    from rhubm_qp.datasets import open_dataset
    from rhubm_qp.datasets.trial_cache import resolve_cache
    from rhubm_qp.evaluate.specs import parse_sides as _sides

    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise RhubmError(f"jobs: expected an integer >= 1, got {jobs!r}")
    dataset = open_dataset(folder)
    # absolute paths: a dask worker runs elsewhere, in a folder of its own
    where = str(Path(folder).absolute())
    store = resolve_cache(cache)
    store = None if store is None else str(Path(store).absolute())
    chosen = _sides(sides, dataset.sides)
    wanted = None if tasks is None else tuple(tasks)
    people = None if participants is None else list(participants)
    job_list = []
    total = 0
    for side in chosen:
        files = dataset.trial_files(people, None if wanted is None else list(wanted), side=side)
        total += len(files)
        for person in dict.fromkeys(f.participant for f in files):
            job_list.append(TrainingJob(where, person, wanted, side, store))
    if not job_list:
        raise RhubmError(
            f"no trial in {folder} matches participants={participants} tasks={tasks} "
            f"sides={','.join(chosen)}"
        )
    loaded = run_in_parallel(
        run_training_job, job_list, total, jobs, scheduler, progress, "read", workers
    )
    trials = [item.trial for item in loaded if item.error is None]
    errors = [f"{item.key}: {item.error.splitlines()[0]}" for item in loaded if item.error]
    return trials, errors


__all__ = ["LoadedTrial", "TrainingJob", "collect_training_trials", "run_training_job"]
