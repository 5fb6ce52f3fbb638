"""Bad input at the API's entry points and in method options: a named project exception whose
message names the field and what was expected (outcome class 1), never an AttributeError, a
numpy TypeError or a silent reading."""

from __future__ import annotations

import numpy as np
import pytest

import rhubm_qp
from rhubm_qp.body.conventions import from_opensim
from rhubm_qp.exceptions import (
    ConventionError,
    InvalidConfigurationError,
    InvalidSubjectError,
    JointLimitError,
    MethodError,
    TrackingError,
)
from rhubm_qp.ik import get_method


def test_from_opensim_refuses_degrees() -> None:
    with pytest.raises(ConventionError, match=r"OpenSim angles: \|angle\| up to 90.0 rad.*degrees"):
        from_opensim({"arm_flex_r": 90.0})
    # radians pass, and a right angle stays a right angle
    q = from_opensim({"elbow_flex_r": np.pi / 2})
    assert q[6] == pytest.approx(np.pi / 2)


def test_joint_ranges_refuse_degrees() -> None:
    with pytest.raises(JointLimitError, match=r"limits: \|angle\| up to 90.0 rad.*degrees"):
        rhubm_qp.JointRanges(np.full(10, -90.0), np.full(10, 90.0))
    ranges = rhubm_qp.JointRanges.from_degrees(np.full(10, -90.0), np.full(10, 90.0))
    np.testing.assert_allclose(ranges.upper, np.pi / 2)


def test_model_and_track_refuse_none() -> None:
    with pytest.raises(InvalidSubjectError, match=r"subject: expected a rhubm_qp\.Subject"):
        rhubm_qp.UpperBodyModel(None)  # type: ignore[arg-type]
    hand = np.broadcast_to(np.eye(4), (3, 4, 4))
    with pytest.raises(TrackingError, match=r"model: expected an UpperBodyModel.*NoneType"):
        rhubm_qp.track(None, hand, np.zeros(10))


@pytest.mark.parametrize("name", ["wln_cwm", "qp_cwm"])
def test_a_non_number_is_refused_by_both_twins(name: str) -> None:
    with pytest.raises(MethodError, match=rf"method '{name}': option 'A': expected a number"):
        get_method(f"{name}:A=abc")


@pytest.mark.parametrize("name", ["wln_cwm", "qp_cwm"])
def test_a_negative_factor_is_refused_by_both_twins_alike(name: str) -> None:
    with pytest.raises(MethodError, match=rf"method '{name}': A: expected a finite number >= 0"):
        get_method(f"{name}:A=-1")


def test_boolean_options_are_strict() -> None:
    assert get_method("qp:hard_limits=no").hard_limits is False
    assert get_method("qp:fallback=no").fallback is False  # type: ignore[attr-defined]
    assert get_method("qp:hard_limits=YES").hard_limits is True
    with pytest.raises(MethodError, match="hard_limits': expected true/false/yes/no/1/0"):
        get_method("qp:hard_limits=maybe")


@pytest.mark.parametrize(
    ("text", "field"),
    [("ln:damping=-1", "damping"), ("qp:joint_limit_potential=-5", "joint_limit_potential")],
)
def test_negative_numbers_are_refused_not_dropped(text: str, field: str) -> None:
    with pytest.raises(MethodError, match=rf"{field}: expected a finite number >= 0, got -"):
        get_method(text)


@pytest.mark.parametrize(
    ("tol_mm", "tol_deg", "what"),
    [(1e6, 1.0, r"tol_mm: expected a tolerance in \(0, 50\] mm, got 1e\+06"),
     (1.0, 90.0, r"tol_deg: expected a tolerance in \(0, 45\] deg, got 90"),
     (0.0, 1.0, "tol_mm: expected a finite number > 0")],
)  # fmt: skip
def test_track_tolerances_are_bounded(tol_mm: float, tol_deg: float, what: str) -> None:
    model = rhubm_qp.UpperBodyModel(rhubm_qp.Subject(height=1.75, mass=70.0))
    q0 = model.ranges.middle
    hand = model.hand_pose(q0)[None]
    with pytest.raises(TrackingError, match=what):
        rhubm_qp.track(model, hand, q0, tol_mm=tol_mm, tol_deg=tol_deg)


def test_track_iterations_are_bounded() -> None:
    model = rhubm_qp.UpperBodyModel(rhubm_qp.Subject(height=1.75, mass=70.0))
    q0 = model.ranges.middle
    with pytest.raises(TrackingError, match=r"max_iter: expected an integer in \[0, 10000\]"):
        rhubm_qp.track(model, model.hand_pose(q0)[None], q0, max_iter=10**9)


def test_null_space_walk_is_bounded() -> None:
    from rhubm_qp.evaluate.analysis import null_space_configurations

    model = rhubm_qp.UpperBodyModel(rhubm_qp.Subject(height=1.75, mass=70.0))
    q = np.deg2rad([0, 0, 0, 30, 40, 10, 60, 10, 0, 0])
    # refused up front (before the change it walked 5e6 predictor steps, past 300 s)
    with pytest.raises(InvalidConfigurationError, match=r"substep = 1e-07 rad.*at most 20000"):
        null_space_configurations(model, q, substep=1e-7, criteria=["LM"])
    with pytest.raises(InvalidConfigurationError, match=r"max_newton: expected an integer in"):
        null_space_configurations(model, q, max_newton=10**9, criteria=["LM"])


def test_paths_methods_and_limits_of_the_wrong_type_are_project_errors() -> None:
    from rhubm_qp.datasets import open_dataset
    from rhubm_qp.datasets.io import read_mot
    from rhubm_qp.evaluate import evaluate
    from rhubm_qp.exceptions import DataFormatError, DatasetError

    with pytest.raises(DatasetError, match="folder: expected a path"):
        evaluate(None)  # type: ignore[arg-type]
    with pytest.raises(DatasetError, match="folder: expected a path"):
        open_dataset(123)  # type: ignore[arg-type]
    with pytest.raises(MethodError, match="methods: expected names"):
        evaluate("/nowhere", methods=123)  # type: ignore[arg-type]
    with pytest.raises(DataFormatError, match="expected a file path"):
        read_mot(None)  # type: ignore[arg-type]
    subject = rhubm_qp.Subject(height=1.75, mass=70.0)
    with pytest.raises(JointLimitError, match="limits: expected a JointRanges or a pair"):
        rhubm_qp.UpperBodyModel(subject, limits="abc")  # type: ignore[arg-type]
