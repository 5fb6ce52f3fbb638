"""The joint-limit weights (eqs. 6.12-6.16) slow a joint that a trajectory pushes into its limit."""

from __future__ import annotations

import numpy as np

import rhubm_qp


def test_wln_cwm_slows_the_elbow_approaching_its_limit(model):
    n = 160
    q = np.tile(model.ranges.middle, (n, 1))
    q[:, 4] = np.deg2rad(40.0)  # arm elevated: away from the hanging-arm singularity
    mid = np.rad2deg(model.ranges.middle[6])
    elbow = np.deg2rad(np.linspace(mid, 150.0, n))  # from mid-range past the 140 deg limit
    q[:, 6] = elbow
    hand = model.hand_pose(q)
    link_only = rhubm_qp.track(model, hand, q[0], method="wln")
    with_limits = rhubm_qp.track(model, hand, q[0], method="wln_cwm")  # no schedule: B W_grad = 0
    upper = model.upper[6]
    # the joint-limit weight is zero at the start and grows as the elbow nears its limit ...
    jl = with_limits.weights[:, 1, 6]  # NaN where no step was taken (a met target)
    first = jl[np.isfinite(jl)][0]
    assert first < 1e-2 and np.nanmax(jl) > 100 * max(first, 1e-9)
    # ... so the elbow moves less and less than with link weights alone as it nears the limit
    step_link = np.abs(np.diff(link_only.q[:, 6]))
    step_jl = np.abs(np.diff(with_limits.q[:, 6]))
    target = np.rad2deg(elbow[1:])

    def ratio(lo, hi):
        band = (target > lo) & (target < hi)
        return step_jl[band].mean() / step_link[band].mean()

    far, near = ratio(90.0, 110.0), ratio(135.0, 140.0)
    assert near < far < 1.0
    assert near < 0.85
    assert with_limits.q[:, 6].max() < link_only.q[:, 6].max() < upper
    # and the hand still tracks wherever it can without the elbow
    assert with_limits.converged[: int(0.5 * n)].all()
