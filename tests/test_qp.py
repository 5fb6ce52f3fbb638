"""The QP step: equivalence with the closed forms, limits, fallback, plug-in criteria, mink."""

from __future__ import annotations

import math
import pickle

import mink
import numpy as np
import pytest
from rhubm_testing import random_q

import rhubm_qp
from rhubm_qp.body.kinematics import dh_frames
from rhubm_qp.body.rotations import pose_error
from rhubm_qp.criteria import LM, Criterion, CriterionContext
from rhubm_qp.exceptions import QPError
from rhubm_qp.ik import (
    LN,
    SOLVER_TOLERANCES,
    WLN,
    WLNCWM,
    QPMethod,
    Status,
    StepState,
    available_solvers,
    build_ik,
    solve_ik,
    track,
)
from rhubm_qp.ik import qp_method as recipe
from rhubm_qp.limits import JointPositionLimit, JointVelocityLimit
from rhubm_qp.tasks import (
    CriterionTask,
    HandPoseTask,
    JointLimitPotentialTask,
    JointWeightTask,
    configuration_for,
)

SOLVERS = available_solvers()
EXACT = {"daqp", "quadprog"}  # active-set solvers: 1e-8 on dq; the others: 1e-6 on J dq


class ElbowLow(Criterion):
    """ "Keep the elbow low", written here and nowhere in the package: value only."""

    name = "elbow_low"
    maximize = False  # minimise the elbow's height [m]

    def evaluate(self, model, q, context):
        return model.landmarks(q)["elbow"][:, 1]


class ElbowLowCriterion(Criterion):
    """The same from the DH frames (the elbow is the origin of DH frame 6)."""

    name = "elbow_low_subclass"
    maximize = False

    def evaluate(self, model, q, context):
        return dh_frames(model.geometry, q)[:, 6, 1, 3]


def random_error(rng: np.random.Generator) -> np.ndarray:
    return rng.normal(size=6) * np.r_[2e-3, 2e-3, 2e-3, 1e-2, 1e-2, 1e-2]


def limit_trajectory(model: rhubm_qp.UpperBodyModel, n: int = 120) -> np.ndarray:
    """A reach whose recorded elbow flexion goes 20 deg past its upper limit."""
    mid = 0.5 * (model.lower + model.upper)
    t = np.linspace(0.0, 1.0, n)
    q = np.tile(mid, (n, 1))
    q[:, 6] = mid[6] + (model.upper[6] + math.radians(20.0) - mid[6]) * np.sin(np.pi * t)
    q[:, 3] = mid[3] + 0.4 * np.sin(np.pi * t)
    q[:, 4] = mid[4] + 0.3 * np.sin(2.0 * np.pi * t)
    q[:, 8] = mid[8] + 0.3 * np.sin(np.pi * t)
    q[:, 1] = mid[1] + 0.1 * t
    return q


def assert_inactive(problem, dq):
    """No inequality active: the step is strictly inside the box."""
    assert np.all(dq > problem.lb + 1e-9) and np.all(dq < problem.ub - 1e-9)


# --------------------------------------------------------------- equivalence
@pytest.mark.parametrize("solver", SOLVERS)
@pytest.mark.parametrize(
    ("weights", "closed_form"),
    [("identity", LN(damping=None)), ("link", WLN(damping=None)), ("cwm", WLNCWM(damping=None))],
    ids=["qp=LN", "qp_wln=WLN", "qp_cwm=WLN_CWM"],
)
def test_qp_step_equals_closed_form(model, rng, solver, weights, closed_form):
    method = recipe(weights, solver=solver)
    criteria = [LM, rhubm_qp.criteria.AVR, rhubm_qp.criteria.GL, None]
    for i, q in enumerate(random_q(model, rng, 12)):
        error6 = random_error(rng)
        state = StepState(
            q_prev=q - rng.normal(size=10) * 1e-2,
            criterion=criteria[i % 4],
            context=CriterionContext(direction=error6[3:]),
        )
        result = method.step(model, q, error6, state)
        expected = closed_form.step(model, q, error6, state)
        assert result.status == "ok"
        assert_inactive(method.build(model, q, error6, state), result.dq)
        jacobian = model.jacobian(q)
        if solver in EXACT:
            np.testing.assert_allclose(result.dq, expected.dq, rtol=0, atol=1e-8)
        else:
            np.testing.assert_allclose(jacobian @ result.dq, jacobian @ expected.dq, atol=1e-6)
            np.testing.assert_allclose(result.dq, expected.dq, atol=1e-6)
        if weights == "cwm":
            np.testing.assert_allclose(result.weights.total, expected.weights.total, rtol=1e-14)


def test_qp_methods_through_track(model):
    """rhubm_qp.track runs the QP methods by name, with each solver."""
    q = limit_trajectory(model, 40)
    q[:, 6] = np.minimum(q[:, 6], model.upper[6] - 0.2)  # no limit on the way
    hand = model.hand_pose(q)
    reference = track(model, hand, q[0], method="wln")
    for solver in SOLVERS:
        result = track(model, hand, q[0], method="qp_wln", solver=solver)
        assert result.converged.all() and not result.flags.any()
        np.testing.assert_allclose(result.q, reference.q, atol=1e-6)
    for name in ("qp", "qp_cwm"):
        assert track(model, hand, q[0], method=name).converged.all()


# ---------------------------------------------------------------- the limits
@pytest.mark.parametrize("solver", SOLVERS)
def test_hard_limits_hold_on_a_trajectory_into_a_limit(model, solver):
    """WLN (weights only) overshoots the elbow's limit; the QP with hard limits never does."""
    q_ref = limit_trajectory(model)
    hand = model.hand_pose(q_ref)
    wln = track(model, hand, q_ref[0], method="wln")
    overshoot = np.max(wln.q[:, 6] - model.upper[6])
    assert overshoot > math.radians(5.0)  # the closed form runs through the limit
    for name in ("qp_wln", "qp_cwm"):
        result = track(model, hand, q_ref[0], method=name, solver=solver)
        assert np.all(result.q <= model.upper + 1e-9), name
        assert np.all(result.q >= model.lower - 1e-9), name
        assert result.converged.all(), name  # the other joints take over: the hand still tracks
        if name == "qp_wln":
            # They differ exactly where the limit binds: equal up to WLN's first overshoot.
            first = int(np.argmax(wln.q[:, 6] > model.upper[6]))
            np.testing.assert_allclose(result.q[:first], wln.q[:first], atol=1e-8)
            assert np.max(np.abs(result.q[first] - wln.q[first])) > 1e-3
            assert np.any(np.abs(result.q[:, 6] - model.upper[6]) < 1e-12)  # held at the limit
    # And at every step, not only at the frames: step by step with the method object.
    method = recipe("link", solver=solver)
    q = q_ref[0].copy()
    state = StepState()
    for target in hand[::4]:
        for _ in range(10):
            error = pose_error(model.hand_pose(q), target).error6
            if np.linalg.norm(error[:3]) < 1e-4 and np.linalg.norm(error[3:]) < 1e-3:
                break
            state.q_prev = q.copy()
            q = q + method.step(model, q, error, state).dq
            assert np.all(q <= model.upper + 1e-9) and np.all(q >= model.lower - 1e-9)


def test_start_outside_limits_moves_back_or_stays(model):
    method = recipe("link")
    q = 0.5 * (model.lower + model.upper)
    q[6] = model.upper[6] + 0.1  # start outside
    error6 = np.r_[0.0, 0.005, 0.0, 0.0, 0.0, 0.0]
    result = method.step(model, q, error6, StepState())
    assert result.dq[6] <= 1e-12  # never further out
    assert result.status in ("ok", Status.QP_FAILED_FALLBACK)


def test_soft_fallback_when_infeasible(model, rng):
    """Target out of reach within the limits: a soft-hand step, flagged, never zero."""
    q = random_q(model, rng, 1)[0]
    error6 = np.r_[0.05, 0.0, 0.0, 0.0, 0.0, 0.0]
    method = recipe("link", max_joint_velocity=1e-3)  # |dq| <= 1 mrad: cannot move 5 cm
    result = method.step(model, q, error6, StepState())
    assert result.status == Status.QP_FAILED_FALLBACK
    assert np.max(np.abs(result.dq)) <= 1e-3 + 1e-15
    assert np.linalg.norm(result.dq) > 1e-4
    assert (model.jacobian(q) @ result.dq)[0] > 0.0  # toward the target
    with pytest.raises(QPError) as info:
        recipe("link", max_joint_velocity=1e-3, fallback=False).step(model, q, error6, StepState())
    assert info.value.problem is not None and info.value.problem.A is not None


def test_daqp_on_kept_arrays_equals_the_quadprog_solution(model, rng):
    """DAQP is called on constraint arrays kept per problem shape and filled in place: one
    problem after another of the same shape (a box with and then without its upper side, other
    rows, other bounds) each gets the solution of its own numbers, that of another solver
    (quadprog, Goldfarb-Idnani) to 1e-9; nothing of the previous problem remains."""
    import qpsolvers

    kin = model.single_kinematics()
    for k in range(4):
        kin.at(random_q(model, rng, 1)[0])
        P = np.diag(rng.uniform(1.0, 5.0, 10))
        c = rng.normal(size=10) * 0.1
        G, h = rng.normal(size=(3, 10)), rng.uniform(0.01, 0.05, 3)
        lb, ub = -rng.uniform(0.01, 0.03, 10), rng.uniform(0.01, 0.03, 10)
        A, b = kin.jacobian[:2].copy(), rng.normal(size=2) * 1e-3
        problem = qpsolvers.Problem(P, c, G, h, A, b, lb, None if k % 2 else ub)
        ours = solve_ik(problem, "daqp")
        if "quadprog" in available_solvers():
            reference = solve_ik(problem, "quadprog")
        else:
            reference = qpsolvers.solve_problem(problem, solver="daqp").x
        np.testing.assert_allclose(ours, reference, atol=1e-9)
        assert np.all(ours >= lb) and (k % 2 or np.all(ours <= ub))


def test_solve_ik_raises_with_the_problem(model, rng):
    kin = model.single_kinematics().at(random_q(model, rng, 1)[0])
    hand = HandPoseTask(model)
    hand.set_error(np.r_[1.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    problem = build_ik(kin, [JointWeightTask(model)], [hand], [JointVelocityLimit(model, 1e-3)])
    for solver in SOLVERS:
        with pytest.raises(QPError) as info:
            solve_ik(problem, solver)
        assert info.value.problem is problem


def test_track_flags_fallback_frames(model):
    """Hand targets 1 m out of reach: soft-fallback steps, flagged, limits still hard."""
    q_ref = limit_trajectory(model, 20)
    hand = model.hand_pose(q_ref)
    hand[:, 0, 3] += 1.0
    result = track(model, hand, q_ref[0], "qp", max_iter=20)
    assert np.all(result.q <= model.upper + 1e-9) and np.all(result.q >= model.lower - 1e-9)
    assert Status.QP_FAILED_FALLBACK in result.status
    fallback = np.array([s == Status.QP_FAILED_FALLBACK for s in result.status])
    assert result.flags[fallback].all()
    assert np.all(np.isfinite(result.q))


# ------------------------------------------------------------ both QP paths
def test_mink_solve_ik_equals_fast_path(model, rng):
    """The same tasks through mink.solve_ik and through QPMethod's numpy assembly."""
    q = random_q(model, rng, 1)[0]
    target = model.hand_pose(q + rng.normal(size=10) * 0.02)
    state = StepState(q_prev=q - 0.01, criterion=LM)
    error6 = pose_error(model.hand_pose(q), target).error6
    method = recipe("cwm", joint_limit_potential=0.01, criteria=[(ElbowLow(), 0.5)])
    fast = method.step(model, q, error6, state).dq

    configuration = configuration_for(model, q)
    hand = HandPoseTask(model)
    hand.set_target(target)
    weights = JointWeightTask(model, "cwm")
    criterion = CriterionTask(model, ElbowLow(), 0.5, null_space_of=hand, metric=weights)
    tasks = [weights, JointLimitPotentialTask(model, weight=0.01), criterion]
    dq = mink.solve_ik(  # mink passes only the configuration: the tasks see the state via views
        configuration,
        [task.with_state(state) for task in tasks],
        1.0,
        "daqp",
        damping=0.0,
        constraints=[hand],
        limits=[JointPositionLimit(model).with_state(state)],
    )
    np.testing.assert_allclose(dq, fast, atol=1e-10)


def test_problem_is_inspectable(model, rng):
    q = random_q(model, rng, 1)[0]
    problem = recipe("link").build(model, q, random_error(rng), StepState())
    np.testing.assert_allclose(problem.P, np.diag(model.link_weights))
    np.testing.assert_allclose(problem.A, model.jacobian(q), atol=1e-12)
    assert problem.G is None and problem.lb.shape == (10,)
    soft = recipe("link").build(model, q, random_error(rng), StepState(), hard=False)
    assert soft.A is None


# ------------------------------------------------------------ plug-in criteria
@pytest.mark.parametrize(
    "criterion", [ElbowLow(), ElbowLowCriterion()], ids=["landmarks", "frames"]
)
def test_outside_criterion_moves_the_solution(model, rng, criterion):
    """A criterion defined in this test lowers the elbow while the hand still tracks."""
    plain = recipe("link")
    low = recipe("link", criteria=[(criterion, 2.0)])
    for q in random_q(model, rng, 8):
        error6 = random_error(rng)
        dq0 = plain.step(model, q, error6, StepState()).dq
        dq1 = low.step(model, q, error6, StepState()).dq
        jacobian = model.jacobian(q)
        np.testing.assert_allclose(jacobian @ dq1, error6, atol=1e-10)  # the hand task holds
        grad = ElbowLow().value(model, q + 1e-6 * np.eye(10)) - ElbowLow().value(
            model, q - 1e-6 * np.eye(10)
        )
        assert grad @ (dq1 - dq0) < 0.0  # the elbow goes down, as its gradient says

    # Along a trajectory: same hand path, elbow lower, every frame converged.
    q_ref = limit_trajectory(model, 40)
    q_ref[:, 6] = np.minimum(q_ref[:, 6], model.upper[6] - 0.2)
    hand = model.hand_pose(q_ref)
    base = track(model, hand, q_ref[0], method="qp_wln")
    moved = track(model, hand, q_ref[0], method="qp_wln", criteria=[(criterion, 2.0)])
    assert moved.converged.all()
    elbow = model.landmarks(moved.q)["elbow"][:, 1]
    elbow_base = model.landmarks(base.q)["elbow"][:, 1]
    assert np.mean(elbow[5:] - elbow_base[5:]) < -1e-3  # lower by > 1 mm on average


def test_library_criterion_by_name(model, rng):
    q = random_q(model, rng, 1)[0]
    error6 = random_error(rng)
    dq0 = recipe("link").step(model, q, error6, StepState()).dq
    dq1 = recipe("link", criteria=[("LM", 5.0)]).step(model, q, error6, StepState()).dq
    assert LM.gradient(model, q) @ (dq1 - dq0) > 0.0  # manipulability up


def test_joint_limit_potential_slows_the_approach(model):
    q = 0.5 * (model.lower + model.upper)
    q[6] = model.upper[6] - 0.1
    error = np.zeros(6)
    jacobian = model.jacobian(q)
    # An error that the elbow alone could remove: its column.
    error = jacobian[:, 6] * 0.05
    free = recipe("identity").step(model, q, error, StepState()).dq
    soft = recipe("identity", joint_limit_potential=0.01).step(model, q, error, StepState()).dq
    assert soft[6] < free[6]


# ---------------------------------------------------------------- solvers
def test_solver_table_and_names(model):
    assert set(SOLVERS) <= set(SOLVER_TOLERANCES)
    assert {"daqp", "osqp", "proxqp"} <= set(SOLVERS)
    assert SOLVER_TOLERANCES["osqp"]["eps_abs"] == 1e-9
    assert SOLVER_TOLERANCES["osqp"]["polishing"] is True
    with pytest.raises(QPError, match="installed") as info:
        recipe(solver="cplex")
    assert isinstance(recipe(), QPMethod)
    assert all(name in str(info.value) for name in SOLVERS)
    assert recipe(solver=None).solver == "daqp"
    assert [recipe(w).name for w in ("identity", "none", "link", "cwm")] == [
        "qp",
        "qp",
        "qp_wln",
        "qp_cwm",
    ]
    with pytest.raises(QPError, match="weights"):
        recipe("mass")


def test_method_pickles(model, rng):
    method = recipe("cwm")
    q = random_q(model, rng, 1)[0]
    error6 = random_error(rng)
    before = method.step(model, q, error6, StepState()).dq
    clone = pickle.loads(pickle.dumps(method))
    np.testing.assert_allclose(clone.step(model, q, error6, StepState()).dq, before, atol=1e-15)


def test_state_jacobian_is_used(model, rng):
    """The tracker's Jacobian (state.jacobian) gives the same step as MuJoCo's."""
    q = random_q(model, rng, 1)[0]
    error6 = random_error(rng)
    method = recipe("link")
    mujoco_step = method.step(model, q, error6, StepState()).dq
    given = method.step(model, q, error6, StepState(jacobian=model.jacobian(q))).dq
    np.testing.assert_allclose(given, mujoco_step, atol=1e-12)


def test_soft_hand_with_projected_criterion(model, rng):
    """hand="soft": the projected criterion moves the joints without moving the hand."""
    q = random_q(model, rng, 1)[0]
    error6 = random_error(rng)
    soft = recipe("link", hand="soft").step(model, q, error6, StepState())
    crit = recipe("link", hand="soft", criteria=[(ElbowLow(), 2.0)])
    moved = crit.step(model, q, error6, StepState())
    jacobian = model.jacobian(q)
    np.testing.assert_allclose(jacobian @ moved.dq, jacobian @ soft.dq, atol=1e-9)
    assert np.linalg.norm(moved.dq - soft.dq) > 1e-4
    np.testing.assert_allclose(jacobian @ soft.dq, error6, atol=1e-4)  # the soft task tracks
    assert crit.uses_criterion  # the tracker passes its context


def test_fixed_weights(model, rng):
    q = random_q(model, rng, 1)[0]
    error6 = random_error(rng)
    w = np.linspace(1.0, 3.0, 10)
    result = recipe(w).step(model, q, error6, StepState())
    np.testing.assert_allclose(
        result.dq, WLN(w, damping=None).step(model, q, error6, StepState()).dq, atol=1e-10
    )
    assert recipe(w).uses_criterion is False


@pytest.mark.parametrize("solver", sorted(EXACT & set(SOLVERS)))
def test_phase_schedule_qp_cwm_equals_wln_cwm(model, solver):
    """Phase by phase (the dominant criterion changes), the QP twin follows WLN_CWM."""
    q_ref = limit_trajectory(model, 50)
    q_ref[:, 6] = np.minimum(q_ref[:, 6], model.upper[6] - 0.3)
    hand = model.hand_pose(q_ref)
    closed = track(model, hand, q_ref[0], method="wln_cwm", schedule="drinking")
    ours = track(model, hand, q_ref[0], method="qp_cwm", schedule="drinking", solver=solver)
    assert ours.converged.all() and not ours.flags.any()
    np.testing.assert_allclose(ours.q, closed.q, atol=1e-8)
    np.testing.assert_allclose(ours.weights, closed.weights, rtol=1e-6, atol=1e-9)
    assert np.nanmax(ours.weights[:, 2]) > 0.0  # gradient weights were in play


@pytest.mark.parametrize("solver", SOLVERS)
def test_singular_jacobian_falls_back(model, rng, solver):
    """J dq = error6 inconsistent (a rank-deficient Jacobian): soft fallback, not a zero step."""
    q = random_q(model, rng, 1)[0]
    jacobian = model.jacobian(q)
    jacobian[5] = 0.0  # no joint can rotate the hand about z
    error6 = np.r_[0.003, 0.0, 0.0, 0.0, 0.0, 0.02]
    result = recipe("link", solver=solver).step(model, q, error6, StepState(jacobian=jacobian))
    assert result.status == Status.QP_FAILED_FALLBACK
    np.testing.assert_allclose((jacobian @ result.dq)[:5], error6[:5], atol=1e-5)
