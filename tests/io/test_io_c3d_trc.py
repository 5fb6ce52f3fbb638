"""C3D and TRC readers: the pyomeca box-lifting files and small broken TRC files."""

from __future__ import annotations

import gzip
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from rhubm_qp.datasets.io import read_c3d, read_markers, read_trc
from rhubm_qp.exceptions import DataFormatError, UnitError

TRC_HEAD = (
    "PathFileType\t4\t(X/Y/Z)\tsmall.trc\n"
    "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\t"
    "OrigNumFrames\n"
    "100\t100\t{n}\t2\t{units}\t100\t1\t{n}\n"
    "Frame#\tTime\tA\t\t\tB\t\t\n"
    "\t\tX1\tY1\tZ1\tX2\tY2\tZ2\n"
    "\n"
)


def small_trc(rows: list[str], units: str = "mm", declared: int | None = None) -> str:
    n = declared if declared is not None else len(rows)
    return TRC_HEAD.format(n=n, units=units) + "\n".join(rows) + "\n"


ROWS = [f"{f}\t{(f - 1) / 100:.2f}\t{f}\t2\t3\t{100 + f}\t2\t3" for f in range(1, 6)]


# --- C3D ----------------------------------------------------------------------------------------


def test_c3d_has_580_frames_of_51_markers_in_metres(shared: Path) -> None:
    trial = read_c3d(shared / "pyomeca_boxlifting/markers_analogs.c3d")
    assert trial.positions.shape == (580, 51, 3)
    assert trial.units == "mm" and trial.rate == 100.0
    np.testing.assert_array_equal(trial.frames[[0, -1]], [1, 580])
    assert trial.time[-1] == pytest.approx(5.79)
    assert set(trial.prefixes) == {"boite", "Daphnee"} and trial.subject_prefix is None
    trial.require(["STER", "T1", "EPICl", "EPICm", "STYLr", "STYLu", "INDEX", "gauche_ext"])
    finite = trial.positions[~trial.gaps]
    assert 0.05 < np.median(np.abs(finite)) < 2.0  # metres, not millimetres
    # PROVENANCE: gaps are small, at most 16 % for SCAP_CP.
    worst = trial.gaps.mean(axis=0)
    assert worst.max() == pytest.approx(0.159, abs=0.005)
    assert trial.names[int(np.argmax(worst))] == "SCAP_CP"
    assert trial.metadata["subjects"] == "boite,Daphnee"


def test_c3d_through_read_markers_and_expected_units(shared: Path) -> None:
    path = shared / "pyomeca_boxlifting/markers_analogs.c3d"
    np.testing.assert_array_equal(read_markers(path).positions, read_c3d(path).positions)
    with pytest.raises(UnitError, match="declares units 'mm', expected 'm'"):
        read_c3d(path, expected_units="m")


def test_not_a_c3d_file(write_file: Callable[[str, str], Path]) -> None:
    with pytest.raises(DataFormatError, match="not a C3D file"):
        read_c3d(write_file("fake.c3d", "Trajectories\n100\n"))


@pytest.mark.parametrize(
    ("size", "what"), [(2_000, "ezc3d cannot read"), (200_000, "announces 580 frames")]
)
def test_truncated_c3d_is_a_data_format_error(
    shared: Path, tmp_path: Path, size: int, what: str
) -> None:
    # ezc3d alone reads the 200 kB cut silently as 48 frames; the reader checks the header.
    path = tmp_path / "truncated.c3d"
    path.write_bytes((shared / "pyomeca_boxlifting/markers_analogs.c3d").read_bytes()[:size])
    with pytest.raises(DataFormatError, match=what):
        read_c3d(path)


# --- TRC ----------------------------------------------------------------------------------------


def test_trc_comma_variant_reads_the_93_frames_present(shared: Path) -> None:
    trial = read_trc(shared / "pyomeca_boxlifting/markers.trc")
    assert trial.positions.shape == (93, 51, 3)
    assert trial.metadata["NumFrames"] == "652"  # what the header claims
    assert trial.metadata["frames_read"] == "93"
    np.testing.assert_allclose(trial.time[[0, -1]], [0.0, 0.92])
    assert trial.units == "mm" and trial.rate == 100.0
    assert trial.names[0] == "ASISl" and trial.names[-1] == "boite_arriere_gauche"
    assert trial.marker("ASISl")[0] == pytest.approx([0.7337041, 0.0809832, 0.1918668])


def test_trc_tab_variant_and_gzip_match_the_comma_variant(shared: Path, tmp_path: Path) -> None:
    source = shared / "pyomeca_boxlifting/markers.trc"
    tab = tmp_path / "markers_tab.trc"
    tab.write_text(source.read_text().replace(",", "\t"))
    gz = tmp_path / "markers.trc.gz"
    gz.write_bytes(gzip.compress(source.read_bytes()))
    reference = read_trc(source)
    for path in (tab, gz):
        trial = read_markers(path)
        np.testing.assert_array_equal(trial.positions, reference.positions)
        assert trial.names == reference.names


def test_small_trc_gaps_and_declared_frames(write_file: Callable[[str, str], Path]) -> None:
    rows = [*ROWS[:2], "3\t0.02\t\t\t\t103\t2\t3", *ROWS[3:]]
    trial = read_trc(write_file("gap.trc", small_trc(rows, declared=50)))
    assert trial.gaps[:, 0].tolist() == [False, False, True, False, False]
    assert trial.metadata["NumFrames"] == "50" and trial.n_frames == 5


def test_trc_row_cut_in_the_middle_names_the_line(write_file: Callable[[str, str], Path]) -> None:
    rows = [*ROWS[:2], "3\t0.02\t3\t2", *ROWS[3:]]
    with pytest.raises(DataFormatError, match=r"line 9: row has 4 cells, expected 8") as info:
        read_trc(write_file("cut.trc", small_trc(rows)))
    assert info.value.line == 9
    text = small_trc(ROWS)
    with pytest.raises(DataFormatError, match=r"line 11: .*cut in the middle"):
        read_trc(write_file("cut_end.trc", text[:-8]))


@pytest.mark.parametrize(
    ("text", "what", "line"),
    [
        ("Trajectories\n100\n", "expected 'PathFileType'", 1),
        (TRC_HEAD.format(n=5, units="mm").replace("100\t100", "fast\t100"), "DataRate", 3),
        (TRC_HEAD.format(n=5, units="mm").replace("Frame#", "Frame"), "'Frame#' and 'Time'", 4),
    ],
)
def test_trc_bad_headers(
    write_file: Callable[[str, str], Path], text: str, what: str, line: int
) -> None:
    with pytest.raises(DataFormatError, match=what) as info:
        read_trc(write_file("bad.trc", text + "\n".join(ROWS)))
    assert info.value.line == line


def test_trc_header_cut_short(write_file: Callable[[str, str], Path]) -> None:
    with pytest.raises(DataFormatError, match="header ends after 2 line"):
        read_trc(write_file("short.trc", "PathFileType\t4\t(X/Y/Z)\tx.trc\nDataRate\n"))


def test_trc_in_metres_with_millimetre_values(write_file: Callable[[str, str], Path]) -> None:
    with pytest.raises(UnitError, match="millimetres declared as metres"):
        read_trc(
            write_file("m.trc", small_trc([r.replace("\t2\t", "\t2000\t") for r in ROWS], "m"))
        )
