"""Swivel angle and elbow error (rhubm_qp.body.swivel) against constructions with known answers."""

from __future__ import annotations

import numpy as np
from rhubm_testing import random_q

from rhubm_qp.body.rotations import exp_so3
from rhubm_qp.body.swivel import arm_landmarks, elbow_error, swivel_angle, swivel_error


def _rotate_elbow(s, e, w, theta):
    """The elbow rotated by theta about the shoulder-wrist axis (Rodrigues)."""
    u = (w - s) / np.linalg.norm(w - s, axis=1, keepdims=True)
    r = exp_so3(u * theta[:, None])
    return s + np.einsum("nij,nj->ni", r, e - s)


def test_rotating_the_elbow_about_the_arm_axis_changes_the_swivel_by_that_angle(model, rng):
    s, e, w = arm_landmarks(model, random_q(model, rng, 50))
    theta = rng.uniform(-2.5, 2.5, 50)
    e2 = _rotate_elbow(s, e, w, theta)
    np.testing.assert_allclose(swivel_error((s, e, w), (s, e2, w)), theta, atol=1e-9)
    d = swivel_angle(s, e2, w) - swivel_angle(s, e, w)
    np.testing.assert_allclose(np.angle(np.exp(1j * d)), theta, atol=1e-9)
    # the elbow moved on a circle: chord = 2 r sin(theta / 2)
    u = (w - s) / np.linalg.norm(w - s, axis=1, keepdims=True)
    v = e - s
    radius = np.linalg.norm(v - np.sum(v * u, axis=1, keepdims=True) * u, axis=1)
    np.testing.assert_allclose(
        elbow_error(e, e2), 2 * radius * np.abs(np.sin(theta / 2)), atol=1e-12
    )


def test_swivel_is_zero_for_an_elbow_straight_below_the_axis():
    s = np.array([[0.0, 0.0, 0.0]])
    w = np.array([[0.5, 0.0, 0.0]])  # arm pointing forward
    e = np.array([[0.25, -0.1, 0.0]])  # elbow below the axis = the reference direction
    np.testing.assert_allclose(swivel_angle(s, e, w), [0.0], atol=1e-15)
    e_out = np.array([[0.25, 0.0, 0.1]])  # elbow out to the right: +90 deg about +x
    np.testing.assert_allclose(swivel_angle(s, e_out, w), [-np.pi / 2], atol=1e-15)


def test_straight_arm_and_arm_along_the_reference_are_nan():
    s = np.zeros((2, 3))
    w = np.array([[0.5, 0.0, 0.0], [0.0, -0.5, 0.0]])
    e = np.array([[0.25, 0.0, 0.0], [0.05, -0.25, 0.0]])  # on the axis; arm straight down
    out = swivel_angle(s, e, w)
    assert np.isnan(out[0]) and np.isnan(out[1])
    assert np.isnan(swivel_error((s, e, w), (s, e, w))[0])


def test_the_swivel_does_not_change_when_the_whole_arm_turns_about_its_axis_with_the_torso(
    model, rng
):
    """Same posture, landmarks seen from a torso turned about the vertical: the swivel error
    (a relative measure) is zero; the error of a perturbed elbow is the same in both frames."""
    q = random_q(model, rng, 20)
    s, e, w = arm_landmarks(model, q)
    theta = rng.uniform(-1, 1, 20)
    e2 = _rotate_elbow(s, e, w, theta)
    r = exp_so3(np.array([0.0, 0.7, 0.0]))
    turned = tuple(x @ r.T for x in (s, e, w))
    np.testing.assert_allclose(
        swivel_error(turned, (turned[0], e2 @ r.T, turned[2])), theta, atol=1e-9
    )
