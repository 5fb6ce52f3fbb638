"""Analytic vs numeric criterion gradients in the WLN_CWM step (run on demand, not a test).

    python benchmarks/bench_gradients.py [--postures 1000] [--batch 1000]

**The goal: one WLN_CWM step as the tracker runs it**, ``WLNCWM().step(model, q, dx, state)``
at a new posture every call (``--postures`` distinct random postures inside the limits, best of
5 passes), A = B = k = 1, with the state the tracker passes: ``q_prev``, the dominant criterion
(LM; AVR with a direction of motion) and ``state.kinematics`` / ``state.jacobian`` already at
``q`` (the tracker computes them for the pose error, before the step; they are recomputed
before every pass, outside the timer, so no pass reuses a cached Hessian). A step is the link,
joint-limit and criterion-gradient weights (eq. 6.20) and the damped WLN solve (eq. 6.10):

* ``analytic``: ``WLNCWM()``, the gradient from the kinematic Hessian;
* ``numeric``: ``WLNCWM(numeric=True)``, the gradient by central differences per joint exactly as
  eq. 6.19 writes them, ``(f(q + h e_i) - f(q - h e_i)) / 2h`` for i = 1..10 with h = 1e-6 rad:
  20 evaluations of the criterion, each one the forward kinematics and the criterion's value at
  a perturbed posture, on the same unchecked single-posture fast path the analytic gradient uses
  (``model.single_kinematics()`` and the criterion's ``value_at``). The rest of the step is
  the same code.

Goals: analytic >= 8x faster than numeric; the two steps ``dq`` equal to 1e-6 rad.

**The single-posture gradients** (``criterion.gradient_at``, what both ``wln_cwm`` and
``qp_cwm`` call once per step): the compiled kernel (:mod:`rhubm_qp.criteria._kinematics`, with
numba) against the numpy code it replaces (``criterion._numpy_gradient_at``, the path without
numba), each at ``--postures`` fresh postures (the record recomputed before every pass, outside
the timer, so the numpy path builds its Hessian once per posture, as in tracking), best of 5
passes, in this process; with the largest difference between the two (relative to the largest
gradient component).

For reference (no goal): the public, checked :func:`rhubm_qp.criteria.weights.combined_weights`
alone, analytic vs ``numeric=True``, whose central differences stack the 20 perturbed postures into
one (20, 10) batch through the batched model (vectorised differences: much cheaper than 20 single
evaluations, so that ratio is smaller), for one posture and for a batch of ``--batch``.
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Callable
from typing import Any

import numpy as np

import rhubm_qp
from rhubm_qp.body.kinematics import PostureKinematics
from rhubm_qp.criteria import AM, AMA, AVR, LM, LMA, LVR, Criterion, CriterionContext
from rhubm_qp.criteria.weights import combined_weights
from rhubm_qp.ik import WLNCWM, StepState


def seconds_per_call(function: Callable[[], Any], repeat: int) -> float:
    """Median over 5 runs of ``repeat`` calls."""
    function()  # warm up
    runs = []
    for _ in range(5):
        start = time.perf_counter()
        for _ in range(repeat):
            function()
        runs.append((time.perf_counter() - start) / repeat)
    return statistics.median(runs)


def seconds_per_gradient(
    gradient: Callable[..., Any],
    model: rhubm_qp.UpperBodyModel,
    records: list[PostureKinematics],
    qs: np.ndarray,
    contexts: list[CriterionContext],
    passes: int = 5,
) -> float:
    """Best of ``passes`` over all postures, per call; every record recomputed before each
    pass (no Hessian kept from the pass before)."""
    best = float("inf")
    for _ in range(passes + 1):  # the first pass warms up (and compiles)
        for kinematics, q in zip(records, qs, strict=True):
            kinematics(q)
        start = time.perf_counter()
        for kinematics, context in zip(records, contexts, strict=True):
            gradient(model, kinematics, context)
        best = min(best, time.perf_counter() - start)
    return best / len(records)


class Steps:
    """The WLN_CWM steps of one method at many postures, timed as the tracker runs them."""

    def __init__(
        self,
        model: rhubm_qp.UpperBodyModel,
        qs: np.ndarray,
        prev: np.ndarray,
        dx: np.ndarray,
        criterion: Criterion,
    ) -> None:
        self.model, self.qs, self.dx = model, qs, dx
        self.kinematics: list[PostureKinematics] = [model.single_kinematics() for _ in qs]
        self.states = []
        for q_prev, d in zip(prev, dx, strict=True):
            context = CriterionContext(direction=d) if criterion is AVR else None
            self.states.append(StepState(q_prev=q_prev, criterion=criterion, context=context))

    def prepare(self) -> None:
        """The tracker's kinematics at every posture (fresh: no cached Hessian)."""
        for kinematics, state, q in zip(self.kinematics, self.states, self.qs, strict=True):
            state.jacobian = kinematics(q)[1]
            state.kinematics = kinematics

    def run(self, method: WLNCWM) -> list[np.ndarray]:
        return [
            method.step(self.model, q, d, state).dq
            for q, d, state in zip(self.qs, self.dx, self.states, strict=True)
        ]

    def seconds_per_step(self, method: WLNCWM, passes: int = 5) -> float:
        """Best of ``passes`` over all postures, per step."""
        self.prepare()
        self.run(method)  # warm up (the method binds to the model)
        best = float("inf")
        for _ in range(passes):
            self.prepare()
            start = time.perf_counter()
            self.run(method)
            best = min(best, time.perf_counter() - start)
        return best / len(self.qs)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--postures", type=int, default=1000, help="postures of the step timing")
    parser.add_argument("--batch", type=int, default=1000, help="postures in the batch timing")
    args = parser.parse_args()

    model = rhubm_qp.UpperBodyModel(rhubm_qp.Subject(height=1.75, mass=86.0))
    rng = np.random.default_rng(7)
    span = model.upper - model.lower
    n = max(args.postures, args.batch)
    qs = rng.uniform(model.lower + 0.05 * span, model.upper - 0.05 * span, size=(n, 10))
    prev = qs + rng.normal(scale=1e-3, size=qs.shape)
    dx = rng.normal(scale=1e-3, size=(n, 6))

    print(f"numpy {np.__version__}")
    print(f"\nWLN_CWM step (weights + WLN solve), {args.postures} postures, best of 5 passes")
    print(f"{'criterion':<10}{'analytic':>12}{'numeric':>12}{'ratio':>8}{'max |dq_a - dq_n|':>20}")
    m = args.postures
    for criterion in (LM, AVR):
        steps = Steps(model, qs[:m], prev[:m], dx[:m], criterion)
        analytic, numeric = WLNCWM(), WLNCWM(numeric=True)
        t_a = steps.seconds_per_step(analytic)
        t_n = steps.seconds_per_step(numeric)
        steps.prepare()
        dq_a, dq_n = np.array(steps.run(analytic)), np.array(steps.run(numeric))
        print(
            f"{criterion.name:<10}{t_a * 1e6:>10.1f}us{t_n * 1e6:>10.1f}us{t_n / t_a:>7.1f}x"
            f"{np.abs(dq_a - dq_n).max():>14.2e} rad  (max |dq| {np.abs(dq_a).max():.2e})"
        )

    print(f"\ngradient_at, {args.postures} fresh postures, best of 5 passes")
    print(f"{'criterion':<10}{'compiled':>12}{'numpy':>12}{'ratio':>8}{'max rel. diff':>16}")
    records = [model.single_kinematics() for _ in qs[:m]]
    contexts = [CriterionContext.unchecked(d, 0.0) for d in dx[:m]]
    for criterion in (LM, AM, LVR, AVR, LMA, AMA):
        t_c = seconds_per_gradient(criterion.gradient_at, model, records, qs[:m], contexts)
        t_p = seconds_per_gradient(criterion._numpy_gradient_at, model, records, qs[:m], contexts)
        worst = 0.0
        for kinematics, q, context in zip(records, qs[:m], contexts, strict=True):
            kinematics(q)
            fast = criterion.gradient_at(model, kinematics, context)
            reference = criterion._numpy_gradient_at(model, kinematics, context)
            worst = max(worst, float(np.abs(fast - reference).max() / np.abs(reference).max()))
        print(
            f"{criterion.name:<10}{t_c * 1e6:>10.2f}us{t_p * 1e6:>10.2f}us{t_p / t_c:>7.1f}x"
            f"{worst:>16.1e}"
        )

    print("\nreference: combined_weights alone (checked input; numeric = one stacked batch)")
    q, q_prev = qs[0], prev[0]
    for criterion in (LM, AVR):
        context = CriterionContext(direction=dx[0, 3:]) if criterion is AVR else None

        def one(c: Criterion = criterion, ctx: Any = context, numeric: bool = False) -> Any:
            return combined_weights(model, q, q_prev, c, ctx, numeric=numeric)

        t_a = seconds_per_call(one, 300)
        t_n = seconds_per_call(lambda f=one: f(numeric=True), 300)
        print(
            f"{criterion.name:<10}one posture: analytic {t_a * 1e6:7.1f} us  numeric "
            f"{t_n * 1e6:7.1f} us  ratio {t_n / t_a:5.1f}x"
        )
    b = args.batch
    for criterion in (LM, AVR):
        context = CriterionContext(direction=dx[:b, 3:]) if criterion is AVR else None
        t_a = seconds_per_call(
            lambda c=criterion, ctx=context: combined_weights(model, qs[:b], prev[:b], c, ctx), 3
        )
        t_n = seconds_per_call(
            lambda c=criterion, ctx=context: combined_weights(
                model, qs[:b], prev[:b], c, ctx, numeric=True
            ),
            3,
        )
        print(
            f"{criterion.name:<10}batch of {b}: analytic {t_a * 1e3:6.2f} ms  numeric "
            f"{t_n * 1e3:6.2f} ms  ratio {t_n / t_a:5.1f}x"
        )


if __name__ == "__main__":
    main()
