"""The closed-form step methods' compiled step against their numpy step, same process (issue 29).

**Per step.** ``ln``, ``wln`` and ``wln_cwm`` track the bundled sample's trials (ADL003
forward reach and drink, right arm) with their phase schedules (the phases' criteria: the
gradient weights of ``wln_cwm``, as ``rhubm-qp evaluate`` tracks them); every step the tracker
takes is timed (best of ``--tracks`` runs of the same deterministic track), on both paths in
the same process, one after the other: ``fast``, the compiled step
(:mod:`rhubm_qp.ik.fast_closed_form`, with numba), and ``general``, the same method with it
switched off (:func:`~rhubm_qp.ik.least_norm.solve_unchecked`, numpy, and for ``wln_cwm`` the
:class:`~rhubm_qp.criteria.weights.CombinedWeights` call). The ratio is general over fast; the
table says whether every step's ``dq`` was equal bit for bit. For ``wln_cwm`` the criterion's
``gradient_at`` (called from Python on both paths) is timed alone on the same steps too.

**Whole run** (``--folder``, a folder ``rhubm-qp measure`` wrote): ``evaluate`` of ``ln`` and
``wln_cwm`` on its right-arm trials in this process, once on each path (``--runs`` times,
alternating, best): the tracking time (the sum of the trials' tracking seconds) and the largest
difference of any tracked angle and of any ``rms_deg`` between the two paths (full precision,
not the CSV's six decimals).

Without numba (``--no-jit`` sets ``RHUBM_QP_NO_JIT=1`` for this process) only the general path
exists.

Run: python benchmarks/bench_closed_form.py [--tracks 5] [--folder MEASURED [--runs 2]] [--no-jit]
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from typing import Any

if "--no-jit" in sys.argv:  # before rhubm_qp is imported: read once, at import
    os.environ["RHUBM_QP_NO_JIT"] = "1"

import numpy as np

from rhubm_qp._plumbing.jit import ENABLED
from rhubm_qp.criteria import Criterion
from rhubm_qp.ik import StepState, get_method, track
from rhubm_qp.ik import closed_form as closed_form_module

METHODS = ("ln", "wln", "wln_cwm")


class _Recorder:
    """A step method timing each step of the method it wraps; keeps the steps and, for the
    gradient's own time, the criterion, context and posture of each."""

    def __init__(self, method: Any) -> None:
        self.method = method
        self.times: list[float] = []
        self.steps: list[Any] = []
        self.inputs: list[tuple[Any, ...]] = []

    def __getattr__(self, name: str) -> Any:
        return getattr(self.method, name)

    def step(self, model: Any, q: Any, error6: Any, state: StepState) -> Any:
        start = time.perf_counter()
        result = self.method.step(model, q, error6, state)
        self.times.append(time.perf_counter() - start)
        self.steps.append(result.dq)
        self.inputs.append((model, q, state.criterion, state.context))
        return result


def _timed_tracks(method: Any, trials: list[Any], tracks: int) -> tuple[list[float], _Recorder]:
    best: list[float] | None = None
    recorder = _Recorder(method)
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
                schedule=trial.task,
            )
        best = recorder.times if best is None else list(map(min, best, recorder.times))
    assert best is not None
    return best, recorder


def _gradient_us(recorder: _Recorder, repeat: int = 5) -> tuple[float, int]:
    """The criterion's ``gradient_at`` alone on the recorded steps (the kinematics at each
    posture computed untimed before each call, as the tracker hands them to the step): mean
    per step [us], steps with one."""
    kinematics: dict[int, Any] = {}
    total, count = 0.0, 0
    for model, q, criterion, context in recorder.inputs:
        if criterion is None:
            continue
        assert isinstance(criterion, Criterion)
        kin = kinematics.setdefault(id(model), model.single_kinematics())
        best = float("inf")
        for _ in range(repeat):
            kin(q)  # fresh, as in the tracker (no Hessian kept from the last call)
            start = time.perf_counter()
            criterion.gradient_at(model, kin, context)
            best = min(best, time.perf_counter() - start)
        total += best
        count += 1
    return (total / count * 1e6 if count else float("nan")), count


def per_step(tracks: int) -> None:
    from rhubm_qp.datasets import open_dataset
    from rhubm_qp.datasets.sample import sample_folder

    dataset = open_dataset(sample_folder())
    trials = [dataset.load("ADL003", task, 1) for task in ("forward_reach", "drink")]
    print("closed-form steps, fast (compiled) vs general (numpy), same process")
    print("(sample: ADL003 forward reach, drink, their phase schedules)")
    print(
        f"{'method':8s} {'steps':>6s} {'fast [us]':>10s} {'general [us]':>13s} "
        f"{'general / fast':>15s}  dq"
    )
    for name in METHODS:
        fast_method, general_method = get_method(name), get_method(name)
        general_method._fast = None
        if ENABLED and fast_method._fast is None:
            raise SystemExit(f"{name}: no fast step")
        fast_times: list[float] | None = None
        general_times: list[float] | None = None
        fast_rec = general_rec = None
        for _ in range(2):  # alternate the two paths, keep the best of each
            t, fast_rec = _timed_tracks(fast_method, trials, tracks)
            fast_times = t if fast_times is None else list(map(min, fast_times, t))
            t, general_rec = _timed_tracks(general_method, trials, tracks)
            general_times = t if general_times is None else list(map(min, general_times, t))
        assert fast_times and general_times and fast_rec and general_rec
        fast_us = sum(fast_times) / len(fast_times) * 1e6
        general_us = sum(general_times) / len(general_times) * 1e6
        same = all(
            np.array_equal(a, b) for a, b in zip(fast_rec.steps, general_rec.steps, strict=True)
        )
        worst = max(
            float(np.abs(a - b).max())
            for a, b in zip(fast_rec.steps, general_rec.steps, strict=True)
        )
        verdict = "bit for bit" if same else f"max diff {worst:.1e}"
        print(
            f"{name:8s} {len(fast_times):6d} {fast_us:10.1f} {general_us:13.1f} "
            f"{general_us / fast_us:14.2f}x  {verdict}"
        )
        if name == "wln_cwm":
            grad_us, count = _gradient_us(fast_rec)
            print(
                f"{'':8s} of which the criterion's gradient_at (both paths): {grad_us:.1f} us "
                f"on the {count} steps with a criterion"
            )


def whole_run(folder: str, runs: int) -> None:
    from rhubm_qp.evaluate import evaluate

    original = closed_form_module.fast_least_norm
    results: dict[str, Any] = {}
    seconds: dict[str, float] = {"fast": float("inf"), "general": float("inf")}
    paths = ("fast", "general") if ENABLED else ("general",)
    for _ in range(runs):
        for path in paths:
            closed_form_module.fast_least_norm = (  # type: ignore[assignment]
                original if path == "fast" else (lambda: None)
            )
            try:
                evaluation = evaluate(folder, "ln,wln_cwm", sides="R", jobs=1)
            finally:
                closed_form_module.fast_least_norm = original  # type: ignore[assignment]
            tracking = sum(m.seconds for o in evaluation.outcomes for m in o.methods)
            seconds[path] = min(seconds[path], tracking)
            results[path] = evaluation
    print()
    print(f"evaluate {folder} (R, ln + wln_cwm, {len(results['general'].outcomes)} trials)")
    for path in paths:
        print(f"  {path:8s} tracking {seconds[path]:6.2f} s (best of {runs})")
    if len(paths) == 2:
        print(f"  general / fast: {seconds['general'] / seconds['fast']:.2f}x")
        dq = drms = 0.0
        for a, b in zip(results["fast"].outcomes, results["general"].outcomes, strict=True):
            for ma, mb in zip(a.methods, b.methods, strict=True):
                assert ma.label == mb.label
                dq = max(dq, float(np.nanmax(np.abs(ma.q - mb.q), initial=0.0)))
                drms = max(drms, float(np.nanmax(np.abs(ma.rms_deg - mb.rms_deg), initial=0.0)))
        print(f"  largest difference: tracked angle {dq:.1e} rad, rms_deg {drms:.1e} deg")


if __name__ == "__main__":
    parser = argparse.ArgumentParser()
    parser.add_argument("--tracks", type=int, default=5, help="tracks timed per method")
    parser.add_argument("--folder", help="a measured folder for the whole-run comparison")
    parser.add_argument("--runs", type=int, default=2, help="whole runs per path")
    parser.add_argument("--no-jit", action="store_true", help="without numba (numpy fallback)")
    args = parser.parse_args()
    per_step(args.tracks)
    if args.folder:
        whole_run(args.folder, args.runs)
