"""Shared test helpers (importable from every test folder: pytest's pythonpath has tests/)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import rhubm_qp

SHARED_DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data"
UE_ADL = SHARED_DATA / "ue_adl"
BOXLIFT = SHARED_DATA / "pyomeca_boxlifting"


def random_q(model: rhubm_qp.UpperBodyModel, rng: np.random.Generator, n: int) -> np.ndarray:
    """Random postures strictly inside the limits (5 % margin)."""
    span = model.upper - model.lower
    return rng.uniform(model.lower + 0.05 * span, model.upper - 0.05 * span, size=(n, 10))


def rtb_robot(model: rhubm_qp.UpperBodyModel):  # -> roboticstoolbox.DHRobot (optional dep)
    """roboticstoolbox-python's modified-DH robot of ``model`` (skips without roboticstoolbox)."""
    rtb = pytest.importorskip("roboticstoolbox")
    from spatialmath import SE3

    links = [
        rtb.RevoluteMDH(
            alpha=float(model.alpha[i]),
            a=float(model.a[i]),
            d=float(model.d[i]),
            offset=float(model.offset[i]),
            flip=bool(model.sign[i] < 0),
        )
        for i in range(10)
    ]
    return rtb.DHRobot(
        links,
        base=SE3(model.transform_base_to_dh0, check=False),
        tool=SE3(model.transform_10_to_hand, check=False),
    )


def require_data(path: Path) -> Path:
    """Skip the test when ../shared/data is not laid out beside the project."""
    if not path.exists():
        pytest.skip(f"shared data not found at {path}")
    return path


_TINY_PRIORS: dict[int, object] = {}


def tiny_prior(model: rhubm_qp.UpperBodyModel):  # -> rhubm_qp.prior.PosturePrior
    """A small posture prior trained on two synthetic "participants" (smooth random postures
    of ``model``): for tests of the terms that read a prior, not for its accuracy."""
    key = id(model)
    if key not in _TINY_PRIORS:
        from rhubm_qp.prior import TrainingTrial, train_prior

        rng = np.random.default_rng(7)
        trials = []
        for person in ("P1", "P2"):
            for task in ("drink", "forward_reach"):
                steps = rng.normal(0.0, 0.02, size=(200, 10)).cumsum(axis=0)
                middle = 0.5 * (model.lower + model.upper)
                span = 0.3 * (model.upper - model.lower)
                q = middle + span * np.tanh(steps)
                time = np.arange(200) * 0.01
                trials.append(TrainingTrial(person, model, q, task, None, time, "R", 1))
        prior, _ = train_prior(trials, stride=2, n_centres=20, gammas=(2.0,), lams=(1e-3,))
        from rhubm_qp.prior.lookup import build_lookup

        _TINY_PRIORS[key] = prior.with_lookup(build_lookup(trials, stride=4))
    return _TINY_PRIORS[key]
