"""Time and units checked on reading: repaired by the documented rule with a warning and a note
(duplicated rows, rows out of order, missing frames), or refused naming the line (the same time
with other values; angles implausible for the declared unit; no inDegrees line)."""

from __future__ import annotations

import warnings
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from conftest import PID, edit_vicon, mot_text, smooth_q

from rhubm_qp.datasets import open_dataset
from rhubm_qp.datasets.io import read_mot, read_vicon_csv
from rhubm_qp.evaluate import evaluate
from rhubm_qp.exceptions import DataFormatError, DataWarning, UnitError

Q_DEG = np.degrees(smooth_q())


def _rows(text: str) -> list[str]:
    return text.splitlines()


def test_mot_duplicated_row_is_dropped_with_a_warning(tmp_path: Path) -> None:
    lines = _rows(mot_text(Q_DEG))
    lines.insert(11, lines[10])  # line 11 (0-based 10) is the 6th data row; copied after it
    path = tmp_path / "dup.mot"
    path.write_text("\n".join(lines) + "\n")
    with pytest.warns(DataWarning, match=r"dup.mot: 1 duplicated row\(s\) dropped \(line 12"):
        table = read_mot(path)
    assert table.n_rows == Q_DEG.shape[0] and np.all(np.diff(table.time) > 0)
    assert table.notes and "line 12" in table.notes[0]


def test_mot_swapped_rows_are_put_in_order_with_a_warning(tmp_path: Path) -> None:
    lines = _rows(mot_text(Q_DEG))
    lines[10], lines[11] = lines[11], lines[10]
    path = tmp_path / "swap.mot"
    path.write_text("\n".join(lines) + "\n")
    with pytest.warns(DataWarning, match=r"rows out of time order put in order \(time goes back"):
        table = read_mot(path)
    np.testing.assert_allclose(np.degrees(table.values), Q_DEG, atol=1e-8)


def test_mot_same_time_with_other_values_is_refused_naming_both_lines(tmp_path: Path) -> None:
    lines = _rows(mot_text(Q_DEG))
    cells = lines[11].split("\t")
    cells[0] = lines[10].split("\t")[0]  # row 7 gets row 6's time, keeps its own angles
    lines[11] = "\t".join(cells)
    path = tmp_path / "clash.mot"
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(DataFormatError, match=r"clash.mot, line 12: time 0.05 appears on lines 11"):
        read_mot(path)


def test_mot_missing_frames_become_flagged_frames_noted_in_the_summary(
    mot_folder: Callable[..., Path], tmp_path: Path, cli: Callable[..., tuple[int, str, str]]
) -> None:
    keep = np.r_[0:15, 20:40]  # frames 15-19 are not in the file
    folder = mot_folder(**{"P01_reach_1.mot": mot_text(Q_DEG[keep], time=keep / 100.0)})
    with pytest.warns(DataWarning, match=r"5 missing frame\(s\) inserted as flagged frames"):
        trial = open_dataset(folder).load("P01", "reach", 1)
    assert trial.q.shape[0] == 40 and trial.flags[15:20].all() and not trial.flags[:15].any()
    np.testing.assert_allclose(trial.time, np.arange(40) / 100.0, atol=1e-12)
    code, _, err = cli("evaluate", folder, "--out", tmp_path / "out", "--methods", "ln",
                       "--no-figures", "--quiet")  # fmt: skip
    assert code == 0
    assert "5 missing frame(s) inserted as flagged frames" in err
    summary = (tmp_path / "out" / "summary.md").read_text()
    assert "## What the pipeline estimated or replaced" in summary
    assert "5 missing frame(s) inserted as flagged frames" in summary


def test_mot_without_in_degrees_is_refused_not_read_as_radians(
    mot_folder: Callable[..., Path],
) -> None:
    # elbow and the rest in degrees but below 12.5: as radians the elbow would be 687 deg
    q_deg = np.clip(Q_DEG, -12.0, 12.0)
    folder = mot_folder(**{"P01_reach_1.mot": mot_text(q_deg, header="")})
    with pytest.raises(UnitError, match=r"P01_reach_1.mot, line 3: the header has no inDegrees"):
        open_dataset(folder).load("P01", "reach", 1)
    ev = evaluate(folder, "ln")  # in an evaluation: that trial fails, naming the file and line
    assert "line 3: the header has no inDegrees line" in (ev.outcomes[0].error or "")


def test_mot_degrees_declared_as_radians_are_refused_naming_the_header_line(
    mot_folder: Callable[..., Path],
) -> None:
    folder = mot_folder(**{"P01_reach_1.mot": mot_text(Q_DEG, header="inDegrees=no\n")})
    with pytest.raises(
        UnitError, match=r"line 3: inDegrees=no but angles reach \d+\.\d+, beyond 12.57 rad"
    ):
        open_dataset(folder).load("P01", "reach", 1)


def test_mot_radians_declared_as_degrees_are_refused_naming_the_header_line(
    mot_folder: Callable[..., Path],
) -> None:
    folder = mot_folder(**{"P01_reach_1.mot": mot_text(np.radians(Q_DEG))})
    with pytest.raises(UnitError, match=r"line 3: inDegrees=yes but every angle stays within"):
        open_dataset(folder).load("P01", "reach", 1)


def _vicon(tmp_path: Path, ue_adl: Callable[..., Path], edit: Callable) -> Path:  # type: ignore[type-arg]
    path = ue_adl(["FR1"]) / PID / f"{PID}FR1.csv.gz"
    edit_vicon(path, edit)
    return path


def test_vicon_duplicated_and_missing_frames_are_repaired_with_notes(
    tmp_path: Path, ue_adl: Callable[..., Path]
) -> None:
    def edit(lines: list[str]) -> list[str]:
        return [*lines[:20], lines[19], *lines[20:30], *lines[33:]]  # line 20 twice; 3 rows cut

    path = _vicon(tmp_path, ue_adl, edit)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        trial = read_vicon_csv(path)
    messages = [str(w.message) for w in caught if issubclass(w.category, DataWarning)]
    assert any("1 duplicated row(s) dropped (line 21" in m for m in messages)
    assert any("3 missing frame(s) inserted as gaps" in m for m in messages)
    assert np.all(np.diff(trial.frames) == 1)
    assert trial.gaps[25:28].all() and not trial.gaps[24].all()  # frames 26-28 (rows 30-32)
    assert "3 missing frame(s)" in trial.metadata["repairs"]


def test_vicon_frame_number_on_two_rows_with_other_values_is_refused(
    tmp_path: Path, ue_adl: Callable[..., Path]
) -> None:
    def edit(lines: list[str]) -> list[str]:
        cells = lines[20].split(",")
        cells[0] = lines[19].split(",")[0]
        return [*lines[:20], ",".join(cells), *lines[21:]]

    path = _vicon(tmp_path, ue_adl, edit)
    with pytest.raises(DataFormatError, match=r"line 21: frame 15 appears on lines 20 and 21"):
        read_vicon_csv(path)


TRC_HEAD = (
    "PathFileType\t4\t(X/Y/Z)\tsmall.trc\n"
    "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\t"
    "OrigNumFrames\n100\t100\t6\t2\tmm\t100\t1\t6\n"
    "Frame#\tTime\tA\t\t\tB\t\t\n\t\tX1\tY1\tZ1\tX2\tY2\tZ2\n\n"
)


def test_trc_duplicated_swapped_and_missing_frames_are_repaired(tmp_path: Path) -> None:
    from rhubm_qp.datasets.io import read_trc

    def row(k: int) -> str:
        return f"{k}\t{(k - 1) / 100:g}\t{k}\t0\t0\t{k}\t100\t0"

    rows = [row(1), row(3), row(2), row(3), row(6)]  # 2/3 swapped, 3 twice, 4-5 missing
    path = tmp_path / "t.trc"
    path.write_text(TRC_HEAD + "\n".join(rows) + "\n")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        trial = read_trc(path)
    assert len([w for w in caught if issubclass(w.category, DataWarning)]) == 3  # one a repair
    np.testing.assert_array_equal(trial.frames, [1, 2, 3, 4, 5, 6])
    np.testing.assert_allclose(trial.time, np.arange(6) / 100.0)
    assert trial.gaps[3:5].all() and not trial.gaps[[0, 1, 2, 5]].any()
    np.testing.assert_allclose(trial.positions[[0, 1, 2, 5], 0, 0], [1e-3, 2e-3, 3e-3, 6e-3])
    assert "2 missing frame(s) inserted as gaps" in trial.metadata["repairs"]
