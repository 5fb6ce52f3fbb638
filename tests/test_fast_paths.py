"""The single-posture fast paths equal the public, checked functions (to 1e-12, or bit for bit).

Criteria (``value_at``, ``gradient_at``), weights (:class:`CombinedWeights` against
:func:`combined_weights`), the WLN_CWM step with the tracker's kinematics, and the QP_CWM step
with MuJoCo's Jacobian, at random postures inside, at and beyond the joint limits.
"""

from __future__ import annotations

import numpy as np
import pytest
from rhubm_testing import random_q

import rhubm_qp
from rhubm_qp.body.kinematics import dh_frames
from rhubm_qp.criteria import AVR, CRITERIA, GL, LM, LVR, PAYLOADS, Criterion, CriterionContext
from rhubm_qp.criteria.weights import CombinedWeights, combined_weights
from rhubm_qp.exceptions import CriterionError, InvalidConfigurationError, JointLimitError
from rhubm_qp.ik import WLNCWM, StepState, qp_method
from rhubm_qp.ik.least_norm import VARIABLE_DAMPING, wln_step

ALL = tuple(CRITERIA.values())  # a new criterion in CRITERIA is tested automatically
DIRECTIONAL = (LVR, AVR, rhubm_qp.criteria.LMA, rhubm_qp.criteria.AMA)


class HandHeight(Criterion):
    """A user criterion written with its value only (no single-posture override)."""

    name = "HH"

    def evaluate(self, model, q, context):
        return (dh_frames(model.geometry, q)[:, 10] @ model.transform_10_to_hand)[:, 1, 3]


def random_error(rng):
    return rng.normal(size=6) * np.r_[2e-3, 2e-3, 2e-3, 1e-2, 1e-2, 1e-2]


# ------------------------------------------------------------------------------- criteria
def single_contexts(rng):
    """Contexts of every kind the fast path handles: 3- and 6-vectors, one row, at rest,
    custom joint weights, a payload."""
    return [
        CriterionContext(direction=rng.normal(size=3), payload=PAYLOADS["half_jug"]),
        CriterionContext(direction=rng.normal(size=6)),
        CriterionContext(direction=rng.normal(size=(1, 3)), weights=rng.uniform(0.5, 9.0, 10)),
        CriterionContext(direction=np.zeros(3)),
    ]


@pytest.mark.parametrize("criterion", ALL, ids=lambda c: c.name)
def test_single_posture_paths_equal_the_public_ones(model, rng, criterion):
    kinematics = model.single_kinematics()
    wide = rng.uniform(model.lower, model.upper, size=(6, 10))
    for q in np.concatenate([random_q(model, rng, 6), wide, np.zeros((1, 10))]):
        kinematics(q)
        for context in single_contexts(rng):
            value = criterion.value(model, q, context)
            gradient = criterion.gradient(model, q, context)
            scale = max(1.0, abs(value), float(np.abs(gradient).max()))
            fast_value = criterion.value_at(model, kinematics, context)
            assert fast_value == pytest.approx(value, rel=1e-12, abs=1e-12 * scale)
            fast_gradient = criterion.gradient_at(model, kinematics, context)
            assert fast_gradient.shape == (10,)
            np.testing.assert_allclose(fast_gradient, gradient, rtol=1e-12, atol=1e-12 * scale)


@pytest.mark.parametrize("criterion", DIRECTIONAL, ids=lambda c: c.name)
def test_single_posture_paths_raise_as_the_public_ones(model, rng, criterion):
    kinematics = model.single_kinematics()
    kinematics(random_q(model, rng, 1)[0])
    with pytest.raises(CriterionError, match="direction"):
        criterion.gradient_at(model, kinematics, None)
    with pytest.raises(CriterionError, match="rows"):
        criterion.value_at(model, kinematics, CriterionContext(direction=np.ones((2, 3))))


def test_a_value_only_criterion_falls_back_on_one_posture(model, rng):
    criterion, kinematics = HandHeight(), model.single_kinematics()
    for q in random_q(model, rng, 3):
        kinematics(q)
        assert criterion.value_at(model, kinematics, None) == criterion.value(model, q)
        np.testing.assert_array_equal(
            criterion.gradient_at(model, kinematics, None), criterion.gradient(model, q)
        )


# -------------------------------------------------------------------------------- weights
def postures_near_limits(model, rng, n):
    """Inside, beyond and exactly at the limits: every case of eqs. 6.13-6.17."""
    span = model.upper - model.lower
    q = rng.uniform(model.lower - 0.2 * span, model.upper + 0.2 * span, size=(n, 10))
    at = rng.random(q.shape) < 0.15
    q[at] = np.where(rng.random(q.shape) < 0.5, model.lower, model.upper)[at]
    return q


@pytest.mark.parametrize(("A", "B", "k"), [(1.0, 1.0, 1.0), (2.0, 0.5, 1.5), (1.0, 1.0, 0.0)])
def test_combined_weights_object_equals_the_function(model, rng, A, B, k):
    weights = CombinedWeights(model, A=A, B=B, k=k)
    kinematics = model.single_kinematics()
    qs = np.concatenate([random_q(model, rng, 20), postures_near_limits(model, rng, 20)])
    criteria = [None, *CRITERIA.values(), "lvr"]
    for i, q in enumerate(qs):
        q_prev = None if i % 5 == 0 else q + rng.normal(scale=0.05, size=10)
        criterion = criteria[i % len(criteria)]
        context = CriterionContext(direction=rng.normal(size=6), payload=0.5)
        expected = combined_weights(model, q, q_prev, criterion, context, A=A, B=B, k=k)
        own = weights(q, q_prev, criterion, context)  # its own kinematics
        given = weights(q, q_prev, criterion, context, kinematics.at(q))  # the caller's
        for parts in (own, given):
            np.testing.assert_array_equal(parts.link, expected.link)
            np.testing.assert_array_equal(parts.joint_limit, expected.joint_limit)
            scale = max(1.0, float(np.abs(expected.gradient).max()))
            np.testing.assert_allclose(parts.gradient, expected.gradient, atol=1e-12 * scale)
            np.testing.assert_allclose(parts.total, expected.total, rtol=1e-12)
            assert (parts.A, parts.B) == (expected.A, expected.B)


def test_combined_weights_object_checks_what_it_cannot_take(model, rng):
    weights = CombinedWeights(model)
    q = random_q(model, rng, 2)
    with pytest.raises(InvalidConfigurationError, match="non-finite"):
        weights(np.full(10, np.nan))
    with pytest.raises(InvalidConfigurationError, match="degrees"):
        weights(np.full(10, 90.0), criterion=LM)
    with pytest.raises(InvalidConfigurationError, match="degrees"):
        weights(q[0], np.full(10, 90.0))
    with pytest.raises(JointLimitError, match="q_prev"):
        weights(q[0], np.zeros((3, 10)))
    with pytest.raises(CriterionError, match="direction"):
        weights(q[0], criterion=LVR)
    with pytest.raises(JointLimitError, match="k"):
        CombinedWeights(model, k=-1.0)
    batch = weights(q, q[::-1], LM)  # a batch goes to the checked function
    expected = combined_weights(model, q, q[::-1], LM)
    np.testing.assert_array_equal(batch.total, expected.total)
    assert not weights(q[0]).link.flags.writeable  # shared between calls: read-only


def test_combined_weights_object_numeric_gradient_is_eq_6_19(model, rng):
    weights = CombinedWeights(model, numeric=True)
    for criterion in (LM, LVR, GL):
        for q in random_q(model, rng, 3):
            context = CriterionContext(direction=rng.normal(size=3), payload=1.0)
            numeric = weights(q, None, criterion, context).gradient
            expected = combined_weights(model, q, None, criterion, context, numeric=True)
            analytic = combined_weights(model, q, None, criterion, context).gradient
            scale = max(1.0, float(np.abs(analytic).max()))
            np.testing.assert_allclose(numeric, expected.gradient, atol=1e-7 * scale)
            np.testing.assert_allclose(numeric, analytic, atol=1e-6 * scale)


# ----------------------------------------------------------------------- the closed form
def test_wln_cwm_reuses_the_trackers_kinematics(model, rng):
    kinematics = model.single_kinematics()
    analytic, numeric = WLNCWM(), WLNCWM(numeric=True)
    for i, q in enumerate(rng.uniform(model.lower, model.upper, size=(6, 10))):
        q_prev = q + rng.normal(scale=0.05, size=10)
        dx = random_error(rng)
        criterion = (LM, AVR, GL)[i % 3]
        context = CriterionContext(direction=dx, payload=0.5)
        plain = StepState(q_prev=q_prev, criterion=criterion, context=context)
        _, jacobian = kinematics(q)
        tracked = StepState(q_prev, criterion, context, jacobian=jacobian, kinematics=kinematics)
        expected = combined_weights(model, q, q_prev, criterion, context)
        reference = wln_step(model.jacobian(q), dx, expected.total, damping=VARIABLE_DAMPING)
        for state in (plain, tracked):
            result = analytic.step(model, q, dx, state)
            np.testing.assert_allclose(result.weights.total, expected.total, rtol=1e-12)
            np.testing.assert_allclose(result.dq, reference, rtol=0, atol=1e-12)
        assert kinematics.jacobian is jacobian  # used as it was, not recomputed
        np.testing.assert_allclose(numeric.step(model, q, dx, tracked).dq, reference, atol=1e-9)


# ---------------------------------------------------------------------------------- the QP
@pytest.mark.parametrize("criterion", [LM, AVR, GL], ids=lambda c: c.name)
def test_cwm_kinematics_from_the_tracker_or_mujoco_agree(model, rng, criterion):
    """The cwm weights and terms from MuJoCo's Jacobian (frames computed only for GL) equal
    those from the tracker's kinematics and the public combined_weights."""
    method = qp_method("cwm", criteria=[(criterion, 0.5)], floors=[(criterion, -1.0)])
    kinematics = model.single_kinematics()
    for q in random_q(model, rng, 4):
        error6 = random_error(rng)
        context = CriterionContext(direction=error6[3:], payload=0.5)
        base = dict(q_prev=q - rng.normal(size=10) * 1e-2, criterion=criterion, context=context)
        own = method.step(model, q, error6, StepState(**base))
        _, jacobian = kinematics(q)
        tracked = StepState(**base, jacobian=jacobian, kinematics=kinematics)
        problem = method.build(model, q, error6, tracked)
        expected = combined_weights(model, q, base["q_prev"], criterion, context).total
        np.testing.assert_allclose(np.diag(problem.P), expected, rtol=1e-12)
        np.testing.assert_allclose(method.step(model, q, error6, tracked).dq, own.dq, atol=1e-10)
        np.testing.assert_allclose(own.weights.total, expected, rtol=1e-12)
