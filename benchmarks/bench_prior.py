"""Posture-prior prediction cost against the model's own kinematics, same process.

Per frame: ``ModelPrior.predict_one`` vs one ``PostureKinematics`` call (the hand pose and
Jacobian an IK iteration computes anyway). Batched: ``PosturePrior.predict`` over 1000 poses
vs ``model.hand_pose`` over the same poses. The prior is trained on synthetic postures with the
shipped design's size (300 RBF centres, 12 features, 13 targets).

Run: python benchmarks/bench_prior.py
"""

from __future__ import annotations

import time

import numpy as np

import rhubm_qp
from rhubm_qp.prior import TrainingTrial, train_prior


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
    span = model.upper - model.lower
    q = rng.uniform(model.lower + 0.1 * span, model.upper - 0.1 * span, size=(3000, 10))
    trials = [TrainingTrial(f"P{k}", model, q[k * 1000 : (k + 1) * 1000]) for k in range(3)]
    start = time.perf_counter()
    prior, _ = train_prior(trials, stride=1, n_centres=300, gammas=(2.0,), lams=(1e-3,))
    print(
        f"training on 3000 frames, 300 centres, one grid point: {time.perf_counter() - start:.2f} s"
    )
    hand = model.hand_pose(q[:1000])
    bound = prior.for_model(model)
    kin = model.single_kinematics()
    n = 1000
    per_prior = best_of(lambda: [bound.predict_one(hand[k]) for k in range(n)]) / n
    per_kin = best_of(lambda: [kin(q[k]) for k in range(n)]) / n
    print(
        f"per frame: prior {per_prior * 1e6:.1f} us, kinematics {per_kin * 1e6:.1f} us, "
        f"ratio {per_prior / per_kin:.2f}x"
    )
    batch_prior = best_of(lambda: prior.predict(model, hand)) / n
    batch_fk = best_of(lambda: model.hand_pose(q[:1000])) / n
    print(
        f"batched (1000): prior {batch_prior * 1e6:.2f} us/frame, hand_pose "
        f"{batch_fk * 1e6:.2f} us/frame, ratio {batch_prior / batch_fk:.2f}x"
    )


if __name__ == "__main__":
    main()
