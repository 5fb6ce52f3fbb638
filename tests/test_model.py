"""The model's kinematics against independent implementations and finite differences."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from rhubm_testing import random_q, rtb_robot

from rhubm_qp.exceptions import InvalidConfigurationError


def test_fk_and_jacobian_match_roboticstoolbox(model, rng):
    robot = rtb_robot(model)
    for q in random_q(model, rng, 8):
        np.testing.assert_allclose(robot.fkine(q).A, model.hand_pose(q), atol=1e-12)
        # rtb's jacob0 is [linear; angular] in the base frame, at the tool point
        np.testing.assert_allclose(robot.jacob0(q), model.jacobian(q), atol=1e-12)


def test_fk_and_jacobian_match_mujoco(model, rng):
    mj = mujoco.MjModel.from_xml_string(model.mjcf())
    data = mujoco.MjData(mj)
    assert [mj.joint(i).name for i in range(mj.njnt)] == list(model.joint_names)
    site = mj.site("hand").id
    jp, jr = np.zeros((3, mj.nv)), np.zeros((3, mj.nv))
    for q in random_q(model, rng, 8):
        data.qpos[:] = q
        mujoco.mj_forward(mj, data)
        pose = model.hand_pose(q)
        np.testing.assert_allclose(data.site_xpos[site], pose[:3, 3], atol=1e-9)
        np.testing.assert_allclose(data.site_xmat[site].reshape(3, 3), pose[:3, :3], atol=1e-9)
        mujoco.mj_jacSite(mj, data, jp, jr, site)
        np.testing.assert_allclose(np.vstack([jp, jr]), model.jacobian(q), atol=1e-9)
    np.testing.assert_allclose(mj.jnt_range[:, 0], model.lower)
    np.testing.assert_allclose(mj.jnt_range[:, 1], model.upper)
    total = model.subject.segment_masses
    arm = total["upper_arm"] + total["forearm"] + total["hand"] + total["torso"]
    assert mj.body_subtreemass[1] == pytest.approx(arm, rel=1e-6)


def test_jacobian_matches_finite_differences(model, rng):
    h = 1e-6
    for q in random_q(model, rng, 6):
        pose = model.hand_pose(q)
        jac = model.jacobian(q)
        numeric = np.zeros((6, 10))
        for i in range(10):
            dq = np.zeros(10)
            dq[i] = h
            plus, minus = model.hand_pose(q + dq), model.hand_pose(q - dq)
            numeric[:3, i] = (plus[:3, 3] - minus[:3, 3]) / (2 * h)
            skew = (plus[:3, :3] - minus[:3, :3]) / (2 * h) @ pose[:3, :3].T
            numeric[3:, i] = [skew[2, 1], skew[0, 2], skew[1, 0]]
        np.testing.assert_allclose(jac, numeric, atol=1e-7)


def test_batches_equal_single_calls(model, rng):
    q = random_q(model, rng, 5)
    batch_pose, batch_jac, batch_lm = model.hand_pose(q), model.jacobian(q), model.landmarks(q)
    assert batch_pose.shape == (5, 4, 4) and batch_jac.shape == (5, 6, 10)
    for k in range(5):
        np.testing.assert_array_equal(batch_pose[k], model.hand_pose(q[k]))
        np.testing.assert_array_equal(batch_jac[k], model.jacobian(q[k]))
        for name in ("shoulder", "elbow", "wrist", "hand"):
            np.testing.assert_array_equal(batch_lm[name][k], model.landmarks(q[k])[name])


def test_every_joint_moves_the_hand(model, rng):
    # The literal Table 3.5 put the palm on the wrist-deviation axis: its column had no linear part.
    for q in random_q(model, rng, 5):
        linear = np.linalg.norm(model.jacobian(q)[:3], axis=0)
        assert np.all(linear > 1e-3), linear


def test_segment_lengths_are_the_subjects(model, rng):
    s = model.subject
    for q in random_q(model, rng, 4):
        lm = model.landmarks(q)
        assert np.linalg.norm(lm["elbow"] - lm["shoulder"]) == pytest.approx(s.upper_arm)
        assert np.linalg.norm(lm["wrist"] - lm["elbow"]) == pytest.approx(s.forearm)
        assert np.linalg.norm(lm["hand"] - lm["wrist"]) == pytest.approx(s.hand)


@pytest.mark.parametrize(
    "bad",
    [np.zeros(9), np.zeros((3, 11)), np.full(10, np.nan), np.full(10, 90.0)],
    ids=["short", "wide", "nan", "degrees"],
)
def test_bad_configurations_raise_project_errors(model, bad):
    with pytest.raises(InvalidConfigurationError):
        model.hand_pose(bad)


def test_check_start_reports_joints_outside_limits(model):
    q = model.ranges.middle.copy()
    assert model.check_start(q) == []
    q[6] = model.upper[6] + 0.2
    (message,) = model.check_start(q)
    assert "elbow_flexion" in message
    assert not model.within_limits(q)
