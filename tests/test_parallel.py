"""The worker pool's scheduling (:mod:`rhubm_qp._plumbing.parallel`): jobs grouped by arm stay on
one worker, the results come back in job order, and the last groups are shared out.

The policy is checked on a simulated pool (a clock, job durations, and the rule of a process
pool with one job per worker: the worker that finished is the one that takes the next job),
so the test is exact and does not depend on the machine's timing; the real pool is checked for
the results and their order."""

from __future__ import annotations

import concurrent.futures
import heapq
import os
from concurrent.futures import Future

import pytest

from rhubm_qp._plumbing.parallel import Workers, _grouped_completed
from rhubm_qp.exceptions import RhubmError


class SimulatedPool:
    """``submit`` as a process pool with ``slots`` workers and one job per worker at a time:
    a job starts on the worker that finished last (the only one idle) and ends ``duration``
    later. ``wait`` (patched into concurrent.futures) ends the job that finishes first."""

    def __init__(self, slots: int, duration):
        self.slots, self.duration = slots, duration
        self.now = 0.0
        self.free = list(range(slots))  # idle workers, the first is taken next
        self.events: list[tuple[float, int, Future]] = []
        self.ran: dict[int, int] = {}  # job -> worker
        self.order: list[int] = []

    def submit(self, fn, job):
        assert self.free, "more jobs handed over than idle workers"
        worker = self.free.pop(0)
        future: Future = Future()
        future.worker = worker  # type: ignore[attr-defined]
        future.job = job  # type: ignore[attr-defined]
        self.ran[job] = worker
        self.order.append(job)
        heapq.heappush(self.events, (self.now + self.duration(job), job, future))
        return future

    def wait(self, futures, return_when):
        end, job, future = heapq.heappop(self.events)
        assert future in futures
        self.now = end
        future.set_result([f"result {job}"])
        self.free.append(future.worker)
        return {future}, set(futures) - {future}


def run_simulated(monkeypatch, groups, slots=2, duration=lambda job: 1.0):
    pool = SimulatedPool(slots, duration)
    monkeypatch.setattr(concurrent.futures, "wait", pool.wait)
    jobs = list(range(len(groups)))
    results = dict(_grouped_completed(pool, slots, None, jobs, groups))
    return pool, results


def test_each_arm_stays_on_one_worker_and_the_last_are_shared(monkeypatch):
    # four arms of 8 trials, two workers: each worker takes whole arms, one after the other
    groups = [arm for arm in "ABCD" for _ in range(8)]
    pool, results = run_simulated(monkeypatch, groups)
    assert results == {i: [f"result {i}"] for i in range(32)}
    by_arm = {arm: {pool.ran[i] for i, g in enumerate(groups) if g == arm} for arm in "ABCD"}
    assert by_arm == {"A": {0}, "B": {1}, "C": {0}, "D": {1}}
    assert pool.now == 16.0  # no worker idles: 32 unit jobs on 2 workers
    # within an arm the trials run in their order
    assert [j for j in pool.order if groups[j] == "A"] == list(range(8))


def test_the_tail_is_shared_so_no_worker_idles(monkeypatch):
    # three arms of 6 on two workers: the third arm is split between them at the end
    groups = [arm for arm in "ABC" for _ in range(6)]
    pool, _ = run_simulated(monkeypatch, groups)
    third = [pool.ran[i] for i, g in enumerate(groups) if g == "C"]
    assert set(third) == {0, 1}
    assert pool.now == 9.0
    # the owner went on from the front, the helper took from the back
    assert [pool.ran[i] for i in range(12, 18)] == [0, 0, 0, 1, 1, 1]


def test_unequal_jobs_keep_both_workers_busy(monkeypatch):
    # one long arm and many short ones: the long arm's trials are shared once the others end
    groups = ["long"] * 10 + [f"short{i}" for i in range(4)]
    pool, results = run_simulated(monkeypatch, groups, duration=lambda job: 1.0)
    assert len(results) == 14 and pool.now == 7.0
    assert {pool.ran[i] for i in range(10)} == {0, 1}


def test_more_workers_than_jobs(monkeypatch):
    pool, results = run_simulated(monkeypatch, ["A"], slots=4)
    assert results == {0: ["result 0"]} and pool.now == 1.0


def _pid_job(job):
    return [(job, os.getpid())]


def test_grouped_results_come_back_in_job_order_on_real_workers():
    jobs = list(range(12))
    groups = [j // 3 for j in jobs]
    with Workers(2) as workers:
        workers.warm(["rhubm_qp.exceptions"])
        out = workers.run(_pid_job, jobs, groups=groups)
        plain = workers.run(_pid_job, jobs)
    assert [j for j, _ in out] == jobs == [j for j, _ in plain]
    assert all(pid != os.getpid() for _, pid in out)
    with pytest.raises(RhubmError, match="groups: expected 12 keys, got 2"):
        Workers(2).start(_pid_job, jobs, groups=[0, 1])
    # in this process (jobs=1) the groups change nothing
    assert Workers(1).run(_pid_job, jobs, groups=groups) == [(j, os.getpid()) for j in jobs]


def _context_job(name):
    import importlib

    module = importlib.import_module(name)
    return [(module.VALUE, os.environ.get("RHUBM_TEST_VALUE"), os.getcwd())]


@pytest.mark.parametrize("method", ["forkserver", "spawn"])
def test_jobs_see_the_path_environment_and_folder_of_their_submission(
    tmp_path, monkeypatch, method
):
    """Workers (a fork server's children too, forked from a process started earlier) run each
    job with this process's sys.path, environment and working folder at submission: a
    user's module folder added after the workers started is found."""
    import multiprocessing as mp
    import sys

    if method not in mp.get_all_start_methods():
        pytest.skip(f"no {method} here")
    monkeypatch.setenv("RHUBM_QP_START_METHOD", method)
    with Workers(2) as workers:
        workers.warm()
        assert workers.run(_pid_job, [0, 1])  # the workers are up
        for value in ("first", "second"):
            folder = tmp_path / value
            folder.mkdir()
            (folder / f"user_module_{value}.py").write_text(f"VALUE = {value!r}\n")
            monkeypatch.syspath_prepend(str(folder))
            monkeypatch.setenv("RHUBM_TEST_VALUE", value)
            monkeypatch.chdir(folder)
            out = workers.run(_context_job, [f"user_module_{value}"] * 2)
            assert out == [(value, value, str(folder))] * 2
    assert str(tmp_path / "second") in sys.path


def test_an_unknown_start_method_is_refused(monkeypatch):
    monkeypatch.setenv("RHUBM_QP_START_METHOD", "fork")
    with pytest.raises(RhubmError, match="RHUBM_QP_START_METHOD: expected 'forkserver' or 'spawn'"):
        Workers(2).run(_pid_job, [0, 1])


def _fingerprint_job(_):
    from rhubm_qp._plumbing.fingerprint import source_fingerprint

    return [source_fingerprint.cache_info().currsize]


def test_fork_server_workers_start_with_the_code_fingerprint_pinned(monkeypatch):
    """Forked from a server that imported the pipeline, a worker keys the measured-trial cache
    by the fingerprint computed there (the code it runs), not by reading the source files at
    its first trial (which may have been edited since the server started)."""
    import multiprocessing as mp

    if "forkserver" not in mp.get_all_start_methods():
        pytest.skip("no fork server here")
    monkeypatch.setenv("RHUBM_QP_START_METHOD", "forkserver")
    with Workers(2) as workers:
        assert workers.run(_fingerprint_job, [0, 1]) == [1, 1]


SCRIPT = """
from rhubm_qp._plumbing.parallel import Workers


def twice(job):  # defined in the script's __main__, pickled by reference
    return [2 * job]


if __name__ == "__main__":
    with Workers(2) as workers:
        print(workers.run(twice, [1, 2, 3], groups=["a", "a", "b"]))
"""


@pytest.mark.parametrize("method", ["forkserver", "spawn"])
def test_a_function_of_the_callers_script_reaches_the_workers(tmp_path, method):
    """A user's script that defines its own job function (or recipe, or Task) at the top level
    runs it on the workers: the fork server imports the script as spawn does."""
    import multiprocessing as mp
    import subprocess
    import sys

    if method not in mp.get_all_start_methods():
        pytest.skip(f"no {method} here")
    script = tmp_path / "user_script.py"
    script.write_text(SCRIPT)
    env = dict(os.environ, RHUBM_QP_START_METHOD=method)
    done = subprocess.run(
        [sys.executable, str(script)], capture_output=True, text=True, env=env, timeout=120
    )
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.strip() == "[2, 4, 6]"


SHADOW_SCRIPT = """
import os, sys
os.chdir(sys.argv[1])  # a folder holding another "rhubm_qp" (a checkout, a worktree)
from rhubm_qp._plumbing.parallel import Workers


def where(job):
    return [sys.modules["rhubm_qp"].__file__]


if __name__ == "__main__":
    with Workers(2) as workers:
        print(workers.run(where, [0, 1])[0])
"""


def test_the_workers_import_the_package_this_process_runs(tmp_path):
    """A fork server started from a folder that holds another ``rhubm_qp`` still imports the
    caller's package (Python before 3.12.8 would put the working folder first), and a job
    whose worker runs another copy of the package refuses to run."""
    import pickle
    import subprocess
    import sys

    import rhubm_qp
    from rhubm_qp._plumbing.parallel import _call

    other = tmp_path / "checkout"
    (other / "rhubm_qp").mkdir(parents=True)
    (other / "rhubm_qp" / "__init__.py").write_text('"""Another copy."""\n')
    script = tmp_path / "shadow.py"
    script.write_text(SHADOW_SCRIPT)
    env = dict(os.environ, RHUBM_QP_START_METHOD="forkserver")
    done = subprocess.run(
        [sys.executable, str(script), str(other)],
        capture_output=True,
        text=True,
        env=env,
        timeout=120,
    )
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.strip() == rhubm_qp.__file__
    payload = pickle.dumps((_pid_job, 0))
    elsewhere = str(other / "rhubm_qp" / "__init__.py")
    with pytest.raises(RhubmError, match=r"the workers run rhubm_qp from .* this process from"):
        _call((list(sys.path), dict(os.environ), None, elsewhere), payload)


def test_the_fork_servers_kernel_preload_never_ends_the_server(monkeypatch):
    """rhubm_qp.ik.preload runs in the fork server, whose preload survives only ImportError: a
    kernel that fails to load or compile there must not raise out of the import (the workers
    meet it, and fall back or report it, at their first step)."""
    import importlib

    import rhubm_qp.ik.preload as preload
    from rhubm_qp._plumbing import jit

    calls = []

    def broken(*args):
        calls.append(args)
        raise RuntimeError("no kernel today")

    monkeypatch.setattr("rhubm_qp.body.rotations.pose_error_single", broken)
    monkeypatch.setattr(jit, "ENABLED", True)
    monkeypatch.setattr(preload, "ENABLED", True)
    importlib.reload(preload)  # the module's own import runs load_kernels: it must not raise
    assert calls, "load_kernels did not reach the kernels"
    with pytest.raises(RuntimeError, match="no kernel today"):
        preload.load_kernels()  # the function itself says what failed


def test_the_fork_servers_fingerprint_pin_never_ends_the_server(monkeypatch):
    """The fork server's other preload, the measurement code's fingerprint
    (rhubm_qp.datasets.ue_adl.preload): a source that cannot be read there must not raise out
    of the import either (a worker needing the fingerprint computes it, and reports it)."""
    import importlib

    import rhubm_qp.datasets.ue_adl.preload as pin

    calls = []

    def unreadable():
        calls.append(1)
        raise OSError("a source file cannot be read")

    monkeypatch.setattr("rhubm_qp.datasets.ue_adl.keys.pin_code_fingerprint", unreadable)
    importlib.reload(pin)  # must not raise
    assert calls
