"""The QP methods' compiled step (:mod:`rhubm_qp.ik.fast_step`) against their general path
(the task and limit objects, ``build_ik``, ``solve_ik``): every step of real tracks, the
weights, the fallback, and which methods take it at all."""

from __future__ import annotations

import pickle

import numpy as np
import pytest
from rhubm_testing import random_q

from rhubm_qp._plumbing.jit import ENABLED
from rhubm_qp.datasets import open_dataset
from rhubm_qp.datasets.sample import sample_folder
from rhubm_qp.ik import Status, StepState, get_method, qp_method, track
from rhubm_qp.ik.qp import QPMethod
from rhubm_qp.limits import JointPositionLimit, JointVelocityLimit
from rhubm_qp.tasks import HandPoseTask, JointWeightTask

pytestmark = pytest.mark.skipif(
    not ENABLED, reason="numba is not installed (pip install rhubm-qp[fast]): no fast step"
)


@pytest.fixture(scope="module")
def trials():
    dataset = open_dataset(sample_folder())
    return [dataset.load("ADL003", task, 1) for task in ("forward_reach", "drink")]


class Twin:
    """A step method taking every step with the fast method and, on the same input, with a
    twin of the same recipe on its general path; keeps both results."""

    def __init__(self, name: str, **options) -> None:
        self.fast = get_method(name, **options)
        self.general = get_method(name, **options)
        self.general._fast = None
        self.pairs: list[tuple] = []

    def __getattr__(self, name):
        return getattr(self.fast, name)

    def step(self, model, q, error6, state):
        result = self.fast.step(model, q, error6, state)
        self.pairs.append((result, self.general.step(model, q, error6, state)))
        return result


@pytest.mark.parametrize(
    ("name", "options", "schedule"),
    [
        ("qp", {}, None),
        ("qp_wln", {}, None),
        ("qp_cwm", {}, None),
        ("qp_cwm", {}, "task"),  # the phases' criteria: the gradient weights
        ("qp_cwm", {"A": 2.0, "B": 0.5, "k": 1.5, "damping": 1e-3}, "task"),
        ("qp_human", {}, None),
    ],
)
def test_every_step_equals_the_general_path(trials, name, options, schedule):
    twin = Twin(name, **options)
    assert twin.fast._fast is not None
    for trial in trials:
        track(
            trial.model,
            trial.hand,
            trial.q[0],
            method=twin,
            time=trial.time,
            task=trial.task,
            schedule=trial.task if schedule else None,
        )
    assert len(twin.pairs) > 100
    for fast, general in twin.pairs:
        assert fast.status == general.status
        np.testing.assert_allclose(fast.dq, general.dq, rtol=0, atol=1e-12)
        if general.weights is None:
            assert fast.weights is None
        else:  # the weights bit for bit (the same operations)
            for part in ("link", "joint_limit", "gradient"):
                np.testing.assert_array_equal(
                    getattr(fast.weights, part), getattr(general.weights, part)
                )
            assert (fast.weights.A, fast.weights.B) == (general.weights.A, general.weights.B)
    if name in ("qp", "qp_wln", "qp_cwm") and schedule is None:  # the weights QP: bit for bit
        assert all(np.array_equal(f.dq, g.dq) for f, g in twin.pairs)


def test_a_method_of_other_terms_takes_the_general_path():
    assert get_method("qp_cwm:solver=osqp")._fast is None
    assert get_method("qp_cwm:hand=soft")._fast is None
    assert qp_method("cwm", max_joint_velocity=2.0)._fast is None
    assert qp_method("cwm", joint_limit_potential=0.1)._fast is None

    class MyWeights(JointWeightTask):  # a subclass may compute anything: not the kernel's
        pass

    hand = HandPoseTask(hard=True)
    assert QPMethod([MyWeights(weights="link"), hand], [JointPositionLimit()])._fast is None
    assert QPMethod([JointWeightTask(weights="link"), hand], [JointPositionLimit()])._fast
    assert (
        QPMethod(
            [JointWeightTask(weights="link"), hand],
            [JointPositionLimit(), JointVelocityLimit(max_velocity=1.0)],
        )._fast
        is None
    )
    assert get_method("qp_human:velocity=false")._fast is not None


def test_infeasible_step_falls_back_as_the_general_path(model):
    """At the upper limit of every joint, a hand error the joints cannot follow: DAQP finds
    no step, the fast path hands the step to the general one (relaxed hand task)."""
    fast, general = get_method("qp_cwm"), get_method("qp_cwm")
    general._fast = None
    q = model.upper.copy()
    state = StepState(q_prev=q - 1e-3)
    error6 = np.array([0.3, 0.3, 0.3, 0.5, 0.5, 0.5])
    a, b = fast.step(model, q, error6, state), general.step(model, q, error6, state)
    assert a.status == b.status == Status.QP_FAILED_FALLBACK
    np.testing.assert_array_equal(a.dq, b.dq)


def test_mujoco_jacobian_and_pickling(model, rng):
    """Outside a tracker (no kinematics in the state: MuJoCo's Jacobian), and after a round
    trip through pickle (a worker's copy: its own buffers)."""
    fast = get_method("qp_cwm")
    copy = pickle.loads(pickle.dumps(fast))
    assert copy._fast is not None and copy._fast._views.work is not fast._fast._views.work
    general = get_method("qp_cwm")
    general._fast = None
    for q in random_q(model, rng, 5):
        state = StepState(q_prev=q - 1e-3)
        error6 = rng.normal(size=6) * np.r_[2e-3, 2e-3, 2e-3, 1e-2, 1e-2, 1e-2]
        expected = general.step(model, q, error6, state).dq
        for method in (fast, copy):
            np.testing.assert_array_equal(method.step(model, q, error6, state).dq, expected)


def test_daqp_c_call_equals_daqp_solve_bit_for_bit(rng):
    """The kernels call DAQP's C function on their arrays (``daqp_solve_into``): the same
    exit flag and solution as ``daqp.solve`` on copies of the same arrays, bit for bit, for
    random problems of both shapes (with and without the two inequality rows), feasible and
    not."""
    import daqp

    from rhubm_qp.ik import fast_step

    assert fast_step._c_solver(), "the locked DAQP (0.11) is called from the kernels"
    views = fast_step._Views(True, c=True)
    flags = set()
    for k in range(200):
        rows = 2 if k % 2 else 0
        root = rng.normal(size=(10, 10))
        views.H[:] = root @ root.T + rng.uniform(0.1, 10.0) * np.eye(10)
        views.f[:] = rng.normal(size=10)
        A = views.A8 if rows else views.A6
        bu, bl, sense = (
            (views.bu8, views.bl8, views.sense8)
            if rows
            else (
                views.bu6,
                views.bl6,
                views.sense6,
            )
        )
        A[:] = rng.normal(size=A.shape)
        width = rng.uniform(0.001, 0.2)
        bu[:10], bl[:10] = width, -width
        bu[10 : 10 + rows], bl[10 : 10 + rows] = rng.normal(size=rows) * 0.05, -1e30
        b = rng.normal(size=6) * (0.01 if k % 3 else 1.0)  # some infeasible
        bu[10 + rows :], bl[10 + rows :] = b, b
        expected, _, flag, _ = daqp.solve(
            views.H.copy(),
            views.f.copy(),
            A.copy(),
            bu.copy(),
            bl.copy(),
            sense.copy(),
            primal_tol=1e-10,
            dual_tol=1e-12,
        )
        x = np.full(10, np.nan)
        got = fast_step._DAQP_SOLVE(views.work, views.control, x, 10, rows)
        assert got == flag
        flags.add(flag > 0)
        if flag > 0:
            np.testing.assert_array_equal(x, expected)
    assert flags == {True, False}  # both outcomes met
