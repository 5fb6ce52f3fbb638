"""WLN weights: link (Tables 6.3-6.16), joint-limit (eqs. 6.12-6.17), gradient (6.19), combined."""

from __future__ import annotations

import numpy as np
import pytest
from rhubm_testing import random_q

import rhubm_qp
from rhubm_qp.criteria import GL, LM, LVR, CriterionContext
from rhubm_qp.criteria.weights import (
    JOINT_LIMIT_WEIGHT_CAP,
    WeightComponents,
    combined_weights,
    gradient_weights,
    joint_limit_potential,
    joint_limit_weights,
    link_weights,
)
from rhubm_qp.exceptions import CriterionError, JointLimitError

LOWER = np.deg2rad([-45.0, -26.0, -73.0, -74.0, 5.0, -175.0, 15.0, -60.0, -70.0, -10.0])
UPPER = np.deg2rad([39.0, 76.0, 73.0, 120.0, 150.0, 129.0, 140.0, 179.0, 155.0, 25.0])
MID = 0.5 * (LOWER + UPPER)


@pytest.mark.parametrize(
    ("mass", "printed"),
    [
        (86.0, ["52.35", "4.962", "2.167", "0.559"]),  # section 6.1.2 / method.md
        (68.0, ["41.39", None, "1.714", None]),
        (68.0, ["41.3916", None, "1.7136", None]),  # Tables 6.3 and 6.4 (subject S06)
    ],
)
def test_link_weights_reproduce_the_tables(mass, printed):
    weights = link_weights(rhubm_qp.Subject(height=1.75, mass=mass))
    groups = [weights[0:3], weights[3:6], weights[6:8], weights[8:10]]
    for group, text in zip(groups, printed, strict=True):
        assert np.all(group == group[0])
        if text is not None:  # equal to the printed digits
            decimals = len(text.split(".")[1])
            assert f"{group[0]:.{decimals}f}" == text


def test_potential_is_the_documented_formula_and_its_gradient_is_eq_6_14(rng):
    span = UPPER - LOWER
    for q in rng.uniform(LOWER + 0.05 * span, UPPER - 0.05 * span, size=(6, 10)):
        value, grad = joint_limit_potential(q, LOWER, UPPER)
        expected = np.sum(0.25 * span**2 / ((UPPER - q) * (q - LOWER)))
        assert value == pytest.approx(expected, rel=1e-12)
        h = 1e-7
        numeric = [
            (
                joint_limit_potential(q + h * e, LOWER, UPPER)[0]
                - joint_limit_potential(q - h * e, LOWER, UPPER)[0]
            )
            / (2 * h)
            for e in np.eye(10)
        ]
        np.testing.assert_allclose(grad, numeric, rtol=1e-6)
    value, grad = joint_limit_potential(MID, LOWER, UPPER)
    assert value == pytest.approx(10.0)  # each term is 1 at mid-range
    np.testing.assert_allclose(grad, 0.0, atol=1e-12)
    batch = joint_limit_potential(np.stack([MID, MID]), LOWER, UPPER)
    assert batch.value.shape == (2,) and batch.gradient.shape == (2, 10)


def test_potential_at_or_beyond_a_limit_is_infinite_not_nan():
    q = MID.copy()
    q[0], q[1] = LOWER[0], UPPER[1] + 0.1
    value, grad = joint_limit_potential(q, LOWER, UPPER)
    assert value == np.inf
    assert grad[0] == -np.inf and grad[1] == np.inf and np.all(np.isfinite(grad[2:]))


def test_joint_limit_weight_zero_at_mid_range_and_growing_toward_a_limit():
    np.testing.assert_allclose(joint_limit_weights(MID, LOWER, UPPER), 0.0, atol=1e-12)
    path = np.linspace(MID[6], UPPER[6] - 1e-3, 40)
    weights, q_prev = [], None
    for angle in path:
        q = MID.copy()
        q[6] = angle
        weights.append(joint_limit_weights(q, LOWER, UPPER, q_prev=q_prev)[6])
        q_prev = q
    assert np.all(np.diff(weights) > 0.0)
    assert weights[-1] > 1e3 and np.isfinite(weights[-1])
    # eq. 6.15 with a gain k
    q = MID.copy()
    q[6] = path[20]
    _, grad = joint_limit_potential(q, LOWER, UPPER)
    assert joint_limit_weights(q, LOWER, UPPER, k=2.5)[6] == pytest.approx(2.5 * abs(grad[6]))


def test_joint_limit_weight_is_zero_moving_away_and_none_means_approaching():
    toward, away = MID.copy(), MID.copy()
    toward[4], away[4] = LOWER[4] + 0.1, LOWER[4] + 0.2
    moving_away = joint_limit_weights(away, LOWER, UPPER, q_prev=toward)
    assert moving_away[4] == 0.0  # eq. 6.16
    approaching = joint_limit_weights(toward, LOWER, UPPER, q_prev=away)
    assert approaching[4] > 0.0
    assert joint_limit_weights(toward, LOWER, UPPER)[4] == approaching[4]  # q_prev None


def test_a_joint_that_stays_put_near_its_limit_keeps_its_weight(subject):
    """Eq. 6.15 covers a joint approaching its limit *or staying put*: only a joint whose
    |dH/dq| shrinks is moving away (eq. 6.16, weight 0). The elbow 3 deg below its 140 deg
    limit, unmoved: w = (qmax - qmin)^2 (2q - qmax - qmin) / (4 (qmax - q)^2 (q - qmin)^2)."""
    from rhubm_qp.criteria.weights import CombinedWeights

    q = MID.copy()
    q[6] = UPPER[6] - np.deg2rad(3.0)
    span, above, below = UPPER[6] - LOWER[6], UPPER[6] - q[6], q[6] - LOWER[6]
    expected = span**2 * (2 * q[6] - UPPER[6] - LOWER[6]) / (4 * above**2 * below**2)
    assert expected == pytest.approx(198.8, abs=0.1)
    assert joint_limit_weights(q, LOWER, UPPER, q_prev=q.copy())[6] == pytest.approx(expected)
    model = rhubm_qp.UpperBodyModel(subject, limits=(LOWER, UPPER))
    per_step = CombinedWeights(model)(q, q.copy()).joint_limit  # the WLN_CWM / QP hot path
    assert per_step[6] == pytest.approx(expected)
    batch = combined_weights(model, q, q_prev=q.copy()).joint_limit
    assert batch[6] == pytest.approx(expected)
    away = q.copy()
    away[6] -= np.deg2rad(0.5)
    assert joint_limit_weights(away, LOWER, UPPER, q_prev=q)[6] == 0.0  # moving away: 0


def test_joint_limit_weight_at_and_beyond_the_limits_is_finite():
    inside, at, beyond, further = (MID.copy() for _ in range(4))
    inside[9], at[9], beyond[9], further[9] = UPPER[9] - 0.01, UPPER[9], UPPER[9] + 0.05, 1.0
    for q, prev in ((at, inside), (beyond, at), (further, beyond), (beyond, None)):
        weights = joint_limit_weights(q, LOWER, UPPER, q_prev=prev)
        assert np.all(np.isfinite(weights))
        assert weights[9] == JOINT_LIMIT_WEIGHT_CAP  # C3: going (further) out
    assert joint_limit_weights(beyond, LOWER, UPPER, q_prev=further)[9] == 0.0  # C4: coming back
    assert joint_limit_weights(inside, LOWER, UPPER, q_prev=beyond)[9] == 0.0  # back inside
    assert joint_limit_weights(beyond, LOWER, UPPER, k=0.0)[9] == 0.0  # term off
    close = MID.copy()
    close[9] = UPPER[9] - 1e-12
    assert joint_limit_weights(close, LOWER, UPPER)[9] == JOINT_LIMIT_WEIGHT_CAP


def test_joint_limit_weights_batch_and_errors():
    qs = np.stack([MID, MID + 0.01, MID - 0.01])
    batch = joint_limit_weights(qs, LOWER, UPPER, q_prev=MID)
    for n in range(3):
        np.testing.assert_array_equal(
            batch[n], joint_limit_weights(qs[n], LOWER, UPPER, q_prev=MID)
        )
    with pytest.raises(JointLimitError, match="lower < upper"):
        joint_limit_weights(MID, UPPER, LOWER)
    with pytest.raises(JointLimitError, match="k"):
        joint_limit_weights(MID, LOWER, UPPER, k=-1.0)
    with pytest.raises(JointLimitError, match="q_prev"):
        joint_limit_weights(qs, LOWER, UPPER, q_prev=qs[:2])


def test_gradient_weights_are_eq_6_19(model, rng):
    context = CriterionContext(direction=[0.2, 0.9, -0.1], payload=0.9)
    for q in random_q(model, rng, 4):
        grad = LM.gradient(model, q)
        expected = np.where(grad <= 0.0, np.abs(grad), 0.0)
        np.testing.assert_array_equal(gradient_weights(model, q, LM), expected)
        np.testing.assert_array_equal(gradient_weights(model, q, "lm"), expected)
        # GL is minimised: the objective's gradient is -dGL/dq
        grad = GL.gradient(model, q, context)
        np.testing.assert_array_equal(
            gradient_weights(model, q, GL, context), np.where(grad >= 0.0, grad, 0.0)
        )
        numeric = gradient_weights(model, q, LVR, context, numeric=True)
        analytic = gradient_weights(model, q, LVR, context)
        np.testing.assert_allclose(numeric, analytic, atol=1e-7 * max(1.0, analytic.max()))
    with pytest.raises(CriterionError, match="LM, AM"):
        gradient_weights(model, q, "nope")


def test_combined_weights_are_eq_6_20(model, rng):
    qs = random_q(model, rng, 4)
    context = CriterionContext(direction=rng.normal(size=(4, 3)))
    parts = combined_weights(
        model,
        qs[1:],
        q_prev=qs[:-1],
        criterion=LVR,
        context=context.replace(direction=context.direction[1:]),
        A=2.0,
        B=3.0,
        k=0.5,
    )
    assert isinstance(parts, WeightComponents) and parts.total.shape == (3, 10)
    jl = joint_limit_weights(qs[1:], model.lower, model.upper, k=0.5, q_prev=qs[:-1])
    grad = gradient_weights(model, qs[1:], LVR, context.replace(direction=context.direction[1:]))
    np.testing.assert_array_equal(parts.joint_limit, jl)
    np.testing.assert_array_equal(parts.gradient, grad)
    np.testing.assert_array_equal(parts.link[0], model.link_weights)
    np.testing.assert_allclose(parts.total, model.link_weights + 2.0 * jl + 3.0 * grad)
    shares = parts.shares()
    np.testing.assert_allclose(shares.link + shares.joint_limit + shares.gradient, 1.0)
    np.testing.assert_allclose(shares.gradient, 3.0 * grad / parts.total)
    mean = parts.mean()
    np.testing.assert_allclose(mean.total, parts.total.mean(axis=0))
    single = combined_weights(model, qs[0])
    np.testing.assert_array_equal(single.gradient, 0.0)  # no criterion
    assert single.total.shape == (10,)
    np.testing.assert_array_equal(single.total, model.link_weights + single.joint_limit)
    with pytest.raises(JointLimitError, match="A"):
        combined_weights(model, qs[0], A=-1.0)
    with pytest.raises(CriterionError, match="B"):
        combined_weights(model, qs[0], B=float("nan"))


def test_combined_weights_at_the_anatomical_posture_are_finite(model):
    # q = 0 lies below the abduction and elbow-flexion limits of the default ranges
    parts = combined_weights(model, np.zeros(10), criterion=LM)
    assert np.all(np.isfinite(parts.total)) and np.all(parts.total > 0.0)
    assert parts.joint_limit[4] == JOINT_LIMIT_WEIGHT_CAP
