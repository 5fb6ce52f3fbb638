"""Readers and writers of motion-capture files.

Marker files give a :class:`MarkerTrial` in metres; joint-angle files give an
:class:`AngleTable` in radians.

=====================  ===============================  ==============================
format                 reader                           returns
=====================  ===============================  ==============================
Vicon Nexus CSV (.gz)  :func:`read_vicon_csv`           :class:`MarkerTrial`
C3D                    :func:`read_c3d`                 :class:`MarkerTrial`
TRC (.gz)              :func:`read_trc`                 :class:`MarkerTrial`
any of the three       :func:`read_markers`             :class:`MarkerTrial`
TRC / C3D out          :func:`write_trc`, write_c3d     (from a :class:`MarkerTrial`)
OpenSim .mot/.sto      :func:`read_mot`, write_mot      :class:`AngleTable`
angle CSV (.gz)        :func:`read_angles_csv`          :class:`AngleTable`
=====================  ===============================  ==============================
"""

from __future__ import annotations

import gzip
import zlib
from pathlib import Path
from typing import Literal

from rhubm_qp.exceptions import DataFormatError

from ._text import GZIP_MAGIC, PathLike
from .angles import AngleTable, is_rotational
from .angles_csv import read_angles_csv
from .c3d import looks_like_c3d, read_c3d
from .marker_writers import write_c3d, write_trc
from .mot import check_angle_units, mot_header_text, read_mot, write_mot
from .trc import read_trc
from .trial import MarkerTrial
from .vicon_csv import NEXUS_SECTIONS, read_vicon_csv

__all__ = [
    "AngleTable",
    "MarkerTrial",
    "check_angle_units",
    "is_rotational",
    "mot_header_text",
    "read_angles_csv",
    "read_c3d",
    "read_markers",
    "read_mot",
    "read_trc",
    "read_vicon_csv",
    "write_c3d",
    "write_mot",
    "write_trc",
]

_Kind = Literal["c3d", "trc", "vicon", "mot", ""]

SUPPORTED_MARKER_FORMATS = (
    "Vicon Nexus Trajectories CSV (.csv, .csv.gz)",
    "C3D (.c3d)",
    "TRC (.trc, .trc.gz)",
)


def read_markers(
    path: PathLike, *, expected_units: str | None = None, check_units: bool = True
) -> MarkerTrial:
    """Read a marker file of any supported format, recognised by content, then by extension.

    Content: the C3D header (a block number, then 0x50), a first line ``PathFileType`` (TRC) or
    ``Trajectories``/another Nexus section (Vicon CSV), after gunzipping if the file starts
    with the gzip magic bytes. When the content is not recognised the extension decides
    (``.csv`` -> Vicon, ``.trc`` -> TRC, ``.c3d`` -> C3D, each optionally ``.gz``), so that the
    reader reports what is wrong with the file.

    Args:
        path: The file.
        expected_units: If given (e.g. ``"mm"``), the unit the file must declare.
        check_units: Check that the values are plausible for the declared unit.

    Raises:
        DataFormatError: Unknown format (the message lists the supported ones), or whatever
            the format's reader finds wrong.
        UnitError: See the readers.
        OSError: The file cannot be opened.
    """
    kind = _sniff(path)
    if kind == "c3d":
        return read_c3d(path, expected_units=expected_units, check_units=check_units)
    if kind == "trc":
        return read_trc(path, expected_units=expected_units, check_units=check_units)
    if kind == "vicon":
        return read_vicon_csv(path, expected_units=expected_units, check_units=check_units)
    hint = " (an OpenSim table: use read_mot)" if kind == "mot" else ""
    raise DataFormatError(
        path,
        f"unknown marker file format{hint}; supported: {'; '.join(SUPPORTED_MARKER_FORMATS)}",
    )


def _sniff(path: PathLike) -> _Kind:
    """Return "c3d", "trc", "vicon", "mot" or "" from the first bytes, else from the suffixes."""
    from rhubm_qp._plumbing.fingerprint import open_regular

    with open_regular(path) as handle:
        head = handle.read(4096)
    if head[:2] == GZIP_MAGIC:
        try:
            with gzip.open(path) as unzipped:
                head = unzipped.read(4096)
        except (OSError, EOFError, zlib.error) as exc:
            raise DataFormatError(path, f"corrupt or truncated gzip data ({exc})") from None
    elif looks_like_c3d(head):
        return "c3d"
    first = head.removeprefix(b"\xef\xbb\xbf").lstrip().split(b"\n")[0].decode("latin-1")
    cell = first.split(",")[0].split("\t")[0].strip()
    if cell == "PathFileType":
        return "trc"
    if cell in NEXUS_SECTIONS:
        return "vicon"
    suffixes = [s.lower() for s in Path(path).suffixes]
    if suffixes and suffixes[-1] == ".gz":
        suffixes.pop()
    ext = suffixes[-1] if suffixes else ""
    by_ext: dict[str, _Kind] = {
        ".csv": "vicon",
        ".trc": "trc",
        ".c3d": "c3d",
        ".mot": "mot",
        ".sto": "mot",
    }
    return by_ext.get(ext, "")
