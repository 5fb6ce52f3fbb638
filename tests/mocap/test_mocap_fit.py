"""The model fit on synthetic targets made by the model itself: it must give q back."""

from __future__ import annotations

import numpy as np
import pytest

import rhubm_qp
from rhubm_qp.datasets.mocap import FitError, FitTargets, FitWeights, fit_model
from rhubm_qp.datasets.mocap.initial import fill_unwrapped, unwrap_columns
from rhubm_qp.datasets.mocap.residuals import FitResiduals

DEG = np.pi / 180.0


@pytest.fixture(scope="module")
def arm() -> rhubm_qp.UpperBodyModel:
    return rhubm_qp.UpperBodyModel(rhubm_qp.Subject(height=1.75, mass=70.0, name="fit"))


def smooth_q(n: int = 200, seed: int = 0) -> np.ndarray:
    """A smooth trajectory of anatomically ordinary postures [rad]."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, 1.0, n)[:, None]
    centre = np.deg2rad([2, 5, -3, 40, 50, -20, 70, 90, 10, 5])
    amp = np.deg2rad([3, 5, 5, 30, 25, 30, 40, 50, 20, 8])
    phase = rng.uniform(0, 2 * np.pi, 10)
    return centre + amp * np.sin(2 * np.pi * t * rng.uniform(0.5, 1.5, 10) + phase)


def targets_from(model: rhubm_qp.UpperBodyModel, q: np.ndarray) -> FitTargets:
    lm = model.landmarks(q)
    rot = model.segment_rotations(q)
    return FitTargets(
        shoulder=lm["shoulder"],
        elbow=lm["elbow"],
        wrist=lm["wrist"],
        rotations={k: rot[k] for k in ("humerus", "forearm", "hand")},
        torso=q[:, :3].copy(),
    )


def test_fit_gives_back_the_angles_that_made_the_targets(arm) -> None:
    q = smooth_q()
    fit = fit_model(arm, targets_from(arm, q))
    assert fit.converged.all() and not fit.flags.any()
    assert np.max(fit.elbow_error) < 1e-5 and np.max(fit.wrist_error) < 1e-5
    assert np.max(fit.hand_angle_error) < 1e-4
    np.testing.assert_allclose(fit.q, q, atol=1e-4)


def test_a_wrong_torso_prior_gives_way_to_the_measured_shoulder(arm) -> None:
    q = smooth_q(seed=4)
    tg = targets_from(arm, q)
    off = FitTargets(tg.shoulder, tg.elbow, tg.wrist, tg.rotations, q[:, :3] + np.deg2rad(5.0))
    fit = fit_model(arm, off)
    # The shoulder position fixes two of the three torso angles; a turn about the line from the
    # lumbar base to the shoulder leaves the shoulder in place (the shoulder joints undo it for
    # the arm), so that one keeps the prior's value.
    assert np.max(fit.shoulder_error) < 1e-3 and np.max(fit.wrist_error) < 2e-3
    assert np.max(np.abs(fit.q[:, :3] - q[:, :3])) < np.deg2rad(5.0)
    lumbar_to_shoulder = arm.landmarks(fit.q)["shoulder"]
    truth = arm.landmarks(q)["shoulder"]
    np.testing.assert_allclose(lumbar_to_shoulder, truth, atol=1e-3)


def test_fixed_torso_is_held(arm) -> None:
    q = smooth_q(50, seed=1)
    tg = targets_from(arm, q)
    fit = fit_model(arm, tg, torso="fixed")
    np.testing.assert_allclose(fit.q[:, :3], q[:, :3], atol=1e-12)


def test_analytic_jacobian_matches_finite_differences(arm) -> None:
    q = smooth_q(20, seed=2)
    tg = targets_from(arm, q + 0.05)  # residuals away from zero
    problem = FitResiduals(arm, tg, FitWeights(position=0.7, humerus=0.2, forearm=0.3, hand=0.4))
    _, jac = problem.evaluate(q, jacobian=True)
    assert jac is not None
    h = 1e-6
    for i in range(10):
        dq = np.zeros(10)
        dq[i] = h
        rp, _ = problem.evaluate(q + dq, jacobian=False)
        rm, _ = problem.evaluate(q - dq, jacobian=False)
        np.testing.assert_allclose(jac[:, :, i], (rp - rm) / (2 * h), atol=1e-7)


def test_through_the_hanging_arm_singularity_angles_stay_continuous(arm) -> None:
    n = 300
    t = np.linspace(-1.0, 1.0, n)
    q = np.zeros((n, 10))
    q[:, 3] = np.deg2rad(30.0) + 1.5 * t  # plane of elevation sweeps ...
    q[:, 4] = np.deg2rad(0.5) + np.deg2rad(20.0) * t**2  # ... while the arm passes hanging
    q[:, 5] = np.deg2rad(-20.0) - 1.5 * t
    q[:, 6] = np.deg2rad(60.0)
    q[:, 7] = np.deg2rad(80.0)
    fit = fit_model(arm, targets_from(arm, q))
    jumps = np.abs(np.diff(fit.q, axis=0)).max(axis=0)
    assert np.all(jumps < np.deg2rad(10.0)), np.rad2deg(jumps)
    # what the data determine is reproduced: positions, hand, and q4 + q6 near the singularity
    assert np.max(fit.wrist_error) < 1e-3 and np.max(fit.hand_angle_error) < 1e-2
    np.testing.assert_allclose(fit.q[:, 3] + fit.q[:, 5], q[:, 3] + q[:, 5], atol=0.05)


def test_frames_without_measurements_are_flagged_and_stay_finite(arm) -> None:
    q = smooth_q(100, seed=3)
    tg = targets_from(arm, q)
    tg.rotations["hand"][40:70] = np.nan  # hand cluster lost for 30 frames
    for arr in (
        tg.shoulder,
        tg.elbow,
        tg.wrist,
        tg.rotations["humerus"],
        tg.rotations["forearm"],
        tg.rotations["hand"],
    ):
        arr[80:83] = np.nan  # nothing measured
    fit = fit_model(arm, tg)
    assert np.all(np.isfinite(fit.q))
    assert fit.flags[40:70].all() and fit.flags[80:83].all()
    assert not fit.flags[:40].any() and not fit.flags[90:].any()
    np.testing.assert_allclose(fit.q[:40, 3:], q[:40, 3:], atol=5e-3)


def test_fit_refuses_what_it_cannot_fit(arm) -> None:
    q = smooth_q(10)
    tg = targets_from(arm, q)
    tg.rotations["humerus"][:] = np.nan
    with pytest.raises(FitError, match="humerus"):
        fit_model(arm, tg)
    with pytest.raises(FitError, match="torso"):
        fit_model(arm, targets_from(arm, q), torso="free")  # type: ignore[arg-type]
    bad = targets_from(arm, q)
    with pytest.raises(FitError, match="shapes"):
        fit_model(arm, FitTargets(bad.shoulder[:5], bad.elbow, bad.wrist, bad.rotations, bad.torso))


def test_unwrap_helpers_remove_two_pi_jumps() -> None:
    a = np.deg2rad(np.array([170.0, 179.0, -178.0, -170.0]))
    out = unwrap_columns(a[:, None], centre=np.array([np.pi]))
    assert np.all(np.abs(np.diff(out[:, 0])) < np.deg2rad(10))
    assert np.all(out > 0)
    filled = fill_unwrapped(a, np.array([True, True, False, True]))
    assert np.all(np.abs(np.diff(filled)) < np.deg2rad(10))
