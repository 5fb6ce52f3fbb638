"""Measure once: ``rhubm-qp measure DATA --out MEASURED``, then ``evaluate MEASURED`` gives the
numbers of ``evaluate DATA`` (the issue asks 1e-6 deg; the files are exact, so they are equal
byte for byte)."""

from __future__ import annotations

import csv
import os

import numpy as np
import pytest
from rhubm_testing import UE_ADL

from rhubm_qp.cli import main
from rhubm_qp.datasets import UEADL, MotFolder, open_dataset
from rhubm_qp.datasets.io import read_mot
from rhubm_qp.exceptions import RhubmError

ARGS = ["--participants", "ADL003", "--tasks", "forward_reach"]


@pytest.fixture(scope="module")
def measured(tmp_path_factory):
    if not (UE_ADL / "ADL003").is_dir():
        pytest.skip(f"UE ADL data not found at {UE_ADL}")
    root = tmp_path_factory.mktemp("measure")
    folder = root / "measured"
    assert main(["measure", str(UE_ADL), "--out", str(folder), "--quiet", *ARGS]) == 0
    return root, folder


def _read(path):
    with path.open() as handle:
        return list(csv.DictReader(handle))


def test_evaluating_the_measured_folder_gives_the_numbers_of_the_raw_markers(measured):
    root, folder = measured
    common = ["--methods", "ln,qp_cwm", "--quiet", "--figures", "none"]
    # the raw markers measured afresh (not from the cache that measure filled)
    raw_args = ["evaluate", str(UE_ADL), "--out", str(root / "raw"), "--no-cache"]
    assert main([*raw_args, *common, *ARGS]) == 0
    assert main(["evaluate", str(folder), "--out", str(root / "mot"), *common]) == 0
    raw, mot = _read(root / "raw" / "rms.csv"), _read(root / "mot" / "rms.csv")
    assert len(raw) == 4 * 2 * 10 and {r["side"] for r in raw} == {"R", "L"}
    # the test: every value within 1e-6 deg, row by row
    assert [{k: v for k, v in r.items() if k != "rms_deg"} for r in raw] == [
        {k: v for k, v in r.items() if k != "rms_deg"} for r in mot
    ]
    diff = [abs(float(a["rms_deg"]) - float(b["rms_deg"])) for a, b in zip(raw, mot, strict=True)]
    assert max(diff) <= 1e-6
    for name in ("rms.csv", "fit.csv", "frames.csv"):  # and in fact bit for bit
        assert (root / "raw" / name).read_bytes() == (root / "mot" / name).read_bytes(), name


def test_the_measured_folder_holds_the_exact_angles_subjects_and_flags(measured):
    _, folder = measured
    umask = os.umask(0)
    os.umask(umask)
    assert folder.stat().st_mode & 0o777 == 0o777 & ~umask  # the mode mkdir gives, not 0700
    trials = _read(folder / "trials.csv")
    order = [(t["side"], t["trial"]) for t in trials]
    assert order == [("R", "1"), ("R", "2"), ("L", "1"), ("L", "2")]
    subjects = _read(folder / "subjects.csv")
    assert {(s["participant"], s["side"]) for s in subjects} == {("ADL003", "R"), ("ADL003", "L")}
    raw = UEADL(UE_ADL)
    view = open_dataset(folder)
    assert isinstance(view, MotFolder) and view.sides == ("R", "L")
    for side in ("R", "L"):
        truth = raw.load("ADL003", "forward_reach", 1, side=side)
        got = view.load("ADL003", "forward_reach", 1, side=side)
        np.testing.assert_array_equal(got.q, truth.q)
        np.testing.assert_array_equal(got.time, truth.time)
        np.testing.assert_array_equal(got.flags, truth.flags)
        np.testing.assert_array_equal(got.hand, truth.hand)
        np.testing.assert_array_equal(got.fit.elbow_error, truth.fit.elbow_error)
        assert got.subject == truth.subject and got.metadata["flag_reasons"] == tuple(
            truth.metadata["flag_reasons"]
        )
    table = read_mot(folder / "ADL003_forward_reach_1_L.mot")
    assert table.header["inDegrees"] == "no" and "fit.csv" in table.header["comment"]


def test_a_flagged_frame_keeps_its_angles_and_a_stray_file_is_no_trial(tmp_path, measured):
    _, folder = measured
    copy = tmp_path / "copy"
    copy.mkdir()
    for path in folder.iterdir():
        copy.joinpath(path.name).write_bytes(path.read_bytes())
    rows = (copy / "fit.csv").read_text().splitlines()
    head = rows[0].split(",")
    at = head.index("flagged")
    cells = rows[5].split(",")
    cells[at] = "1"  # frame 4 of the first trial flagged
    rows[5] = ",".join(cells)
    (copy / "fit.csv").write_text("\n".join(rows) + "\n")
    (copy / "ADL009_drink_1_R.mot").write_bytes((folder / trials_file(folder)).read_bytes())
    view = MotFolder(copy)
    assert "ADL009" not in view.participants  # trials.csv lists the trials
    trial = view.load("ADL003", "forward_reach", 1, side="R")
    original = MotFolder(folder).load("ADL003", "forward_reach", 1, side="R")
    assert trial.flags[4] and not original.flags[4]
    np.testing.assert_array_equal(trial.hand, original.hand)  # no bridge over a finite frame


def test_workers_take_the_fit_rows_the_command_read(tmp_path, measured, monkeypatch):
    """--jobs 2 on a measured folder: the command reads fit.csv once and hands each job its
    trial's rows; the reports are those of --jobs 1 byte for byte, and a view given the rows
    does not read the file (here one whose frame 4 was flagged since: the given rows win)."""
    _, folder = measured
    common = ["--methods", "ln,qp_cwm", "--quiet", "--figures", "none"]
    outs = {}
    for jobs in ("1", "2"):
        outs[jobs] = tmp_path / f"j{jobs}"
        assert (
            main(["evaluate", str(folder), "--out", str(outs[jobs]), "--jobs", jobs, *common]) == 0
        )
    for name in ("rms.csv", "fit.csv", "frames.csv", "measures.csv"):
        assert (outs["1"] / name).read_bytes() == (outs["2"] / name).read_bytes(), name

    from rhubm_qp.evaluate import run

    class Pool:
        parallel = True

    keys = [run.TrialKey("ADL003", "forward_reach", 1, "R"), run.TrialKey("ADL003", "x", 9, "R")]
    records = run._fit_records(str(folder), keys, Pool())
    given, absent = records[keys[0]], records[keys[1]]
    assert given[0][0] == ("ADL003", "R", "forward_reach", 1) and absent[0][1] is None
    assert run._fit_records(str(folder), keys, type("Here", (), {"parallel": False})()) == {}
    copy = tmp_path / "copy"
    copy.mkdir()
    for path in folder.iterdir():
        copy.joinpath(path.name).write_bytes(path.read_bytes())
    rows = (copy / "fit.csv").read_text().splitlines()
    at = rows[0].split(",").index("flagged")
    cells = rows[5].split(",")
    cells[at] = "1"
    rows[5] = ",".join(cells)
    (copy / "fit.csv").write_text("\n".join(rows) + "\n")
    view = MotFolder(copy)
    view.give_frame_records(given)

    def unread(path):
        raise AssertionError(f"{path} read although its rows were given")

    original = MotFolder(folder).load("ADL003", "forward_reach", 1, side="R")
    monkeypatch.setattr("rhubm_qp.datasets.mot_folder.read_fit", unread)
    trial = view.load("ADL003", "forward_reach", 1, side="R")
    np.testing.assert_array_equal(trial.flags, original.flags)
    assert not trial.flags[4]
    np.testing.assert_array_equal(trial.fit.elbow_error, original.fit.elbow_error)


def trials_file(folder):
    return _read(folder / "trials.csv")[0]["file"]


def test_measure_refuses_to_overwrite_without_being_told(measured, tmp_path, capsys):
    _, folder = measured
    before = (folder / "trials.csv").read_bytes()
    code = main(["measure", str(UE_ADL), "--out", str(folder), "--quiet", *ARGS])
    assert code == 2 and "--overwrite" in capsys.readouterr().err
    assert (folder / "trials.csv").read_bytes() == before
    other = tmp_path / "other"
    other.mkdir()
    (other / "notes.txt").write_text("mine")
    assert main(["measure", str(UE_ADL), "--out", str(other), "--quiet", *ARGS]) == 2
    assert "not a measured folder" in capsys.readouterr().err
    assert sorted(p.name for p in other.iterdir()) == ["notes.txt"]
    with pytest.raises(RhubmError, match="nothing to measure"):
        from rhubm_qp.evaluate.measure import measure

        measure(folder, tmp_path / "again")
