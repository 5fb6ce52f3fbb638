"""Running an evaluation over a data set: in this process, in worker processes, or on dask."""

from __future__ import annotations

import time
import traceback
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rhubm_qp.evaluate.results import Evaluation, TrialKey, TrialOutcome
from rhubm_qp.evaluate.specs import MethodSpec, parse_methods
from rhubm_qp.evaluate.trial import SUBJECT_LIMIT_MARGIN_DEG, evaluate_trial, subject_ranges
from rhubm_qp.exceptions import MethodError, RhubmError

Array = NDArray[np.float64]


@dataclass(frozen=True)
class TrialJob:
    """A picklable unit of work for processes and dask workers: one participant's trials.

    Grouping by participant lets a worker calibrate each participant once (the data set view
    is cached per process); the results do not depend on the grouping.
    """

    folder: str
    keys: tuple[TrialKey, ...]
    methods: tuple[MethodSpec, ...]
    tol_mm: float = 1.0
    tol_deg: float = 1.0
    limits: str = "table"


def run_job(job: TrialJob) -> list[TrialOutcome]:
    """Load and evaluate each trial of a job; any failure becomes that outcome's ``error``."""
    loaded: dict[tuple[str, int], Any] = {}
    observed = _observed_ranges(job, loaded) if job.limits == "subject" else {}
    return [_run_one(job, key, observed, loaded) for key in job.keys]


def _observed_ranges(job: TrialJob, loaded: dict[tuple[str, int], Any]) -> dict[Any, Array]:
    """Measured q (reliable frames) of every trial of the job's participant, by (task, n);
    the trials loaded on the way are kept in ``loaded``."""
    from rhubm_qp.datasets import open_dataset

    out: dict[tuple[str, int], Array] = {}
    try:
        dataset = open_dataset(job.folder)
        participant, side = job.keys[0].participant, job.keys[0].side
        files = dataset.trial_files([participant], side=side)
    except RhubmError:
        return out  # the trials themselves will report the problem
    for f in files:
        try:
            trial = dataset.load(f.participant, f.task, f.number, side=side)
        except RhubmError:
            continue
        loaded[(f.task, f.number)] = trial
        out[(f.task, f.number)] = np.asarray(trial.q)[~np.asarray(trial.flags, bool)]
    return out


def _run_one(
    job: TrialJob,
    key: TrialKey,
    observed: dict[tuple[str, int], Array],
    loaded: dict[tuple[str, int], Any],
) -> TrialOutcome:
    try:
        from rhubm_qp.datasets import open_dataset
        from rhubm_qp.model import UpperBodyModel

        trial = loaded.pop((key.task, key.number), None)
        if trial is None:
            dataset = open_dataset(job.folder)
            trial = dataset.load(key.participant, key.task, key.number, side=key.side)
        model = None
        if job.limits == "subject":
            others = [q for k, q in observed.items() if k != (key.task, key.number)]
            margin = np.deg2rad(SUBJECT_LIMIT_MARGIN_DEG)
            ranges = subject_ranges(trial.model, others, margin)
            model = UpperBodyModel(trial.subject, limits=ranges)
        return evaluate_trial(
            trial, job.methods, tol_mm=job.tol_mm, tol_deg=job.tol_deg, model=model
        )
    except RhubmError as exc:
        return TrialOutcome(key=key, error=f"{type(exc).__name__}: {exc}")
    except Exception as exc:  # a bug must not stop the other trials; keep its traceback
        tb = traceback.format_exc(limit=4)
        return TrialOutcome(key=key, error=f"{type(exc).__name__}: {exc}\n{tb}")


def evaluate(
    folder: str | Path,
    methods: str | Sequence[str | MethodSpec] | None = None,
    *,
    participants: Iterable[str] | None = None,
    tasks: Iterable[str] | None = None,
    side: str = "R",
    jobs: int = 1,
    scheduler: str | Any | None = None,
    progress: bool | Callable[[int, int, TrialOutcome], None] = False,
    tol_mm: float = 1.0,
    tol_deg: float = 1.0,
    limits: str = "table",
) -> Evaluation:
    """Evaluate methods on every trial of a data set folder.

    Args:
        folder: A UE-ADL-style folder (``ADLinfo.xlsx`` + one folder per participant) or a
            folder of ``.mot`` files with a ``subjects.csv`` (see :mod:`rhubm_qp.datasets`).
        methods: Names (``"ln,wln_cwm,qp_cwm"``), specs, or None for :data:`DEFAULT_METHODS`.
        participants, tasks: Filters (None: all).
        side: ``"R"`` (the model is a right arm).
        jobs: Worker processes on this machine (1: in this process).
        scheduler: A ``dask.distributed`` scheduler address or ``Client``; overrides ``jobs``.
        progress: True for a progress bar, or a callback ``(done, total, outcome)``.
        tol_mm, tol_deg: Tracking tolerances.
        limits: ``"table"``: the model's limits (Table 3.8 defaults); ``"subject"``: those
            widened to the person's own extremes in their *other* trials plus
            :data:`SUBJECT_LIMIT_MARGIN_DEG` (:func:`subject_ranges`; the data sets hold no
            range-of-motion trials, and leaving the scored trial out keeps its own motion from
            shaping its limits).
    """
    from rhubm_qp.datasets import open_dataset

    if limits not in ("table", "subject"):
        raise RhubmError(f"limits: expected 'table' or 'subject', got {limits!r}")

    specs = tuple(parse_methods(methods))
    _check_run_arguments(specs, jobs, tol_mm, tol_deg)
    dataset = open_dataset(folder)
    files = dataset.trial_files(
        participants=None if participants is None else list(participants),
        tasks=None if tasks is None else list(tasks),
        side=side,
    )
    keys = [TrialKey(t.participant, t.task, t.number, t.side) for t in files]
    if not keys:
        raise RhubmError(
            f"no trial in {folder} matches participants={participants} tasks={tasks} side={side}"
        )
    groups: dict[str, list[TrialKey]] = {}
    for key in keys:
        groups.setdefault(key.participant, []).append(key)
    job_list = [
        TrialJob(str(folder), tuple(g), specs, tol_mm, tol_deg, limits) for g in groups.values()
    ]
    t0 = time.perf_counter()
    outcomes = _run(job_list, len(keys), jobs, scheduler, progress)
    from rhubm_qp.joints import JOINT_NAMES

    return Evaluation(
        tuple(outcomes), specs, JOINT_NAMES, time.perf_counter() - t0, tol_mm, tol_deg, limits
    )


def _check_run_arguments(
    specs: Sequence[MethodSpec], jobs: int, tol_mm: float, tol_deg: float
) -> None:
    """Fail once, before any trial, on what would fail every trial."""
    import math

    from rhubm_qp.ik import get_method

    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise RhubmError(f"jobs: expected an integer >= 1, got {jobs!r}")
    for name, tol in (("tol_mm", tol_mm), ("tol_deg", tol_deg)):
        if not (isinstance(tol, int | float) and math.isfinite(tol) and tol > 0):
            raise RhubmError(f"{name}: expected a positive number, got {tol!r}")
    for spec in specs:
        try:
            get_method(spec.method, **dict(spec.options))
        except MethodError:
            raise  # it names the method, the option and what was expected
        except RhubmError as exc:
            raise MethodError(str(exc), method=spec.label) from None
        except TypeError as exc:  # a recipe that does not take what its signature says
            raise MethodError(str(exc), method=spec.label) from None


def _run(
    jobs_list: list[TrialJob],
    total: int,
    jobs: int,
    scheduler: str | Any | None,
    progress: bool | Callable[[int, int, TrialOutcome], None],
) -> list[TrialOutcome]:
    bar = None
    if progress is True:
        from tqdm import tqdm

        bar = tqdm(total=total, unit="trial", desc="evaluate")
    done = 0

    def report(outcomes: list[TrialOutcome]) -> None:
        nonlocal done
        for outcome in outcomes:
            done += 1
            if bar is not None:
                bar.set_postfix_str(str(outcome.key))
                bar.update(1)
            elif callable(progress):
                progress(done, total, outcome)

    results: list[list[TrialOutcome] | None] = [None] * len(jobs_list)
    try:
        if scheduler is not None:
            from distributed import Client, as_completed

            client = scheduler if isinstance(scheduler, Client) else Client(scheduler)
            try:
                futures = client.map(run_job, jobs_list, pure=False)
                index = {f.key: i for i, f in enumerate(futures)}
                for future in as_completed(futures):
                    outcomes = future.result()
                    results[index[future.key]] = outcomes
                    report(outcomes)
            finally:
                if client is not scheduler:
                    client.close()
        elif jobs > 1 and len(jobs_list) > 1:
            import multiprocessing as mp
            from concurrent.futures import ProcessPoolExecutor
            from concurrent.futures import as_completed as cf_completed

            # spawn, not fork: MuJoCo and BLAS threads do not survive a fork reliably.
            ctx = mp.get_context("spawn")
            workers = min(jobs, len(jobs_list))
            with ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as pool:
                fut_index = {pool.submit(run_job, job): i for i, job in enumerate(jobs_list)}
                for fut in cf_completed(fut_index):
                    outcomes = fut.result()
                    results[fut_index[fut]] = outcomes
                    report(outcomes)
        else:
            for i, job in enumerate(jobs_list):
                outcomes = run_job(job)
                results[i] = outcomes
                report(outcomes)
    finally:
        if bar is not None:
            bar.close()
    return [outcome for group in results if group is not None for outcome in group]
