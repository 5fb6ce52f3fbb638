"""How human-like is each method's motion? RMS error per joint against measured angles.

For each trial: take the measured joint angles (from the marker pipeline), the hand trajectory
from their forward kinematics, start every method at the measured first frame, track, and
compute the RMS error per joint (eq. 6.21) against the measured angles::

    RMS_j = sqrt( mean_k (q_sim[k, j] - q_meas[k, j])^2 )

over the frames whose measured angles are reliable (``trial.flags`` False). Frames where the
tracker did not converge stay in the RMS (they are part of the method's output) and are
counted in ``frames.csv``.

Trials run in parallel in processes (``jobs``) or on a ``dask.distributed`` cluster
(``scheduler``). Each trial is computed by the same deterministic code whatever the
parallelism, and results are put back in the order of the trial list, so the tables are
identical bit for bit.
"""

from __future__ import annotations

import math
import time
import traceback
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rhubm_qp.exceptions import RhubmError

Array = NDArray[np.float64]

#: Methods compared by default (the dissertation's LN and WLN_CWM, and its QP twin).
DEFAULT_METHODS: tuple[str, ...] = ("ln", "wln_cwm", "qp_cwm")
KNOWN_METHODS: tuple[str, ...] = ("ln", "wln", "wln_cwm", "qp", "qp_wln", "qp_cwm")


@dataclass(frozen=True)
class MethodSpec:
    """A method to evaluate: a label for the tables, the method name and its options.

    ``MethodSpec.parse("qp_cwm:solver=osqp,A=2")`` gives label ``qp_cwm[solver=osqp,A=2]``.
    """

    label: str
    method: str
    options: tuple[tuple[str, Any], ...] = ()

    @classmethod
    def parse(cls, text: str) -> MethodSpec:
        name, _, opts = text.strip().partition(":")
        name = name.strip()
        if name not in KNOWN_METHODS:
            raise RhubmError(f"unknown method {name!r}; expected one of {list(KNOWN_METHODS)}")
        options: list[tuple[str, Any]] = []
        for item in filter(None, (o.strip() for o in opts.split(";" if ";" in opts else ","))):
            key, eq, value = item.partition("=")
            if not eq:
                raise RhubmError(f"method option {item!r} is not key=value (in {text!r})")
            options.append((key.strip(), _parse_value(value.strip())))
        label = name if not options else f"{name}[{','.join(f'{k}={v}' for k, v in options)}]"
        return cls(label, name, tuple(options))


def _parse_value(value: str) -> Any:
    for cast in (int, float):
        try:
            return cast(value)
        except ValueError:
            pass
    return {"true": True, "false": False}.get(value.lower(), value)


def parse_methods(methods: str | Sequence[str | MethodSpec] | None) -> list[MethodSpec]:
    """Method specs from ``"ln,wln_cwm,qp_cwm"``, a list of names/specs, or None (defaults).

    In a comma-separated string, options go after a colon and are separated by semicolons:
    ``"ln,qp_cwm:solver=osqp;A=2"``.
    """
    if methods is None:
        items: Sequence[str | MethodSpec] = DEFAULT_METHODS
    elif isinstance(methods, str):
        items = (
            [m for m in methods.split(",") if m.strip()] if ":" not in methods else _split(methods)
        )
    else:
        items = methods
    specs = [m if isinstance(m, MethodSpec) else MethodSpec.parse(m) for m in items]
    labels = [s.label for s in specs]
    if len(set(labels)) != len(labels):
        raise RhubmError(f"a method is listed twice: {labels}")
    if not specs:
        raise RhubmError("no method to evaluate")
    return specs


def _split(text: str) -> list[str]:
    # "ln,qp_cwm:solver=osqp;A=2,wln" -> commas separate methods, semicolons options
    return [part for part in text.split(",") if part.strip()]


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


def evaluate_trial(
    trial: Any,
    methods: Sequence[MethodSpec],
    *,
    tol_mm: float = 1.0,
    tol_deg: float = 1.0,
    schedule: Any = "auto",
    model: Any = None,
) -> TrialOutcome:
    """Track one loaded trial with each method and score it against the measured angles.

    Args:
        trial: A loaded trial (``.participant``, ``.task``, ``.number``, ``.model``, ``.q``,
            ``.hand``, ``.time``, ``.flags``, ``.fit``), e.g. from ``rhubm_qp.datasets``.
        methods: What to run.
        tol_mm, tol_deg: Tracking tolerances.
        schedule: A phase schedule, None, or ``"auto"`` (the shipped schedule of the trial's
            task when there is one).
        model: The model to track with (default ``trial.model``), e.g. with other limits.
    """
    from rhubm_qp.track import track

    key = TrialKey(trial.participant, trial.task, int(trial.number), getattr(trial, "side", "R"))
    if isinstance(schedule, str) and schedule == "auto":
        schedule = _schedule_for(trial.task)
    q_meas = np.asarray(trial.q, float)
    valid = ~np.asarray(trial.flags, bool)
    start = int(np.argmax(valid)) if valid.any() else 0
    outcomes = []
    n = q_meas.shape[0]
    for spec in methods:
        t0 = time.perf_counter()
        result = track(
            trial.model if model is None else model,
            trial.hand[start:],
            q_meas[start],
            method=spec.method,
            schedule=schedule,
            tol_mm=tol_mm,
            tol_deg=tol_deg,
            **dict(spec.options),
        )
        seconds = time.perf_counter() - t0
        q_sim = np.full_like(q_meas, np.nan)
        q_sim[start:] = result.q
        rms = np.rad2deg(rms_per_joint(q_sim[start:], q_meas[start:], valid[start:]))
        outcomes.append(
            MethodOutcome(
                label=spec.label,
                rms_deg=rms,
                q=q_sim,
                converged=_pad(result.converged, n, start, False, bool),
                flags=_pad(result.flags, n, start, True, bool),
                position_error=_pad(result.position_error, n, start, np.nan),
                angle_error=_pad(result.angle_error, n, start, np.nan),
                iterations=_pad(result.iterations, n, start, 0, int),
                weights=_pad(result.weights, n, start, np.nan),
                seconds=seconds,
                start_violations=tuple(getattr(result, "start_violations", ()) or ()),
            )
        )
    fit = trial.fit
    fit_summary = FitSummary(
        elbow_median_mm=_median(fit.elbow_error) * 1e3,
        wrist_median_mm=_median(fit.wrist_error) * 1e3,
        hand_angle_median_deg=float(np.rad2deg(_median(fit.hand_angle_error))),
        flagged_frames=int(np.count_nonzero(trial.flags)),
        frames=int(q_meas.shape[0]),
    )
    return TrialOutcome(
        key=key,
        time=np.asarray(trial.time, float),
        q_measured=q_meas,
        measured_flags=~valid,
        fit=fit_summary,
        methods=tuple(outcomes),
    )


def _median(values: Any) -> float:
    arr = np.asarray(values, float)
    return float(np.median(arr[np.isfinite(arr)])) if np.isfinite(arr).any() else math.nan


def _pad(values: Any, n: int, start: int, fill: Any, dtype: Any = float) -> Any:
    """Values of frames ``start..n-1`` placed in an (n, ...) array filled with ``fill``."""
    out = np.full((n, *np.shape(values)[1:]), fill, dtype=dtype)
    out[start:] = values
    return out


def _schedule_for(task: str) -> Any:
    from rhubm_qp.phases import available_schedules, load_schedule

    return load_schedule(task) if task in available_schedules() else None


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


def subject_ranges(model: Any, others: Sequence[Array], margin_rad: float) -> Any:
    """Table limits widened to what the person did in their other trials (leave-one-out).

    ``lower = min(table lower, observed min - margin)``, likewise the upper limit: the trials
    are activities, not range-of-motion trials, so they can only widen the table, never
    narrow it. Without other trials the table is returned unchanged.
    """
    from rhubm_qp.joint_ranges import JointRanges

    frames = [o for o in others if o.shape[0]]
    if not frames:
        return model.ranges
    seen = JointRanges.from_trials(frames, margin_rad)
    return JointRanges(
        np.minimum(model.lower, seen.lower), np.maximum(model.upper, seen.upper), "table+subject"
    )


#: Margin added outside a person's observed extremes for ``limits="subject"`` [deg].
SUBJECT_LIMIT_MARGIN_DEG = 5.0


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


@dataclass(frozen=True)
class Evaluation:
    """Outcomes of all trials, in the order of the trial list."""

    outcomes: tuple[TrialOutcome, ...]
    methods: tuple[MethodSpec, ...]
    joint_names: tuple[str, ...]
    seconds: float = math.nan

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
    from rhubm_qp.model import JOINT_NAMES

    return Evaluation(tuple(outcomes), specs, JOINT_NAMES, time.perf_counter() - t0)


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
