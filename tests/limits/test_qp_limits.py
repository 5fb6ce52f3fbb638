"""The QP limits: boxes, their G dq <= h form, the criterion floor."""

from __future__ import annotations

import mink
import numpy as np
import pytest
from rhubm_testing import random_q

from rhubm_qp.criteria import Criterion
from rhubm_qp.exceptions import QPError
from rhubm_qp.ik import build_ik, solve_ik
from rhubm_qp.limits import (
    CriterionFloorLimit,
    JointPositionLimit,
    JointVelocityLimit,
    Limit,
    empty_constraint,
)
from rhubm_qp.tasks import HandPoseTask, JointWeightTask, Task, configuration_for


class ElbowHeight(Criterion):
    """A criterion defined only here: the elbow's height [m] (value only)."""

    name = "EH"
    maximize = False

    def evaluate(self, model, q, context):
        return model.landmarks(q)["elbow"][:, 1]


class TowardStep(Task):
    """A task defined only here: 1/2 |dq - step|^2 (error -step, Jacobian I)."""

    jacobian_is_derivative = False  # a regulariser toward a fixed step, not d e / d q

    def __init__(self, step):
        super().__init__(cost=np.ones(10))
        self.step = step

    def error_and_jacobian(self, kinematics, state=None):
        return -self.step, np.eye(10)


def kinematics(model, q):
    return model.single_kinematics().at(q)


def test_position_limit_inside(model, rng):
    limit = JointPositionLimit(model)
    q = random_q(model, rng, 1)[0]
    lb, ub = limit.bounds(kinematics(model, q), 1.0)
    np.testing.assert_allclose(lb, model.lower - q, rtol=0, atol=0)
    np.testing.assert_allclose(ub, model.upper - q, rtol=0, atol=0)
    G, h = limit.inequalities(kinematics(model, q), 1.0)
    dq = rng.uniform(lb, ub)
    assert np.all(G @ dq <= h)
    assert np.any(G @ (ub + 0.01) > h)


def test_position_limit_outside_allows_return_only(model):
    """A joint beyond its limit may stay or come back, never go further out; 0 is feasible."""
    limit = JointPositionLimit(model)
    q = 0.5 * (model.lower + model.upper)
    q[6] = model.upper[6] + 0.2
    q[2] = model.lower[2] - 0.1
    lb, ub = limit.bounds(kinematics(model, q), 1.0)
    assert ub[6] == 0.0 and lb[6] == model.lower[6] - q[6]
    assert lb[2] == 0.0 and ub[2] == model.upper[2] - q[2]
    assert np.all(lb <= 0.0) and np.all(ub >= 0.0)


def test_position_limit_gain_and_margin(model):
    limit = JointPositionLimit(model, gain=0.5, margin=0.01)
    q = 0.5 * (model.lower + model.upper)
    lb, ub = limit.bounds(kinematics(model, q), 1.0)
    np.testing.assert_allclose(ub, 0.5 * (model.upper - 0.01 - q))
    np.testing.assert_allclose(lb, 0.5 * (model.lower + 0.01 - q))
    with pytest.raises(QPError, match="gain"):
        JointPositionLimit(model, gain=0.0)
    with pytest.raises(QPError, match="margin"):
        JointPositionLimit(model, margin=10.0)
    unbound = JointPositionLimit(margin=10.0)  # no model yet: checked on the first step
    with pytest.raises(QPError, match="margin"):
        unbound.bounds(kinematics(model, q), 1.0)


def test_velocity_limit(model):
    limit = JointVelocityLimit(model, {"elbow_flexion": 2.0})
    lb, ub = limit.bounds(kinematics(model, np.zeros(10)), 0.01)
    assert ub[6] == pytest.approx(0.02) and lb[6] == pytest.approx(-0.02)
    assert np.isinf(ub[0])
    lb, ub = JointVelocityLimit(model, 1.5).bounds(kinematics(model, np.zeros(10)), 0.1)
    np.testing.assert_allclose(ub, 0.15)
    with pytest.raises(QPError, match="unknown joints"):
        JointVelocityLimit(model, {"knee": 1.0})
    with pytest.raises(QPError, match="> 0"):
        JointVelocityLimit(model, 0.0)


def test_velocity_limit_binds_in_qp(model, rng):
    q = random_q(model, rng, 1)[0]
    kin = kinematics(model, q)
    hand = HandPoseTask(model, 10.0, 10.0)
    hand.set_error(np.r_[0.05, 0.0, 0.0, 0.0, 0.0, 0.0])
    problem = build_ik(
        kin, [JointWeightTask(model, "identity"), hand], limits=[JointVelocityLimit(model, 0.01)]
    )
    dq = solve_ik(problem, "daqp")
    assert np.max(np.abs(dq)) <= 0.01 + 1e-15
    assert np.isclose(np.max(np.abs(dq)), 0.01)


def test_empty_constraint():
    G, h = empty_constraint()
    assert G.shape == (0, 10) and h.shape == (0,)


def test_criterion_floor(model, rng):
    """Keep the elbow below a ceiling: a step that would raise it past the bound is cut."""
    q = random_q(model, rng, 1)[0]
    kin = kinematics(model, q)
    height = float(ElbowHeight().value(model, q))
    limit = CriterionFloorLimit(model, ElbowHeight(), height + 1e-3, side="below")
    G, h = limit.inequalities(kin, 1.0)
    assert G.shape == (1, 10) and h[0] == pytest.approx(1e-3)
    grad = -G[0]  # "below": -grad b = grad f
    fd = np.array(
        [
            (ElbowHeight().value(model, q + 1e-6 * e) - ElbowHeight().value(model, q - 1e-6 * e))
            / 2e-6
            for e in np.eye(10)
        ]
    )
    np.testing.assert_allclose(-grad, fd, atol=1e-8)
    # A QP that would raise the elbow: pull dq toward a step up the gradient.
    push = TowardStep(0.02 * fd / np.linalg.norm(fd))
    free = solve_ik(build_ik(kin, [push]), "daqp")
    assert fd @ free > 1e-3  # the unconstrained step raises the elbow by more than 1 mm
    capped = solve_ik(build_ik(kin, [push], limits=[limit]), "daqp")
    assert fd @ capped <= 1e-3 + 1e-12
    assert isinstance(limit, mink.Limit)


def test_criterion_floor_validation(model):
    with pytest.raises(QPError, match="criterion"):
        CriterionFloorLimit(model, object(), 0.0)
    with pytest.raises(QPError, match="side"):
        CriterionFloorLimit(model, ElbowHeight(), 0.0, side="left")


def test_limits_work_with_mink(model, rng):
    """mink.solve_ik with our limits keeps q + dq inside (mink's own limit API)."""
    q = random_q(model, rng, 1)[0]
    configuration = configuration_for(model, q)
    hand = HandPoseTask(model)
    hand.set_target(model.hand_pose(random_q(model, rng, 1)[0]))
    limits: list[Limit] = [JointPositionLimit(model), JointVelocityLimit(model, 0.2)]
    v = mink.solve_ik(
        configuration, [hand, JointWeightTask(model, "link")], 1.0, "daqp", limits=limits
    )
    assert np.all(q + v <= model.upper + 1e-12) and np.all(q + v >= model.lower - 1e-12)
    assert np.max(np.abs(v)) <= 0.2 + 1e-9
