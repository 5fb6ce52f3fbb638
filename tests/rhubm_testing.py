"""Shared test helpers (importable from every test folder: pytest's pythonpath has tests/)."""

from __future__ import annotations

import os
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


#: Every skip for missing shared data starts with this (conftest.py counts them in one line).
DATA_SKIP = "shared data not found"
#: With this environment variable set to 1 (``.ci/run`` sets it), missing data fail the test.
REQUIRE_DATA = "RHUBM_REQUIRE_DATA"


def require_data(path: Path) -> Path:
    """``path`` (a file or folder of ``../shared/data``) if it exists; else skip the test, or
    fail it when ``RHUBM_REQUIRE_DATA=1`` (CI: no test may skip green for want of data)."""
    if not path.exists():
        message = f"{DATA_SKIP} at {path} (../shared beside the checkout)"
        if os.environ.get(REQUIRE_DATA) == "1":
            pytest.fail(f"{message}; {REQUIRE_DATA}=1 makes that an error", pytrace=False)
        pytest.skip(message)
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


#: The dissertation's full text (for its printed tables), beside the data.
DISSERTATION = SHARED_DATA.parent / "seed" / "000_2110afb25c740a92.txt"


def hand_cluster_in_hand_frame(trial, hand: np.ndarray | None = None) -> np.ndarray:
    """The hand cluster's four markers (``<side>HAN1-4``, read from the trial's raw marker file)
    in the coordinates of the hand frame ``hand`` (default ``trial.hand``) [m], (N, 4, 3).

    The markers sit on the back of the hand: if ``hand`` is where the hand is, they keep their
    place in its frame (to the skin's give and the fit's error), whatever the arm does. This
    reads the markers themselves, not what the fit was given, so it checks ``trial.hand``
    against the motion capture, independently of the model's forward kinematics."""
    hand = trial.hand if hand is None else hand
    raw = trial.raw
    columns = [raw.index(f"{trial.side}HAN{i}") for i in range(1, 5)]
    markers = trial.motion.base.points(raw.positions[:, columns])  # lab -> base frame
    return np.einsum("nji,nmj->nmi", hand[:, :3, :3], markers - hand[:, None, :3, 3])


def hand_cluster_spread(trial, hand: np.ndarray | None = None) -> float:
    """Largest st.d. over the trial of one hand-cluster marker coordinate in the hand frame [m]."""
    return float(np.nanmax(np.nanstd(hand_cluster_in_hand_frame(trial, hand), axis=0)))
