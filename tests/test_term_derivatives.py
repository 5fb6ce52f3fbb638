"""Every Task's Jacobian and every Limit's G rows against central differences.

The test walks the subclasses of :class:`rhubm_qp.tasks.Task` and :class:`rhubm_qp.limits.Limit`
it can find (``__subclasses__()``, recursively): the package's and those of a user's module
(``tests/user_terms.py``). Each concrete one needs an example below; a new term without one
fails here, so none escapes the check. At several random postures inside the limits:

* a task whose Jacobian is the derivative of its error (``jacobian_is_derivative``) must match
  ``(e(q + h e_i) - e(q - h e_i)) / 2h`` column by column; the others (the joint weights, the
  joint-limit potential: metrics and Taylor terms) must give the least-squares objective of
  their error and "Jacobian", and the potential's objective the derivatives of ``H(q)``;
* a limit that says which functions of ``q`` its rows linearise (``constraint_values``) must
  have ``G`` equal to their derivative; the others must be boxes on the step.
"""

from __future__ import annotations

import inspect

import numpy as np
import pytest
import user_terms
from rhubm_testing import random_q, tiny_prior

import rhubm_qp.limits as limits_package
import rhubm_qp.tasks as tasks_package
from rhubm_qp.criteria import AVR, GL, LM, CriterionContext
from rhubm_qp.ik import StepState
from rhubm_qp.limits import (
    CriterionFloorLimit,
    FrameVelocityLimit,
    JointPositionLimit,
    JointVelocityLimit,
    Limit,
    LinearJointLimit,
    axial_rotation_limit,
)
from rhubm_qp.tasks import (
    CriterionTask,
    ElbowPriorTask,
    HandPoseTask,
    HandPositionTask,  # a package term: always walked
    JointLimitPotentialTask,
    JointWeightTask,
    PosturePriorTask,
    PostureTask,
    Task,
)

H = 1e-6
POSTURES = 5


def subclasses(cls: type) -> list[type]:
    out = []
    for sub in cls.__subclasses__():
        out.append(sub)
        out.extend(subclasses(sub))
    return out


def ours(cls: type) -> bool:
    """The package's and the user module's classes (other tests may define their own)."""
    return cls.__module__.startswith("rhubm_qp.") or cls.__module__ == user_terms.__name__


def context(q: np.ndarray) -> CriterionContext:
    return CriterionContext(direction=np.r_[0.3, -0.2, 0.5, 0.1, 0.4, -0.2], payload=0.5)


# class -> list of (label, factory(model, q) -> (term, state))
TASKS = {
    HandPoseTask: [
        ("target at q", lambda m, q: (_hand(m, q), None)),
    ],
    HandPositionTask: [
        ("target at q", lambda m, q: (_hand(m, q, HandPositionTask(position_cost=2.0)), None)),
    ],
    JointWeightTask: [
        ("identity", lambda m, q: (JointWeightTask(weights="identity"), None)),
        ("link", lambda m, q: (JointWeightTask(weights="link"), None)),
        (
            "cwm",
            lambda m, q: (JointWeightTask(weights="cwm"), StepState(q_prev=q + 1e-3, criterion=LM)),
        ),
    ],
    CriterionTask: [
        ("LM", lambda m, q: (CriterionTask(criterion=LM, weight=2.0), None)),
        ("AVR", lambda m, q: (CriterionTask(criterion=AVR), StepState(context=context(q)))),
        (
            "GL (state's)",
            lambda m, q: (CriterionTask(), StepState(criterion=GL, context=context(q))),
        ),
    ],
    JointLimitPotentialTask: [
        ("weight 0.5", lambda m, q: (JointLimitPotentialTask(weight=0.5), None)),
    ],
    PostureTask: [
        ("target", lambda m, q: (PostureTask(target=q + 0.2, cost=np.linspace(0.5, 2, 10)), None)),
    ],
    # in a tracker's step the prior's targets are fixed over the point (its target hand pose
    # and start posture), so the error's derivative is the Jacobian
    PosturePriorTask: [
        (
            "point of a trajectory",
            lambda m, q: (PosturePriorTask(prior=tiny_prior(m), alpha=0.3), _point(m, q)),
        ),
    ],
    ElbowPriorTask: [
        (
            "point of a trajectory",
            lambda m, q: (ElbowPriorTask(prior=tiny_prior(m), cost=40.0), _point(m, q)),
        ),
    ],
    user_terms.ElbowAwayFromTorso: [
        ("clearance 0.4", lambda m, q: (user_terms.ElbowAwayFromTorso(0.4, 3.0), None)),
    ],
}
LIMITS = {
    JointPositionLimit: [("gain 0.5", lambda m, q: (JointPositionLimit(gain=0.5), None))],
    JointVelocityLimit: [("1 rad/s", lambda m, q: (JointVelocityLimit(max_velocity=1.0), None))],
    CriterionFloorLimit: [
        ("LM floor", lambda m, q: (CriterionFloorLimit(criterion=LM, bound=0.0), None)),
        (
            "AVR ceiling",
            lambda m, q: (
                CriterionFloorLimit(criterion=AVR, bound=10.0, side="below"),
                StepState(context=context(q)),
            ),
        ),
    ],
    FrameVelocityLimit: [
        ("human limits, a point", lambda m, q: (FrameVelocityLimit(), _point(m, q))),
    ],
    LinearJointLimit: [
        ("axial rotation", lambda m, q: (axial_rotation_limit(), None)),
        (
            "elbow + pronation",
            lambda m, q: (LinearJointLimit(coefficients=np.eye(10)[6] - np.eye(10)[7]), None),
        ),
    ],
    user_terms.HandAboveTable: [("table 0.2", lambda m, q: (user_terms.HandAboveTable(0.2), None))],
}


def _point(model, q):
    """The state of a tracker's step at a trajectory point near ``q``."""
    return StepState(
        frame=3,
        frame_target=model.hand_pose(q + 0.05),
        frame_start=q - 0.01,
        frame_dt=0.01,
    )


def _hand(model, q, task=None):
    task = HandPoseTask(position_cost=2.0, orientation_cost=0.5) if task is None else task
    task.set_target(model.hand_pose(q))  # at the target: d e / d q = J exactly (module doc)
    return task


def found(base: type) -> list[type]:
    return [c for c in subclasses(base) if ours(c) and not inspect.isabstract(c)]


def test_every_term_has_an_example():
    """The walk finds the package's terms and the user's; each has an example above."""
    tasks, limits = found(Task), found(Limit)
    assert {HandPoseTask, JointWeightTask, CriterionTask, JointLimitPotentialTask} <= set(tasks)
    assert user_terms.ElbowAwayFromTorso in tasks and user_terms.HandAboveTable in limits
    public = {getattr(tasks_package, n) for n in tasks_package.__all__}
    public |= {getattr(limits_package, n) for n in limits_package.__all__}
    terms = {c for c in public if isinstance(c, type) and issubclass(c, Task | Limit)}
    assert set(tasks) | set(limits) >= terms - {Task, Limit}
    missing = [c.__qualname__ for c in tasks if c not in TASKS]
    missing += [c.__qualname__ for c in limits if c not in LIMITS]
    assert not missing, f"add an example for {missing}"


def _cases(table):
    return [
        pytest.param(cls, label, factory, id=f"{cls.__name__}[{label}]")
        for cls, examples in table.items()
        for label, factory in examples
    ]


@pytest.mark.parametrize(("cls", "label", "factory"), _cases(TASKS))
def test_task_jacobian_by_finite_differences(model, rng, cls, label, factory):
    kinematics = model.single_kinematics()
    for q in random_q(model, rng, POSTURES):
        task, state = factory(model, q)
        assert isinstance(task, cls)
        error, jacobian = task.error_and_jacobian(kinematics.at(q), state)
        assert jacobian.shape == (error.shape[0], 10) and np.all(np.isfinite(jacobian))
        if task.jacobian_is_derivative:
            numeric = np.empty_like(jacobian)
            for i in range(10):
                step = np.zeros(10)
                step[i] = H
                plus = task.error_and_jacobian(kinematics.at(q + step), state)[0]
                minus = task.error_and_jacobian(kinematics.at(q - step), state)[0]
                numeric[:, i] = (plus - minus) / (2 * H)
            scale = max(1.0, float(np.abs(jacobian).max()))
            np.testing.assert_allclose(numeric, jacobian, rtol=0, atol=2e-6 * scale)
        else:
            # a metric / Taylor term: its objective is the least squares of (e, J) ...
            H_task, c_task = task.objective(kinematics.at(q), state)
            np.testing.assert_allclose(jacobian.T @ jacobian, H_task, rtol=1e-12, atol=1e-12)
            np.testing.assert_allclose(jacobian.T @ error, c_task, rtol=1e-10, atol=1e-12)
            if isinstance(task, JointLimitPotentialTask):
                check_potential(task, model, q, c_task)


def check_potential(task: JointLimitPotentialTask, model, q: np.ndarray, c: np.ndarray) -> None:
    """The potential term's objective is the derivatives of ``H(q)``: ``c = w dH/dq`` and
    ``diag(H) = w d2H/dq2``, both against central differences."""
    d = task.derivatives(q, model)
    np.testing.assert_allclose(task.weight * d.gradient, c, rtol=1e-12)
    gradient = np.empty(10)
    curvature = np.empty(10)
    for i, e in enumerate(np.eye(10)):
        plus, minus = task.derivatives(q + H * e, model), task.derivatives(q - H * e, model)
        gradient[i] = (plus.value - minus.value) / (2 * H)
        curvature[i] = (plus.gradient[i] - minus.gradient[i]) / (2 * H)
    np.testing.assert_allclose(d.gradient, gradient, rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(d.curvature, curvature, rtol=1e-4, atol=1e-5)


@pytest.mark.parametrize(("cls", "label", "factory"), _cases(LIMITS))
def test_limit_rows_by_finite_differences(model, rng, cls, label, factory):
    kinematics = model.single_kinematics()
    for q in random_q(model, rng, POSTURES):
        limit, state = factory(model, q)
        assert isinstance(limit, cls)
        G, h = limit.inequalities(kinematics.at(q), 0.01, state)
        assert G.shape == (h.shape[0], 10) and np.all(np.isfinite(G))
        values = limit.constraint_values(kinematics.at(q), state)
        if values is None:  # a bound on the step itself, not a function of q
            assert limit.bounds(kinematics.at(q), 0.01, state) is not None
            continue
        numeric = np.empty((values.shape[0], 10))
        for i in range(10):
            step = np.zeros(10)
            step[i] = H
            plus = limit.constraint_values(kinematics.at(q + step), state)
            minus = limit.constraint_values(kinematics.at(q - step), state)
            numeric[:, i] = (plus - minus) / (2 * H)
        scale = max(1.0, float(np.abs(G).max()))
        np.testing.assert_allclose(numeric, G, rtol=0, atol=2e-6 * scale)
