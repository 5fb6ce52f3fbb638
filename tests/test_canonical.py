"""Canonical measured angles (:mod:`rhubm_qp.body.canonical`): the shoulder's elevation >= 0 by
the other Y-X-Y solution, checked on the model's own forward kinematics (the same joint centres
and segment orientations), each angle continuous in time, and nothing changed on angles that
are canonical already (the shipped trials, bit for bit)."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from rhubm_qp.body.canonical import canonical_angles, needs_canonical
from rhubm_qp.exceptions import ConventionError


def _trajectory(model, n: int = 80) -> np.ndarray:
    """A smooth posture path whose elevation dips below 0 in its middle (through the hanging
    arm), as a fit that crossed to the other branch gives."""
    t = np.linspace(0.0, 1.0, n)
    q = np.zeros((n, 10))
    q[:, 0] = 0.05 * np.sin(3 * t)
    q[:, 3] = 0.6 + 0.3 * t
    q[:, 4] = 0.5 * np.cos(2 * np.pi * t) + 0.1  # < 0 in the middle of the trial
    q[:, 5] = 0.2 - 0.4 * t
    q[:, 6] = 1.0 + 0.3 * t
    q[:, 7:] = 0.1
    return q


def test_negative_elevation_takes_the_same_posture_with_elevation_positive(model):
    q = _trajectory(model)
    neg = q[:, 4] < 0
    assert 5 < neg.sum() < len(q) - 5
    c = canonical_angles(q)
    assert np.all(c[:, 4] >= 0.0)
    np.testing.assert_allclose(c[:, 4], np.abs(q[:, 4]), atol=1e-15)
    # the same posture: joint centres and segment orientations of the model's kinematics
    for name, point in model.landmarks(q).items():
        np.testing.assert_allclose(model.landmarks(c)[name], point, atol=1e-12, err_msg=name)
    rot_q, rot_c = model.segment_rotations(q), model.segment_rotations(c)
    for name in rot_q:
        np.testing.assert_allclose(rot_c[name], rot_q[name], atol=1e-12, err_msg=name)
    # the flipped frames' plane and axial rotation differ by 180 deg (mod 360), the others not
    for j in (3, 5):
        d = np.angle(np.exp(1j * (c[:, j] - q[:, j])))
        np.testing.assert_allclose(np.abs(d[neg]), math.pi, atol=1e-12)
        np.testing.assert_allclose(d[~neg], 0.0, atol=1e-12)
    np.testing.assert_array_equal(c[:, [0, 1, 2, 6, 7, 8, 9]], q[:, [0, 1, 2, 6, 7, 8, 9]])
    # canonical is canonical: a second pass changes nothing
    np.testing.assert_array_equal(canonical_angles(c), c)
    assert needs_canonical(q) and not needs_canonical(c)


def test_angles_are_unwrapped_along_the_trial_and_turned_into_the_anatomical_ranges():
    t = np.linspace(0.0, 1.0, 50)
    q = np.zeros((50, 10))
    q[:, 4] = 0.5
    q[:, 5] = 2.6 + 1.0 * t  # runs past 180 deg ...
    q[:, 5] = np.angle(np.exp(1j * q[:, 5]))  # ... and was written wrapped: a 360 deg jump
    q[:, 7] = 0.3 + 2.0 * np.pi  # a whole trial one turn off
    q[10, 8] = np.nan  # a missing frame stays missing and does not break the unwrap
    q[:, 8] = 0.2 * t
    q[10, 8] = np.nan
    c = canonical_angles(q)
    assert np.nanmax(np.abs(np.diff(c, axis=0))) < 0.1  # continuous
    # 149..206 deg of internal rotation: one turn down, -211..-154 deg, lies in the anatomical
    # -230..160 deg on every frame (as written, half the frames are past 160)
    np.testing.assert_allclose(c[:, 5], 2.6 + 1.0 * t - 2.0 * np.pi, atol=1e-12)
    np.testing.assert_allclose(c[:, 7], 0.3, atol=1e-12)
    assert np.isnan(c[10, 8]) and np.isnan(q[10, 8])
    np.testing.assert_array_equal(q[:, 4], 0.5)  # the input is not changed
    with pytest.raises(ConventionError, match=r"\(N, 10\)"):
        canonical_angles(np.zeros((4, 7)))


def test_load_trial_returns_canonical_angles_and_says_so(model):
    from rhubm_qp.datasets.trial_cache import CachedTrial, load_trial

    q = _trajectory(model)
    n = len(q)
    raw = CachedTrial(
        "P1", "drink", 1, "R", model.subject, model, np.arange(n) / 100.0, q,
        np.zeros(n, bool), None, {"notes": ["as measured"]},
    )  # fmt: skip

    class Folder:  # a data set without measure_key: read every time, as a .mot folder
        def load(self, participant, task, number, side="R"):
            return raw

    got = load_trial(Folder(), "P1", "drink", 1, "R", None)
    assert np.all(got.q[:, 4] >= 0.0)
    np.testing.assert_allclose(got.hand, model.hand_pose(q), atol=1e-12)
    flipped = int(np.count_nonzero(q[:, 4] < 0))
    assert got.metadata["notes"][0] == "as measured"
    assert f"{flipped} frames with negative shoulder elevation" in got.metadata["notes"][1]
    same = replace(raw, q=canonical_angles(q))

    class Canonical:
        def load(self, participant, task, number, side="R"):
            return same

    assert load_trial(Canonical(), "P1", "drink", 1, "R", None) is same  # untouched


def test_the_shipped_trials_are_canonical_already():
    """On the shipped UE ADL trials as measured canonical_angles is the identity, bit for bit
    (all 128 checked once, CHANGELOG; here the one whose forearm is pronated past 180 deg:
    ADL001's right forward reach, pronation median +182 deg, inside the anatomical -10..190).
    Read the same trial one turn off, at -178 deg (outside every range), it comes back."""
    from rhubm_testing import SHARED_DATA, require_data

    from rhubm_qp.datasets import open_dataset

    ds = open_dataset(require_data(SHARED_DATA / "ue_adl"))
    trial = ds.load("ADL001", "forward_reach", 1, side="R")  # as measured: no canonical pass
    pronation = np.rad2deg(np.median(trial.q[:, 7]))
    assert 180.0 < pronation < 190.0 and np.all(trial.q[:, 4] > 0.0)
    assert not needs_canonical(trial.q)
    off = trial.q.copy()
    off[:, 7] -= 2.0 * np.pi  # the median rule alone would keep it in [-180, 180)
    np.testing.assert_allclose(canonical_angles(off), trial.q, atol=1e-12)
