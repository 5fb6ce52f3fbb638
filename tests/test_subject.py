"""Subject validation, anthropometric defaults, link weights, joint ranges, ADLinfo rows."""

from __future__ import annotations

import numpy as np
import pytest
from rhubm_testing import UE_ADL, require_data

import rhubm_qp
from rhubm_qp.exceptions import InvalidSubjectError, JointLimitError


def test_lengths_default_to_height_ratios():
    s = rhubm_qp.Subject(height=1.70, mass=70)
    assert s.upper_arm == pytest.approx(0.186 * 1.70)
    assert s.forearm == pytest.approx(0.146 * 1.70)
    assert s.measured == frozenset()
    t = rhubm_qp.Subject(height=1.70, mass=70, upper_arm=0.30)
    assert t.upper_arm == 0.30 and t.measured == {"upper_arm"}


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"height": -1.7, "mass": 70}, "height"),
        ({"height": float("nan"), "mass": 70}, "height"),
        ({"height": 170, "mass": 70}, "height"),
        ({"height": 1.7, "mass": 0}, "mass"),
        ({"height": 1.7, "mass": 70, "forearm": -0.2}, "forearm"),
        ({"height": 1.7, "mass": 70, "upper_arm": float("nan")}, "upper_arm"),
        ({"height": 1.7, "mass": 70, "hand": 0.6}, "hand"),
    ],
)
def test_invalid_values_name_the_field(kwargs, field):
    with pytest.raises(InvalidSubjectError) as info:
        rhubm_qp.Subject(**kwargs)
    assert info.value.field == field
    assert field in str(info.value)


def test_link_weights_match_the_dissertation():
    w86 = rhubm_qp.link_weights(rhubm_qp.Subject(height=1.75, mass=86))
    np.testing.assert_allclose(w86[:3], 52.35, atol=0.005)
    np.testing.assert_allclose(w86[3:6], 4.962, atol=0.0005)
    np.testing.assert_allclose(w86[6:8], 2.167, atol=0.0005)
    np.testing.assert_allclose(w86[8:], 0.559, atol=0.0005)
    w68 = rhubm_qp.link_weights(rhubm_qp.Subject(height=1.75, mass=68))
    assert w68[0] == pytest.approx(41.39, abs=0.005)
    assert w68[6] == pytest.approx(1.714, abs=0.0005)


def test_default_ranges_are_valid_and_hold_the_anatomical_posture():
    r = rhubm_qp.default_ranges()
    assert np.all(r.lower < r.upper)
    deg = np.rad2deg
    assert deg(r.lower[6]) == pytest.approx(15.0) and deg(r.upper[6]) == pytest.approx(140.0)
    assert deg(r.upper[2]) == pytest.approx(146.69 / 2)  # the torso-rotation outlier handling
    assert deg(r.lower[9]) == pytest.approx(-10.0, abs=1e-3)
    assert deg(r.upper[9]) == pytest.approx(25.0, abs=1e-3)


def test_lower_not_below_upper_is_an_error():
    lower = np.zeros(10)
    upper = np.ones(10)
    upper[4] = -0.1
    with pytest.raises(JointLimitError, match="shoulder_abduction"):
        rhubm_qp.JointRanges(lower, upper)


def test_ranges_from_trials():
    rng = np.random.default_rng(1)
    a = rng.normal(size=(50, 10))
    b = rng.normal(size=(30, 10))
    b[3] = np.nan
    r = rhubm_qp.JointRanges.from_trials([a, b])
    np.testing.assert_allclose(r.lower, np.nanmin(np.vstack([a, b]), axis=0))
    assert r.source == "trials"
    with pytest.raises(JointLimitError):
        rhubm_qp.JointRanges.from_trials([np.zeros((5, 10))])
    model = rhubm_qp.UpperBodyModel(rhubm_qp.Subject(height=1.7, mass=70), limits=r)
    np.testing.assert_allclose(model.upper, r.upper)


def test_subject_from_adlinfo():
    path = require_data(UE_ADL) / "ADLinfo.xlsx"
    s = rhubm_qp.Subject.from_adlinfo(path, "ADL003")
    assert (s.height, s.mass, s.upper_arm, s.forearm) == (1.8, 100.0, 0.315, 0.250)
    assert s.measured == {"upper_arm", "forearm"}
    with pytest.raises(InvalidSubjectError, match="ADL999"):
        rhubm_qp.Subject.from_adlinfo(path, "ADL999")
