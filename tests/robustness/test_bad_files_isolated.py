"""One file spoils only itself: a participant whose trial files are broken in different ways
(a marker cluster renamed, a folder in a trial's place, rows duplicated and swapped) and whose
ADLinfo.xlsx is absent. The intact trials are evaluated; each broken one fails alone with a
project error naming its file; the calibration says what it left out; what was estimated or
repaired reaches stderr and the summary. One real evaluation (module scope), several checks."""

from __future__ import annotations

import contextlib
import gzip
import io
import shutil
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
from conftest import PID, UE_ADL, edit_vicon

from rhubm_qp.cli import main


def _copy(folder: Path, *names: str) -> None:
    (folder / PID).mkdir(parents=True, exist_ok=True)
    for name in names:
        shutil.copy(UE_ADL / PID / name, folder / PID / name)


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    if not (UE_ADL / PID).is_dir():
        pytest.skip(f"shared data folder not found at {UE_ADL}")
    folder = tmp_path_factory.mktemp("ue") / "data"
    _copy(
        folder, f"{PID}_static.csv.gz", f"{PID}FR1.csv.gz", f"{PID}AR1.csv.gz", f"{PID}CR1.csv.gz"
    )  # fmt: skip  (no ADLinfo.xlsx)
    edit_vicon(  # the upper-arm cluster renamed: MissingMarkerError in this file only
        folder / PID / f"{PID}AR1.csv.gz",
        lambda lines: [lines[0], lines[1], lines[2].replace(":RUAR", ":XUAR"), *lines[3:]],
    )

    def swap_and_copy(lines: list[str]) -> list[str]:
        lines = list(lines)
        lines[30], lines[31] = lines[31], lines[30]  # two rows swapped
        return [*lines[:40], lines[39], *lines[40:]]  # and one written twice

    edit_vicon(folder / PID / f"{PID}CR1.csv.gz", swap_and_copy)
    (folder / PID / f"{PID}DR1.csv.gz").mkdir()  # a folder where a trial file should be
    out = folder.parent / "out"
    err, std = io.StringIO(), io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(std):
        code = main(["evaluate", str(folder), "--out", str(out), "--methods", "ln",
                     "--no-figures", "--quiet"])  # fmt: skip
    return {
        "code": code,
        "err": err.getvalue(),
        "out": out,
        "summary": (out / "summary.md").read_text() if (out / "summary.md").exists() else "",
        "rms": (out / "rms.csv").read_text() if (out / "rms.csv").exists() else "",
    }


def test_exit_1_and_the_report_is_written(run: dict[str, Any]) -> None:
    assert run["code"] == 1
    assert "## Failed trials" in run["summary"]


def test_intact_trials_are_evaluated(run: dict[str, Any]) -> None:
    rows = run["rms"].splitlines()
    assert any("forward_reach" in r for r in rows) and any("comb_hair" in r for r in rows)


def test_a_missing_marker_fails_its_trial_alone_naming_file_and_markers(
    run: dict[str, Any],
) -> None:
    assert f"trial {PID} reach_across #1 (R) failed: MissingMarkerError:" in run["err"]
    assert f"{PID}AR1.csv.gz: marker(s) RUAR1, RUAR2, RUAR3, RUAR4 not in the trial" in run["err"]


def test_a_folder_in_place_of_a_file_fails_its_trial_alone_naming_it(run: dict[str, Any]) -> None:
    line = next(x for x in run["err"].splitlines() if f"{PID} drink #1 (R) failed" in x)
    assert "DataFormatError" in line and f"{PID}DR1.csv.gz: cannot be read (Is a directory)" in line


def test_the_calibration_says_what_it_left_out(run: dict[str, Any]) -> None:
    assert f"{PID}AR1.csv.gz left out of SCoRE: MissingMarkerError" in run["summary"]
    assert f"{PID}DR1.csv.gz left out of SCoRE: DataFormatError" in run["summary"]


def test_repaired_rows_are_noted_per_trial_on_stderr_and_in_the_summary(
    run: dict[str, Any],
) -> None:
    for text in (run["err"], run["summary"]):
        assert "1 duplicated row(s) dropped (line 41" in text
        assert "rows out of frame order put in order (frame goes back at line 32" in text


def test_estimated_anthropometrics_reach_stderr_and_the_summary(run: dict[str, Any]) -> None:
    for text in (run["err"], run["summary"]):
        assert f"{PID} has no row in ADLinfo.xlsx (or the file is absent)" in text
        assert "height missing:" in text and "mass missing:" in text


@pytest.mark.parametrize("content", [b"", b"Trajectories\n100\n"])
def test_an_empty_or_cut_only_trial_is_a_project_error_naming_the_file(
    ue_adl: Callable[..., Path], cli: Callable[..., tuple[int, str, str]], content: bytes
) -> None:
    folder = ue_adl([])
    trial = folder / PID / f"{PID}FR1.csv.gz"
    trial.write_bytes(gzip.compress(content))
    code, _, err = cli("evaluate", folder, "--out", folder.parent / "out", "--methods", "ln",
                       "--no-figures", "--quiet")  # fmt: skip
    assert code == 1
    assert f"failed: DataFormatError: {trial}, line 1" in err or f"{trial}, line 2" in err
    assert "need at least one array" not in err and "Traceback" not in err
