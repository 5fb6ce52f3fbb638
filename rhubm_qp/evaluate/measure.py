"""Measure once: every trial of a data set as measured joint angles in a folder of ``.mot``
files (``rhubm-qp measure DATA --out MEASURED``).

The folder (:mod:`rhubm_qp.datasets.measured`) is a data set of its own: ``rhubm-qp evaluate
MEASURED`` reads it as :class:`~rhubm_qp.datasets.MotFolder` and gives the numbers of
``rhubm-qp evaluate DATA``, bit for bit (the angles, subjects, flags and fit residuals are
written exactly), at the cost of the IK only. The trials are measured one per job, in this
process, in worker processes or on dask (:mod:`rhubm_qp._plumbing.parallel`), through the
measured-trial cache (:mod:`rhubm_qp.datasets.trial_cache`).

The folder is written whole: into a temporary folder beside it, then moved into place, so that
a failed run leaves no half-written folder and a previous one is replaced only by a complete
one.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from rhubm_qp._plumbing.parallel import failure_message
from rhubm_qp.evaluate.results import TrialKey
from rhubm_qp.exceptions import RhubmError


@dataclass(frozen=True)
class MeasureJob:
    """Measure one trial (a picklable unit of work)."""

    folder: str
    key: TrialKey
    cache: str | None = None


@dataclass(frozen=True)
class MeasuredTrial:
    """One trial's measurement (:class:`~rhubm_qp.datasets.trial_cache.CachedTrial`), or why
    not."""

    key: TrialKey
    trial: Any = None
    error: str | None = None


@dataclass(frozen=True)
class Measurement:
    """What :func:`measure` wrote.

    Attributes:
        folder: The measured folder.
        trials: The trials written, in the data set's order.
        failed: The trials that could not be measured, with the reason.
        seconds: Wall time [s].
    """

    folder: Path
    trials: tuple[TrialKey, ...]
    failed: tuple[tuple[TrialKey, str], ...]
    seconds: float


def run_measure_job(job: MeasureJob) -> list[MeasuredTrial]:
    """The job's trial measured (or read from the cache); a failure becomes its ``error``."""
    from rhubm_qp.datasets import open_dataset
    from rhubm_qp.datasets.trial_cache import CachedTrial, load_trial

    key = job.key
    try:
        dataset = open_dataset(job.folder)
        trial = load_trial(dataset, key.participant, key.task, key.number, key.side, job.cache)
        cached = trial if isinstance(trial, CachedTrial) else CachedTrial.of(trial)
        return [MeasuredTrial(key, cached)]
    except Exception as exc:  # a bug must not stop the other trials either
        return [MeasuredTrial(key, error=failure_message(exc))]


def measure(
    folder: str | Path,
    out: str | Path,
    *,
    participants: Iterable[str] | None = None,
    tasks: Iterable[str] | None = None,
    sides: str | Iterable[str] | None = None,
    jobs: int = 1,
    scheduler: str | Any | None = None,
    progress: bool | Callable[[int, int, Any], None] = False,
    cache: bool | str | Path | None = None,
    overwrite: bool = False,
    workers: Any = None,
) -> Measurement:
    """Measure every trial of a data set and write the measured folder (module docstring).

    Args:
        folder: A raw data set (a UE-ADL-style folder).
        out: The measured folder to write; it must be new or empty, or a measured folder with
            ``overwrite``.
        participants, tasks, sides, jobs, scheduler, progress, cache, workers: As
            :func:`~rhubm_qp.evaluate.evaluate`.
        overwrite: Replace an existing measured folder ``out``.

    Raises:
        RhubmError: ``out`` is not empty (and not a measured folder with ``overwrite``), bad
            arguments, no trial matches, or no trial could be measured.
    """
    from rhubm_qp._plumbing.parallel import Workers
    from rhubm_qp.datasets import open_dataset
    from rhubm_qp.datasets.measured import MeasuredWriter
    from rhubm_qp.datasets.trial_cache import resolve_cache
    from rhubm_qp.evaluate.run import _sides

    out = Path(out)
    _check_out(out, overwrite)
    dataset = open_dataset(folder)
    if not hasattr(dataset, "measure_key"):
        raise RhubmError(f"{folder}: already joint angles (not raw markers): nothing to measure")
    chosen = _sides(sides, dataset.sides)
    keys = [
        TrialKey(f.participant, f.task, f.number, f.side)
        for s in chosen
        for f in dataset.trial_files(
            None if participants is None else list(participants),
            None if tasks is None else list(tasks),
            side=s,
        )
    ]
    if not keys:
        raise RhubmError(f"no trial in {folder} matches participants={participants} tasks={tasks}")
    store = resolve_cache(cache)
    store = None if store is None else str(Path(store).absolute())
    t0 = time.perf_counter()
    # absolute paths: a dask worker runs elsewhere, in a folder of its own
    jobs_list = [MeasureJob(str(Path(folder).absolute()), key, store) for key in keys]
    with Workers(jobs, scheduler) if workers is None else contextlib.nullcontext(workers) as pool:
        arms = [(key.participant, key.side) for key in keys]  # an arm's trials on one worker
        results = pool.run(
            run_measure_job, jobs_list, len(jobs_list), progress, "measure", groups=arms
        )
    done = [r for r in results if r.error is None]
    failed = tuple((r.key, r.error or "") for r in results if r.error is not None)
    if not done:
        raise RhubmError(
            f"no trial of {folder} could be measured; the first: {failed[0][0]}: "
            + failed[0][1].splitlines()[0]
        )
    root = Path(dataset.folder).resolve()
    out.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=out.parent))
    umask = os.umask(0)  # mkdtemp's mode is 0700: the folder gets the mode mkdir would give
    os.umask(umask)
    staging.chmod(0o777 & ~umask)
    try:
        writer = MeasuredWriter(staging)
        for r in done:
            path = getattr(r.trial, "path", None)
            source = _relative(Path(path), root) if path is not None else ""
            writer.add(r.trial, source=source)
        writer.close()
        _move_into_place(staging, out)
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    return Measurement(out, tuple(r.key for r in done), failed, time.perf_counter() - t0)


def _relative(path: Path, root: Path) -> str:
    try:
        return path.resolve().relative_to(root).as_posix()
    except ValueError:
        return path.name


def _check_out(out: Path, overwrite: bool) -> None:
    """Before any work: ``out`` is a new, empty or measured folder whose place can be written
    (creates nothing)."""
    from rhubm_qp.body.validation import check_can_create

    if out.exists() and not out.is_dir():
        raise RhubmError(f"--out {out}: a file, not a folder")
    check_can_create(out)
    if out.is_dir() and any(out.iterdir()):
        if not (out / "trials.csv").is_file():
            raise RhubmError(
                f"--out {out}: not empty and not a measured folder; choose a new or empty folder"
            )
        if not overwrite:
            raise RhubmError(
                f"--out {out}: a measured folder is already there; --overwrite replaces it"
            )


def _move_into_place(staging: Path, out: Path) -> None:
    """``staging`` becomes ``out``; a previous ``out`` is removed only once it is replaced."""
    old = None
    if out.exists():
        old = out.with_name(f".{out.name}.old-{time.time_ns()}")
        out.rename(old)
    try:
        staging.rename(out)
    except OSError:
        if old is not None:
            old.rename(out)
        raise
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


__all__ = ["MeasureJob", "MeasuredTrial", "Measurement", "measure", "run_measure_job"]
