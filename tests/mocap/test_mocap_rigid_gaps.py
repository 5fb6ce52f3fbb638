"""Rigid cluster fits and gap filling on synthetic markers (known poses, known gaps)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from rhubm_qp.datasets.mocap import MAX_GAP_FRAMES, fill_gaps, rigid_fit
from rhubm_qp.datasets.mocap.gaps import gap_runs
from rhubm_qp.exceptions import DataFormatError, RhubmError


def cluster_motion(rng: np.random.Generator, n: int = 50, m: int = 4):
    ref = rng.normal(scale=0.05, size=(m, 3))
    rot = Rotation.random(n, random_state=1).as_matrix()
    trans = rng.normal(scale=0.5, size=(n, 3))
    meas = np.einsum("nij,mj->nmi", rot, ref) + trans[:, None]
    return ref, rot, trans, meas


def test_rigid_fit_recovers_known_poses_and_tolerates_one_missing_marker() -> None:
    rng = np.random.default_rng(0)
    ref, rot, trans, meas = cluster_motion(rng)
    meas[5, 2] = np.nan  # one marker missing: three remain
    fit = rigid_fit(ref, meas)
    assert fit.valid.all()
    np.testing.assert_allclose(fit.rotation, rot, atol=1e-9)
    np.testing.assert_allclose(fit.translation, trans, atol=1e-9)
    assert np.nanmax(fit.rms) < 1e-9
    np.testing.assert_allclose(fit.apply(ref)[7], meas[7], atol=1e-9)


def test_rigid_fit_with_noise_is_least_squares() -> None:
    rng = np.random.default_rng(1)
    ref, rot, _, meas = cluster_motion(rng, n=200)
    noisy = meas + rng.normal(scale=0.001, size=meas.shape)
    fit = rigid_fit(ref, noisy)
    err = Rotation.from_matrix(np.einsum("nji,njk->nik", fit.rotation, rot)).magnitude()
    assert np.median(np.rad2deg(err)) < 3.0  # 1 mm noise on a 5 cm cluster
    # least squares: no pose fits the noisy markers better than the fitted one, the true one
    # included
    true_rms = np.sqrt(np.mean(np.sum((meas - noisy) ** 2, axis=-1), axis=1))
    assert np.all(fit.rms <= true_rms + 1e-12)
    assert 0.0005 < np.median(fit.rms) < 0.0015  # about the noise, not zero, not more


def test_fewer_than_three_visible_markers_are_flagged_not_guessed() -> None:
    rng = np.random.default_rng(2)
    ref, _, _, meas = cluster_motion(rng, n=10)
    meas[3, :2] = np.nan  # two of four missing
    meas[4] = np.nan  # all missing
    fit = rigid_fit(ref, meas)
    assert not fit.valid[3] and not fit.valid[4]
    assert fit.valid[[0, 1, 2, 5]].all()
    assert np.isnan(fit.rotation[3]).all() and np.isnan(fit.translation[4]).all()
    assert fit.n_visible[3] == 2


def test_collinear_visible_markers_are_flagged() -> None:
    ref = np.array([[0, 0, 0], [0.1, 0, 0], [0.2, 0, 0], [0, 0.1, 0.0]])
    meas = np.broadcast_to(ref, (3, 4, 3)).copy()
    meas[1, 3] = np.nan  # the three left lie on a line: the roll about it is unknown
    fit = rigid_fit(ref, meas)
    np.testing.assert_array_equal(fit.valid, [True, False, True])


def test_rigid_fit_rejects_bad_shapes() -> None:
    with pytest.raises(DataFormatError, match="reference must be"):
        rigid_fit(np.zeros((2, 3)), np.zeros((5, 2, 3)))
    with pytest.raises(RhubmError, match="measured must be"):
        rigid_fit(np.eye(3), np.zeros((5, 4, 3)))


def test_short_interior_gaps_are_filled_long_and_edge_gaps_are_not() -> None:
    t = np.linspace(0.0, 2.0, 201)
    path = np.stack([np.sin(2 * t), t**2, np.cos(t)], axis=1)  # smooth [m]
    pos = np.stack([path, path + 0.1], axis=1)
    truth = pos.copy()
    pos[50:60, 0] = np.nan  # 10 frames: at the cap, filled
    pos[100:111, 0] = np.nan  # 11 frames: over the cap
    pos[:3, 1] = np.nan  # touches the start: no extrapolation
    out = fill_gaps(pos)
    assert out.max_gap == MAX_GAP_FRAMES == 10
    assert out.filled[50:60, 0].all() and not out.filled[100:111, 0].any()
    np.testing.assert_allclose(out.positions[50:60, 0], truth[50:60, 0], atol=1e-4)
    assert out.missing[100:111, 0].all() and out.missing[:3, 1].all()
    assert np.isnan(out.positions[100:111, 0]).all()
    lin = fill_gaps(pos, method="linear")
    np.testing.assert_allclose(lin.positions[50:60, 0], truth[50:60, 0], atol=2e-2)


def test_gap_runs_and_argument_checks() -> None:
    assert gap_runs(np.array([0, 1, 1, 0, 1], bool)) == [(1, 3), (4, 5)]
    with pytest.raises(DataFormatError, match="max_gap"):
        fill_gaps(np.zeros((4, 1, 3)), max_gap=-1)
    with pytest.raises(DataFormatError, match="method"):
        fill_gaps(np.zeros((4, 1, 3)), method="quintic")  # type: ignore[arg-type]


def test_gaps_at_the_start_in_the_middle_and_at_the_end() -> None:
    """Only the interior gap is filled (by either method); a gap touching the first or the last
    frame would need extrapolation and stays missing (NaN, reported), as the docstring says."""
    t = np.linspace(0.0, 2.0, 201)
    path = np.stack([np.sin(2 * t), t**2, np.cos(t)], axis=1)[:, None, :]  # one marker [m]
    pos = path.copy()
    pos[:4] = np.nan  # at the start
    pos[100:105] = np.nan  # in the middle
    pos[-3:] = np.nan  # at the end
    for method in ("cubic", "linear"):
        out = fill_gaps(pos, method=method)
        assert out.filled[100:105, 0].all() and out.filled.sum() == 5, method
        np.testing.assert_allclose(out.positions[100:105], path[100:105], atol=2e-3)
        for edge in (slice(0, 4), slice(198, 201)):
            assert out.missing[edge, 0].all() and not out.filled[edge, 0].any(), method
            assert np.isnan(out.positions[edge]).all(), method
        assert not out.missing[4:198, 0].any()
