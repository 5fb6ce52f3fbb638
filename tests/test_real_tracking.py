"""Tracking the hand trajectories of real trials (measured angles from the marker pipeline)."""

from __future__ import annotations

import numpy as np
import pytest
from rhubm_testing import UE_ADL, require_data

import rhubm_qp
from rhubm_qp.datasets import open_dataset


@pytest.fixture(scope="module")
def dataset():
    return open_dataset(require_data(UE_ADL))


@pytest.fixture(scope="module")
def drink(dataset):
    return dataset.load("ADL003", "drink", 1)


def test_every_frame_within_1mm_1deg_and_ln_moves_the_torso_more(drink):
    q0 = drink.q[0]
    results = {
        m: rhubm_qp.track(drink.model, drink.hand, q0, method=m, schedule="drink")
        for m in ("ln", "wln", "wln_cwm")
    }
    for name, r in results.items():
        assert r.converged.all() and not r.flags.any(), name
        assert r.position_error.max() <= 1e-3 and np.rad2deg(r.angle_error.max()) <= 1.0, name
        # the reached poses are the trial's hand poses
        reached = drink.model.hand_pose(r.q)
        np.testing.assert_allclose(reached[:, :3, 3], drink.hand[:, :3, 3], atol=1e-3)

    def torso_travel(r):
        return np.abs(np.diff(r.q[:, :3], axis=0)).sum()

    # the dissertation's central observation: link weights keep the heavy torso still
    assert torso_travel(results["ln"]) > 3 * torso_travel(results["wln"])


@pytest.mark.slow
def test_qp_with_hard_limits_never_leaves_them_on_any_shipped_trial(dataset):
    checked, flagged, frames = 0, 0, 0
    for trial in dataset.trials():
        model = trial.model
        r = rhubm_qp.track(model, trial.hand, trial.q[0], method="qp_cwm", schedule=trial.task)
        below = r.q < model.lower - 1e-9
        above = r.q > model.upper + 1e-9
        assert not (below.any() or above.any()), (trial.participant, trial.task, trial.number)
        ok = r.converged & (r.position_error <= 1e-3) & (r.angle_error <= np.deg2rad(1.0))
        assert np.all(ok | r.flags), (trial.participant, trial.task, trial.number)
        # flagged frames are allowed, not unbounded: at most 10 % of any trial (the worst,
        # ADL008 comb hair #1, has 4.5 %) and 1 % of all frames (0.07 % measured)
        assert r.flags.mean() <= 0.10, (trial.participant, trial.task, trial.number)
        checked, flagged, frames = checked + 1, flagged + int(r.flags.sum()), frames + r.flags.size
    assert checked == 64
    assert flagged / frames < 0.01
