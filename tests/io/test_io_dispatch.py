"""read_markers: recognition by content, then by extension; unknown formats."""

from __future__ import annotations

import gzip
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

import rhubm_qp.datasets.io as rio
from rhubm_qp.datasets.io import read_markers, read_vicon_csv
from rhubm_qp.exceptions import DataFormatError, RhubmError


def test_public_api_is_exported() -> None:
    for name in (
        "read_markers", "read_vicon_csv", "read_c3d", "read_trc", "read_mot", "write_mot",
        "read_angles_csv", "MarkerTrial", "AngleTable",
    ):  # fmt: skip
        assert name in rio.__all__ and hasattr(rio, name)


def test_unknown_extension_lists_the_supported_formats(
    write_file: Callable[[str, str], Path],
) -> None:
    with pytest.raises(DataFormatError, match=r"unknown marker file format; supported: .*C3D.*TRC"):
        read_markers(write_file("trial.xyz", "hello\n1,2,3\n"))


def test_mot_given_to_read_markers_gets_a_hint(write_file: Callable[[str, str], Path]) -> None:
    with pytest.raises(DataFormatError, match="use read_mot"):
        read_markers(write_file("ik.mot", "Coordinates\nendheader\ntime\ta\n0\t1\n"))


def test_content_wins_over_the_name(make_vicon: Callable[..., Path], tmp_path: Path) -> None:
    source = make_vicon()
    odd = tmp_path / "export.txt.gz"  # gzipped Vicon CSV with a misleading name
    odd.write_bytes(gzip.compress(source.read_bytes()))
    np.testing.assert_array_equal(read_markers(odd).positions, read_vicon_csv(source).positions)
    plain_named_gz = tmp_path / "plain.csv.gz"  # not gzipped despite its name
    plain_named_gz.write_bytes(source.read_bytes())
    np.testing.assert_array_equal(
        read_markers(plain_named_gz).positions, read_markers(source).positions
    )


def test_csv_with_wrong_first_line_reports_it(write_file: Callable[[str, str], Path]) -> None:
    with pytest.raises(DataFormatError, match=r"line 1: expected 'Trajectories'") as info:
        read_markers(write_file("trial.csv", "Frame,Sub Frame,X,Y,Z\n1,0,1,2,3\n"))
    assert isinstance(info.value, RhubmError) and info.value.line == 1


def test_corrupt_gzip_is_a_data_format_error(
    make_vicon: Callable[..., Path], tmp_path: Path
) -> None:
    broken = tmp_path / "broken.csv.gz"
    broken.write_bytes(gzip.compress(make_vicon().read_bytes())[:60])
    with pytest.raises(DataFormatError, match="gzip"):
        read_markers(broken)
    with pytest.raises(DataFormatError, match="gzip"):
        read_vicon_csv(broken)


def test_binary_file_with_csv_name(tmp_path: Path) -> None:
    path = tmp_path / "noise.csv"
    path.write_bytes(bytes(range(256)) * 4)
    with pytest.raises(DataFormatError):
        read_markers(path)
