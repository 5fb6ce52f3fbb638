"""Anatomy through the OpenSim conversion: each of these fails for a literal Table 3.5."""

from __future__ import annotations

import numpy as np
import pytest
from rhubm_testing import random_q

from rhubm_qp.body import conventions

DEG = np.pi / 180.0


def landmarks_at(model, **angles):
    return model.landmarks(conventions.from_opensim({k: v * DEG for k, v in angles.items()}))


def test_opensim_zero_is_the_anatomical_posture(model):
    lm = landmarks_at(model)
    s = model.subject
    np.testing.assert_allclose(lm["elbow"], lm["shoulder"] - [0, s.upper_arm, 0], atol=1e-12)
    np.testing.assert_allclose(lm["wrist"], lm["elbow"] - [0, s.forearm, 0], atol=1e-12)
    np.testing.assert_allclose(lm["hand"], lm["wrist"] - [0, s.hand, 0], atol=1e-12)
    assert lm["shoulder"][2] > 0.1  # the right shoulder is to the right of the midline


def test_arm_flexion_puts_the_elbow_in_front_at_shoulder_height(model):
    lm = landmarks_at(model, arm_flex_r=90)
    np.testing.assert_allclose(
        lm["elbow"], lm["shoulder"] + [model.subject.upper_arm, 0, 0], atol=1e-12
    )


def test_negative_adduction_puts_the_elbow_to_the_right(model):
    lm = landmarks_at(model, arm_add_r=-90)
    np.testing.assert_allclose(
        lm["elbow"], lm["shoulder"] + [0, 0, model.subject.upper_arm], atol=1e-12
    )


def test_elbow_flexion_puts_the_wrist_in_front_of_the_elbow(model):
    lm = landmarks_at(model, elbow_flex_r=90)
    np.testing.assert_allclose(lm["wrist"], lm["elbow"] + [model.subject.forearm, 0, 0], atol=1e-12)


def test_trunk_flexion_moves_the_shoulder_forward_and_down(model):
    upright = landmarks_at(model)["shoulder"]
    bent = landmarks_at(model, lumbar_extension=-30)["shoulder"]
    assert bent[0] > upright[0] + 0.05
    assert bent[1] < upright[1] - 0.01


def test_wrist_flexion_moves_the_hand_forward(model):
    straight = landmarks_at(model)["hand"]
    flexed = landmarks_at(model, wrist_flex_r=60)["hand"]
    assert flexed[0] > straight[0] + 0.5 * model.subject.hand * np.sin(60 * DEG)


def test_lateral_bending_and_rotation_signs(model):
    base = landmarks_at(model)["shoulder"]
    right = landmarks_at(model, lumbar_bending=20)["shoulder"]
    left_turn = landmarks_at(model, lumbar_rotation=30)["shoulder"]
    assert right[2] > base[2]  # bending right moves the (right) shoulder further right
    assert left_turn[0] > base[0]  # turning the chest left brings the right shoulder forward


def test_pronation_turns_the_palm_medially(model):
    rot = model.segment_rotations(conventions.from_opensim({"pro_sup_r": 90 * DEG}))["hand"]
    palm_normal = rot[:, 0]  # hand x: palmar direction, forward at zero
    np.testing.assert_allclose(palm_normal, [0, 0, -1], atol=1e-12)


def test_round_trip_opensim_model_opensim(rng):
    angles = (
        np.column_stack(
            [
                rng.uniform(-40, 20, 200),
                rng.uniform(-30, 30, 200),
                rng.uniform(-40, 40, 200),
                rng.uniform(-60, 150, 200),
                rng.uniform(-85, 30, 200),  # Z-X-Y's principal branch: |arm_add| < 90
                rng.uniform(-80, 80, 200),
                rng.uniform(10, 140, 200),
                rng.uniform(-80, 80, 200),
                rng.uniform(-60, 60, 200),
                rng.uniform(-10, 25, 200),
            ]
        )
        * DEG
    )
    q = conventions.from_opensim(angles)
    back = conventions.to_opensim_array(q, in_range=False)  # the principal branch, as drawn
    np.testing.assert_allclose(back, angles, atol=1e-10)
    # and the dict form
    as_dict = conventions.to_opensim(q)
    np.testing.assert_allclose(conventions.from_opensim(as_dict), q, atol=1e-10)


def test_round_trip_model_opensim_model(model, rng):
    q = random_q(model, rng, 100)
    np.testing.assert_allclose(conventions.from_opensim(conventions.to_opensim(q)), q, atol=1e-10)


def test_conversion_preserves_segment_orientations(model, rng):
    q = random_q(model, rng, 20)
    os_ = conventions.to_opensim_array(q)
    for k in range(20):
        j = os_[k]
        rz = lambda a: np.array(  # noqa: E731
            [[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]]
        )
        rx = lambda a: np.array(  # noqa: E731
            [[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]]
        )
        ry = lambda a: np.array(  # noqa: E731
            [[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]]
        )
        torso = rz(j[0]) @ rx(j[1]) @ ry(j[2])
        humerus = torso @ rz(j[3]) @ rx(j[4]) @ ry(j[5])
        seg = model.segment_rotations(q[k])
        np.testing.assert_allclose(seg["torso"], torso, atol=1e-12)
        np.testing.assert_allclose(seg["humerus"], humerus, atol=1e-12)


def test_hanging_arm_singularity_is_a_documented_continuous_choice():
    # Arm hanging, rotated 30 deg: plane of elevation undefined, the turn goes to axial rotation.
    q = conventions.from_opensim({"arm_rot_r": 30 * DEG})
    assert q[3] == 0.0
    assert q[4] == pytest.approx(0.0, abs=1e-12)
    assert q[5] == pytest.approx(30 * DEG)
    # With a reference plane the total is split so that the plane keeps its value.
    q_ref = conventions.from_opensim({"arm_rot_r": 30 * DEG}, reference=50 * DEG)
    assert q_ref[3] == pytest.approx(50 * DEG)
    assert q_ref[3] + q_ref[5] == pytest.approx(30 * DEG)
    # Continuity: a tiny elevation in the same plane gives (almost) the same angles.
    near = conventions.from_opensim({"arm_rot_r": 30 * DEG, "arm_add_r": -1e-8})
    assert near[3] + near[5] == pytest.approx(30 * DEG, abs=1e-6)


def test_unknown_opensim_name_is_a_project_error():
    from rhubm_qp.exceptions import ConventionError

    with pytest.raises(ConventionError, match="arm_flex_r"):
        conventions.from_opensim({"arm_flexion": 0.1})


def test_matlab_space_round_trip_and_drinking_mid_range(model):
    # Table 3.10 (drinking), MATLAB space: (max, min) per joint
    table_3_10 = [
        (93.7981, 80.9618),
        (90.5921, 85.9159),
        (277.6499, 268.4833),
        (67.9502, 1.7810),
        (-29.1256, -66.5396),
        (201.0171, 160.7752),
        (141.0105, 50.3020),
        (82.7843, 54.5901),
        (146.8197, 112.2965),
        (201.0802, 171.9556),
    ]
    mid = np.deg2rad([(a + b) / 2 for a, b in table_3_10])
    q = conventions.from_matlab(mid)
    lm = model.landmarks(q)
    assert lm["hand"][0] > 0.2  # the hand is in front of the torso, not behind the back
    assert lm["elbow"][1] < lm["shoulder"][1]  # elbow below shoulder when drinking
    assert model.within_limits(q)
    np.testing.assert_allclose(
        np.mod(conventions.to_matlab(q) - mid + np.pi, 2 * np.pi) - np.pi, 0, atol=1e-10
    )
