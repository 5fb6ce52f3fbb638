"""Batched model calls vs a Python loop of single calls, same process (goal: >= 20x).

Run: python benchmarks/bench_model.py
"""

from __future__ import annotations

import time

import numpy as np

import rhubm_qp


def best_of(fn, repeat: int = 5) -> float:
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times)


def main() -> None:
    model = rhubm_qp.UpperBodyModel(rhubm_qp.Subject(height=1.75, mass=70.0))
    rng = np.random.default_rng(0)
    q = rng.uniform(model.lower, model.upper, size=(1000, 10))
    print(f"{'call':12s} {'loop [ms]':>10s} {'batch [ms]':>11s} {'ratio':>7s}")
    for name in ("hand_pose", "jacobian", "landmarks"):
        fn = getattr(model, name)
        loop = best_of(lambda fn=fn: [fn(row) for row in q])
        batch = best_of(lambda fn=fn: fn(q))
        print(f"{name:12s} {loop * 1e3:10.2f} {batch * 1e3:11.2f} {loop / batch:6.1f}x")


if __name__ == "__main__":
    main()
