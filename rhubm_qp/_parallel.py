"""Running picklable jobs in this process, in spawned worker processes, or on dask.

Shared by the evaluation (:mod:`rhubm_qp.evaluate.run`), the report's figures
(:mod:`rhubm_qp.report.render`), the measurement (:mod:`rhubm_qp.evaluate.measure`) and the
analyses of a data set (:mod:`rhubm_qp.analysis.trial_phases`): each job returns a list of
results with a ``key`` (shown on the progress bar); the results come back in job order whatever
the parallelism and whichever worker ran a job.

:class:`Workers` keeps its processes (or its dask client) between runs, so that an evaluation
and the report after it start the workers once; :func:`run_in_parallel` is one run on workers
of its own.
"""

from __future__ import annotations

import traceback
from collections.abc import Callable, Iterator, Sequence
from typing import Any

from rhubm_qp.exceptions import RhubmError

Progress = bool | Callable[[int, int, Any], None]


def failure_message(exc: BaseException) -> str:
    """How a job reports the failure of one of its trials, so that the others still run:
    ``Type: message`` for a project error (bad input, named by the error itself), and for
    anything else (a bug) the last frames of its traceback as well. Call it in the ``except``
    block."""
    text = f"{type(exc).__name__}: {exc}"
    if isinstance(exc, RhubmError):
        return text
    return f"{text}\n{traceback.format_exc(limit=4)}"


class Workers:
    """Where jobs run, kept between runs (a context manager; :meth:`close` ends the workers).

    Args:
        jobs: Worker processes on this machine (1: in this process).
        scheduler: A ``dask.distributed`` scheduler address (``"tcp://host:8786"``) or
            ``Client``; overrides ``jobs``. A client given is used, not closed.

    Raises:
        RhubmError: ``jobs`` not an integer >= 1.
    """

    def __init__(self, jobs: int = 1, scheduler: str | Any | None = None) -> None:
        if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
            raise RhubmError(f"jobs: expected an integer >= 1, got {jobs!r}")
        self.jobs = jobs
        self.scheduler = scheduler
        self._pool: Any = None
        self._client: Any = None
        self._own_client = False

    # ------------------------------------------------------------------ lifetime
    def __enter__(self) -> Workers:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        """End the worker processes (or close the dask client this object opened)."""
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None
        if self._client is not None and self._own_client:
            self._client.close()
        self._client = None

    @property
    def remote(self) -> bool:
        """True on dask: the workers may run on other machines (files they write stay there)."""
        return self.scheduler is not None

    @property
    def parallel(self) -> bool:
        """True when jobs run outside this process."""
        return self.scheduler is not None or self.jobs > 1

    # ------------------------------------------------------------------ running
    def run(
        self,
        worker: Callable[[Any], list[Any]],
        jobs_list: Sequence[Any],
        total: int | None = None,
        progress: Progress = False,
        desc: str = "evaluate",
        unit: str = "trial",
    ) -> list[Any]:
        """``worker(job)`` of every job, flattened in job order.

        Args:
            worker: An importable (picklable) function: job -> list of results with ``key``.
            jobs_list: The jobs.
            total: The number of results expected (for the progress bar; default the jobs).
            progress: True for a progress bar on stderr, or a callback
                ``(done, total, result)`` called as each result arrives.
            desc, unit: The progress bar's label and unit.
        """
        return self.start(worker, jobs_list).collect(total, progress, desc, unit)

    def start(self, worker: Callable[[Any], list[Any]], jobs_list: Sequence[Any]) -> Running:
        """Hand the jobs to the workers now (in this process: when collected), so that this
        process can do other work meanwhile; :meth:`Running.collect` gathers the results."""
        jobs_list = list(jobs_list)
        if self.scheduler is not None:
            futures = self._dask().map(worker, jobs_list, pure=False)
            return Running(jobs_list, _dask_completed(futures))
        if self.jobs > 1 and (len(jobs_list) > 1 or self._pool is not None):
            pool = self._processes()
            fut_index = {pool.submit(worker, job): i for i, job in enumerate(jobs_list)}
            return Running(jobs_list, _pool_completed(fut_index))
        return Running(jobs_list, ((i, worker(job)) for i, job in enumerate(jobs_list)))

    def _processes(self) -> Any:
        if self._pool is None:
            import multiprocessing as mp
            from concurrent.futures import ProcessPoolExecutor

            # spawn, not fork: MuJoCo and BLAS threads do not survive a fork reliably.
            self._pool = ProcessPoolExecutor(
                max_workers=self.jobs, mp_context=mp.get_context("spawn")
            )
        return self._pool

    def _dask(self) -> Any:
        if self._client is None:
            from distributed import Client

            if isinstance(self.scheduler, Client):
                self._client, self._own_client = self.scheduler, False
            else:
                try:
                    self._client = Client(self.scheduler)
                except Exception as exc:  # distributed raises OSError, ValueError, TimeoutError
                    raise RhubmError(
                        f"scheduler {self.scheduler!r}: cannot connect to a dask scheduler "
                        f"there ({type(exc).__name__}: {exc}); expected an address such as "
                        "tcp://host:8786"
                    ) from None
                self._own_client = True
        return self._client


class Running:
    """Jobs handed to workers (:meth:`Workers.start`); :meth:`collect` their results."""

    def __init__(self, jobs_list: Sequence[Any], completed: Iterator[tuple[int, list[Any]]]):
        self._n = len(jobs_list)
        self._completed = completed

    def collect(
        self,
        total: int | None = None,
        progress: Progress = False,
        desc: str = "evaluate",
        unit: str = "trial",
    ) -> list[Any]:
        """Every job's results, flattened in job order (arguments as :meth:`Workers.run`)."""
        total = self._n if total is None else total
        bar = None
        if progress is True and self._n:
            from tqdm import tqdm

            bar = tqdm(total=total, unit=unit, desc=desc)
        done = 0
        results: list[list[Any] | None] = [None] * self._n
        try:
            for index, outcomes in self._completed:
                results[index] = outcomes
                for outcome in outcomes:
                    done += 1
                    if bar is not None:
                        bar.set_postfix_str(str(outcome.key))
                        bar.update(1)
                    elif callable(progress):
                        progress(done, total, outcome)
        finally:
            if bar is not None:
                bar.close()
        return [outcome for group in results if group is not None for outcome in group]


def _pool_completed(fut_index: dict[Any, int]) -> Iterator[tuple[int, list[Any]]]:
    from concurrent.futures import as_completed

    for fut in as_completed(fut_index):
        yield fut_index[fut], fut.result()


def _dask_completed(futures: list[Any]) -> Iterator[tuple[int, list[Any]]]:
    from distributed import as_completed

    index = {f.key: i for i, f in enumerate(futures)}
    for future in as_completed(futures):
        yield index[future.key], future.result()


def run_in_parallel(
    worker: Callable[[Any], list[Any]],
    jobs_list: Sequence[Any],
    total: int,
    jobs: int,
    scheduler: str | Any | None,
    progress: Progress,
    desc: str = "evaluate",
    workers: Workers | None = None,
) -> list[Any]:
    """``worker(job)`` of every job (each returns a list of results with a ``key``), in this
    process, in ``jobs`` spawned worker processes, or on a dask scheduler; the results in job
    order, flattened. ``worker`` must be importable (picklable) for processes and dask.
    ``workers``: run there (their own ``jobs``/``scheduler``) instead of on new workers."""
    if workers is not None:
        return workers.run(worker, jobs_list, total, progress, desc)
    with Workers(jobs, scheduler) as own:
        return own.run(worker, jobs_list, total, progress, desc)


__all__ = ["Progress", "Running", "Workers", "run_in_parallel"]
