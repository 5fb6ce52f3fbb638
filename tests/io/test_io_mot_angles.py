"""OpenSim .mot/.sto reader and writer, and the angle-CSV reader."""

from __future__ import annotations

import gzip
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from rhubm_qp.datasets.io import AngleTable, is_rotational, read_angles_csv, read_mot, write_mot
from rhubm_qp.exceptions import DataFormatError, InvalidConfigurationError

ADL_COLUMNS = (
    "Finger Velocity", "Scap_X", "Scap_Y", "Scap_Z", "Shoulder horiz abd-adduction",
    "Shoulder flexion-extension", "Shoulder internal-external rotation",
    "elbow flexion-extension", "forearm pronation-supination", "wrist flexion-extension",
    "wrist radial-ulnar deviation",
)  # fmt: skip


def raw_csv_column(path: Path, name: str, skip: int) -> np.ndarray:
    lines = path.read_text().splitlines()[skip:]
    col = lines[0].split(",").index(name)
    return np.array([float(line.split(",")[col]) for line in lines[1:]])


# --- .mot / .sto --------------------------------------------------------------------------------


def test_mot_comma_variant_88_rows_in_degrees_honoured(shared: Path) -> None:
    path = shared / "pyomeca_boxlifting/inverse_kin.mot"
    table = read_mot(path)
    assert isinstance(table, AngleTable)
    assert table.values.shape == (88, 25)
    assert table.in_degrees is True
    assert table.header["nRows"] == "250"  # declared; the fixture holds 88
    assert table.header["name"] == "Coordinates"
    np.testing.assert_allclose(table.time[[0, -1]], [1.56, 2.43])
    assert table.rate == pytest.approx(100.0)
    elbow_deg = raw_csv_column(path, "elbow_flexion", 10)
    np.testing.assert_allclose(table.column("elbow_flexion"), np.radians(elbow_deg))
    np.testing.assert_allclose(table.values_deg()[:, table.names.index("elbow_flexion")], elbow_deg)
    # Translations stay in metres.
    np.testing.assert_array_equal(table.column("thorax_tx"), raw_csv_column(path, "thorax_tx", 10))
    np.testing.assert_array_equal(
        table.column("box_transZ"), raw_csv_column(path, "box_transZ", 10)
    )
    flat = {n for n, r in zip(table.names, table.rotational, strict=True) if not r}
    assert flat == {"thorax_tx", "thorax_ty", "thorax_tz", "box_transX", "box_transY", "box_transZ"}
    with pytest.raises(DataFormatError, match="no column 'lumbar_bending'; available: thorax_tilt"):
        table.column("lumbar_bending")


def test_sto_in_degrees_no_converts_nothing(shared: Path) -> None:
    path = shared / "pyomeca_boxlifting/inverse_dyn.sto"
    table = read_mot(path)
    assert table.in_degrees is False
    assert table.values.shape == (92, 25)
    raw = raw_csv_column(path, "thorax_tilt_moment", 6)
    np.testing.assert_array_equal(table.column("thorax_tilt_moment"), raw)


def test_write_read_round_trip(tmp_path: Path) -> None:
    rng = np.random.default_rng(0)
    time = np.arange(50) / 100.0
    names = ["elbow_flexion", "pro_sup", "pelvis_tx", "arm_flex_r"]
    q = rng.uniform(-1.5, 1.5, size=(50, 4))
    for in_degrees in (True, False):
        path = write_mot(tmp_path / f"q_{in_degrees}.mot", time, q, names, in_degrees=in_degrees)
        table = read_mot(path)
        assert table.names == tuple(names) and table.in_degrees is in_degrees
        np.testing.assert_allclose(table.time, time, atol=1e-12)
        np.testing.assert_allclose(table.values, q, rtol=1e-10, atol=1e-12)
        assert path.read_text().startswith("rhubm_qp\nversion=1\nnRows=50\nnColumns=5\n")


def test_written_mot_reads_in_opensim(tmp_path: Path) -> None:
    osim = pytest.importorskip("opensim", reason="opensim is needed for the OpenSim cross-check")
    time = np.linspace(0.0, 0.5, 11)
    q = np.column_stack([np.linspace(0.1, 1.2, 11), np.linspace(-0.3, 0.2, 11), np.full(11, 0.05)])
    names = ["elbow_flexion", "pro_sup", "thorax_tx"]
    path = write_mot(tmp_path / "ik.mot", time, q, names, name="ik test")
    table = osim.TimeSeriesTable(str(path))
    assert list(table.getColumnLabels()) == names
    np.testing.assert_allclose(list(table.getIndependentColumn()), time, atol=1e-12)
    values = table.getMatrix().to_numpy()
    # OpenSim keeps the values as written: degrees for the angles, metres for thorax_tx.
    assert table.getTableMetaDataAsString("inDegrees") == "yes"
    np.testing.assert_allclose(values[:, :2], np.degrees(q[:, :2]), rtol=1e-10)
    np.testing.assert_allclose(values[:, 2], q[:, 2], rtol=1e-10)


def test_tab_and_space_variants(write_file: Callable[[str, str], Path]) -> None:
    head = "x\nversion=1\ninDegrees=yes\nendheader\n"
    tab = read_mot(write_file("t.mot", head + "time\ta_r\ta_tx\n0\t90\t1\n0.1\t180\t2\n"))
    space = read_mot(write_file("s.mot", head + "time  a_r  a_tx\n0  90  1\n0.1 180   2\n"))
    for table in (tab, space):
        np.testing.assert_allclose(table.values, [[np.pi / 2, 1.0], [np.pi, 2.0]])
    none = read_mot(write_file("n.sto", "endheader\ntime\ta\n0\t1\n"))
    assert none.in_degrees is None and none.values[0, 0] == 1.0


@pytest.mark.parametrize(
    ("text", "what"),
    [
        ("version=1\ntime\ta\n0\t1\n", "no 'endheader'"),
        ("inDegrees=maybe\nendheader\ntime\ta\n0\t1\n", "inDegrees is 'maybe'"),
        ("endheader\nframe\ta\n0\t1\n", "expected 'time'"),
        ("endheader\n", "no column labels"),
        ("endheader\ntime\ta\tb\n0\t1\t2\n0.01\t1\n", r"line 4: row has 2 cells, expected 3"),
        ("endheader\ntime\ta\n0\t1\n0.01\tx\n", r"line 4: cell 2 is 'x'"),
        ("endheader\ntime\ta\n\t1\n", r"line 3: the time cell"),
    ],
)
def test_bad_mot_files(write_file: Callable[[str, str], Path], text: str, what: str) -> None:
    with pytest.raises(DataFormatError, match=what):
        read_mot(write_file("bad.mot", text))


def test_write_mot_rejects_bad_input(tmp_path: Path) -> None:
    t, q = np.arange(3) / 100, np.zeros((3, 2))
    with pytest.raises(InvalidConfigurationError, match="do not match"):
        write_mot(tmp_path / "a.mot", t, q, ["a"])
    with pytest.raises(InvalidConfigurationError, match="unique"):
        write_mot(tmp_path / "a.mot", t, q, ["a", "a"])
    with pytest.raises(InvalidConfigurationError, match="whitespace"):
        write_mot(tmp_path / "a.mot", t, q, ["a b", "c"])
    with pytest.raises(InvalidConfigurationError, match="strictly increasing"):
        write_mot(tmp_path / "a.mot", t[::-1], q, ["a", "b"])


def test_rotational_rule() -> None:
    assert is_rotational("elbow_flexion") and is_rotational("lumbar_transverse")
    assert not is_rotational("pelvis_tx") and not is_rotational("box_transY")
    assert not is_rotational("Finger Velocity")


# --- angle CSV ------------------------------------------------------------------------------------


def test_ue_adl_angles_file(shared: Path) -> None:
    path = shared / "ue_adl/ADL003/ADL003CR1angles.csv.gz"
    table = read_angles_csv(path, rate=100.0)
    assert table.names == ADL_COLUMNS
    assert table.values.shape[1] == 11
    assert table.in_degrees is True
    np.testing.assert_allclose(table.time[:3], [0.0, 0.01, 0.02])
    elbow = table.column("elbow flexion-extension")
    assert 0.0 <= elbow.min() and elbow.max() <= np.radians(150.0)
    assert np.degrees(elbow.max()) > 90.0  # converted to radians, not left in degrees
    raw = np.loadtxt(gzip.open(path, "rt"), delimiter=",", skiprows=1)
    np.testing.assert_allclose(np.degrees(elbow), raw[:, 7])
    np.testing.assert_array_equal(table.column("Finger Velocity"), raw[:, 0])  # not an angle


def test_all_ue_adl_angle_files_in_range(shared: Path) -> None:
    for path in sorted((shared / "ue_adl").glob("ADL00*/*angles.csv.gz")):
        table = read_angles_csv(path, rate=100.0)
        assert table.names == ADL_COLUMNS, path.name
        elbow_deg = np.degrees(table.column("elbow flexion-extension"))
        assert -10.0 < elbow_deg.min() and elbow_deg.max() < 150.0, path.name


def test_angles_csv_time_column_degrees_flag_and_errors(
    write_file: Callable[[str, str], Path],
) -> None:
    path = write_file("a.csv", "time,knee,hip\n0,0.5,1\n0.02,0.6,1.1\n")
    with_time = read_angles_csv(path, degrees=False)
    assert with_time.names == ("knee", "hip") and with_time.rate == pytest.approx(50.0)
    np.testing.assert_array_equal(with_time.values, [[0.5, 1.0], [0.6, 1.1]])
    tab = read_angles_csv(write_file("b.tsv", "t\tknee\n0\t90\n1\t180\n"))
    np.testing.assert_allclose(tab.values[:, 0], [np.pi / 2, np.pi])
    with pytest.raises(DataFormatError, match=r"no time column .* pass rate"):
        read_angles_csv(write_file("c.csv", "knee,hip\n1,2\n"))
    with pytest.raises(DataFormatError, match=r"line 3: row has 1 cells, expected 2"):
        read_angles_csv(write_file("d.csv", "knee,hip\n1,2\n3\n"), rate=100)
    with pytest.raises(DataFormatError, match="header row of column names"):
        read_angles_csv(write_file("e.csv", "1,2\n3,4\n"), rate=100)
    with pytest.raises(DataFormatError, match="duplicate column names"):
        read_angles_csv(write_file("f.csv", "knee,knee\n1,2\n"), rate=100)
