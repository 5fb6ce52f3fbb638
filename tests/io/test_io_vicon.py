"""Vicon Nexus Trajectories CSV reader: the UE ADL files and small broken files."""

from __future__ import annotations

import gzip
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from rhubm_qp.datasets.io import MarkerTrial, read_markers, read_vicon_csv
from rhubm_qp.exceptions import DataFormatError, MissingMarkerError, RhubmError, UnitError

ANATOMICAL = ("RGTH", "RLEP", "RMEP", "RSPR", "RSPU", "LGTH", "LLEP", "LMEP", "LSPR", "LSPU")
CLUSTERS = tuple(
    f"{side}{seg}{k}" for side in "RL" for seg in ("SHO", "UAR", "LAR", "HAN") for k in range(1, 5)
)
ALL_49 = (
    *CLUSTERS[:16], "RFTP", *CLUSTERS[16:], "LFTP", "STRN",
    "RGTH", "RLEP", "RMEP", "RSPR", "RSPU", "RFB", "RTHUM",
    "LGTH", "LLEP", "LMEP", "LSPR", "LSPU", "LFB", "LTHUM",
)  # fmt: skip


# --- real files -------------------------------------------------------------------------------


def test_movement_trial_shape_units_and_prefix(shared: Path) -> None:
    trial = read_vicon_csv(shared / "ue_adl/ADL003/ADL003AR1.csv.gz")
    assert isinstance(trial, MarkerTrial)
    assert trial.positions.shape == (382, 49, 3)
    assert trial.names == ALL_49
    assert trial.subject_prefix == "ADL003"
    assert trial.full_names[0] == "ADL003:RSHO1"
    assert trial.units == "mm"
    assert trial.rate == 100.0
    np.testing.assert_array_equal(trial.frames, np.arange(1, 383))
    np.testing.assert_allclose(trial.time[:3], [0.0, 0.01, 0.02])
    # First cell of the data block is 133.165970 mm.
    assert trial.marker("RSHO1")[0, 0] == pytest.approx(0.133165970, abs=1e-12)
    np.testing.assert_array_equal(trial.marker("ADL003:RSHO1"), trial.marker("RSHO1"))
    assert not trial.positions.flags.writeable


def test_gzipped_and_plain_give_the_identical_trial(shared: Path, tmp_path: Path) -> None:
    source = shared / "ue_adl/ADL003/ADL003FR2.csv.gz"
    plain = tmp_path / "ADL003FR2.csv"
    plain.write_bytes(gzip.decompress(source.read_bytes()))
    disguised = tmp_path / "gzipped_without_suffix.csv"  # detection by magic bytes, not by name
    disguised.write_bytes(source.read_bytes())
    a, b, c = read_vicon_csv(source), read_vicon_csv(plain), read_vicon_csv(disguised)
    for other in (b, c):
        np.testing.assert_array_equal(a.positions, other.positions)
        np.testing.assert_array_equal(a.gaps, other.gaps)
        np.testing.assert_array_equal(a.frames, other.frames)
        assert (a.names, a.prefixes, a.rate, a.units) == (
            other.names,
            other.prefixes,
            other.rate,
            other.units,
        )


def test_static_trials_lack_nothing(shared: Path) -> None:
    for path in sorted((shared / "ue_adl").glob("ADL00*/ADL00?_static.csv.gz")):
        trial = read_vicon_csv(path)
        trial.require(ALL_49)
        assert trial.n_markers == 49
        assert not trial.gaps.any(), path.name
        assert trial.frames[0] > 1  # static exports start later in the capture
        np.testing.assert_allclose(trial.time, (trial.frames - 1) / 100.0)


def test_movement_trials_have_anatomical_markers_empty(shared: Path) -> None:
    paths = sorted((shared / "ue_adl").glob("ADL00*/ADL00?[ACDF]R[12].csv.gz"))
    assert len(paths) == 64
    for path in paths:
        trial = read_vicon_csv(path)
        cols = [trial.index(name) for name in ANATOMICAL]
        assert trial.gaps[:, cols].all(), path.name
        assert np.isnan(trial.positions[:, cols]).all()
        others = [j for j in range(49) if j not in cols]
        assert trial.gaps[:, others].mean() < 0.01, path.name


def test_reads_3000_frames_of_49_markers(shared: Path, tmp_path: Path) -> None:
    """A long export (a real trial repeated to 3000 frames) reads whole and in order; how fast
    is benchmarks/bench_read_vicon.py's question (a ratio to numpy's own parser)."""
    lines = (
        gzip.decompress((shared / "ue_adl/ADL005/ADL005DR2.csv.gz").read_bytes())
        .decode("utf-8-sig")
        .splitlines()
    )
    head, data = lines[:5], [line for line in lines[5:] if line]
    data = [f"{k + 1}," + row.split(",", 1)[1] for k, row in enumerate((data * 3)[:3000])]
    big = tmp_path / "big.csv.gz"
    big.write_bytes(gzip.compress(("\ufeff" + "\n".join(head + data) + "\n").encode()))
    trial = read_vicon_csv(big)
    assert trial.positions.shape == (3000, 49, 3)
    first = read_vicon_csv(shared / "ue_adl/ADL005/ADL005DR2.csv.gz")
    n = first.positions.shape[0]
    np.testing.assert_array_equal(trial.positions[:n], first.positions)
    np.testing.assert_array_equal(trial.positions[n : 2 * n], first.positions)


# --- helpers of MarkerTrial -----------------------------------------------------------------------


def test_missing_marker_error_names_file_marker_and_available(shared: Path) -> None:
    path = shared / "ue_adl/ADL003/ADL003AR1.csv.gz"
    trial = read_vicon_csv(path)
    with pytest.raises(MissingMarkerError) as info:
        trial.marker("C7")
    message = str(info.value)
    assert str(path) in message and "C7" in message and "RSHO1" in message and "LTHUM" in message
    with pytest.raises(MissingMarkerError, match=r"C7, T8"):
        trial.require(["RFTP", "C7", "T8"])
    assert isinstance(info.value, RhubmError)


def test_subset_and_select(make_vicon: Callable[..., Path]) -> None:
    trial = read_vicon_csv(make_vicon(n_frames=10))
    part = trial.subset(range(3, 6))
    np.testing.assert_array_equal(part.frames, [3, 4, 5])
    np.testing.assert_array_equal(part.positions, trial.positions[2:5])
    np.testing.assert_array_equal(trial.subset(slice(0, 2)).frames, [1, 2])
    np.testing.assert_array_equal(trial.subset(trial.frames % 2 == 0).frames, [2, 4, 6, 8, 10])
    with pytest.raises(DataFormatError, match="not in the trial"):
        trial.subset([99])
    picked = trial.select(["C", "A"])
    assert picked.names == ("C", "A")
    np.testing.assert_array_equal(picked.marker("A"), trial.marker("A"))


# --- small broken or unusual files ---------------------------------------------------------------


def test_file_cut_mid_row_names_the_line(make_vicon: Callable[..., Path], tmp_path: Path) -> None:
    text = make_vicon().read_text(encoding="utf-8")
    cut = tmp_path / "cut.csv"
    cut.write_text(text[: len(text) - 20], encoding="utf-8")  # last row loses its last cells
    with pytest.raises(DataFormatError, match=r"line 10: .*expected 11.*cut") as info:
        read_vicon_csv(cut)
    assert info.value.line == 10 and str(cut) in str(info.value)


def test_garbage_row_names_line_and_cell(make_vicon: Callable[..., Path]) -> None:
    rows = ["1,0,1,2,3,4,5,6,7,8,9", "2,0,1,2,oops,4,5,6,7,8,9"]
    with pytest.raises(DataFormatError, match=r"line 7: cell 5 is 'oops'"):
        read_vicon_csv(make_vicon(rows=rows))
    with pytest.raises(DataFormatError, match=r"line 6"):
        read_vicon_csv(make_vicon(rows=["#### garbage ####"]))


@pytest.mark.parametrize(
    ("kwargs", "line", "what"),
    [
        ({"first": "Devicez"}, 1, "expected 'Trajectories'"),
        ({"first": "Frame,Sub Frame"}, 1, "expected 'Trajectories'"),
        ({"rate": "fast"}, 2, "expected the frame rate"),
        ({"rate": "-100"}, 2, "positive"),
        ({"units": ""}, 5, "unit"),
    ],
)
def test_bad_header_names_the_line(
    make_vicon: Callable[..., Path], kwargs: dict[str, str], line: int, what: str
) -> None:
    with pytest.raises(DataFormatError, match=what) as info:
        read_vicon_csv(make_vicon(**kwargs))
    assert info.value.line == line


def test_missing_header_lines(write_file: Callable[[str, str], Path]) -> None:
    with pytest.raises(DataFormatError, match="expected 5 lines"):
        read_vicon_csv(write_file("short.csv", "Trajectories\n100\n,,S:A,,\n"))
    with pytest.raises(DataFormatError, match="Frame,Sub Frame") as info:
        read_vicon_csv(
            write_file("nocols.csv", "Trajectories\n100\n,,S:A,,\n,,mm,mm,mm\n1,0,1,2,3\n")
        )
    assert info.value.line == 4
    with pytest.raises(DataFormatError, match="empty file"):
        read_vicon_csv(write_file("empty.csv", ""))


def test_millimetres_declared_as_metres_is_a_unit_error(make_vicon: Callable[..., Path]) -> None:
    with pytest.raises(UnitError, match="millimetres declared as metres"):
        read_vicon_csv(make_vicon(units="m"))
    trial = read_vicon_csv(make_vicon(units="m"), check_units=False)
    assert trial.units == "m"
    with pytest.raises(UnitError, match="expected 'mm'"):
        read_vicon_csv(make_vicon(units="cm"), expected_units="mm")
    with pytest.raises(UnitError, match="unknown length unit 'furlong'"):
        read_vicon_csv(make_vicon(units="furlong"))
    cm = read_vicon_csv(make_vicon(units="cm"))
    mm = read_vicon_csv(make_vicon(units="mm"))
    np.testing.assert_allclose(cm.positions, 10 * mm.positions)


def test_metres_declared_as_millimetres_is_a_unit_error(make_vicon: Callable[..., Path]) -> None:
    rows = [f"{f},0,0.1,0.2,0.3,0.2,0.2,0.3,0.1,0.25,0.3" for f in range(1, 4)]
    with pytest.raises(UnitError, match="metres declared as millimetres"):
        read_vicon_csv(make_vicon(rows=rows))


def test_all_empty_frames_are_gaps_not_errors(make_vicon: Callable[..., Path]) -> None:
    rows = ["1,0,1,2,3,101,2,3,201,2,3", "2,0,,,,,,,,,", "3,0,1,2,3,,,,201,2,3", "4,0,,,,,,,,,"]
    trial = read_vicon_csv(make_vicon(rows=rows))
    np.testing.assert_array_equal(trial.gaps.all(axis=1), [False, True, False, True])
    assert trial.gaps[2].tolist() == [False, True, False]
    assert np.isnan(trial.positions[trial.gaps]).all()
    assert np.isfinite(trial.positions[~trial.gaps]).all()


def test_partial_marker_cell_is_a_whole_gap(make_vicon: Callable[..., Path]) -> None:
    rows = ["1,0,1,,3,101,2,3,201,2,3"]
    trial = read_vicon_csv(make_vicon(rows=rows))
    assert trial.gaps[0].tolist() == [True, False, False]
    assert np.isnan(trial.positions[0, 0]).all()


def test_trailing_columns_blank_lines_crlf_and_devices_block(
    make_vicon: Callable[..., Path], write_file: Callable[[str, str], Path]
) -> None:
    reference = read_vicon_csv(make_vicon())
    text = make_vicon().read_text(encoding="utf-8")
    lines = text.splitlines()
    padded = "\n".join(line + ",," for line in lines) + "\n\n\n"
    devices = "Devices\n1000\n,,Force Plate,,\nFrame,Sub Frame,Fx,Fy,Fz\n,,N,N,N\n1,0,1,2,3\n\n"
    variants = {
        "padded.csv": padded,
        "crlf.csv": text.replace("\n", "\r\n"),
        "devices_after.csv": text + "\n" + devices,
        "devices_before.csv": "\ufeff" + devices + text.lstrip("\ufeff"),
    }
    for name, content in variants.items():
        trial = read_vicon_csv(write_file(name, content))
        np.testing.assert_array_equal(trial.positions, reference.positions, err_msg=name)
        assert trial.names == reference.names
    with pytest.raises(DataFormatError, match="data resume after the blank line"):
        read_vicon_csv(write_file("resume.csv", text + "\n9,0,1,2,3,4,5,6,7,8,9\n"))
    with pytest.raises(DataFormatError, match="extra cells are not empty"):
        read_vicon_csv(write_file("extra.csv", text.rstrip("\n") + ",42\n"))


def test_read_markers_dispatches_vicon(shared: Path) -> None:
    path = shared / "ue_adl/ADL003/ADL003_static.csv.gz"
    a, b = read_markers(path), read_vicon_csv(path)
    np.testing.assert_array_equal(a.positions, b.positions)


def test_header_without_data_rows(make_vicon: Callable[..., Path]) -> None:
    with pytest.raises(DataFormatError, match="no data rows") as info:
        read_vicon_csv(make_vicon(rows=[]))
    assert info.value.line == 6
