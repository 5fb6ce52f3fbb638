"""Running an evaluation over a data set: in this process, in worker processes, or on dask."""

from __future__ import annotations

import contextlib
import tempfile
import time
import warnings
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rhubm_qp._plumbing.parallel import failure_message
from rhubm_qp.body.validation import check_scheduler_address, check_tolerances
from rhubm_qp.evaluate.results import MIN_RELIABLE_SHARE, Evaluation, TrialKey, TrialOutcome
from rhubm_qp.evaluate.specs import MethodSpec, parse_methods, parse_sides
from rhubm_qp.evaluate.trial import SUBJECT_LIMIT_MARGIN_DEG, evaluate_trial, subject_ranges
from rhubm_qp.exceptions import MethodError, RhubmError, RhubmWarning

Array = NDArray[np.float64]


@dataclass(frozen=True)
class TrialJob:
    """A picklable unit of work for processes and dask workers: trials of one participant's arm.

    :func:`evaluate` gives each job one trial, so that the trials are scheduled one by one
    (the progress moves per trial, and the workers stay busy to the end), grouped by arm
    (:meth:`~rhubm_qp._plumbing.parallel.Workers.start`): a worker that ends a trial of an arm gets
    the arm's next one, and the data set view, cached per process, calibrates the arm there
    once. The results do not depend on the grouping or on which worker runs a trial.

    Attributes:
        folder: The data set folder.
        keys: The trials (all of one participant and side).
        methods: What to run.
        tol_mm, tol_deg, limits, schedules: As :func:`evaluate`.
        cache: A measured-trial cache folder (:mod:`rhubm_qp.datasets.trial_cache`), or None.
        others: With ``limits="subject"``: the reliable measured angles of the participant's
            other trials of that arm, by (task, number); None: read them here.
        fit_records: A folder of ``.mot`` files: its trials' ``fit.csv`` rows, read once by
            the process that made the jobs (``(participant, side, task, number)`` and the
            :class:`~rhubm_qp.datasets.measured.FrameRecord` or None), so that a worker does
            not read the whole file again; None: the worker reads it.
    """

    folder: str
    keys: tuple[TrialKey, ...]
    methods: tuple[MethodSpec, ...]
    tol_mm: float = 1.0
    tol_deg: float = 1.0
    limits: str = "table"
    schedules: str | None = None
    cache: str | None = None
    others: tuple[tuple[tuple[str, int], Array], ...] | None = None
    fit_records: tuple[tuple[tuple[str, str, str, int], Any], ...] | None = None


@dataclass(frozen=True)
class Observed:
    """The reliable measured angles of one trial (``q`` None: it could not be read)."""

    key: TrialKey
    q: Array | None


@dataclass(frozen=True)
class ObserveJob:
    """Read one trial (into the cache) and return its reliable measured angles."""

    folder: str
    key: TrialKey
    cache: str | None = None


def run_observe_job(job: ObserveJob) -> list[Observed]:
    """:class:`Observed` of the job's trial; a trial that cannot be read gives ``q = None``
    (it fails again, with its message, when it is evaluated)."""
    from rhubm_qp.datasets import open_dataset

    try:
        trial = _load(job.folder, job.key, job.cache, open_dataset(job.folder))
    except RhubmError:
        return [Observed(job.key, None)]
    return [Observed(job.key, np.asarray(trial.q)[~np.asarray(trial.flags, bool)])]


def run_job(job: TrialJob) -> list[TrialOutcome]:
    """Load and evaluate each trial of a job; any failure becomes that outcome's ``error``."""
    loaded: dict[tuple[str, int], Any] = {}
    observed: dict[tuple[str, int], Array] = {}
    if job.fit_records is not None:
        _give_fit_records(job)
    if job.limits == "subject":
        observed = dict(job.others) if job.others is not None else _observed_ranges(job, loaded)
    return [_run_one(job, key, observed, loaded) for key in job.keys]


def _give_fit_records(job: TrialJob) -> None:
    """Hand the job's ``fit.csv`` rows to this process's view of the folder (a folder that
    cannot be opened here is reported by its trials)."""
    from rhubm_qp.datasets import open_dataset

    try:
        dataset = open_dataset(job.folder)
    except RhubmError:
        return
    give = getattr(dataset, "give_frame_records", None)
    if give is not None:
        give(job.fit_records)


def _fit_records(
    folder: str, keys: Sequence[TrialKey], workers: Any
) -> dict[TrialKey, tuple[tuple[tuple[str, str, str, int], Any], ...]]:
    """For jobs that run on workers, each trial's ``fit.csv`` rows of a folder of ``.mot``
    files, read here once (:class:`TrialJob` ``fit_records``; every worker would read the
    whole file: 0.4 s each for the shipped one, while this process waits for them); empty
    for another layout, in this process, or a file that cannot be read (the trials report it)."""
    if not workers.parallel:
        return {}
    from rhubm_qp.datasets import open_dataset

    try:
        dataset = open_dataset(folder)
        records = getattr(dataset, "frame_records", None)
        if records is None:
            return {}
        idents = [(k.participant, k.side, k.task, int(k.number)) for k in keys]
        found = records(idents)
    except RhubmError:
        return {}
    return {key: ((ident, record),) for key, ident, record in zip(keys, idents, found, strict=True)}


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
        key = TrialKey(f.participant, f.task, f.number, side)
        try:
            trial = _load(job.folder, key, job.cache, dataset)
        except RhubmError:
            continue
        loaded[(f.task, f.number)] = trial
        out[(f.task, f.number)] = np.asarray(trial.q)[~np.asarray(trial.flags, bool)]
    return out


def _load(folder: str, key: TrialKey, cache: str | None, dataset: Any) -> Any:
    """The trial, from the measured-trial cache when it holds it
    (:mod:`rhubm_qp.datasets.trial_cache`)."""
    from rhubm_qp.datasets.trial_cache import load_trial

    return load_trial(dataset, key.participant, key.task, key.number, key.side, cache)


def _run_one(
    job: TrialJob,
    key: TrialKey,
    observed: dict[tuple[str, int], Array],
    loaded: dict[tuple[str, int], Any],
) -> TrialOutcome:
    """One trial's outcome; the project's warnings raised on the way become its notes (they
    reach the summary and, through the CLI, stderr, whichever process ran the trial)."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", RhubmWarning)
        outcome = _run_one_unwarned(job, key, observed, loaded)
    extra = [str(w.message) for w in caught if issubclass(w.category, RhubmWarning)]
    for w in caught:  # the others as they would have been shown
        if not issubclass(w.category, RhubmWarning):
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    fresh = [n for n in extra if not any(n.endswith(o) or o in n for o in outcome.notes)]
    return replace(outcome, notes=(*outcome.notes, *fresh)) if fresh else outcome


def _run_one_unwarned(
    job: TrialJob,
    key: TrialKey,
    observed: dict[tuple[str, int], Array],
    loaded: dict[tuple[str, int], Any],
) -> TrialOutcome:
    try:
        from rhubm_qp.body.model import UpperBodyModel
        from rhubm_qp.datasets import open_dataset

        trial = loaded.pop((key.task, key.number), None)
        if trial is None:
            trial = _load(job.folder, key, job.cache, open_dataset(job.folder))
        model = None
        if job.limits == "subject":
            others = [q for k, q in observed.items() if k != (key.task, key.number)]
            margin = np.deg2rad(SUBJECT_LIMIT_MARGIN_DEG)
            ranges = subject_ranges(trial.model, others, margin)
            model = UpperBodyModel(trial.subject, limits=ranges)
        return evaluate_trial(
            trial,
            job.methods,
            tol_mm=job.tol_mm,
            tol_deg=job.tol_deg,
            model=model,
            schedules=job.schedules,
        )
    except Exception as exc:  # a bug must not stop the other trials either
        return TrialOutcome(key=key, error=failure_message(exc))


def evaluate(
    folder: str | Path,
    methods: str | Sequence[str | MethodSpec] | None = None,
    *,
    participants: Iterable[str] | None = None,
    tasks: Iterable[str] | None = None,
    sides: str | Iterable[str] | None = None,
    jobs: int = 1,
    scheduler: str | Any | None = None,
    progress: bool | Callable[[int, int, TrialOutcome], None] = False,
    tol_mm: float = 1.0,
    tol_deg: float = 1.0,
    limits: str = "table",
    min_reliable: float = MIN_RELIABLE_SHARE,
    side: str | None = None,
    schedules: str | Path | None = None,
    cache: bool | str | Path | None = None,
    workers: Any = None,
    protocol: str | Iterable[str] | None = None,
    personalise: str | None = None,
    personal_dir: str | Path | None = None,
) -> Evaluation:
    """Evaluate methods on every trial of a data set folder.

    Args:
        folder: A UE-ADL-style folder (``ADLinfo.xlsx`` + one folder per participant) or a
            folder of ``.mot`` files with a ``subjects.csv`` (see :mod:`rhubm_qp.datasets`).
        methods: Names (``"ln,wln_cwm,qp_cwm"``), specs, or None for :data:`DEFAULT_METHODS`.
        participants, tasks: Filters (None: all).
        sides: Arms, ``"R,L"``, ``["L"]`` ...; None: every side present in the data. A left
            arm is measured mirrored, as a right arm (:mod:`rhubm_qp.datasets.ue_adl`), so the
            same right-arm model and methods run on it.
        jobs: Worker processes on this machine (1: in this process).
        scheduler: A ``dask.distributed`` scheduler address or ``Client``; overrides ``jobs``.
        progress: True for a progress bar, or a callback ``(done, total, outcome)``.
        tol_mm, tol_deg: Tracking tolerances.
        limits: ``"table"``: the model's limits (Table 3.8 defaults); ``"subject"``: those
            widened to the person's own extremes in their *other* trials plus
            :data:`SUBJECT_LIMIT_MARGIN_DEG` (:func:`subject_ranges`; the data sets hold no
            range-of-motion trials, and leaving the scored trial out keeps its own motion from
            shaping its limits).
        min_reliable: Least share of reliable measured frames for a trial to count in the
            means (:data:`~rhubm_qp.evaluate.results.MIN_RELIABLE_SHARE`); the others are
            still run, kept in ``rms.csv`` with ``included = 0`` and listed in the summary.
        side: One side (the former argument): the same as ``sides=[side]``.
        schedules: A folder of ``<task>.toml`` phase schedules used instead of the shipped
            ones (e.g. the learned schedules of ``rhubm-qp analyse dominance``); a method's
            own ``schedules`` option overrides it (:mod:`rhubm_qp.evaluate.schedules`).
        cache: Measured trials kept between runs (:mod:`rhubm_qp.datasets.trial_cache`): None or
            True the default folder (``$RHUBM_QP_CACHE``, else ``~/.cache/rhubm-qp/measured``),
            False none, or a folder. A trial is read from there only when its raw files, the
            pipeline's code and the options are those it was measured with.
        workers: A :class:`rhubm_qp._plumbing.parallel.Workers` to run on (kept for the
            report after); overrides ``jobs`` and ``scheduler``.
        protocol: What the methods are given (:mod:`rhubm_qp.evaluate.protocols`):
            ``"measured"`` (None: the calibrated model and the measured start), ``"cold"``
            (the model from the height and mass, the prior's start posture), ``"position-only"``
            (cold without the hand orientation), or several comma-separated: each method under
            each, as ``<label>@<protocol>`` (``measured`` keeps the plain label).
        personalise: ``"other-tasks"``: each method that reads a prior also runs as
            ``<label>+personal``, its prior adapted per trial to the same person and arm on
            their trials of the other tasks only (:mod:`rhubm_qp.evaluate.personal`); None: no.
        personal_dir: Where the personal prior files are written (None: a temporary folder
            for the run).

    Each trial is one job (:class:`TrialJob`): the progress moves per trial, and which worker
    runs which trial changes no number.

    Raises:
        RhubmError: Bad methods, tolerances (bounds of
            :func:`~rhubm_qp.body.validation.check_tolerances`), jobs, scheduler address, sides or
            share; no trial matches; the scheduler cannot be reached.
    """
    from rhubm_qp.datasets import open_dataset

    if limits not in ("table", "subject"):
        raise RhubmError(f"limits: expected 'table' or 'subject', got {limits!r}")

    from rhubm_qp.evaluate.protocols import with_protocols

    specs = tuple(with_protocols(parse_methods(methods), protocol))
    _check_run_arguments(specs, jobs, tol_mm, tol_deg, schedules)
    if scheduler is not None:
        check_scheduler_address(scheduler, RhubmError)
    if not (isinstance(min_reliable, int | float) and 0.0 <= min_reliable <= 1.0):
        raise RhubmError(f"min_reliable: expected a share in [0, 1], got {min_reliable!r}")
    dataset = open_dataset(folder)
    chosen = _sides(sides if sides is not None or side is None else [side], dataset.sides)
    files = [
        f
        for s in chosen
        for f in dataset.trial_files(
            participants=None if participants is None else list(participants),
            tasks=None if tasks is None else list(tasks),
            side=s,
        )
    ]
    keys = [TrialKey(t.participant, t.task, t.number, t.side) for t in files]
    if not keys:
        raise RhubmError(
            f"no trial in {folder} matches participants={participants} tasks={tasks} "
            f"sides={','.join(chosen)}"
        )
    t0 = time.perf_counter()
    outcomes, labels, notes = run_plan(
        str(folder),
        [(key, specs) for key in keys],
        specs,
        personalise=personalise,
        personal_dir=personal_dir,
        tol_mm=tol_mm,
        tol_deg=tol_deg,
        limits=limits,
        schedules=schedules,
        cache=cache,
        workers=workers,
        jobs=jobs,
        scheduler=scheduler,
        progress=progress,
    )
    from rhubm_qp.body.joints import JOINT_NAMES

    return Evaluation(
        tuple(outcomes),
        labels,
        JOINT_NAMES,
        time.perf_counter() - t0,
        tol_mm,
        tol_deg,
        limits,
        float(min_reliable),
        personal_notes=notes,
    )


def run_plan(
    folder: str,
    plan: Sequence[tuple[TrialKey, tuple[MethodSpec, ...]]],
    table_specs: tuple[MethodSpec, ...],
    *,
    personalise: str | None,
    personal_dir: str | Path | None,
    tol_mm: float,
    tol_deg: float,
    limits: str,
    schedules: str | Path | None,
    cache: bool | str | Path | None,
    workers: Any,
    jobs: int = 1,
    scheduler: str | Any | None = None,
    progress: bool | Callable[[int, int, TrialOutcome], None] = False,
) -> tuple[list[TrialOutcome], tuple[MethodSpec, ...], tuple[str, ...]]:
    """:func:`run_trials` of ``plan``, with ``personalise`` (``"other-tasks"``) each method that
    reads a prior also as ``<label>+personal`` (:mod:`rhubm_qp.evaluate.personal`; the personal
    prior files in ``personal_dir``, None: a temporary folder for the run), as
    :func:`evaluate` and :func:`~rhubm_qp.evaluate.crossval.crossval` run it: the outcomes,
    the specs of the tables (``table_specs``, with the personal ones) and the personal notes."""
    notes: tuple[str, ...] = ()
    with contextlib.ExitStack() as stack:
        if personalise is not None:
            from rhubm_qp.evaluate.personal import (
                check_personalise,
                personal_specs,
                personalised_plan,
            )

            check_personalise(personalise)
            table_specs = personal_specs(table_specs)
            if personal_dir is None:
                personal_dir = stack.enter_context(
                    tempfile.TemporaryDirectory(prefix="rhubm-personal-")
                )
            plan, notes = personalised_plan(
                folder, plan, personal_dir, cache, workers, jobs, scheduler, progress
            )
        outcomes = run_trials(
            folder,
            plan,
            tol_mm=tol_mm,
            tol_deg=tol_deg,
            limits=limits,
            schedules=schedules,
            cache=cache,
            workers=workers,
            jobs=jobs,
            scheduler=scheduler,
            progress=progress,
        )
    return outcomes, table_specs, notes


def run_trials(
    folder: str,
    plan: Sequence[tuple[TrialKey, tuple[MethodSpec, ...]]],
    *,
    tol_mm: float,
    tol_deg: float,
    limits: str,
    schedules: str | Path | None,
    cache: bool | str | Path | None,
    workers: Any,
    jobs: int = 1,
    scheduler: str | Any | None = None,
    progress: bool | Callable[[int, int, TrialOutcome], None] = False,
) -> list[TrialOutcome]:
    """Each trial of ``plan`` with its methods, one :class:`TrialJob` per trial, on
    ``workers`` (or on new ones from ``jobs``/``scheduler``); outcomes in plan order."""
    from rhubm_qp._plumbing.parallel import Workers
    from rhubm_qp.datasets.trial_cache import resolve_cache

    # absolute paths: a dask worker runs elsewhere, in a folder of its own; the reports name a
    # user's schedules folder as given (absolute -> given)
    folder = str(Path(folder).absolute())
    given = _given_folders(plan, schedules)
    plan = [(key, tuple(_absolute_paths(spec) for spec in specs)) for key, specs in plan]
    store = resolve_cache(cache)
    store = None if store is None else str(Path(store).absolute())
    folder_of_schedules = None if schedules is None else str(Path(schedules).absolute())
    with contextlib.ExitStack() as stack:
        if workers is None:
            workers = stack.enter_context(Workers(jobs, scheduler))
        others: dict[TrialKey, tuple[tuple[tuple[str, int], Array], ...]] = {}
        if limits == "subject":
            if store is None:  # every trial is read twice: keep them for this run only
                store = stack.enter_context(tempfile.TemporaryDirectory(prefix="rhubm-trials-"))
            others = _others(folder, [key for key, _ in plan], store, workers)
        fit_records = _fit_records(folder, [key for key, _ in plan], workers)
        job_list = [
            TrialJob(
                folder,
                (key,),
                specs,
                tol_mm,
                tol_deg,
                limits,
                folder_of_schedules,
                store,
                others.get(key),
                fit_records.get(key),
            )
            for key, specs in plan
        ]
        # a worker keeps an arm's calibration: the trials of one arm go to one worker
        arms = [(key.participant, key.side) for key, _ in plan]
        outcomes = workers.run(run_job, job_list, len(job_list), progress, groups=arms)
        return [_schedules_as_given(o, given) for o in outcomes]


def _given_folders(
    plan: Sequence[tuple[TrialKey, tuple[MethodSpec, ...]]], schedules: str | Path | None
) -> dict[str, str]:
    """The schedules folders of a plan as given, by their absolute path."""
    from rhubm_qp.evaluate.schedules import SCHEDULES_OPTION

    given = [] if schedules is None else [str(schedules)]
    for _, specs in plan:
        given += [
            str(v)
            for k, v in dict(x for s in specs for x in s.options).items()
            if k == SCHEDULES_OPTION and isinstance(v, str)
        ]
    out = {}
    for g in given:
        absolute = str(Path(g).expanduser().absolute())
        if absolute != g:
            out[absolute] = g
    return out


def _schedules_as_given(outcome: TrialOutcome, given: dict[str, str]) -> TrialOutcome:
    """``outcome`` with its methods' schedule files named by the folder as given."""
    from rhubm_qp.evaluate.schedules import as_given

    if not given or not outcome.ok:
        return outcome
    methods = tuple(replace(m, schedule=as_given(m.schedule, given)) for m in outcome.methods)
    return replace(outcome, methods=methods)


#: Method options that name a file or folder (a method's own schedules, a posture prior).
PATH_OPTIONS = frozenset({"schedules", "prior"})


def _absolute_paths(spec: MethodSpec) -> MethodSpec:
    """``spec`` with its relative path options (:data:`PATH_OPTIONS`) made absolute, so that a
    worker elsewhere (dask) reads the same file; the label is kept."""
    options = tuple(
        (k, str(Path(v).expanduser().absolute()))
        if k in PATH_OPTIONS and isinstance(v, str) and not Path(v).expanduser().is_absolute()
        else (k, v)
        for k, v in spec.options
    )
    return spec if options == spec.options else MethodSpec(spec.label, spec.method, options)


def _others(
    folder: str, keys: Sequence[TrialKey], cache: str, workers: Any
) -> dict[TrialKey, tuple[tuple[tuple[str, int], Array], ...]]:
    """For ``limits="subject"``: per trial, the reliable measured angles of the participant's
    other trials of that arm (every trial of the arm is read, once, into ``cache``)."""
    from rhubm_qp.datasets import open_dataset

    dataset = open_dataset(folder)
    arms = list(dict.fromkeys((k.participant, k.side) for k in keys))
    every = [
        TrialKey(f.participant, f.task, f.number, side)
        for participant, side in arms
        for f in dataset.trial_files([participant], side=side)
    ]
    jobs = [ObserveJob(folder, key, cache) for key in every]
    arms_of_jobs = [(job.key.participant, job.key.side) for job in jobs]
    seen = workers.run(run_observe_job, jobs, len(jobs), False, groups=arms_of_jobs)
    by_arm: dict[tuple[str, str], list[tuple[tuple[str, int], Array]]] = {}
    for item in seen:
        if item.q is not None:
            arm = by_arm.setdefault((item.key.participant, item.key.side), [])
            arm.append(((item.key.task, item.key.number), item.q))
    return {key: tuple(by_arm.get((key.participant, key.side), [])) for key in keys}


#: The sides' parser under its former name (measure, crossval, the training data use it).
_sides = parse_sides


def check_methods(
    specs: Sequence[MethodSpec],
    tol_mm: float = 1.0,
    tol_deg: float = 1.0,
    *,
    jobs: int = 1,
    schedules: str | Path | None = None,
) -> list[Any]:
    """Build each method once and check the tolerances (and ``jobs``, the ``schedules``
    folder), before any data is loaded (every CLI command that takes methods calls it first);
    returns the methods built.

    Raises:
        MethodError: An unknown method, or an unknown or invalid option.
        RhubmError: A tolerance out of its bounds, a bad ``jobs`` or schedules folder.
    """
    return _check_run_arguments(specs, jobs, tol_mm, tol_deg, schedules)


def _check_run_arguments(
    specs: Sequence[MethodSpec],
    jobs: int,
    tol_mm: float,
    tol_deg: float,
    schedules: str | Path | None = None,
) -> list[Any]:
    """Fail once, before any trial, on what would fail every trial; the methods built."""
    from rhubm_qp.evaluate.schedules import check_schedules_folder, method_options
    from rhubm_qp.ik import get_method

    if schedules is not None:
        check_schedules_folder(schedules)

    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise RhubmError(f"jobs: expected an integer >= 1, got {jobs!r}")
    check_tolerances(tol_mm, tol_deg, RhubmError)
    built = []
    for spec in specs:
        options, own = method_options(spec)
        if own is not None:
            try:
                check_schedules_folder(own)
            except RhubmError as exc:
                raise RhubmError(f"method {spec.label}: {exc}") from None
        try:
            built.append(get_method(spec.method, **options))
        except MethodError:
            raise  # it names the method, the option and what was expected
        except RhubmError as exc:
            raise MethodError(str(exc), method=spec.label) from None
        except TypeError as exc:  # a recipe that does not take what its signature says
            raise MethodError(str(exc), method=spec.label) from None
    return built
