"""Single-posture kinematics (``model.single_kinematics()``) against the checked, batched model."""

from __future__ import annotations

import pickle

import mujoco
import numpy as np
from rhubm_testing import random_q

from rhubm_qp.body.kinematics import PostureKinematics, chain_hessian, cross_rows, dh_frames
from rhubm_qp.criteria._kinematics import hand_axes_columns, hessian
from rhubm_qp.tasks import HAND_SITE, configuration_for


def postures(model, rng, n=12):
    """Inside the limits, anywhere in them, and the singular anatomical posture."""
    wide = rng.uniform(model.lower, model.upper, size=(n, 10))
    return np.concatenate([random_q(model, rng, n), wide, np.zeros((1, 10))])


def test_single_kinematics_equals_the_model(model, rng):
    kinematics = model.single_kinematics()
    assert isinstance(kinematics, PostureKinematics)
    for q in postures(model, rng):
        hand, jacobian = kinematics(q)
        np.testing.assert_allclose(hand, model.hand_pose(q), rtol=0, atol=1e-14)
        np.testing.assert_allclose(jacobian, model.jacobian(q), rtol=0, atol=1e-14)
        np.testing.assert_allclose(
            kinematics.frames, dh_frames(model.geometry, q[None])[0], atol=1e-14
        )
        axes, origins = model.joint_axes(q)
        np.testing.assert_allclose(kinematics.axes, axes, rtol=0, atol=1e-14)
        np.testing.assert_allclose(kinematics.origins, origins, rtol=0, atol=1e-14)
        assert kinematics.hand is hand and kinematics.jacobian is jacobian
        np.testing.assert_array_equal(kinematics.q, q)


def test_returned_arrays_survive_the_next_call(model, rng):
    kinematics = model.single_kinematics()
    q1, q2 = random_q(model, rng, 2)
    hand, jacobian = kinematics(q1)
    kept = hand.copy(), jacobian.copy()
    kinematics(q2)
    np.testing.assert_array_equal(hand, kept[0])
    np.testing.assert_array_equal(jacobian, kept[1])


def test_at_reuses_the_posture_it_holds(model, rng):
    kinematics = model.single_kinematics()
    q1, q2 = random_q(model, rng, 2)
    _, jacobian = kinematics(q1)
    assert kinematics.at(q1.copy()) is kinematics and kinematics.jacobian is jacobian
    assert kinematics.at(q2).jacobian is not jacobian  # another posture: recomputed
    np.testing.assert_allclose(kinematics.jacobian, model.jacobian(q2), atol=1e-14)
    np.testing.assert_allclose(kinematics.at(list(q1)).jacobian, model.jacobian(q1), atol=1e-14)


def test_an_adopted_jacobian_computes_the_frames_when_read(model, rng):
    configuration = configuration_for(model)
    site = mujoco.mj_name2id(configuration.model, mujoco.mjtObj.mjOBJ_SITE, HAND_SITE)
    kinematics = model.single_kinematics()
    for q in random_q(model, rng, 4):
        configuration.update(q)
        mj = np.empty((6, 10))
        mujoco.mj_jacSite(configuration.model, configuration.data, mj[:3], mj[3:], site)
        assert kinematics.adopt(q, mj).jacobian is mj
        assert kinematics.at(q).jacobian is mj  # held: no recomputation
        np.testing.assert_allclose(
            kinematics.frames, dh_frames(model.geometry, q[None])[0], atol=1e-14
        )
        np.testing.assert_allclose(kinematics.jacobian, mj, atol=1e-14)  # now the model's
        np.testing.assert_allclose(kinematics.hand, model.hand_pose(q), atol=1e-14)


def test_pickling_rebuilds_the_buffers(model, rng):
    q1, q2 = random_q(model, rng, 2)
    kinematics = model.single_kinematics()
    kinematics(q1)
    copy = pickle.loads(pickle.dumps(kinematics))
    _, jacobian = copy(q2)
    np.testing.assert_allclose(jacobian, model.jacobian(q2), atol=1e-14)
    np.testing.assert_allclose(copy.frames, dh_frames(model.geometry, q2[None])[0], atol=1e-14)


def test_chain_hessian_equals_the_reference_tensor(model, rng):
    kinematics = model.single_kinematics()
    for q in postures(model, rng, 6):
        kinematics(q)
        for part in ("linear", "angular"):
            axes, columns = hand_axes_columns(model, q[None], part)
            reference = hessian(axes, columns, part)[0]  # [j, i, a]
            np.testing.assert_allclose(kinematics.hessian(part).full(), reference, atol=1e-14)
            k = rng.normal(size=(3, 10))
            np.testing.assert_allclose(
                kinematics.hessian(part).contract(k),
                np.einsum("jia,ai->j", reference, k),
                atol=1e-13,
            )


def test_chain_hessian_matches_finite_differences_of_the_jacobian(model, rng):
    kinematics, h = model.single_kinematics(), 1e-6
    for q in random_q(model, rng, 3):
        kinematics(q)
        full = np.concatenate(
            [kinematics.hessian("linear").full(), kinematics.hessian("angular").full()], axis=2
        )  # [j, i, row]
        for j in range(10):
            step = np.zeros(10)
            step[j] = h
            numeric = (model.jacobian(q + step) - model.jacobian(q - step)) / (2 * h)
            np.testing.assert_allclose(full[j].T, numeric, atol=1e-8)


def test_cross_rows_is_the_cross_product(rng):
    a, b = rng.normal(size=(7, 3)), rng.normal(size=(7, 3))
    np.testing.assert_allclose(cross_rows(a, b), np.cross(a, b), atol=1e-15)


def test_angular_hessian_is_strictly_upper(rng):
    z = rng.normal(size=(10, 3))
    full = chain_hessian(z, z, strict=True).full()  # [j, i, a]
    for j in range(10):
        for i in range(10):
            expected = np.cross(z[j], z[i]) if j < i else np.zeros(3)
            np.testing.assert_allclose(full[j, i], expected, atol=1e-15)
