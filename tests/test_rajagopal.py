"""The Rajagopal export: in-range equivalents where they exist, honest notes where not."""

from __future__ import annotations

import numpy as np
import pytest
from rhubm_testing import random_q

from rhubm_qp.body import conventions
from rhubm_qp.body.conventions import OPENSIM_NAMES, to_opensim_array
from rhubm_qp.body.rajagopal import (
    RAJAGOPAL_LOCKED,
    RAJAGOPAL_RANGES,
    in_range_zxy,
    range_excursions,
)

DEG = np.pi / 180
LO = np.array([RAJAGOPAL_RANGES[n][0] for n in OPENSIM_NAMES])
HI = np.array([RAJAGOPAL_RANGES[n][1] for n in OPENSIM_NAMES])


def _zxy(a):
    rz, rx, ry = conventions._rz, conventions._rx, conventions._ry
    return rz(a[..., 0]) @ rx(a[..., 1]) @ ry(a[..., 2])


def _outside(a, tol=1e-9):
    return (a < LO - tol) | (a > HI + tol)


@pytest.mark.parametrize("abduction", [100.0, 110.0, 120.0])
def test_abduction_past_90_is_written_in_range(abduction):
    q = conventions.from_opensim({"arm_add_r": -abduction * DEG})
    principal = np.rad2deg(to_opensim_array(q, in_range=False)[3:6])
    np.testing.assert_allclose(np.abs(principal[[0, 2]]), 180.0, atol=1e-9)  # the old output
    written = np.rad2deg(to_opensim_array(q)[3:6])
    np.testing.assert_allclose(written, [0.0, -abduction, 0.0], atol=1e-9)


def test_in_range_postures_are_always_written_in_range(model, rng):
    """Postures built from Rajagopal coordinates inside its ranges come back inside them
    (perhaps as another equivalent set), with the same segment orientations."""
    n = 3000
    angles = rng.uniform(LO + 1e-6, HI - 1e-6, size=(n, 10))
    angles[:, 8:] = 0.0
    q = conventions.from_opensim(angles)
    written = to_opensim_array(q)
    assert not _outside(written).any()
    np.testing.assert_allclose(_zxy(written[:, 3:6]), _zxy(angles[:, 3:6]), atol=1e-10)
    np.testing.assert_allclose(_zxy(written[:, 0:3]), _zxy(angles[:, 0:3]), atol=1e-10)


def test_rewriting_keeps_orientations_and_never_moves_further_out(model, rng):
    q = random_q(model, rng, 5000)
    principal, written = to_opensim_array(q, in_range=False), to_opensim_array(q)
    for cols in (slice(0, 3), slice(3, 6)):
        np.testing.assert_allclose(_zxy(written[:, cols]), _zxy(principal[:, cols]), atol=1e-10)

    def excess(a):
        return np.sum(np.maximum(LO - a, 0) + np.maximum(a - HI, 0), axis=1)

    assert np.all(excess(written) <= excess(principal) + 1e-12)
    # inside our own limits, the principal branch leaves the humerus coordinates in ~2/3 of
    # the postures; the rewriting brings a part of them inside (the rest has no equivalent)
    before = _outside(principal)[:, 3:6].any(axis=1).mean()
    after = _outside(written)[:, 3:6].any(axis=1).mean()
    assert after < before
    # the elbow, pronation and wrist have no equivalent: kept as they are
    np.testing.assert_array_equal(written[:, 6:], q[:, 6:])


def test_gimbal_lock_is_split_into_the_range():
    # only a - c = 170 deg is defined; neither Z-X-Y branch is inside, the even split is
    a = np.array([[0.0, -90 * DEG, -170 * DEG]])
    out = in_range_zxy(a, LO[3:6], HI[3:6])
    np.testing.assert_allclose(_zxy(out), _zxy(a), atol=1e-9)
    assert not _outside(np.concatenate([np.zeros((1, 3)), out, np.zeros((1, 4))], axis=1)).any()


def test_out_of_range_frames_are_listed_with_times():
    time = np.arange(10) / 10.0
    values = np.zeros((10, 10))
    values[:, 6] = 30 * DEG  # elbow inside
    values[2:5, 7] = 150 * DEG  # pronation past 90, twice
    values[7:9, 7] = 100 * DEG
    values[:, 8] = 10 * DEG  # wrist flexion, locked in the model
    notes = range_excursions(time, values, OPENSIM_NAMES, RAJAGOPAL_RANGES, RAJAGOPAL_LOCKED)
    by_name = {n.coordinate: n for n in notes}
    assert set(by_name) == {"pro_sup_r", "wrist_flex_r", "wrist_dev_r"}
    pro = by_name["pro_sup_r"]
    assert pro.frames == 5 and pro.total == 10 and not pro.locked
    assert pro.intervals == ((0.2, 0.4), (0.7, 0.8))
    text = pro.describe()
    assert "5 of 10 frames outside 0..90 deg" in text and "=" not in text
    assert by_name["wrist_flex_r"].frames == 0 and "locked" in by_name["wrist_flex_r"].describe()


def test_rajagopal_mot_header_names_what_the_stock_model_cannot_show(model, tmp_path):
    from rhubm_qp.datasets.io import read_mot
    from rhubm_qp.evaluate.report.opensim_files import write_rajagopal_mot

    q = np.tile(model.ranges.middle, (20, 1))
    q[:, 7] = 150 * DEG
    path = tmp_path / "t.mot"
    notes = write_rajagopal_mot(path, np.arange(20) / 100.0, q, "t")
    assert "pro_sup_r" in {n.coordinate for n in notes}
    table = read_mot(path)
    assert "pro_sup_r: 20 of 20 frames outside 0..90 deg" in table.header["comment"]
    assert "wrist_flex_r" in table.header["comment"]
    np.testing.assert_allclose(table.values[:, 7], 150 * DEG, atol=1e-9)  # kept, not clamped
