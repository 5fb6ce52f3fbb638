"""Performance criteria against their definitions, independent libraries and finite differences."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from rhubm_testing import random_q, rtb_robot

import rhubm_qp
from rhubm_qp.body.geometry import ChainGeometry
from rhubm_qp.body.kinematics import dh_frames
from rhubm_qp.criteria import (
    AM,
    AMA,
    AVR,
    CRITERIA,
    GL,
    LM,
    LMA,
    LVR,
    PAYLOADS,
    Criterion,
    CriterionContext,
    get_criterion,
    gravity_torques,
)
from rhubm_qp.exceptions import CriterionError

DIRECTIONAL = (LVR, AVR, LMA, AMA)
ALL = tuple(CRITERIA.values())  # a new criterion in CRITERIA is tested automatically


def loop_central_difference(criterion, model, q, context, h=1e-6):
    """Eq. 6.19 one joint at a time, independent of the package's stacked version."""
    out = np.zeros(10)
    for i in range(10):
        step = np.zeros(10)
        step[i] = h
        plus = criterion.value(model, q + step, context)
        minus = criterion.value(model, q - step, context)
        out[i] = (plus - minus) / (2 * h)
    return out


def context_for(rng, n=None):
    shape = (3,) if n is None else (n, 3)
    return CriterionContext(direction=rng.normal(size=shape), payload=PAYLOADS["half_jug"])


@pytest.mark.parametrize("criterion", ALL, ids=lambda c: c.name)
def test_analytic_gradient_matches_central_differences(model, rng, criterion):
    for q in random_q(model, rng, 10):
        context = context_for(rng)
        analytic = criterion.gradient(model, q, context)
        numeric = loop_central_difference(criterion, model, q, context)
        scale = np.abs(numeric).max()
        np.testing.assert_allclose(analytic, numeric, rtol=1e-5, atol=1e-5 * scale)


@pytest.mark.parametrize("criterion", ALL, ids=lambda c: c.name)
def test_batches_equal_single_calls(model, rng, criterion):
    qs = random_q(model, rng, 5)
    context = context_for(rng, 5)
    values = criterion.value(model, qs, context)
    grads = criterion.gradient(model, qs, context)
    numeric = criterion.numeric_gradient(model, qs, context)
    assert values.shape == (5,) and grads.shape == (5, 10) and numeric.shape == (5, 10)
    for n, q in enumerate(qs):
        row = context.replace(direction=context.direction[n])
        assert criterion.value(model, q, row) == pytest.approx(values[n], rel=1e-12)
        np.testing.assert_allclose(criterion.gradient(model, q, row), grads[n], atol=1e-12)
        # the stacked central differences equal the one-joint-at-a-time loop (to round-off)
        loop = loop_central_difference(criterion, model, q, row)
        np.testing.assert_allclose(numeric[n], loop, rtol=1e-6, atol=1e-7 * np.abs(loop).max())


def test_manipulability_matches_roboticstoolbox(model, rng):
    robot = rtb_robot(model)
    for q in random_q(model, rng, 6):
        np.testing.assert_allclose(robot.fkine(q).A, model.hand_pose(q), atol=1e-12)
        for criterion, axes in ((LM, "trans"), (AM, "rot")):
            expected = robot.manipulability(q, method="yoshikawa", axes=axes)
            assert criterion.value(model, q) == pytest.approx(expected, rel=1e-10)
            # rtb's jacobm: the manipulability gradient from its own kinematic Hessian
            np.testing.assert_allclose(
                criterion.gradient(model, q), np.ravel(robot.jacobm(q, axes=axes)), atol=1e-10
            )


def test_kinematic_hessian_matches_roboticstoolbox_and_its_contraction(model, rng):
    from rhubm_qp.criteria import _kinematics

    robot = rtb_robot(model)
    qs = random_q(model, rng, 4)
    reference = np.stack([robot.hessian0(q) for q in qs])  # [n, j, row, i] = d J[row, i] / d q_j
    for part, rows in (("linear", slice(0, 3)), ("angular", slice(3, 6))):
        axes, columns = _kinematics.hand_axes_columns(model, qs, part)
        np.testing.assert_allclose(columns.transpose(0, 2, 1), model.jacobian(qs)[:, rows])
        full = _kinematics.hessian(axes, columns, part)  # [n, j, i, row]
        np.testing.assert_allclose(full.transpose(0, 1, 3, 2), reference[:, :, rows], atol=1e-12)
        k = rng.normal(size=(4, 10, 3))
        np.testing.assert_allclose(
            _kinematics.contract_hessian(axes, columns, k, part),
            np.einsum("nia,njia->nj", k, full),
            atol=1e-12,
        )


def test_velocity_ratio_is_eq_2_13_with_the_wln_solution(model, rng):
    weights = np.diag(model.link_weights)
    for q in random_q(model, rng, 6):
        jac = model.jacobian(q)
        for criterion, rows in ((LVR, slice(0, 3)), (AVR, slice(3, 6))):
            xdot = rng.normal(size=3) * 0.3  # not unit: only the direction matters
            j = jac[rows]
            w_inv = np.linalg.inv(weights)
            qdot = w_inv @ j.T @ np.linalg.solve(j @ w_inv @ j.T, xdot)  # eq. 2.14
            np.testing.assert_allclose(j @ qdot, xdot, atol=1e-12)
            expected = (xdot @ xdot) / (qdot @ weights @ qdot)  # eq. 2.13
            value = criterion.value(model, q, CriterionContext(direction=xdot))
            assert value == pytest.approx(expected, rel=1e-10)


def test_mechanical_advantage_is_eq_2_15_with_tau_equal_jt_f(model, rng):
    weights = np.diag(model.link_weights)
    for q in random_q(model, rng, 6):
        jac = model.jacobian(q)
        for criterion, rows in ((LMA, slice(0, 3)), (AMA, slice(3, 6))):
            f = rng.normal(size=3) * 5.0
            tau = jac[rows].T @ f
            expected = np.linalg.norm(f) / np.sqrt(tau @ weights @ tau)
            value = criterion.value(model, q, CriterionContext(direction=f))
            assert value == pytest.approx(expected, rel=1e-10)
            # custom weights: the unweighted ratio |f| / |tau|
            ones = CriterionContext(direction=f, weights=np.ones(10))
            unweighted = np.linalg.norm(f) / np.linalg.norm(tau)
            assert criterion.value(model, q, ones) == pytest.approx(unweighted, rel=1e-10)


def test_six_vector_direction_uses_its_linear_or_angular_half(model, rng):
    q = random_q(model, rng, 1)[0]
    twist = rng.normal(size=6)
    for criterion in DIRECTIONAL:
        half = twist[:3] if criterion.name.startswith("L") else twist[3:]
        both = criterion.value(model, q, CriterionContext(direction=twist))
        assert both == criterion.value(model, q, CriterionContext(direction=half))


@pytest.mark.parametrize("payload", ["", "full_jug"])
def test_gravity_load_matches_mujoco(model, rng, payload):
    mass = PAYLOADS[payload] if payload else 0.0
    mj = mujoco.MjModel.from_xml_string(model.mjcf(payload_mass=mass))
    data = mujoco.MjData(mj)
    context = CriterionContext.for_payload(payload) if payload else None
    for q in random_q(model, rng, 6):
        data.qpos[:] = q
        data.qvel[:] = 0.0
        mujoco.mj_forward(mj, data)
        # at rest qfrc_bias is the gravity torque; the massless helper bodies weigh 1e-9 kg
        np.testing.assert_allclose(gravity_torques(model, q, mass), data.qfrc_bias, atol=1e-6)
        expected = np.linalg.norm(data.qfrc_bias)
        assert GL.value(model, q, context) == pytest.approx(expected, rel=1e-8)


def test_anatomical_posture_is_finite(model):
    q = np.zeros(10)  # elbow straight, arm hanging: the chain's singular posture
    context = CriterionContext(direction=[0.3, -0.2, 0.9])
    for criterion in ALL:
        value = criterion.value(model, q, context)
        assert np.isfinite(value) and value >= 0.0
        assert np.all(np.isfinite(criterion.gradient(model, q, context)))
        assert np.all(np.isfinite(criterion.numeric_gradient(model, q, context)))
    assert AM.value(model, q) == pytest.approx(6.0)  # axes along x, y, z: Jw Jw^T = diag(3, 4, 3)


class PointChain:
    """The model's chain with every link length zero (all joint axes through the base origin)
    and the palm still D4 from it: Jv = z_i x p has rank 2 in every posture. Duck-types the
    part of the model the criteria use."""

    def __init__(self, model):
        g = model.geometry
        zeros = np.zeros(10)
        self.geometry = ChainGeometry(
            g.alpha, zeros, zeros, g.offset, g.sign, g.hand_length, g.transform_base_to_dh0
        )
        self.sign = model.sign
        self.transform_10_to_hand = model.transform_10_to_hand
        self.link_weights = model.link_weights

    def palm_and_jv(self, q):
        frames = dh_frames(self.geometry, q[None])[0]
        palm = frames[10, :3, :3] @ self.transform_10_to_hand[:3, 3]
        axes = frames[1:, :3, 2] * self.sign[:, None]
        return palm, np.cross(axes, palm).T


def test_singular_posture_gives_zero_not_nan(model, rng):
    degenerate = PointChain(model)
    q = random_q(model, rng, 1)[0]
    palm, jv = degenerate.palm_and_jv(q)
    assert np.linalg.matrix_rank(jv, tol=1e-9) == 2
    for direction in (palm, np.cross(palm, [0.0, 1.0, 0.0])):  # along / across the "arm"
        context = CriterionContext(direction=direction)
        for criterion in (LM, LVR, LMA):
            value = criterion.value(degenerate, q, context)
            assert np.isfinite(value)
            assert np.all(np.isfinite(criterion.gradient(degenerate, q, context)))
        assert LVR.value(degenerate, q, context) == 0.0
        np.testing.assert_array_equal(LVR.gradient(degenerate, q, context), 0.0)
    np.testing.assert_array_equal(LM.gradient(degenerate, q), 0.0)
    assert LM.value(degenerate, q) == pytest.approx(0.0, abs=1e-6)
    # a force along the arm needs no torque: defined as 0 (not inf)
    along = CriterionContext(direction=palm)
    assert LMA.value(degenerate, q, along) == 0.0
    np.testing.assert_array_equal(LMA.gradient(degenerate, q, along), 0.0)


@pytest.mark.parametrize("criterion", DIRECTIONAL, ids=lambda c: c.name)
def test_zero_direction_gives_zero_value_and_gradient(model, rng, criterion):
    qs = random_q(model, rng, 3)
    directions = rng.normal(size=(3, 3))
    directions[1] = 0.0  # the hand at rest in frame 1
    context = CriterionContext(direction=directions)
    values = criterion.value(model, qs, context)
    assert values[1] == 0.0 and values[0] > 0.0 and values[2] > 0.0
    np.testing.assert_array_equal(criterion.gradient(model, qs, context)[1], 0.0)
    np.testing.assert_array_equal(criterion.numeric_gradient(model, qs, context)[1], 0.0)


@pytest.mark.parametrize("criterion", DIRECTIONAL, ids=lambda c: c.name)
def test_missing_or_misshapen_direction_is_a_criterion_error(model, rng, criterion):
    qs = random_q(model, rng, 3)
    with pytest.raises(CriterionError, match="direction"):
        criterion.value(model, qs[0])
    with pytest.raises(CriterionError, match="rows"):
        criterion.value(model, qs, CriterionContext(direction=np.ones((2, 3))))
    with pytest.raises(CriterionError, match="rows"):
        criterion.numeric_gradient(model, qs, CriterionContext(direction=np.ones((2, 3))))


def test_registry_and_payloads():
    assert set(CRITERIA) == {"LM", "AM", "LVR", "AVR", "LMA", "AMA", "GL"}
    assert get_criterion("lvr") is LVR and get_criterion(GL) is GL
    assert [c.maximize for c in (LM, AM, LVR, AVR, LMA, AMA)] == [True] * 6
    assert not GL.maximize
    with pytest.raises(CriterionError, match="LM, AM, LVR"):
        get_criterion("manipulability")
    assert CriterionContext.for_payload("full_jug").payload == 3.79
    assert CriterionContext.for_payload("Cup", direction=[1, 0, 0]).payload == 0.02
    with pytest.raises(CriterionError, match="box, cup, duster"):
        CriterionContext.for_payload("kettle")
    with pytest.raises(CriterionError, match="payload"):
        CriterionContext(payload=-1.0)
    with pytest.raises(CriterionError, match="weights"):
        CriterionContext(weights=np.zeros(10))


def test_payload_raises_the_gravity_load(model, rng):
    q = random_q(model, rng, 1)[0]
    light = GL.value(model, q, CriterionContext.for_payload("cup"))
    heavy = GL.value(model, q, CriterionContext.for_payload("full_jug"))
    assert heavy > light > GL.value(model, q)


class HandHeight(Criterion):
    """A user criterion written with its value only."""

    name = "HH"

    def evaluate(self, model, q, context):
        return (dh_frames(model.geometry, q)[:, 10] @ model.transform_10_to_hand)[:, 1, 3]


def test_a_value_only_criterion_gets_the_numeric_gradient(model, rng):
    criterion = HandHeight()
    for q in random_q(model, rng, 3):
        np.testing.assert_allclose(
            criterion.gradient(model, q), model.jacobian(q)[1], rtol=1e-7, atol=1e-9
        )
    assert isinstance(rhubm_qp.criteria.weights.gradient_weights(model, q, criterion), np.ndarray)
