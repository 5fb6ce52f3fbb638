"""Time per tracking iteration of each step method, same process (goal: WLN_CWM under ~80 us).

    python benchmarks/bench_track.py [--cycles 10]

The trajectory: every joint on a sinusoid around mid-range (30 % of its half-range, random
phases), 40 points per cycle and ``--cycles`` cycles, so that a point takes about four
iterations at the default 1 mm / 1 deg; ``rhubm_qp.track`` from the first point, 1.75 m, 70 kg.
A tracking iteration is the whole run divided by the iterations it took (every point's final
convergence check and the per-point work included), best of 5 runs, the methods interleaved.
``wln_cwm`` and ``qp_cwm`` also run with the "drinking" schedule (LM and AVR phases: a
criterion-gradient weight at every step).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import rhubm_qp
from rhubm_qp.ik.phases import load_schedule


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cycles", type=int, default=10, help="cycles of 40 points")
    args = parser.parse_args()

    model = rhubm_qp.UpperBodyModel(rhubm_qp.Subject(height=1.75, mass=70.0))
    rng = np.random.default_rng(11)
    t = np.linspace(0.0, 2.0 * np.pi * args.cycles, 40 * args.cycles)[:, None]
    mid, half = 0.5 * (model.lower + model.upper), 0.5 * (model.upper - model.lower)
    q_path = mid + 0.3 * half * np.sin(t + rng.uniform(0.0, 2.0 * np.pi, 10))
    hand = model.hand_pose(q_path)
    drinking = load_schedule("drinking")  # loaded once: not part of the timing
    cases = [
        ("ln", None),
        ("wln", None),
        ("wln_cwm", None),
        ("wln_cwm", drinking),
        ("qp_cwm", drinking),
    ]
    best = [float("inf")] * len(cases)
    iterations = [0] * len(cases)
    for _ in range(5):
        for i, (method, schedule) in enumerate(cases):
            start = time.perf_counter()
            result = rhubm_qp.track(model, hand, q_path[0], method=method, schedule=schedule)
            best[i] = min(best[i], time.perf_counter() - start)
            iterations[i] = int(result.iterations.sum())
    print(f"{len(hand)} points; per tracking iteration, best of 5 runs")
    print(f"{'method':10s} {'schedule':10s} {'iterations':>10s} {'us / iteration':>15s}")
    for (method, schedule), seconds, n in zip(cases, best, iterations, strict=True):
        name = "none" if schedule is None else schedule.name
        print(f"{method:10s} {name:10s} {n:10d} {seconds / n * 1e6:15.1f}")


if __name__ == "__main__":
    main()
