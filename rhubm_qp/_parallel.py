"""Running picklable jobs in this process, in spawned worker processes, or on dask.

Shared by the evaluation (:mod:`rhubm_qp.evaluate.run`) and the analyses of a data set
(:mod:`rhubm_qp.analysis.trial_phases`): each job returns a list of results with a ``key``
(shown on the progress bar); the results come back in job order whatever the parallelism.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any


def run_in_parallel(
    worker: Callable[[Any], list[Any]],
    jobs_list: Sequence[Any],
    total: int,
    jobs: int,
    scheduler: str | Any | None,
    progress: bool | Callable[[int, int, Any], None],
    desc: str = "evaluate",
) -> list[Any]:
    """``worker(job)`` of every job (each returns a list of results with a ``key``), in this
    process, in ``jobs`` spawned worker processes, or on a dask scheduler; the results in job
    order, flattened. ``worker`` must be importable (picklable) for processes and dask."""
    bar = None
    if progress is True:
        from tqdm import tqdm

        bar = tqdm(total=total, unit="trial", desc=desc)
    done = 0

    def report(outcomes: list[Any]) -> None:
        nonlocal done
        for outcome in outcomes:
            done += 1
            if bar is not None:
                bar.set_postfix_str(str(outcome.key))
                bar.update(1)
            elif callable(progress):
                progress(done, total, outcome)

    results: list[list[Any] | None] = [None] * len(jobs_list)
    try:
        if scheduler is not None:
            from distributed import Client, as_completed

            client = scheduler if isinstance(scheduler, Client) else Client(scheduler)
            try:
                futures = client.map(worker, jobs_list, pure=False)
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
                fut_index = {pool.submit(worker, job): i for i, job in enumerate(jobs_list)}
                for fut in cf_completed(fut_index):
                    outcomes = fut.result()
                    results[fut_index[fut]] = outcomes
                    report(outcomes)
        else:
            for i, job in enumerate(jobs_list):
                outcomes = worker(job)
                results[i] = outcomes
                report(outcomes)
    finally:
        if bar is not None:
            bar.close()
    return [outcome for group in results if group is not None for outcome in group]
