"""The QP tasks: Jacobians against finite differences, both kinematics routes, closed forms."""

from __future__ import annotations

import math

import mink
import mujoco
import numpy as np
import pytest
from rhubm_testing import random_q

from rhubm_qp.body.rotations import pose_error
from rhubm_qp.criteria import Criterion
from rhubm_qp.exceptions import QPError
from rhubm_qp.ik import StepState
from rhubm_qp.tasks import (
    HAND_SITE,
    CriterionTask,
    HandPoseTask,
    JointLimitPotentialTask,
    JointWeightTask,
    configuration_for,
)
from rhubm_qp.tasks.criterion_task import project_cost
from rhubm_qp.tasks.joint_limit_potential_task import potential_derivatives


class HandHeight(Criterion):
    """A criterion defined only here (value only): the palm centre's height [m]."""

    name = "HH"
    maximize = True

    def evaluate(self, model, q, context):
        return model.landmarks(q)["hand"][:, 1]


class ElbowHeight(HandHeight):
    """The elbow's height: not a function of the hand pose alone (it has a null-space part)."""

    name = "EH"

    def evaluate(self, model, q, context):
        return model.landmarks(q)["elbow"][:, 1]


@pytest.fixture(scope="module")
def configuration(model):
    return configuration_for(model)


def kinematics_at(configuration, q, model=None):
    """The step's kinematics record as the QP method builds it without a tracker: MuJoCo's
    hand Jacobian (``mj_jacSite`` on ``model.mjcf()``), adopted by a PostureKinematics."""
    configuration.update(q)
    mj_model, data = configuration.model, configuration.data
    site = mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_SITE, HAND_SITE)
    jacobian = np.empty((6, 10))
    mujoco.mj_jacSite(mj_model, data, jacobian[:3], jacobian[3:], site)
    return _MODEL[0].single_kinematics().adopt(np.array(q, dtype=float), jacobian)


_MODEL: list = []


@pytest.fixture(autouse=True)
def _the_model(model):
    _MODEL[:] = [model]


def test_kinematics_mujoco_equals_numpy(model, configuration, rng):
    for q in random_q(model, rng, 5):
        fast = kinematics_at(configuration, q)
        slow = model.single_kinematics().at(q)
        np.testing.assert_allclose(fast.jacobian, slow.jacobian, atol=1e-12)
        np.testing.assert_allclose(fast.hand, slow.hand, atol=1e-12)  # frames on first read
        site = mujoco.mj_name2id(configuration.model, mujoco.mjtObj.mjOBJ_SITE, HAND_SITE)
        np.testing.assert_allclose(fast.hand[:3, 3], configuration.data.site_xpos[site], atol=1e-12)
        np.testing.assert_array_equal(fast.q, q)


def test_hand_task_jacobian_finite_differences(model, configuration, rng):
    """At the target (e = 0) the error's derivative is the task Jacobian, to O(h)."""
    h = 1e-6
    for q in random_q(model, rng, 3):
        task = HandPoseTask(model)
        task.set_target(model.hand_pose(q))
        kin = kinematics_at(configuration, q)
        error, jacobian = task.error_and_jacobian(kin)
        np.testing.assert_allclose(error, 0.0, atol=1e-12)
        numeric = np.empty((6, 10))
        for i in range(10):
            dq = np.zeros(10)
            dq[i] = h
            plus = task.error_and_jacobian(kinematics_at(configuration, q + dq))[0]
            minus = task.error_and_jacobian(kinematics_at(configuration, q - dq))[0]
            numeric[:, i] = (plus - minus) / (2 * h)
        np.testing.assert_allclose(numeric, jacobian, atol=1e-7)


def test_hand_task_error_is_pose_error(model, configuration, rng):
    q, q_target = random_q(model, rng, 2)
    task = HandPoseTask(model)
    target = model.hand_pose(q_target)
    task.set_target(target)
    kin = kinematics_at(configuration, q)
    expected = pose_error(model.hand_pose(q), target).error6
    np.testing.assert_allclose(task.error6(kin), expected, atol=1e-12)
    task.set_error(np.arange(6.0))
    np.testing.assert_array_equal(task.error_and_jacobian(kin)[0], -np.arange(6.0))
    A, b = task.equality(kin)
    np.testing.assert_array_equal(A, kin.jacobian)
    np.testing.assert_array_equal(b, np.arange(6.0))


def test_hand_task_soft_objective_is_least_squares(model, configuration, rng):
    q = random_q(model, rng, 1)[0]
    task = HandPoseTask(model, position_cost=2.0, orientation_cost=0.5)
    error6 = rng.normal(size=6) * 1e-2
    task.set_error(error6)
    kin = kinematics_at(configuration, q)
    H, c = task.objective(kin)
    C = np.diag([2.0] * 3 + [0.5] * 3)
    dq = rng.normal(size=10)
    lhs = 0.5 * dq @ H @ dq + c @ dq
    rhs = 0.5 * np.sum((C @ (kin.jacobian @ dq - error6)) ** 2) - 0.5 * np.sum((C @ error6) ** 2)
    assert math.isclose(lhs, rhs, rel_tol=1e-12, abs_tol=1e-14)


def test_hand_task_without_target_raises(model, configuration):
    with pytest.raises(QPError, match="no target"):
        HandPoseTask(model).error6(kinematics_at(configuration, np.zeros(10)))
    with pytest.raises(QPError, match="costs must be >= 0"):
        HandPoseTask(model, position_cost=-1.0)


@pytest.mark.parametrize("mode", ["identity", "link", "fixed"])
def test_joint_weight_task_static(model, configuration, mode):
    weights = np.linspace(1.0, 2.0, 10) if mode == "fixed" else mode
    task = JointWeightTask(model, weights)
    kin = kinematics_at(configuration, np.zeros(10))
    expected = {
        "identity": np.ones(10),
        "link": model.link_weights,
        "fixed": np.linspace(1.0, 2.0, 10),
    }[mode]
    H, c = task.objective(kin)
    np.testing.assert_allclose(H, np.diag(expected), rtol=1e-15)
    np.testing.assert_array_equal(c, 0.0)
    # The mink least-squares form is the same term.
    error, jacobian = task.error_and_jacobian(kin)
    np.testing.assert_allclose(jacobian.T @ jacobian, H, rtol=1e-14)
    np.testing.assert_array_equal(error, 0.0)
    assert (task.weight_components(kin) is None) == (mode == "identity")


def test_joint_weight_task_combined_follows_state(model, configuration):
    from rhubm_qp.criteria import LM
    from rhubm_qp.criteria.weights import combined_weights

    task = JointWeightTask(weights="cwm")  # no model: it reads the kinematics' model
    q = model.upper - 0.05 * (model.upper - model.lower)  # near the upper limits
    q_prev = q - 0.01  # moving toward them
    kin = model.single_kinematics().at(q)
    toward = StepState(q_prev=q_prev, criterion=LM)
    w = task.weights(kin, toward)
    expected = combined_weights(model, q, q_prev=q_prev, criterion=LM).total
    np.testing.assert_allclose(w, expected, rtol=1e-15)
    assert np.any(task.weight_components(kin, toward).joint_limit > 0.0)
    w_away = task.weights(kin, StepState(q_prev=q + 0.01))  # moving away, no criterion
    np.testing.assert_allclose(w_away, model.link_weights, rtol=1e-15)
    assert task.uses_criterion and not JointWeightTask(weights="link").uses_criterion


def test_joint_weight_task_rejects_bad_weights(model):
    with pytest.raises(QPError, match="expected one of"):
        JointWeightTask(model, "mass")
    with pytest.raises(QPError, match="10 values > 0"):
        JointWeightTask(model, np.zeros(10))
    with pytest.raises(QPError, match="A: expected a finite number >= 0"):
        JointWeightTask(weights="cwm", A=-1.0)
    with pytest.raises(QPError, match="optional\\) model"):
        JointWeightTask("cwm")  # the first argument is the model: the rest go by keyword


def test_criterion_task_gradient_and_sign(model, configuration, rng):
    q = random_q(model, rng, 1)[0]
    kin = kinematics_at(configuration, q)
    criterion = HandHeight()
    task = CriterionTask(criterion=criterion, weight=2.0)
    expected = criterion.gradient(model, q)  # the base class's central differences
    h = 1e-6
    fd = np.array(
        [
            (criterion.value(model, q + h * e) - criterion.value(model, q - h * e)) / (2 * h)
            for e in np.eye(10)
        ]
    )
    np.testing.assert_allclose(expected, fd, atol=1e-9)
    np.testing.assert_allclose(kin.jacobian[1], fd, atol=1e-7)  # d(height)/dq = J row y
    H, c = task.objective(kin)
    np.testing.assert_array_equal(H, 0.0)
    np.testing.assert_allclose(c, -2.0 * expected, rtol=1e-12)
    criterion.maximize = False
    np.testing.assert_allclose(task.objective(kin).c, 2.0 * expected, rtol=1e-12)


def test_duck_typed_criterion_goes_through_the_base_class(model, configuration, rng):
    """The former duck-typed protocol (value only, one posture only): deprecated, wrapped
    into a Criterion whose gradient is the base class's central differences."""

    class OnePosture:
        name = "one"
        maximize = True

        def value(self, model, q, context=None):
            q = np.asarray(q)
            if q.ndim != 1:
                raise TypeError("one posture only")
            return float(np.sin(q[6]) + q[0] ** 2)

    q = random_q(model, rng, 1)[0]
    with pytest.warns(DeprecationWarning, match="duck-typed"):
        task = CriterionTask(criterion=OnePosture())
    assert isinstance(task.criterion, Criterion)
    expected = np.zeros(10)
    expected[0], expected[6] = 2 * q[0], np.cos(q[6])
    np.testing.assert_allclose(task.criterion.gradient(model, q), expected, atol=1e-8)
    np.testing.assert_allclose(
        task.objective(kinematics_at(configuration, q)).c, -expected, atol=1e-8
    )
    with pytest.raises(QPError, match="Criterion"):
        CriterionTask(criterion=object())


def test_criterion_task_uses_library_criterion_gradient(model, configuration, rng):
    from rhubm_qp.criteria import LM

    q = random_q(model, rng, 1)[0]
    task = CriterionTask(model, LM)
    kin = kinematics_at(configuration, q)
    np.testing.assert_allclose(task.objective(kin).c, -LM.gradient(model, q), atol=1e-14)
    # None: the step state's dominant criterion (and nothing without one).
    free = CriterionTask(criterion=None)
    np.testing.assert_array_equal(free.objective(kin).c, 0.0)
    state = StepState(criterion=LM)
    np.testing.assert_allclose(free.objective(kin, state).c, -LM.gradient(model, q), atol=1e-14)


def test_null_space_projection(model, configuration, rng):
    """N_W^T c: the criterion's motion -W^-1 N_W^T c leaves the hand still."""
    q = random_q(model, rng, 1)[0]
    kin = kinematics_at(configuration, q)
    hand = HandPoseTask(hard=True)
    weights = JointWeightTask(weights="link")
    task = CriterionTask(criterion=ElbowHeight(), null_space_of=hand, metric=weights)
    relaxed = StepState(error6=np.zeros(6))  # the hand task not held exactly in this QP
    c = task.objective(kin, relaxed).c
    inv_w = 1.0 / model.link_weights
    np.testing.assert_allclose(kin.jacobian @ (inv_w * c), 0.0, atol=1e-12)
    raw = -ElbowHeight().gradient(model, q)
    np.testing.assert_allclose(project_cost(raw, kin.jacobian, inv_w), c, atol=1e-14)
    # Held exactly (in state.equalities), the equality projects: the cost is left alone.
    held = StepState(error6=np.zeros(6), equalities=(hand,))
    np.testing.assert_allclose(task.objective(kin, held).c, raw, rtol=1e-14)
    # Soft hand task: P = W + J^T C J; the criterion's share of the step is null-space motion.
    hand_soft = HandPoseTask(model, 30.0, 30.0)
    hand_soft.set_error(np.zeros(6))
    P = weights.objective(kin).H + hand_soft.objective(kin).H
    dq = -np.linalg.solve(P, c)
    np.testing.assert_allclose(kin.jacobian @ dq, 0.0, atol=1e-12)
    assert np.linalg.norm(dq) > 1e-6


def test_potential_derivatives_finite_differences(model, rng):
    lower, upper = model.lower, model.upper
    h = 1e-6
    for q in random_q(model, rng, 3):
        d = potential_derivatives(q, lower, upper)
        for i in range(10):
            e = np.zeros(10)
            e[i] = h
            plus = potential_derivatives(q + e, lower, upper)
            minus = potential_derivatives(q - e, lower, upper)
            assert math.isclose(
                (plus.value - minus.value) / (2 * h), d.gradient[i], rel_tol=1e-6, abs_tol=1e-6
            )
            assert math.isclose(
                (plus.gradient[i] - minus.gradient[i]) / (2 * h),
                d.curvature[i],
                rel_tol=1e-5,
                abs_tol=1e-5,
            )
        assert np.all(d.curvature > 0.0)


def test_potential_matches_weights_module(model, rng):
    from rhubm_qp.criteria.weights import joint_limit_potential

    for q in random_q(model, rng, 3):
        ours = potential_derivatives(q, model.lower, model.upper)
        theirs = joint_limit_potential(q, model.lower, model.upper)
        assert math.isclose(ours.value, float(theirs.value), rel_tol=1e-13)
        np.testing.assert_allclose(ours.gradient, theirs.gradient, rtol=1e-12, atol=1e-12)


def test_potential_task_objective_and_clamp(model, configuration):
    task = JointLimitPotentialTask(weight=3.0)
    mid = 0.5 * (model.lower + model.upper)
    kin = kinematics_at(configuration, mid)
    H, c = task.objective(kin)
    np.testing.assert_allclose(c, 0.0, atol=1e-12)  # mid-range: no push
    assert np.all(np.diag(H) > 0.0)
    # Outside the upper limit of the elbow: a finite, strong push back (c_i > 0 -> dq_i < 0).
    q = mid.copy()
    q[6] = model.upper[6] + 0.1
    outside = model.single_kinematics().at(q)
    H_out, c_out = task.objective(outside)
    assert np.all(np.isfinite(H_out)) and np.isfinite(c_out).all()
    assert c_out[6] > 1e3
    # The least-squares form (for mink's accessors) is the same quadratic up to a constant.
    error, jacobian = task.error_and_jacobian(outside)
    np.testing.assert_allclose(jacobian.T @ jacobian, H_out, rtol=1e-12)
    np.testing.assert_allclose(jacobian.T @ error, c_out, rtol=1e-12)


def test_tasks_are_mink_tasks(model, configuration, rng):
    q = random_q(model, rng, 1)[0]
    configuration.update(q)
    kin = model.single_kinematics().at(q)
    for task in (
        HandPoseTask(model),
        JointWeightTask(model),
        CriterionTask(model, HandHeight()),
        JointLimitPotentialTask(model),
    ):
        assert isinstance(task, mink.Task)
        if isinstance(task, HandPoseTask):
            task.set_target(model.hand_pose(q))
        # mink's accessors give the task's own terms at the configuration's q
        np.testing.assert_allclose(
            task.compute_jacobian(configuration), task.error_and_jacobian(kin)[1], atol=1e-12
        )
        np.testing.assert_allclose(
            task.compute_qp_objective(configuration).H, task.objective(kin).H, atol=1e-9
        )
    with pytest.raises(QPError, match="model="):
        HandPoseTask().compute_error(configuration)  # mink's path needs the model
