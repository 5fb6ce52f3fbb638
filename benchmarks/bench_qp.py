"""The QP step against mink's own solve_ik, same process, same MJCF (goal: <= 1.0x).

Ours: the ``qp_cwm`` method, ``qp_method("cwm")`` (a :class:`rhubm_qp.ik.QPMethod` of the
link + joint-limit + gradient weights of eq. 6.20, LM the dominant criterion, hand task hard,
hard joint limits), DAQP, one step per call at postures that change
every call (no cache hits). mink: a ``FrameTask`` on the ``hand`` site plus a ``DampingTask``,
``mink.solve_ik(..., "daqp")`` after ``configuration.update(q)``, in three variants: default
limits (mink builds a ``ConfigurationLimit`` per call), a prebuilt ``ConfigurationLimit`` (hard
limits, as ours) and no limits (the barest step).

Ours gets no kinematics from a tracker here (``StepState`` without ``jacobian`` or
``kinematics``): it computes the hand Jacobian with MuJoCo and the LM gradient weights from it
through the single-posture fast path (``rhubm_qp.criteria.weights.CombinedWeights``).

Then where the time of our step goes, and the per-solver table: the full ``QPMethod("cwm")``
step and the solve alone (a prebuilt problem) for each installed backend.

Last, **the step against the bare solver** (issue 29): ``qp_cwm`` and ``qp_human`` track the
bundled sample's trials (ADL003 forward reach and drink, right arm); every step the tracker
takes is timed (best of ``--tracks`` runs of the same deterministic track), its QP is rebuilt
(untimed, ``QPMethod.build``) and, after the track, solved alone by ``daqp.solve`` on
DAQP's own stacked arrays (what the step hands DAQP: the bare call, no wrapper) and by
``qpsolvers.solve_qp(..., solver="daqp")``. The ratio is the sum of the steps' times over the
sum of the bare calls' times, measured in the same process one after the other. Each method is
timed on both of its paths in the same process: ``fast``, the compiled step of the built-in
configurations (:mod:`rhubm_qp.ik.fast_step`, with numba), and ``general``, the same method
with its fast step switched off (what any method with a task or limit of yours takes: the
terms' objects, :func:`~rhubm_qp.ik.build_ik`, :func:`~rhubm_qp.ik.solve_ik`). Both take the
same steps (the table says whether every step's ``dq`` was equal to 1e-12). Without numba
(``--no-jit`` sets ``RHUBM_QP_NO_JIT=1`` for this process) only the general path exists, and
it runs with the numpy kinematics and weights: the pure-numpy fallback.

Run: python benchmarks/bench_qp.py [--bare-only] [--tracks 3] [--no-jit]
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections.abc import Callable
from itertools import cycle
from typing import Any

if "--no-jit" in sys.argv:  # before rhubm_qp is imported: read once, at import
    os.environ["RHUBM_QP_NO_JIT"] = "1"

import daqp
import mink
import mujoco
import numpy as np
import qpsolvers

import rhubm_qp
from rhubm_qp.criteria import LM
from rhubm_qp.criteria.weights import CombinedWeights, combined_weights
from rhubm_qp.ik import QPMethod, StepState, available_solvers, get_method, qp_method, solve_ik
from rhubm_qp.ik.solve import SOLVER_TOLERANCES

POSTURES = 256
CALLS = 2000
REPEAT = 7


def per_call_us(fn: Callable[[], object], calls: int = CALLS, repeat: int = REPEAT) -> float:
    """Best-of-``repeat`` mean time of one call [us]."""
    best = float("inf")
    for _ in range(repeat):
        start = time.perf_counter()
        for _ in range(calls):
            fn()
        best = min(best, time.perf_counter() - start)
    return best / calls * 1e6


def main() -> None:
    model = rhubm_qp.UpperBodyModel(rhubm_qp.Subject(height=1.75, mass=70.0))
    rng = np.random.default_rng(0)
    span = model.upper - model.lower
    qs = rng.uniform(model.lower + 0.1 * span, model.upper - 0.1 * span, size=(POSTURES, 10))
    errors = rng.normal(size=(POSTURES, 6)) * np.r_[[2e-3] * 3, [1e-2] * 3]
    frames = list(zip(qs, qs - 1e-3, errors, strict=True))

    # ------------------------------------------------------------------ ours
    def ours_step(method: QPMethod) -> Callable[[], object]:
        items = cycle(frames)
        state = StepState(criterion=LM)

        def run() -> object:
            q, q_prev, error6 = next(items)
            state.q_prev = q_prev
            return method.step(model, q, error6, state)

        return run

    # ------------------------------------------------------------------ mink
    mj_model = mujoco.MjModel.from_xml_string(model.mjcf())
    configuration = mink.Configuration(mj_model, qs[0])
    frame_task = mink.FrameTask("hand", "site", position_cost=1.0, orientation_cost=1.0)
    damping_task = mink.DampingTask(mj_model, cost=1e-3)
    targets = [mink.SE3.from_matrix(model.hand_pose(q + rng.normal(size=10) * 0.01)) for q in qs]
    prebuilt = [mink.ConfigurationLimit(mj_model)]

    def mink_step(limits: list[mink.Limit] | None) -> Callable[[], object]:
        items = cycle(zip(qs, targets, strict=True))

        def run() -> object:
            q, target = next(items)
            configuration.update(q)
            frame_task.set_target(target)
            return mink.solve_ik(
                configuration, [frame_task, damping_task], 1.0, "daqp", limits=limits
            )

        return run

    cwm = qp_method("cwm", solver="daqp")
    rows = {
        "ours: QPMethod('cwm'), DAQP": ours_step(cwm),
        "ours: QPMethod('link'), DAQP": ours_step(qp_method("link", solver="daqp")),
        "mink: prebuilt ConfigurationLimit": mink_step(prebuilt),
        "mink: default limits (built per call)": mink_step(None),
        "mink: no limits": mink_step([]),
    }
    for fn in rows.values():  # warm up (MuJoCo model of the QP method, imports, caches)
        for _ in range(50):
            fn()
    times = {name: per_call_us(fn) for name, fn in rows.items()}
    ours = times["ours: QPMethod('cwm'), DAQP"]
    print(f"{'step (one call)':42s} {'us':>8s} {'ours / this':>12s}")
    for name, us in times.items():
        print(f"{name:42s} {us:8.1f} {ours / us:11.2f}x")

    # ----------------------------------------------------- where our time goes
    jacobians = list(model.jacobian(qs))
    posture = model.single_kinematics()
    fast = CombinedWeights(model)
    items = cycle(zip(frames, jacobians, strict=True))

    def weights_only() -> object:  # as the step computes them: the Jacobian given (MuJoCo's)
        (q, q_prev, _), jacobian = next(items)
        return fast(q, q_prev, LM, None, posture.adopt(q, jacobian))

    checked_items = cycle(frames)

    def checked_weights() -> object:
        q, q_prev, _ = next(checked_items)
        return combined_weights(model, q, q_prev=q_prev, criterion=LM)

    # The same QP with the combined weights given (fixed weights: no weights computed).
    given = [
        (qp_method(combined_weights(model, q, q_prev=q_prev, criterion=LM).total), q, error6)
        for q, q_prev, error6 in frames[:16]
    ]
    given_items = cycle(given)
    empty_state = StepState()

    def qp_only() -> object:
        method, q, error6 = next(given_items)
        return method.step(model, q, error6, empty_state)

    for _ in range(50):
        qp_only()
    weights_us = per_call_us(weights_only)
    checked_us = per_call_us(checked_weights, calls=500)
    qp_us = per_call_us(qp_only)
    mink_us = times["mink: prebuilt ConfigurationLimit"]
    print()
    print("our cwm step, by part [us]:")
    print(f"  combined weights, LM (CombinedWeights, Jacobian given) {weights_us:8.1f}")
    print(f"    (the checked combined_weights, for reference:        {checked_us:8.1f})")
    print(f"  the QP step with those weights given (kinematics,      {qp_us:8.1f}")
    print(f"    assembly, DAQP solve, result) / mink prebuilt limits {qp_us / mink_us:8.2f}x")

    # ------------------------------------------------------------- per solver
    print()
    print(
        f"{'solver':10s} {'cwm step [us]':>14s} {'solve only [us]':>16s} {'vs mink prebuilt':>17s}"
    )
    q, q_prev, error6 = frames[0]
    solve_state = StepState(q_prev=q_prev, criterion=LM)
    for solver in available_solvers():
        method = qp_method("cwm", solver=solver)
        step_us = per_call_us(ours_step(method), calls=300)
        problem = method.build(model, q, error6, solve_state)
        solve_us = per_call_us(lambda p=problem, s=solver: solve_ik(p, s), calls=300)
        ratio = step_us / times["mink: prebuilt ConfigurationLimit"]
        print(f"{solver:10s} {step_us:14.1f} {solve_us:16.1f} {ratio:16.2f}x")


class _Recorder:
    """A step method timing each step of the method it wraps and keeping its QP (rebuilt after
    the timed call, with the same state) as DAQP's stacked arrays."""

    def __init__(self, method: QPMethod) -> None:
        self.method = method
        self.times: list[float] = []
        self.problems: list[tuple[Any, ...]] = []
        self.steps: list[Any] = []
        self.prepared = 0.0

    def prepare_track(self, model: Any, state: StepState) -> None:
        start = time.perf_counter()
        self.method.prepare_track(model, state)
        self.prepared += time.perf_counter() - start

    def __getattr__(self, name: str) -> Any:
        return getattr(self.method, name)

    def step(self, model: Any, q: Any, error6: Any, state: StepState) -> Any:
        start = time.perf_counter()
        result = self.method.step(model, q, error6, state)
        self.times.append(time.perf_counter() - start)
        self.steps.append(result.dq)
        problem = self.method.build(model, q, error6, state)
        self.problems.append(_daqp_arrays(problem))
        return result


def _daqp_arrays(problem: qpsolvers.Problem) -> tuple[Any, ...]:
    """``(H, f, A, bupper, blower, sense)`` of a problem, stacked as DAQP takes them, and the
    problem for qpsolvers."""
    n = problem.q.shape[0]
    rows, upper, lower, sense = [], [], [], []
    if problem.lb is not None or problem.ub is not None:
        upper.append(problem.ub if problem.ub is not None else np.full(n, 1e30))
        lower.append(problem.lb if problem.lb is not None else np.full(n, -1e30))
        sense.append(np.zeros(n, dtype=np.intc))
    if problem.G is not None and problem.h is not None:
        rows.append(problem.G)
        upper.append(problem.h)
        lower.append(np.full(problem.h.shape[0], -1e30))
        sense.append(np.zeros(problem.h.shape[0], dtype=np.intc))
    if problem.A is not None and problem.b is not None:
        rows.append(problem.A)
        upper.append(problem.b)
        lower.append(problem.b)
        sense.append(np.full(problem.b.shape[0], 5, dtype=np.intc))
    A = np.ascontiguousarray(np.vstack(rows)) if rows else np.zeros((0, n))
    return (
        np.ascontiguousarray(problem.P),
        np.ascontiguousarray(problem.q),
        A,
        np.concatenate(upper),
        np.concatenate(lower),
        np.concatenate(sense),
        problem,
    )


def bare_solver(tracks: int = 3) -> None:
    """The step against the bare solver on the same QPs (module docstring)."""
    from rhubm_qp.datasets import open_dataset
    from rhubm_qp.datasets.sample import sample_folder

    dataset = open_dataset(sample_folder())
    trials = [dataset.load("ADL003", task, 1) for task in ("forward_reach", "drink")]
    settings = SOLVER_TOLERANCES["daqp"]
    print()
    print("the step against the bare solver on the same QPs (sample: ADL003 forward reach, drink)")
    header = (
        f"{'method':9s} {'steps':>6s} {'step [us]':>10s} {'daqp.solve [us]':>16s} "
        f"{'qpsolvers [us]':>15s} {'step / daqp.solve':>18s} {'qpsolvers / daqp':>17s}"
    )
    print(header.replace("method   ", "method    path   "))
    from rhubm_qp._plumbing.jit import ENABLED

    paths = ("fast", "general") if ENABLED else ("general",)
    for name in ("qp_cwm", "qp_human"):
        reference: list[Any] | None = None
        for path in paths:
            method = get_method(name)
            if path == "general":
                method._fast = None  # the general path (what any user-added term takes)
            elif method._fast is None:
                raise SystemExit(f"{name}: no fast step (not a built-in configuration?)")
            best, problems, steps = _timed_tracks(method, trials, tracks)
            bare, wrapped = _bare_times(problems, settings)
            count = len(best)
            step_us, bare_us, wrapped_us = (sum(v) / count * 1e6 for v in (best, bare, wrapped))
            same = ""
            if reference is None:
                reference = steps
            else:
                worst = max(
                    float(np.abs(a - b).max()) for a, b in zip(reference, steps, strict=True)
                )
                same = f"  (dq vs fast: max {worst:.1e})"
            print(
                f"{name:9s} {path:7s}{count:6d} {step_us:10.1f} {bare_us:16.1f} "
                f"{wrapped_us:15.1f} {step_us / bare_us:17.2f}x {wrapped_us / bare_us:16.2f}x{same}"
            )


def _timed_tracks(
    method: Any, trials: list[Any], tracks: int
) -> tuple[list[float], list[tuple[Any, ...]], list[Any]]:
    """Best-of-``tracks`` time of every step of the method on the trials, their QPs (as DAQP
    takes them) and their steps."""
    from rhubm_qp.ik import track

    best: list[float] | None = None
    problems: list[tuple[Any, ...]] = []
    steps: list[Any] = []
    for _ in range(tracks):
        recorder = _Recorder(method)
        for trial in trials:
            track(
                trial.model,
                trial.hand,
                trial.q[0],
                method=recorder,
                time=trial.time,
                task=trial.task,
            )
        best = recorder.times if best is None else list(map(min, best, recorder.times))
        problems, steps = recorder.problems, recorder.steps
    assert best is not None
    return best, problems, steps


def _bare_times(
    problems: list[tuple[Any, ...]], settings: dict[str, Any]
) -> tuple[list[float], list[float]]:
    """Best of 5 times of ``daqp.solve`` and of qpsolvers' DAQP on each QP."""
    bare = [float("inf")] * len(problems)
    wrapped = [float("inf")] * len(problems)
    for _ in range(5):  # best of 5 per QP
        for i, (H, f, A, bu, bl, sense, problem) in enumerate(problems):
            t0 = time.perf_counter()
            daqp.solve(H, f, A, bu, bl, sense, **settings)
            t1 = time.perf_counter()
            qpsolvers.solve_qp(
                problem.P,
                problem.q,
                problem.G,
                problem.h,
                problem.A,
                problem.b,
                problem.lb,
                problem.ub,
                solver="daqp",
                **settings,
            )
            t2 = time.perf_counter()
            bare[i] = min(bare[i], t1 - t0)
            wrapped[i] = min(wrapped[i], t2 - t1)
    return bare, wrapped


if __name__ == "__main__":
    parser = argparse.ArgumentParser()
    parser.add_argument("--bare-only", action="store_true", help="only the bare-solver table")
    parser.add_argument("--tracks", type=int, default=3, help="tracks timed per method")
    parser.add_argument("--no-jit", action="store_true", help="without numba (numpy fallback)")
    args = parser.parse_args()
    if not args.bare_only:
        main()
    bare_solver(args.tracks)
