"""The closed-form methods' compiled step (:mod:`rhubm_qp.ik.fast_closed_form`) against their
general path (:func:`~rhubm_qp.ik.least_norm.solve_unchecked` and
:class:`~rhubm_qp.criteria.weights.CombinedWeights`, numpy): every step of real tracks, damped
steps at a real singular posture, and the cases it hands to the general path (which raises as
before)."""

from __future__ import annotations

import json
import os
import pickle
import subprocess
import sys

import numpy as np
import pytest
from rhubm_testing import random_q

from rhubm_qp._plumbing.jit import ENABLED
from rhubm_qp.criteria import LM
from rhubm_qp.criteria.weights import CombinedWeights
from rhubm_qp.datasets import open_dataset
from rhubm_qp.datasets.sample import sample_folder
from rhubm_qp.exceptions import RhubmError, TrackingError
from rhubm_qp.ik import LN, WLN, WLNCWM, StepState, get_method, track
from rhubm_qp.ik.least_norm import DAMPING_MAX, DAMPING_THRESHOLD, Damping

needs_numba = pytest.mark.skipif(
    not ENABLED, reason="numba is not installed (pip install rhubm-qp[fast]): no fast step"
)


@pytest.fixture(scope="module")
def trials():
    dataset = open_dataset(sample_folder())
    return [dataset.load("ADL003", task, 1) for task in ("forward_reach", "drink")]


def _general(method):
    """A twin of ``method`` on its general path (numpy)."""
    twin = pickle.loads(pickle.dumps(method))
    twin._fast = None
    return twin


def _fast(method, model, q, error6, state):
    """The compiled step alone (None: it hands the step to the general path)."""
    fast = method._fast
    if isinstance(method, WLNCWM):
        weights = method._weights
        if weights is None or weights.model is not model:  # as WLNCWM.step binds them
            weights = CombinedWeights(model, method.A, method.B, method.k, numeric=method.numeric)
            method._weights = weights
        return fast.combined_step(weights, q, error6, state, method.damping)
    jac = state.jacobian if state.jacobian is not None else model.jacobian(q)
    if isinstance(method, WLN):
        if method._model is not model:
            method._prepare(model)
        return fast.step(jac, error6, method.damping, method._inv_w, method._components)
    return fast.step(jac, error6, method.damping)


class Twin:
    """Takes every step with the method's compiled step and, on the same input, with a twin
    on the general path; keeps both results."""

    def __init__(self, method) -> None:
        self.method = method
        self.general = _general(method)
        self.pairs: list[tuple] = []

    def __getattr__(self, name):
        return getattr(self.method, name)

    def step(self, model, q, error6, state):
        fast = _fast(self.method, model, q, error6, state)
        assert fast is not None, "an ordinary step of a real track: the compiled path takes it"
        self.pairs.append((fast, self.general.step(model, q, error6, state)))
        return fast


def assert_same_step(fast, general) -> None:
    """dq to 1e-12 (bit for bit with the locked BLAS), the flags, s_min and the weights."""
    np.testing.assert_allclose(fast.dq, general.dq, rtol=0, atol=1e-12)
    assert (fast.status, fast.damped) == (general.status, general.damped)
    assert fast.min_singular_value == pytest.approx(general.min_singular_value, rel=1e-12)
    assert type(fast.min_singular_value) is float
    if general.weights is None:
        assert fast.weights is None
    else:  # the weights bit for bit (the same operations)
        for part in ("link", "joint_limit", "gradient"):
            np.testing.assert_array_equal(
                getattr(fast.weights, part), getattr(general.weights, part)
            )
        assert (fast.weights.A, fast.weights.B) == (general.weights.A, general.weights.B)
        np.testing.assert_array_equal(fast.weights.total, general.weights.total)


@needs_numba
@pytest.mark.parametrize(
    ("name", "options", "schedule"),
    [
        ("ln", {}, False),
        ("ln", {"damping": None}, False),
        ("ln", {"damping": 0.02}, False),  # constant damping: every step damped
        ("wln", {}, False),
        ("wln_cwm", {}, False),
        ("wln_cwm", {}, True),  # the phases' criteria: the gradient weights
        ("wln_cwm", {"A": 2.0, "B": 0.5, "k": 1.5}, True),
    ],
)
def test_every_step_equals_the_general_path(trials, name, options, schedule):
    method = get_method(name, **options)
    assert method._fast is not None
    twin = Twin(method)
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
    assert len(twin.pairs) > 500
    for fast, general in twin.pairs:
        assert_same_step(fast, general)
    if options.get("damping"):
        assert all(fast.damped for fast, _ in twin.pairs)
    if schedule:  # the criteria's gradient weights were on
        assert any(np.any(fast.weights.gradient > 0.0) for fast, _ in twin.pairs)
    # the compiled step is what the method takes: the same steps through method.step
    again = get_method(name, **options)
    for trial in trials[:1]:
        a = track(trial.model, trial.hand, trial.q[0], method=again, time=trial.time)
        b = track(trial.model, trial.hand, trial.q[0], method=_general(again), time=trial.time)
        np.testing.assert_allclose(a.q, b.q, rtol=0, atol=1e-12)


@needs_numba
def test_damped_steps_at_a_singular_posture(model, rng):
    """The arm alone (torso frozen by infinite weights) at and near the anatomical posture,
    where joints 4, 6 and 8 share the arm's long axis: s_min of J W^-1/2 below eps, the
    variable damping on (lambda^2 as Damping computes it), the same steps as numpy."""
    frozen = np.r_[np.full(3, np.inf), np.ones(7)]
    method = WLN(weights=frozen)
    general = _general(method)
    damped = 0
    for scale in (0.0, 1e-3, 1e-2, 0.1, 0.3, 0.5, 1.0):
        for _ in range(20):
            q = rng.normal(size=10) * scale
            state = StepState(jacobian=model.jacobian(q))
            error6 = rng.normal(size=6) * 1e-2
            fast = _fast(method, model, q, error6, state)
            assert fast is not None
            expected = general.step(model, q, error6, state)
            assert_same_step(fast, expected)
            if fast.damped:
                damped += 1
                assert fast.min_singular_value < DAMPING_THRESHOLD
                ratio = fast.min_singular_value / DAMPING_THRESHOLD
                lam2 = (1.0 - ratio**2) * DAMPING_MAX**2
                jw = state.jacobian * np.r_[np.zeros(3), np.ones(7)]
                direct = jw.T @ np.linalg.solve(jw @ state.jacobian.T + lam2 * np.eye(6), error6)
                np.testing.assert_allclose(fast.dq, direct, rtol=1e-6, atol=1e-12)
    assert 60 < damped < 130  # damped near the singularity (of 140), not away from it
    # a Damping of other numbers, and a subclass (which may compute anything): general path
    wide = WLN(weights=frozen, damping=Damping(threshold=0.05, lambda_max=0.1))
    q = np.zeros(10)
    state = StepState(jacobian=model.jacobian(q))
    error6 = np.r_[0.01, 0.0, 0.0, 0.0, 0.0, 0.0]
    assert_same_step(
        _fast(wide, model, q, error6, state), _general(wide).step(model, q, error6, state)
    )

    class Mine(Damping):
        pass

    assert _fast(WLN(weights=frozen, damping=Mine()), model, q, error6, state) is None


@needs_numba
@pytest.mark.filterwarnings("ignore:invalid value:RuntimeWarning")  # numpy's path, on NaN
def test_singular_and_non_finite_steps_raise_as_before(model):
    """What numpy's path raises (a singular Jacobian without damping, NaN in the Jacobian or the
    error): the compiled step hands it over and the method raises the same message."""
    q = np.zeros(10)
    frozen = np.r_[np.full(3, np.inf), np.ones(7)]
    error6 = np.r_[0.01, 0.0, 0.0, 0.0, 0.0, 0.0]
    bad_jacobian = model.jacobian(q)
    bad_jacobian[2, 4] = np.nan
    cases = [
        (WLN(weights=frozen, damping=None), StepState(jacobian=model.jacobian(q)), error6),
        (LN(), StepState(jacobian=bad_jacobian), error6),
        (WLNCWM(), StepState(q_prev=q, jacobian=bad_jacobian), error6),
        (LN(), StepState(jacobian=model.jacobian(q)), np.full(6, np.nan)),
        (WLN(), StepState(jacobian=model.jacobian(q)), np.r_[np.inf, np.zeros(5)]),
    ]
    for method, state, error in cases:
        assert _fast(method, model, q, error, state) is None
        with pytest.raises(TrackingError) as expected:
            _general(method).step(model, q, error, state)
        with pytest.raises(TrackingError) as raised:
            method.step(model, q, error, state)
        assert str(raised.value) == str(expected.value)


@needs_numba
def test_out_of_the_ordinary_input_takes_the_general_path(model, rng):
    """Input the kernel does not take (a list, float32, a Fortran-order Jacobian, degrees, the
    numeric gradient, k = 0): the general path, the same result or error."""
    q = random_q(model, rng, 1)[0]
    error6 = rng.normal(size=6) * 1e-2
    jac = model.jacobian(q)
    for method in (LN(), WLN(), WLNCWM()):
        general = _general(method)
        for state, err in (
            (StepState(q_prev=q, jacobian=np.asfortranarray(jac)), error6),
            (StepState(q_prev=q, jacobian=jac.astype(np.float32)), error6),
            (StepState(q_prev=q, jacobian=jac), error6.tolist()),
        ):
            assert _fast(method, model, q, err, state) is None
            np.testing.assert_array_equal(
                method.step(model, q, err, state).dq, general.step(model, q, err, state).dq
            )
    state = StepState(q_prev=q, criterion=LM, jacobian=jac)
    for method in (WLNCWM(numeric=True), WLNCWM(k=0.0)):
        assert _fast(method, model, q, error6, state) is None
        assert_same_step(
            method.step(model, q, error6, state), _general(method).step(model, q, error6, state)
        )
    degrees = np.rad2deg(q)  # beyond 4 pi: the checked weights, which raise
    state = StepState(q_prev=degrees, jacobian=jac)
    method = WLNCWM()
    assert _fast(method, model, degrees, error6, state) is None
    with pytest.raises(RhubmError) as expected:
        _general(method).step(model, degrees, error6, state)
    with pytest.raises(type(expected.value)) as raised:
        method.step(model, degrees, error6, state)
    assert str(raised.value) == str(expected.value)


@needs_numba
def test_outside_a_tracker_and_after_pickling(model, rng):
    """No Jacobian or kinematics in the state (the model's own, and the weights' kinematics
    for the gradient), at a joint limit (the capped joint-limit weight), and a worker's copy
    (pickled: its own dispatcher)."""
    for name in ("ln", "wln", "wln_cwm"):
        method = get_method(name)
        copy = pickle.loads(pickle.dumps(method))
        assert copy._fast is not None and copy._fast._consts is not method._fast._consts
        general = _general(method)
        for q in random_q(model, rng, 5):
            q[6] = model.upper[6]  # at a limit: C3, the cap
            state = StepState(q_prev=q - 1e-3, criterion=LM)
            error6 = rng.normal(size=6) * np.r_[2e-3, 2e-3, 2e-3, 1e-2, 1e-2, 1e-2]
            expected = general.step(model, q, error6, state)
            for m in (method, copy):
                assert _fast(m, model, q, error6, state) is not None
                assert_same_step(m.step(model, q, error6, state), expected)


def test_without_numba_the_methods_take_the_numpy_step():
    """``RHUBM_QP_NO_JIT=1`` (or no numba): no compiled step; the methods' steps are
    ``solve_unchecked``'s (a fresh process: the switch is read at import)."""
    script = (
        "import json, numpy as np\n"
        "import rhubm_qp\n"
        "from rhubm_qp.ik import LN, WLN, WLNCWM, StepState\n"
        "from rhubm_qp.ik.least_norm import VARIABLE_DAMPING, solve_unchecked\n"
        "model = rhubm_qp.UpperBodyModel(rhubm_qp.Subject(height=1.75, mass=70.0))\n"
        "q = 0.5 * (model.lower + model.upper)\n"
        "dx = np.array([0.01, -0.02, 0.005, 0.01, 0.0, -0.01])\n"
        "methods = (LN(), WLN(), WLNCWM())\n"
        "steps = [m.step(model, q, dx, StepState(q_prev=q)) for m in methods]\n"
        "j = model.jacobian(q)\n"
        "expected = solve_unchecked(j, dx, None, VARIABLE_DAMPING).dq\n"
        "print(json.dumps({'fast': [m._fast is not None for m in methods],\n"
        "                  'ln': bool(np.array_equal(steps[0].dq, expected))}))\n"
    )
    env = {**os.environ, "RHUBM_QP_NO_JIT": "1"}
    done = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, env=env, check=True
    )
    out = json.loads(done.stdout.strip().splitlines()[-1])
    assert out == {"fast": [False, False, False], "ln": True}


@needs_numba
def test_the_kernel_equals_its_python_source_and_says_what_it_cannot_take(model, rng):
    """``least_norm_into`` compiled against its plain Python (``py_func``) on the three modes,
    damped or not, bit for bit; and its codes for the general path: 1 the checked joint-limit
    weights (a joint inside a range starting at 0 by less than 1e-100 rad), 2 not finite, 3
    singular without damping."""
    from rhubm_qp.ik import fast_closed_form as fcf

    kernel = fcf._LEAST_NORM
    fast = fcf.FastLeastNorm()
    weights = CombinedWeights(model)
    weights._set_limits(model.ranges)
    c = fast._consts
    c[0:10], c[10:20], c[20:30] = weights._lower, weights._upper, weights._span2
    c[fcf._K], c[fcf._A], c[fcf._B] = 1.5, 2.0, 0.5
    fast._set_damping(Damping())
    link = np.asarray(model.link_weights, dtype=float).copy()
    for k, q in enumerate(random_q(model, rng, 30)):
        jac = model.jacobian(q) * (0.02 if k % 3 == 0 else 1.0)  # a third damped
        error6 = rng.normal(size=6) * 1e-2
        gradient = np.abs(rng.normal(size=10))
        mode = k % 3
        weights_in = link if mode == 2 else 1.0 / link
        runs = []
        for function in (kernel, kernel.py_func):
            jl, dq, out = np.zeros(10), np.zeros(10), np.zeros(2)
            code = function(
                q, q - 1e-3, True, jac, error6, weights_in, gradient, c, mode, jl, dq, out
            )
            runs.append((code, jl, dq, out))
        (code_c, jl_c, dq_c, out_c), (code_p, jl_p, dq_p, out_p) = runs
        assert code_c == code_p == 0
        for a, b in ((jl_c, jl_p), (dq_c, dq_p), (out_c, out_p)):
            np.testing.assert_array_equal(a, b)
        assert (out_c[1] > 0.0) == (k % 3 == 0)
    q = random_q(model, rng, 1)[0]
    jac, error6 = model.jacobian(q), np.full(6, 1e-3)
    spare = (np.zeros(10), np.zeros(10), np.zeros(2))
    near = np.full(10, 0.5)
    near[3] = 1e-120
    ranges = c.copy()
    ranges[0:10], ranges[10:20], ranges[20:30] = 0.0, 1.0, 1.0
    assert kernel(near, near, False, jac, error6, link, np.zeros(10), ranges, 2, *spare) == 1
    bad = jac.copy()
    bad[0, 0] = np.inf
    assert kernel(q, q, False, bad, error6, link, np.zeros(10), c, 0, *spare) == 2
    assert kernel(q, q, False, jac, np.full(6, np.nan), link, np.zeros(10), c, 0, *spare) == 2
    fast._set_damping(None)
    singular = jac.copy()
    singular[5] = singular[4]
    assert kernel(q, q, False, singular, error6, link, np.zeros(10), c, 0, *spare) == 3
    assert kernel(q, q, False, jac, error6, link, np.zeros(10), c, 0, *spare) == 0
