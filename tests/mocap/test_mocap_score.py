"""SCoRE centre of rotation on a synthetic ball joint, and the prior where motion is poor."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from rhubm_qp.datasets.mocap import score_centre
from rhubm_qp.exceptions import DataFormatError


def ball_joint(rng: np.random.Generator, axes: str = "xyz", n: int = 300):
    """Body a moves rigidly; body b turns about a point c fixed in both."""
    c = np.array([0.1, 1.2, 0.3])
    rot_a = Rotation.from_euler("xyz", rng.normal(scale=0.1, size=(n, 3))).as_matrix()
    trans_a = rng.normal(scale=0.05, size=(n, 3))
    angles = np.zeros((n, 3))
    for k, ax in enumerate("xyz"):
        if ax in axes:
            angles[:, k] = np.sin(np.linspace(0, 6, n) * (k + 1)) * 0.8
    rel = Rotation.from_euler("xyz", angles).as_matrix()
    rot_b = rot_a @ rel
    # c fixed in both: R_a c + t_a = R_b c + t_b
    trans_b = np.einsum("nij,j->ni", rot_a, c) + trans_a - np.einsum("nij,j->ni", rot_b, c)
    return c, rot_a, trans_a, rot_b, trans_b


def test_score_recovers_the_centre_of_a_ball_joint() -> None:
    rng = np.random.default_rng(0)
    c, ra, ta, rb, tb = ball_joint(rng)
    res = score_centre(ra, ta, rb, tb, prior=c + np.array([0.03, -0.04, 0.02]))
    # within 0.5 mm of the truth: the prior's weight (1e-3) biases well-excited directions
    # by about 1e-3 of the prior's offset
    np.testing.assert_allclose(res.centre_a, c, atol=5e-4)
    np.testing.assert_allclose(res.centre_b, c, atol=5e-4)
    assert res.rms < 1e-3 and res.n_frames == 300


def test_a_one_axis_movement_takes_the_prior_along_the_axis() -> None:
    rng = np.random.default_rng(1)
    c, ra, ta, rb, tb = ball_joint(rng, axes="z")
    prior = c + np.array([0.0, 0.0, 0.05])  # off along the (only) rotation axis z of body a
    res = score_centre(ra, ta, rb, tb, prior=prior)
    # the undetermined direction keeps (about) the prior, the others follow the data
    assert res.singular_values[0] < 0.1 * res.singular_values[-1]
    assert abs(res.centre_a[2] - prior[2]) < 0.02
    np.testing.assert_allclose(res.centre_a[:2], c[:2], atol=5e-3)


def test_score_needs_frames() -> None:
    nan = np.full((5, 3, 3), np.nan)
    with pytest.raises(DataFormatError, match="SCoRE needs"):
        score_centre(nan, np.zeros((5, 3)), nan, np.zeros((5, 3)), prior=np.zeros(3))
