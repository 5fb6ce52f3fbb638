"""Running picklable jobs in this process, in worker processes, or on dask.

Shared by the evaluation (:mod:`rhubm_qp.evaluate.run`), the report's figures
(:mod:`rhubm_qp.evaluate.report.render`), the measurement (:mod:`rhubm_qp.evaluate.measure`) and the
analyses of a data set (:mod:`rhubm_qp.evaluate.analysis.trial_phases`): each job returns a list of
results with a ``key`` (shown on the progress bar); the results come back in job order whatever
the parallelism and whichever worker ran a job.

:class:`Workers` keeps its processes (or its dask client) between runs, so that an evaluation
and the report after it start the workers once; :func:`run_in_parallel` is one run on workers
of its own. How the worker processes start (a fork server on Linux, else spawn): see
:func:`_start_context`.
"""

from __future__ import annotations

import traceback
from collections.abc import Callable, Hashable, Iterator, Sequence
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
        self.close(wait=exc[0] is None)  # leaving on an error: do not wait for the workers

    def close(self, wait: bool = True) -> None:
        """End the worker processes (or close the dask client this object opened); ``wait``
        for the jobs running to end (the jobs not started are cancelled either way). Without
        ``wait`` (leaving on an error, Ctrl-C or SIGTERM) the worker processes are terminated
        and reaped, so that none keeps running a job nobody will collect."""
        if self._pool is not None:
            self._pool.shutdown(wait=wait, cancel_futures=True)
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

    def warm(self, modules: Sequence[str] = (), measured: bool = True) -> Workers:
        """Begin starting the worker processes now, with :data:`PRELOAD` and ``modules``
        (names) imported there, so that it overlaps what this process does before the first
        jobs (its own imports, the checks of the input): under ``forkserver`` the fork server
        starts importing them (the workers are forked from it at the first job); under
        ``spawn`` the workers start and import them. Nothing on dask or with ``jobs=1``.

        ``measured``: False when the jobs read no measured-trial cache (a folder of ``.mot``
        files): the fork server then does not pin the measurement code's fingerprint
        (:data:`_PIN`, about 0.17 s before its first worker). A server started so serves this
        process's later pools too; a worker of it that does read the cache computes the
        fingerprint itself, of the source files as they are then."""
        if self.scheduler is not None or self.jobs == 1 or self._pool is not None:
            return self
        context = _start_context(modules, pin=measured)  # a fork server starts, and imports
        if context.get_start_method() == "forkserver":
            return self
        pool = self._processes()
        for _ in range(self.jobs):  # one each: a job goes to an idle worker, or a new one
            pool.submit(import_modules, (*PRELOAD, *modules))
        return self

    # ------------------------------------------------------------------ running
    def run(
        self,
        worker: Callable[[Any], list[Any]],
        jobs_list: Sequence[Any],
        total: int | None = None,
        progress: Progress = False,
        desc: str = "evaluate",
        unit: str = "trial",
        groups: Sequence[Hashable] | None = None,
    ) -> list[Any]:
        """``worker(job)`` of every job, flattened in job order.

        Args:
            worker: An importable (picklable) function: job -> list of results with ``key``.
            jobs_list: The jobs.
            total: The number of results expected (for the progress bar; default the jobs).
            progress: True for a progress bar on stderr, or a callback
                ``(done, total, result)`` called as each result arrives.
            desc, unit: The progress bar's label and unit.
            groups: One key per job: jobs of a group share work that a worker keeps between
                jobs (a participant's calibration); see :meth:`start`.
        """
        return self.start(worker, jobs_list, groups).collect(total, progress, desc, unit)

    def start(
        self,
        worker: Callable[[Any], list[Any]],
        jobs_list: Sequence[Any],
        groups: Sequence[Hashable] | None = None,
    ) -> Running:
        """Hand the jobs to the workers now (in this process: when collected), so that this
        process can do other work meanwhile; :meth:`Running.collect` gathers the results.

        With ``groups`` (one hashable key per job) and worker processes, the jobs go out one
        per free worker, and a worker that finishes a job of a group gets the group's next job
        (:func:`_grouped_completed`): each group stays on one worker, as long as another
        worker has an unstarted group to take, and the last groups are shared so that no
        worker idles at the end. Without ``groups`` (or on dask, which places jobs itself) all
        jobs are handed over at once. The results, and their order, are the same either way.

        Raises:
            RhubmError: ``groups`` not one key per job.
        """
        jobs_list = list(jobs_list)
        if groups is not None and len(groups) != len(jobs_list):
            raise RhubmError(f"groups: expected {len(jobs_list)} keys, got {len(groups)}")
        if self.scheduler is not None:
            futures = self._dask().map(worker, jobs_list, pure=False)
            return Running(jobs_list, _dask_completed(futures))
        if self.jobs > 1 and (len(jobs_list) > 1 or self._pool is not None):
            pool = self._processes()
            if groups is not None:
                completed = _grouped_completed(pool, self.jobs, worker, jobs_list, groups)
                return Running(jobs_list, completed)
            fut_index = {pool.submit(worker, job): i for i, job in enumerate(jobs_list)}
            return Running(jobs_list, _pool_completed(fut_index))
        return Running(jobs_list, ((i, worker(job)) for i, job in enumerate(jobs_list)))

    def _processes(self) -> Any:
        if self._pool is None:
            import os
            from concurrent.futures import ProcessPoolExecutor

            executor = ProcessPoolExecutor(
                max_workers=self.jobs,
                mp_context=_start_context(),
                initializer=watch_submitter,
                initargs=(os.getpid(),),
            )
            self._pool = _Pool(executor)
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


#: The environment variable choosing how worker processes start: ``forkserver`` (the default
#: where the platform has it) or ``spawn``.
START_METHOD_ENV = "RHUBM_QP_START_METHOD"

#: What the fork server imports once, before it forks the workers: the modules every job of
#: the package's evaluation runs (the IK, the data sets), so that each worker starts with them
#: imported instead of importing them again (about 0.5 s of CPU per worker).
#: :meth:`Workers.warm` adds more (the CLI adds the measurement's, when raw markers are read;
#: :data:`rhubm_qp.cli.common.MEASUREMENT_MODULES`). Under spawn, ``warm`` imports them too.
PRELOAD = (
    "rhubm_qp.evaluate.run",
    "rhubm_qp.datasets",
    "rhubm_qp.ik",
    "rhubm_qp.tasks",
    "rhubm_qp.limits",
    "rhubm_qp.ik.preload",  # numba and the first kernels loaded (it has no imports to add)
)
#: Imported by the fork server after everything else: it pins the fingerprint of the
#: measurement's code that keys the measured-trial cache to the code the workers run.
_PIN = "rhubm_qp.datasets.ue_adl.preload"


def _start_context(modules: Sequence[str] = (), pin: bool = True) -> Any:
    """How the worker processes start (:data:`START_METHOD_ENV`), the fork server started.

    Never a plain fork of this process: MuJoCo, BLAS and the caller's own threads (a notebook's,
    the progress bar's) do not survive a fork reliably.

    - ``forkserver`` (the default on Linux with Python >= 3.11): one clean process, started as
      ``spawn`` is, imports :data:`PRELOAD` (and ``modules``, if it starts now) once, before
      any thread of ours runs in it, and forks each worker from there. Last it computes the
      fingerprint of the measurement's code (:mod:`rhubm_qp.datasets.ue_adl.preload`), so that
      the workers key the measured-trial cache by the code they run even if a source file is
      edited later. It is started with this process's ``sys.path`` (as ``PYTHONPATH``, with
      ``PYTHONSAFEPATH``: CPython before 3.12.8 would put the working folder first, gh-117378),
      and each job runs with this process's current ``sys.path``, environment and working
      folder (:func:`_call`), as under spawn; a job refuses to run if the workers imported
      the package from another folder than this process did. The server is shared by the
      process's later pools and lives until the process ends: its preloaded modules are those
      of its start (restart the interpreter after editing the package, as for this process).
    - ``spawn`` (the default elsewhere: macOS, where forking after Accelerate and MuJoCo is
      unsafe, Windows, Python 3.10): each worker a new interpreter that imports what it needs.

    Raises:
        RhubmError: An unknown start method in the environment variable.
    """
    import multiprocessing as mp
    import os
    import sys

    method = os.environ.get(START_METHOD_ENV, "").strip().lower() or None
    if method not in (None, "forkserver", "spawn"):
        raise RhubmError(f"{START_METHOD_ENV}: expected 'forkserver' or 'spawn', got {method!r}")
    if method is None:
        linux = sys.platform.startswith("linux") and sys.version_info >= (3, 11)
        method = "forkserver" if linux and "forkserver" in mp.get_all_start_methods() else "spawn"
    context = mp.get_context(method)
    if method == "forkserver":
        # the first call starts the fork server; later ones leave its imports as they are
        pinned = [_PIN] if pin else []
        context.set_forkserver_preload(list(dict.fromkeys([*PRELOAD, *modules, *pinned])))
        _start_fork_server()
    return context


#: The variables the fork server is started with (:func:`_start_fork_server`), which its
#: workers do not keep unless the submitter of a job has them too (:func:`_call`).
_SERVER_ONLY = ("PYTHONPATH", "PYTHONSAFEPATH")


def _start_fork_server() -> None:
    """Start the fork server (if it is not running) with this process's ``sys.path`` and
    without the working folder in front of it; returns at once (it imports meanwhile)."""
    import os
    import sys
    from multiprocessing import forkserver

    saved = {name: os.environ.get(name) for name in _SERVER_ONLY}
    os.environ["PYTHONPATH"] = os.pathsep.join(p for p in sys.path if p)
    os.environ["PYTHONSAFEPATH"] = "1"
    try:
        forkserver.ensure_running()
    finally:
        for name, value in saved.items():
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = value


class _Pool:
    """A process pool whose jobs run with this process's ``sys.path``, environment variables
    and working folder at the time they were submitted, as spawned workers would (a fork
    server's workers would otherwise keep those of the server's start: a user's module
    folder added since would not be found)."""

    def __init__(self, executor: Any) -> None:
        self.executor = executor

    def submit(self, worker: Callable[[Any], list[Any]], job: Any) -> Any:
        import os
        import pickle
        import sys

        try:
            cwd: str | None = os.getcwd()
        except OSError:  # the working folder was removed
            cwd = None
        payload = pickle.dumps((worker, job), protocol=pickle.HIGHEST_PROTOCOL)
        package = getattr(sys.modules.get("rhubm_qp"), "__file__", None)
        context = (list(sys.path), dict(os.environ), cwd, package)
        return self.executor.submit(_call, context, payload)

    def shutdown(self, wait: bool = True, cancel_futures: bool = False) -> None:
        processes = list((getattr(self.executor, "_processes", None) or {}).values())
        self.executor.shutdown(wait=wait, cancel_futures=cancel_futures)
        if wait:
            return
        for process in processes:  # a job under way is abandoned: end it (Workers.close)
            if process.is_alive():
                process.terminate()
        for process in processes:
            process.join(timeout=5.0)


#: How often a worker looks whether its submitter is still there, where the platform cannot
#: wait for it (no ``os.pidfd_open``): seconds.
WATCH_INTERVAL_S = 0.5


def watch_submitter(pid: int) -> None:
    """End this worker process as soon as process ``pid`` (the one that made the pool) ends:
    the initializer of every worker of :class:`Workers`.

    :meth:`_Pool.shutdown` terminates the workers the executor lists, but a worker being forked
    at the moment of a SIGTERM (a job submitted as a result arrives) is not listed yet, and a
    submitter killed outright (SIGKILL, the out-of-memory killer) terminates none. Such a
    worker would run its job to the end for nobody, holding the command's stderr open (a test
    reading it waits) and the files it writes. A daemon thread waits for ``pid`` to end
    (``os.pidfd_open`` on Linux: no polling, and no mistake if the number is reused; else a
    check every :data:`WATCH_INTERVAL_S`) and then leaves with ``os._exit(1)``: nothing of a
    job nobody will collect is worth finishing. A worker's parent is the fork server, not the
    submitter, so the parent-death signal of Linux (``PR_SET_PDEATHSIG``) would not do."""
    import os
    import threading

    def watch() -> None:
        import select
        import time

        try:
            handle = os.pidfd_open(pid) if hasattr(os, "pidfd_open") else None
        except ProcessLookupError:  # gone already
            os._exit(1)
        except OSError:  # a kernel without pidfd (before Linux 5.3): poll
            handle = None
        if handle is not None:  # poll, not select: a descriptor may be >= FD_SETSIZE
            waiting = select.poll()
            waiting.register(handle, select.POLLIN)
            while not waiting.poll():
                pass
            os._exit(1)
        while True:
            time.sleep(WATCH_INTERVAL_S)
            try:
                os.kill(pid, 0)
            except ProcessLookupError:
                os._exit(1)
            except PermissionError:  # there, under another user (a reused number): wait on
                pass

    threading.Thread(target=watch, name="rhubm-qp-watch-submitter", daemon=True).start()


def _call(
    context: tuple[list[str], dict[str, str], str | None, str | None], payload: bytes
) -> list[Any]:
    """Run a job of :class:`_Pool` in a worker: the submitter's ``sys.path``, its environment
    variables (those it has, set where they differ; of the rest only :data:`_SERVER_ONLY` are
    removed: what libraries set for themselves stays) and working folder, then the job.

    Raises:
        RhubmError: The worker's package is not the submitter's (another folder).
    """
    import os
    import pickle
    import sys

    path, environ, cwd, package = context
    mine = getattr(sys.modules.get("rhubm_qp"), "__file__", None)
    if package is not None and mine is not None and package != mine:
        raise RhubmError(
            f"the workers run rhubm_qp from {mine}, this process from {package}: start them "
            f"with {START_METHOD_ENV}=spawn"
        )
    if sys.path != path:
        sys.path[:] = path
    for name, value in environ.items():
        if os.environ.get(name) != value:
            os.environ[name] = value
    for name in _SERVER_ONLY:
        if name not in environ:
            os.environ.pop(name, None)
    if cwd is not None and os.getcwd() != cwd:
        try:
            os.chdir(cwd)
        except OSError:  # gone: the job runs where the worker is (paths are absolute)
            pass
    worker, job = pickle.loads(payload)
    return worker(job)


def import_modules(modules: Sequence[str]) -> list[Any]:
    """Import ``modules`` in this process (the job of :meth:`Workers.warm`); no results."""
    import importlib

    for name in modules:
        importlib.import_module(name)
    return []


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


def _grouped_completed(
    pool: Any,
    slots: int,
    worker: Callable[[Any], list[Any]],
    jobs_list: list[Any],
    groups: Sequence[Hashable],
) -> Iterator[tuple[int, list[Any]]]:
    """The jobs on ``pool`` (``slots`` worker processes), at most one per worker at a time, so
    that the worker that finished a job is the one that takes the next (the only one idle):
    the next job of its group; with none left, the first job of the next unstarted group; with
    none either, the last job of the group with the most left, after which that worker goes on
    from the back of the group while its owner goes on from the front. The first jobs are
    submitted now, the others as the results are collected."""
    from collections import deque

    left: dict[Hashable, deque[int]] = {}
    for i, group in enumerate(groups):
        left.setdefault(group, deque()).append(i)
    unstarted = deque(left)
    # a job running: (its index, its group, whether its worker goes on from the back)
    running: dict[Any, tuple[int, Hashable, bool]] = {}

    def submit(group: Hashable | None, back: bool) -> None:
        if group is None or not left[group]:
            group, back = None, False
            while unstarted and group is None:
                fresh = unstarted.popleft()
                group = fresh if left[fresh] else None
            if group is None:  # share the group with the most left
                group, back = max(left, key=lambda g: len(left[g])), True
                if not left[group]:
                    return
        index = left[group].pop() if back else left[group].popleft()
        running[pool.submit(worker, jobs_list[index])] = (index, group, back)

    for _ in range(min(slots, len(jobs_list))):  # now, not when first collected
        submit(None, False)

    def completed() -> Iterator[tuple[int, list[Any]]]:
        from concurrent import futures

        while running:
            done, _ = futures.wait(running, return_when=futures.FIRST_COMPLETED)
            for future in done:
                index, group, back = running.pop(future)
                submit(group, back)  # before the result is read: the worker does not wait
                yield index, future.result()

    return completed()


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
    process, in ``jobs`` worker processes, or on a dask scheduler; the results in job
    order, flattened. ``worker`` must be importable (picklable) for processes and dask.
    ``workers``: run there (their own ``jobs``/``scheduler``) instead of on new workers."""
    if workers is not None:
        return workers.run(worker, jobs_list, total, progress, desc)
    with Workers(jobs, scheduler) as own:
        return own.run(worker, jobs_list, total, progress, desc)


__all__ = [
    "Progress",
    "Running",
    "Workers",
    "import_modules",
    "run_in_parallel",
    "watch_submitter",
]
