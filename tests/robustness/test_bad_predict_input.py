"""Bad input to ``rhubm-qp predict``: a project error naming the problem (file, line, column),
exit 2, nothing written; small faults repaired by the documented rule (a quaternion within
1 % of unit norm is normalised)."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

import rhubm_qp
from rhubm_qp.cli import main
from rhubm_qp.exceptions import DataFormatError, InvalidSubjectError, UnitError
from rhubm_qp.prediction import read_hand_csv

GOOD = [
    "time,x,y,z,qw,qx,qy,qz",
    "0.00,0.30,0.10,0.30,1,0,0,0",
    "0.01,0.30,0.11,0.30,1,0,0,0",
    "0.02,0.30,0.12,0.30,1,0,0,0",
]


def _write(tmp_path: Path, lines: list[str], name: str = "hand.csv") -> Path:
    path = tmp_path / name
    path.write_text("\n".join(lines) + "\n")
    return path


def _run(tmp_path: Path, path: Path, *extra: str) -> tuple[int, Path]:
    out = tmp_path / "out"
    argv = ["predict", str(path), "--out", str(out), "--height", "1.75", "--mass", "70"]
    return main([*argv, "--figures", "none", *extra]), out


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda r: ["t,x,y,z", *r[1:]], r"line 1: header 't,x,y,z'"),
        (lambda r: [r[0], "0.00,0.30,abc,0.30,1,0,0,0", *r[2:]], r"line 2: y: 'abc' is not a"),
        (lambda r: [r[0], "0.00,0.30,0.10,0.30,1,0,0", *r[2:]], r"line 2: 7 values, expected 8"),
        (lambda r: [*r[:2], "0.00,0.30,0.11,0.30,1,0,0,0", *r[3:]], r"line 3 has t = 0.0 s"),
        (lambda r: [*r[:2], "0.01,nan,0.11,0.30,1,0,0,0", *r[3:]], r"non-finite value at line 3"),
        (lambda r: [*r[:3], "0.02,0.30,0.12,0.30,1.5,0,0,0"], r"line 4 has norm 1.5"),
        (lambda r: [r[0], "0.00,300,100,300,1,0,0,0", *r[2:]], r"probably millimetres"),
        (lambda r: r[:1], r"no hand frames"),
        (lambda r: [], r"empty"),
    ],
)
def test_a_bad_hand_csv_is_refused_naming_the_line(tmp_path, capsys, edit, message):
    path = _write(tmp_path, edit(list(GOOD)))
    with pytest.raises(DataFormatError, match=message):
        read_hand_csv(path)
    code, out = _run(tmp_path, path)
    err = capsys.readouterr().err
    assert code == 2 and "hand.csv" in err and "Traceback" not in err
    assert not out.exists()


def test_millimetres_are_a_unit_error(tmp_path):
    path = _write(tmp_path, [GOOD[0], "0.00,300,100,300,1,0,0,0", "0.01,301,100,300,1,0,0,0"])
    with pytest.raises(UnitError, match=r"300 at line 2 is beyond 3 m"):
        read_hand_csv(path)


def test_a_nearly_unit_quaternion_is_normalised(tmp_path):
    lines = list(GOOD)
    lines[2] = "0.01,0.30,0.11,0.30,1.005,0,0,0"
    path = read_hand_csv(_write(tmp_path, lines))
    np.testing.assert_allclose(path.rotation[1], np.eye(3), atol=1e-12)
    # a sign-flipped quaternion is the same rotation
    lines[2] = "0.01,0.30,0.11,0.30,-1,0,0,0"
    np.testing.assert_allclose(read_hand_csv(_write(tmp_path, lines)).rotation[1], np.eye(3))


def test_comments_blank_lines_and_a_position_only_header_are_read(tmp_path):
    lines = ["# from a workstation design", "time,x,y,z", "", "0,0.3,0.1,0.3", "0.5,0.35,0.1,0.3"]
    path = read_hand_csv(_write(tmp_path, lines))
    assert path.position_only and path.n_frames == 2 and path.lines.tolist() == [4, 5]


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--height", "175"], r"height"),
        (["--mass", "-3"], r"mass"),
        (["--upper-arm", "31"], r"upper_arm"),
        (["--method", "no_such_method"], r"no_such_method"),
        (["--prior", "missing.npz"], r"missing\.npz"),
        (["--rate", "0", "--waypoints", "WAYPOINTS"], r"--rate"),
        (["--start", "START"], r"lacks"),
    ],
)
def test_bad_options_exit_2_before_any_work(tmp_path, capsys, extra, message):
    path = _write(tmp_path, GOOD)
    (tmp_path / "start.csv").write_text("a,b\n1,2\n")
    extra = [
        str(path) if e == "WAYPOINTS" else str(tmp_path / "start.csv") if e == "START" else e
        for e in extra
    ]
    out = tmp_path / "out"
    argv = ["predict", "--out", str(out), "--height", "1.75", "--mass", "70", "--figures", "none"]
    if "--waypoints" not in extra:
        argv.insert(1, str(path))
    assert main([*argv, *extra]) == 2
    err = capsys.readouterr().err
    assert re.search(message, err), err
    assert not out.exists()


def test_the_person_needs_height_and_mass(tmp_path):
    with pytest.raises(InvalidSubjectError, match="mass"):
        rhubm_qp.predict(_write(tmp_path, GOOD), height=1.75)


def test_out_holding_other_files_is_never_replaced(tmp_path, capsys):
    path = _write(tmp_path, GOOD)
    out = tmp_path / "out"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    code = main(
        [
            "predict",
            str(path),
            "--out",
            str(out),
            "--height",
            "1.75",
            "--mass",
            "70",
            "--overwrite",
            "--figures",
            "none",
        ]
    )
    assert code == 2 and "no rhubm-qp report" in capsys.readouterr().err
    assert (out / "notes.txt").read_text() == "mine"


def test_a_reflection_or_a_skewed_matrix_is_no_hand_rotation():
    """Rotations given as matrices: a mirror image (orthonormal, determinant -1) and a matrix
    1e-3 off orthonormal are refused naming the frame (1, the second); the proper rotation
    beside them is not."""
    from rhubm_qp.prediction import hand_path

    turn = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    position = np.array([[0.3, 0.1, 0.3], [0.3, 0.11, 0.3], [0.3, 0.12, 0.3]])
    assert hand_path([0.0, 0.01, 0.02], position, rotation=np.stack([turn] * 3)).n_frames == 3
    mirrored = turn @ np.diag([1.0, 1.0, -1.0])
    assert np.allclose(mirrored.T @ mirrored, np.eye(3)) and np.linalg.det(
        mirrored
    ) == pytest.approx(-1.0)
    skewed = turn + np.array([[0.0, 1e-3, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    for bad in (mirrored, skewed):
        with pytest.raises(DataFormatError, match=r"rotation at frame 1 is not a rotation matrix"):
            hand_path([0.0, 0.01, 0.02], position, rotation=np.stack([turn, bad, turn]))


def test_a_waypoint_path_over_60000_frames_is_refused_naming_the_count():
    """0 to 600 s at 100 Hz is 60001 frames: refused, naming both counts; 599.99 s is 60000
    frames, the cap itself: built."""
    from rhubm_qp.prediction import hand_path, waypoint_path
    from rhubm_qp.prediction.waypoints import MAX_FRAMES

    assert MAX_FRAMES == 60_000
    ends = np.array([[0.3, 0.1, 0.3], [0.35, 0.2, 0.25]])
    with pytest.raises(DataFormatError, match=r"give 60001 frames; at most 60000"):
        waypoint_path(hand_path([0.0, 600.0], ends), 100.0)
    path, index = waypoint_path(hand_path([0.0, 599.99], ends), 100.0)
    assert path.n_frames == 60_000 and index.tolist() == [0, 59_999]


def test_a_marker_file_missing_a_marker_is_named(tmp_path, capsys):
    """A TRC hand file without one of the hand cluster's markers: exit 2, the message names
    the user's file (not the staged copy) and the marker; nothing is written."""
    from dataclasses import replace

    from rhubm_testing import UE_ADL, require_data

    from rhubm_qp.cli import main
    from rhubm_qp.datasets.io import read_vicon_csv
    from rhubm_qp.datasets.io.marker_writers import write_trc

    raw = require_data(UE_ADL) / "ADL003"
    trial = read_vicon_csv(raw / "ADL003DR1.csv.gz")
    keep = [i for i, n in enumerate(trial.names) if n != "RFB"]
    cut = replace(
        trial,
        positions=trial.positions[:, keep],
        names=tuple(trial.names[i] for i in keep),
        gaps=trial.gaps[:, keep],
        prefixes=tuple(trial.prefixes[i] for i in keep),
    )
    hand = write_trc(tmp_path / "my_drink.trc", cut)
    static = write_trc(tmp_path / "static.trc", read_vicon_csv(raw / "ADL003_static.csv.gz"))
    out = tmp_path / "out"
    argv = ["predict", str(hand), "--out", str(out), "--height", "1.7", "--mass", "60"]
    code = main([*argv, "--markerset", "ue_adl", "--static", str(static), "--figures", "none"])
    err = capsys.readouterr().err
    assert code == 2, err
    assert "my_drink.trc" in err and "RFB" in err and "subject_hand_R_1" not in err
    assert not out.exists()
