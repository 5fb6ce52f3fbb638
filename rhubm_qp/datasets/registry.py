"""Opening a data-set folder by its layout, with one cached view per folder and process."""

from __future__ import annotations

import os
from functools import lru_cache
from pathlib import Path
from typing import Any

from .lab import LabDataset, looks_like_lab
from .mot_folder import MotFolder
from .trials import DatasetError
from .ue_adl import UEADL

#: The environment variable naming the marker set of a lab folder without ``markerset.toml``
#: (a file or a shipped name; several comma-separated): ``--markerset`` sets it for the
#: command and its worker processes on this machine. A dask worker elsewhere does not see it:
#: put ``markerset.toml`` in the folder there.
MARKERSET_ENV = "RHUBM_QP_MARKERSET"


def open_dataset(folder: str | Path, markerset: str | None = None) -> Any:
    """The data-set view of ``folder``: :class:`UEADL`, :class:`LabDataset` or
    :class:`MotFolder`.

    A folder with ``subjects.csv`` and ``.mot`` (or ``.sto``) files is a :class:`MotFolder`;
    a folder with ``markerset.toml`` or ``participants.csv``, or participant folders holding
    ``<p>_<task>_<side>_<n>.trc|.c3d`` trials, is a :class:`LabDataset`
    (:mod:`rhubm_qp.datasets.lab`); otherwise a folder of participant folders
    (``ADLinfo.xlsx`` optional) is a :class:`UEADL`. The view is cached per resolved path
    in this process (until one of the folder's own files changes), so its per-participant
    calibrations are computed once per process (worker processes each keep their own).

    Args:
        folder: The folder.
        markerset: A lab folder's marker set (file or shipped name, several comma-separated)
            instead of its ``markerset.toml``; None: ``$RHUBM_QP_MARKERSET`` if set
            (:data:`MARKERSET_ENV`), else the folder's own file.

    Raises:
        DatasetError: Not a path, not a folder, or no known layout.
        MarkerSetError: The lab folder's marker set is not valid.
    """
    if not isinstance(folder, str | Path):
        raise DatasetError(f"folder: expected a path (str or Path), got {type(folder).__name__}")
    path = Path(folder).resolve()
    chosen = markerset if markerset is not None else os.environ.get(MARKERSET_ENV) or None
    return _open(str(path), _stamp(path), chosen)


def _stamp(path: Path) -> tuple[tuple[str, int, int], ...]:
    """Name, modification time [ns] and size of the folder's own files (``subjects.csv``,
    ``trials.csv``, ``ADLinfo.xlsx`` ...): a view is opened again when one of them changed
    (the UE ADL view also keys its calibrations by the content of the files they read)."""
    try:
        entries = sorted(path.iterdir())
    except OSError:
        return ()
    out = []
    for entry in entries:
        try:
            st = entry.stat()
        except OSError:
            continue
        if not entry.is_dir():
            out.append((entry.name, st.st_mtime_ns, st.st_size))
    return tuple(out)


@lru_cache(maxsize=8)
def _open(
    folder: str, stamp: tuple[tuple[str, int, int], ...] = (), markerset: str | None = None
) -> Any:
    path = Path(folder)
    if not path.is_dir():
        raise DatasetError(f"{path}: not a folder")
    # the same rule in rhubm_qp.cli.common.measurement_modules (before the data sets import)
    if (path / "subjects.csv").is_file() and (any(path.glob("*.mot")) or any(path.glob("*.sto"))):
        return MotFolder(path)
    if looks_like_lab(path):
        chosen = (
            None if markerset is None else [m.strip() for m in markerset.split(",") if m.strip()]
        )
        return LabDataset(path, markerset=chosen)
    dataset = UEADL(path)
    if not dataset.participants:
        raise DatasetError(
            f"{path}: neither a UE ADL layout (participant folders with <PID><A|C|D|F><R|L><n>"
            ".csv[.gz] trials), nor a lab layout (markerset.toml, participants.csv, "
            "<p>/<p>_<task>_<side>_<n>.trc|.c3d), nor a folder of .mot files with subjects.csv"
        )
    return dataset
