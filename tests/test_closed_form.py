"""LN / WLN / WLN_CWM steps (eqs. 6.4, 6.10, 6.20), damping, and method resolution."""

from __future__ import annotations

import importlib.util

import numpy as np
import pytest

from rhubm_qp import Subject, UpperBodyModel
from rhubm_qp.criteria import LM, CriterionContext
from rhubm_qp.criteria.weights import combined_weights
from rhubm_qp.exceptions import MethodError, TrackingError
from rhubm_qp.ik import (
    LN,
    METHOD_NAMES,
    WLN,
    WLNCWM,
    StepMethod,
    StepResult,
    StepState,
    get_method,
)
from rhubm_qp.ik.least_norm import (
    DAMPING_MAX,
    DAMPING_THRESHOLD,
    VARIABLE_DAMPING,
    Damping,
    ln_step,
    solve_step,
    wln_step,
)

RNG = np.random.default_rng(7)


@pytest.fixture(scope="module")
def model() -> UpperBodyModel:
    return UpperBodyModel(Subject(height=1.75, mass=70.0))


def random_postures(model: UpperBodyModel, n: int) -> np.ndarray:
    return RNG.uniform(model.lower, model.upper, size=(n, 10))


def jacobian_with_singular_values(s: np.ndarray) -> np.ndarray:
    u, _ = np.linalg.qr(RNG.normal(size=(6, 6)))
    v, _ = np.linalg.qr(RNG.normal(size=(10, 10)))
    return u @ np.diag(s) @ v[:6]


# ------------------------------------------------------------------ closed forms
def test_ln_step_equals_pinv(model: UpperBodyModel) -> None:
    for q in random_postures(model, 5):
        j = model.jacobian(q)
        dx = RNG.normal(size=6) * 0.01
        dq = ln_step(j, dx)
        np.testing.assert_allclose(dq, np.linalg.pinv(j) @ dx, atol=1e-12)
        np.testing.assert_allclose(j @ dq, dx, atol=1e-12)  # the task is met exactly
        # the default variable damping is off away from singularities: same step
        np.testing.assert_allclose(ln_step(j, dx, VARIABLE_DAMPING), dq, atol=1e-12)


def test_wln_with_identity_weights_equals_ln(model: UpperBodyModel) -> None:
    q = random_postures(model, 1)[0]
    j, dx = model.jacobian(q), RNG.normal(size=6) * 0.01
    np.testing.assert_allclose(wln_step(j, dx, np.ones(10)), ln_step(j, dx), atol=1e-12)


def test_wln_step_is_the_weighted_least_norm(model: UpperBodyModel) -> None:
    q = random_postures(model, 1)[0]
    j, dx = model.jacobian(q), RNG.normal(size=6) * 0.01
    w = model.link_weights
    dq = wln_step(j, dx, w)
    # eq. 6.6-6.8: dq = W^-1/2 (J W^-1/2)^+ dx
    root = 1.0 / np.sqrt(w)
    np.testing.assert_allclose(dq, root * (np.linalg.pinv(j * root) @ dx), atol=1e-12)
    np.testing.assert_allclose(j @ dq, dx, atol=1e-12)
    # any other solution of J dq = dx has a larger weighted norm
    null = np.linalg.svd(j)[2][6:]
    other = dq + null.T @ RNG.normal(size=4) * 0.01
    assert other @ (w * other) > dq @ (w * dq)


def test_infinite_weight_freezes_a_joint(model: UpperBodyModel) -> None:
    j = model.jacobian(random_postures(model, 1)[0])
    w = np.ones(10)
    w[2] = np.inf
    dq = wln_step(j, RNG.normal(size=6) * 0.01, w)
    assert dq[2] == 0.0 and np.all(np.isfinite(dq))


def test_damping_switches_on_only_below_eps() -> None:
    dx = RNG.normal(size=6) * 0.01
    # at and above eps: exact eq. 6.4 ("at" to within rounding: the constructed Jacobian's
    # smallest singular value comes back a few ulp either side of the one asked for, and which
    # side depends on the shared generator's state, i.e. on which tests ran before)
    for ratio in (2.0, 1.0 + 1e-9):
        j = jacobian_with_singular_values(
            np.array([2.0, 1.5, 1.0, 0.5, 0.2, ratio * DAMPING_THRESHOLD])
        )
        sol = solve_step(j, dx)
        assert not sol.damped and sol.lambda_squared == 0.0
        assert sol.min_singular_value == pytest.approx(ratio * DAMPING_THRESHOLD, rel=1e-9)
        np.testing.assert_allclose(sol.dq, np.linalg.pinv(j) @ dx, rtol=1e-9, atol=1e-12)
    for ratio in (0.5, 0.0):  # below eps: lambda^2 = (1 - (s/eps)^2) lambda_max^2
        j = jacobian_with_singular_values(
            np.array([2.0, 1.5, 1.0, 0.5, 0.2, ratio * DAMPING_THRESHOLD])
        )
        sol = solve_step(j, dx)
        assert sol.damped
        assert sol.lambda_squared == pytest.approx((1.0 - ratio**2) * DAMPING_MAX**2, rel=1e-6)
        expected = j.T @ np.linalg.solve(j @ j.T + sol.lambda_squared * np.eye(6), dx)
        np.testing.assert_allclose(sol.dq, expected, rtol=1e-9, atol=1e-12)
        assert np.linalg.norm(sol.dq) <= np.linalg.norm(dx) / (2.0 * DAMPING_MAX) * (1 + 1e-9)


def test_damped_step_finite_at_singular_pose(model: UpperBodyModel) -> None:
    q = np.zeros(10)  # anatomical posture: joints 4, 6 and 8 share the arm's long axis
    j = model.jacobian(q)
    dx = np.array([0.01, 0.0, 0.0, 0.0, 0.0, 0.0])
    # The full 10-joint chain keeps rank 6 there thanks to the torso (s_min ~0.17 > eps) ...
    assert not solve_step(j, dx).damped
    # ... the arm alone (torso frozen by infinite weights) is singular.
    w = np.r_[np.full(3, np.inf), np.ones(7)]
    sol = solve_step(j, dx, w)
    assert sol.damped and sol.min_singular_value < 1e-8
    assert np.all(np.isfinite(sol.dq)) and np.linalg.norm(sol.dq) < 1.0
    with pytest.raises(TrackingError, match=r"singular|not finite"):
        solve_step(j, dx, w, damping=None)
    result = WLN(weights=w).step(model, q, dx, StepState())
    assert result.damped and result.status == "damped" and np.all(np.isfinite(result.dq))


def test_constant_damping() -> None:
    j = jacobian_with_singular_values(np.array([2.0, 1.5, 1.0, 0.5, 0.2, 0.1]))
    dx = RNG.normal(size=6)
    sol = solve_step(j, dx, damping=0.1)
    assert sol.damped and sol.lambda_squared == pytest.approx(0.01)
    np.testing.assert_allclose(sol.dq, j.T @ np.linalg.solve(j @ j.T + 0.01 * np.eye(6), dx))
    with pytest.raises(TrackingError, match="threshold"):
        Damping(threshold=0.0)


def test_bad_inputs_raise() -> None:
    j = jacobian_with_singular_values(np.ones(6))
    with pytest.raises(TrackingError, match="shape"):
        ln_step(j, np.zeros(5))
    with pytest.raises(TrackingError, match="finite"):
        ln_step(np.full((6, 10), np.nan), np.zeros(6))
    with pytest.raises(TrackingError, match="weights"):
        wln_step(j, np.zeros(6), np.r_[0.0, np.ones(9)])
    with pytest.raises(TrackingError, match="weights"):
        WLN(weights=np.ones(9))


# ------------------------------------------------------------------ method objects
def test_methods_follow_the_protocol(model: UpperBodyModel) -> None:
    q = random_postures(model, 1)[0]
    dx = RNG.normal(size=6) * 0.01
    for method in (LN(), WLN(), WLNCWM()):
        assert isinstance(method, StepMethod)
        result = method.step(model, q, dx, StepState())
        assert isinstance(result, StepResult) and result.status == "ok" and not result.damped
        np.testing.assert_allclose(model.jacobian(q) @ result.dq, dx, atol=1e-12)
    assert LN().step(model, q, dx, StepState()).weights is None


def test_met_target_gives_zero_step(model: UpperBodyModel) -> None:
    q = random_postures(model, 1)[0]
    for method in (LN(), WLN(), WLNCWM()):
        dq = method.step(model, q, np.zeros(6), StepState(criterion=LM)).dq
        assert np.all(dq == 0.0)


def test_state_jacobian_is_used(model: UpperBodyModel) -> None:
    q = random_postures(model, 1)[0]
    dx = RNG.normal(size=6) * 0.01
    fake = jacobian_with_singular_values(np.ones(6))
    dq = LN().step(model, q, dx, StepState(jacobian=fake)).dq
    np.testing.assert_allclose(dq, np.linalg.pinv(fake) @ dx, atol=1e-12)


def test_non_finite_step_raises(model: UpperBodyModel) -> None:
    q = random_postures(model, 1)[0]
    with pytest.raises(TrackingError, match="finite"):
        LN().step(model, q, np.full(6, np.nan), StepState())


def test_wln_uses_link_weights(model: UpperBodyModel) -> None:
    q = random_postures(model, 1)[0]
    dx = RNG.normal(size=6) * 0.01
    result = WLN().step(model, q, dx, StepState())
    np.testing.assert_allclose(result.weights.link, model.link_weights)
    np.testing.assert_allclose(result.weights.total, model.link_weights)
    np.testing.assert_allclose(result.dq, wln_step(model.jacobian(q), dx, model.link_weights))


def test_wln_cwm_uses_combined_weights(model: UpperBodyModel) -> None:
    q, q_prev = random_postures(model, 2)
    dx = RNG.normal(size=6) * 0.01
    context = CriterionContext(direction=dx)
    state = StepState(q_prev=q_prev, criterion=LM, context=context, phase="P1")
    method = WLNCWM(A=2.0, B=0.5, k=1.5)
    result = method.step(model, q, dx, state)
    expected = combined_weights(model, q, q_prev, LM, context, A=2.0, B=0.5, k=1.5)
    np.testing.assert_allclose(result.weights.total, expected.total)
    np.testing.assert_allclose(result.dq, wln_step(model.jacobian(q), dx, expected.total))
    # no criterion: link + A * joint-limit weights only
    plain = method.step(model, q, dx, StepState(q_prev=q_prev)).weights
    np.testing.assert_allclose(plain.gradient, 0.0)
    with pytest.raises(TrackingError):
        WLNCWM(A=-1.0)


# ------------------------------------------------------------------ get_method
def test_get_method_names() -> None:
    assert isinstance(get_method("ln"), LN)
    assert isinstance(get_method("WLN"), WLN)
    cwm = get_method("wln-cwm", A=2.0)
    assert isinstance(cwm, WLNCWM) and cwm.A == 2.0
    method = LN(damping=None)
    assert get_method(method) is method
    assert set(METHOD_NAMES) == {
        "ln", "wln", "wln_cwm", "qp", "qp_wln", "qp_cwm", "qp_human", "wln_human", "lookup"
    }  # fmt: skip


def test_get_method_errors() -> None:
    with pytest.raises(TrackingError, match="unknown method"):
        get_method("pinv")
    with pytest.raises(MethodError, match="unknown option 'A'"):
        get_method("ln", A=1.0)
    with pytest.raises(TrackingError, match="QP methods only"):
        get_method("wln", solver="osqp")
    with pytest.raises(TrackingError, match="expected a name"):
        get_method(42)  # type: ignore[arg-type]
    with pytest.raises(TrackingError, match="method object"):
        get_method(LN(), A=1.0)  # type: ignore[arg-type]


@pytest.mark.skipif(importlib.util.find_spec("mink") is None, reason="mink absent")
def test_get_method_qp_names() -> None:
    for name in ("qp", "qp_wln", "qp_cwm"):
        method = get_method(name)
        assert isinstance(method, StepMethod)
