"""Inputs that used to give silent wrong numbers are refused, noted or flagged (issue 25,
item 4): duplicate ADLinfo.xlsx rows and trials.csv rows (both named), a BMI outside 13-60, a
prior with a NaN coefficient, a user Task or Limit of the wrong shape (the class and the shape
expected named), another participant's static trial (its marker prefix)."""

from __future__ import annotations

import gzip
import shutil
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from conftest import PID, UE_ADL

import rhubm_qp
from rhubm_qp.datasets import UEADL
from rhubm_qp.datasets.sample import sample_folder
from rhubm_qp.exceptions import DataFormatError, PriorError, TermShapeError
from rhubm_qp.limits import Constraint, Limit
from rhubm_qp.tasks import Task


# ----------------------------------------------------------------------------- ADLinfo.xlsx
def _adlinfo_with(path: Path, edit: Callable[[Any], None]) -> None:
    import openpyxl

    workbook = openpyxl.load_workbook(sample_folder() / "ADLinfo.xlsx")
    edit(workbook.worksheets[0])
    workbook.save(path)


def _rows(sheet: Any) -> dict[str, int]:
    header = [c.value for c in sheet[1]]
    return {str(h).strip(): i + 1 for i, h in enumerate(header) if h}


def test_two_adlinfo_rows_of_one_participant_are_refused_naming_both(tmp_path: Path) -> None:
    from rhubm_qp.body.adlinfo import read_adlinfo

    def duplicate(sheet: Any) -> None:
        row = next(r for r in sheet.iter_rows(min_row=2) if r[0].value == PID)
        sheet.append([c.value for c in row])

    path = tmp_path / "ADLinfo.xlsx"
    _adlinfo_with(path, duplicate)
    with pytest.raises(DataFormatError, match=rf"participant {PID} has two rows \(\d+ and \d+\)"):
        read_adlinfo(path)


def test_a_bmi_outside_13_to_60_is_warned(tmp_path: Path) -> None:
    from rhubm_qp.body.subject_from_data import subject_from_static

    lengths = {"upper_arm": 0.28, "forearm": 0.25, "hand": 0.08, "shoulder_offset": 0.19}
    heavy = subject_from_static(lengths, height=1.8, mass=220.0)  # pounds
    assert any("BMI of 67.9" in w and "pounds" in w for w in heavy.warnings)
    assert not any("BMI" in w for w in subject_from_static(lengths, 1.8, 100.0).warnings)
    # through the data set: the note of the participant's every trial
    folder = tmp_path / "data"
    shutil.copytree(sample_folder(), folder)

    def pounds(sheet: Any) -> None:
        column = _rows(sheet)["Weight"]
        row = next(r for r in sheet.iter_rows(min_row=2) if r[0].value == PID)
        row[column - 1].value = 220.0

    _adlinfo_with(folder / "ADLinfo.xlsx", pounds)
    notes = UEADL(folder).setup(PID).notes
    assert any("BMI of" in n for n in notes), notes


# ------------------------------------------------------------------------------- trials.csv
def test_a_trial_listed_twice_in_trials_csv_is_refused_naming_both_lines(
    tmp_path: Path, cli: Any
) -> None:
    measured = tmp_path / "measured"
    code, _, err = cli("measure", sample_folder(), "--out", measured, "--tasks", "forward_reach",
                       "--no-cache", "--quiet")  # fmt: skip
    assert code == 0, err
    index = measured / "trials.csv"
    lines = index.read_text().splitlines()
    index.write_text("\n".join([*lines, lines[1]]) + "\n")
    code, _, err = cli("evaluate", measured, "--out", tmp_path / "out", "--methods", "ln",
                       "--figures", "none", "--quiet")  # fmt: skip
    assert code == 2
    assert "lines 2 and 3 list the same trial" in err and "trials.csv" in err


# ---------------------------------------------------------------------------------- prior
def test_a_prior_with_one_nan_coefficient_is_refused_when_read(tmp_path: Path) -> None:
    from rhubm_qp.prior import load_prior
    from rhubm_qp.prior.io import read_prior_file, write_prior_file
    from rhubm_qp.prior.shipped import shipped_prior_path

    meta, arrays = read_prior_file(shipped_prior_path())
    arrays["coef"][3, 1] = np.nan
    for name in [n for n in arrays if n.startswith("lookup_")]:
        arrays[name] = arrays[name].astype(np.int16)
    path = tmp_path / "nan_prior.npz"
    write_prior_file(path, meta, arrays)
    with pytest.raises(PriorError, match=r"'coef' holds 1 of \d+ numbers that are not finite"):
        load_prior(path)
    meta["regressor"]["gamma"] = float("inf")
    arrays["coef"][3, 1] = 0.0
    write_prior_file(path, meta, arrays)
    with pytest.raises(PriorError, match=r"meta regressor\.gamma is not a finite number"):
        load_prior(path)


# ------------------------------------------------------------------ user terms' shapes
class ShortJacobian(Task):
    def error_and_jacobian(self, kinematics: Any, state: Any = None) -> Any:
        return np.zeros(1), np.zeros((1, 7))


class Disagreeing(Task):
    def error_and_jacobian(self, kinematics: Any, state: Any = None) -> Any:
        return np.zeros(3), np.zeros((2, 10))


class BadConstraint(Limit):
    def inequalities(self, kinematics: Any, dt: float, state: Any = None) -> Any:
        return Constraint(G=np.zeros((2, 9)), h=np.zeros(3))


@pytest.mark.parametrize(
    ("tasks", "limits", "message"),
    [
        ([ShortJacobian()], [], r"ShortJacobian\.error_and_jacobian returned an error of shape "
         r"\(1,\) and a Jacobian of shape \(1, 7\); expected .*\(k, 10\)"),
        ([Disagreeing()], [], r"Disagreeing\.error_and_jacobian .* \(3,\) .* \(2, 10\)"),
        ([], [BadConstraint()], r"BadConstraint\.inequalities returned G of shape \(2, 9\) and "
         r"h of shape \(3,\); expected \(k, 10\) and \(k,\)"),
    ],
)  # fmt: skip
def test_a_user_term_of_the_wrong_shape_is_named_with_the_shape_expected(
    model: rhubm_qp.UpperBodyModel, tasks: list[Any], limits: list[Any], message: str
) -> None:
    from rhubm_qp.ik import QPMethod, track
    from rhubm_qp.tasks import HandPoseTask, JointWeightTask

    method = QPMethod([HandPoseTask(), JointWeightTask(), *tasks], limits)
    q0 = model.ranges.middle
    hand = model.hand_pose(np.stack([q0, q0 + 0.05, q0 + 0.1]))
    with pytest.raises(TermShapeError, match=message):
        track(model, hand, q0, method)


# ------------------------------------------------------------- another person's static trial
def test_the_static_trial_of_another_participant_is_refused(
    ue_adl: Callable[..., Path],
) -> None:
    folder = ue_adl(["FR1"])
    other = UE_ADL / "ADL005" / "ADL005_static.csv.gz"
    shutil.copy(other, folder / PID / f"{PID}_static.csv.gz")
    assert b"ADL005:" in gzip.decompress(other.read_bytes())
    view = UEADL(folder)
    with pytest.raises(DataFormatError, match=r"prefix ADL005:, the movement trials' another "
                       r"\(ADL003: in ADL003FR1\.csv\.gz\)"):  # fmt: skip
        view.load(PID, "forward_reach", 1)
