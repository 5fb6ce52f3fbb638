"""Analytic vs numeric criterion gradients in the WLN_CWM weights (run on demand, not a test).

    python benchmarks/bench_gradients.py [--repeat 300] [--batch 1000]

Times :func:`rhubm_qp.weights.combined_weights` with the LM and AVR criteria (section 6.1.2.4,
A = B = k = 1) three ways, in one process:

* ``analytic``: the gradient from the kinematic Hessian (the default);
* ``numeric``: central differences (eq. 6.19), all 20 perturbed postures in one batched call
  (``numeric=True``);
* ``numeric, loop``: central differences the way the dissertation describes them, one joint
  and one sign at a time (20 separate criterion evaluations).

for one posture per call (the tracking loop: each step depends on the previous one) and for a
batch of postures. It then compares the WLN steps ``dq = W^-1 J^T (J W^-1 J^T)^-1 dx`` that
the analytic and numeric weights give. Goals: analytic >= 8x faster than numeric; steps equal
to 1e-6.
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Callable
from typing import Any

import numpy as np

import rhubm_qp
from rhubm_qp.criteria import AVR, LM, Criterion, CriterionContext
from rhubm_qp.weights import WeightComponents, combined_weights

H = 1e-6


def loop_combined(
    model: rhubm_qp.UpperBodyModel,
    q: np.ndarray,
    q_prev: np.ndarray,
    criterion: Criterion,
    context: CriterionContext | None,
) -> WeightComponents:
    """combined_weights with the dissertation's one-joint-at-a-time central differences."""
    base = combined_weights(model, q, q_prev)  # link and joint-limit parts, no criterion
    grad = np.empty(10)
    for i in range(10):
        step = np.zeros(10)
        step[i] = H
        plus = criterion.value(model, q + step, context)
        minus = criterion.value(model, q - step, context)
        grad[i] = (plus - minus) / (2 * H)
    weights = np.maximum(-grad if criterion.maximize else grad, 0.0)
    return WeightComponents(base.link, base.joint_limit, weights, base.A, base.B)


def seconds_per_call(function: Callable[[], Any], repeat: int) -> float:
    function()  # warm up
    runs = []
    for _ in range(5):
        start = time.perf_counter()
        for _ in range(repeat):
            function()
        runs.append((time.perf_counter() - start) / repeat)
    return statistics.median(runs)


def wln_step(jac: np.ndarray, weights: np.ndarray, dx: np.ndarray) -> np.ndarray:
    """``dq = W^-1 J^T (J W^-1 J^T)^-1 dx`` (eq. 6.10) for one posture."""
    w_inv = 1.0 / weights
    return w_inv * (jac.T @ np.linalg.solve((jac * w_inv) @ jac.T, dx))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=300, help="calls per timing run")
    parser.add_argument("--batch", type=int, default=1000, help="postures in the batch timing")
    args = parser.parse_args()

    model = rhubm_qp.UpperBodyModel(rhubm_qp.Subject(height=1.75, mass=86.0))
    rng = np.random.default_rng(7)
    span = model.upper - model.lower
    qs = rng.uniform(model.lower + 0.05 * span, model.upper - 0.05 * span, size=(args.batch, 10))
    prev = qs + rng.normal(scale=1e-3, size=qs.shape)
    dx = rng.normal(scale=1e-3, size=(args.batch, 6))
    q, q_prev = qs[0], prev[0]

    print(f"numpy {np.__version__}; one posture per call, {args.repeat} calls x 5 runs (median)")
    print(
        f"{'criterion':<10}{'analytic':>12}{'numeric':>12}{'numeric, loop':>15}"
        f"{'ratio':>8}{'ratio loop':>12}"
    )
    for criterion in (LM, AVR):
        context = CriterionContext(direction=dx[0, 3:]) if criterion is AVR else None

        def analytic(c: Criterion = criterion, ctx: Any = context) -> Any:
            return combined_weights(model, q, q_prev, criterion=c, context=ctx)

        def numeric(c: Criterion = criterion, ctx: Any = context) -> Any:
            return combined_weights(model, q, q_prev, criterion=c, context=ctx, numeric=True)

        def loop(c: Criterion = criterion, ctx: Any = context) -> Any:
            return loop_combined(model, q, q_prev, c, ctx)

        t_a, t_n = seconds_per_call(analytic, args.repeat), seconds_per_call(numeric, args.repeat)
        t_l = seconds_per_call(loop, max(1, args.repeat // 10))
        print(
            f"{criterion.name:<10}{t_a * 1e6:>10.1f}us{t_n * 1e6:>10.1f}us{t_l * 1e6:>13.1f}us"
            f"{t_n / t_a:>7.1f}x{t_l / t_a:>11.1f}x"
        )

    print(f"\nbatch of {args.batch} postures per call (median of 5)")
    for criterion in (LM, AVR):
        context = CriterionContext(direction=dx[:, 3:]) if criterion is AVR else None
        t_a = seconds_per_call(
            lambda c=criterion, ctx=context: combined_weights(model, qs, prev, c, ctx), 3
        )
        t_n = seconds_per_call(
            lambda c=criterion, ctx=context: combined_weights(
                model, qs, prev, c, ctx, numeric=True
            ),
            3,
        )
        print(
            f"{criterion.name:<10}analytic {t_a * 1e3:8.2f} ms  numeric {t_n * 1e3:8.2f} ms"
            f"  ratio {t_n / t_a:5.1f}x"
        )

    print(f"\nWLN step dq = W^-1 J^T (J W^-1 J^T)^-1 dx over {args.batch} postures")
    jac = model.jacobian(qs)
    for criterion in (LM, AVR):
        context = CriterionContext(direction=dx[:, 3:]) if criterion is AVR else None
        w_a = combined_weights(model, qs, prev, criterion, context).total
        w_n = combined_weights(model, qs, prev, criterion, context, numeric=True).total
        steps_a = np.array([wln_step(j, w, e) for j, w, e in zip(jac, w_a, dx, strict=True)])
        steps_n = np.array([wln_step(j, w, e) for j, w, e in zip(jac, w_n, dx, strict=True)])
        print(
            f"{criterion.name:<10}max |W_a - W_n| {np.abs(w_a - w_n).max():.2e}"
            f"   max |dq_a - dq_n| {np.abs(steps_a - steps_n).max():.2e} rad"
            f" (max |dq| {np.abs(steps_a).max():.2e})"
        )


if __name__ == "__main__":
    main()
