"""Opening a data-set folder by its layout, with one cached view per folder and process."""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path
from typing import Any

from .mot_folder import MotFolder
from .trials import DatasetError
from .ue_adl import UEADL


def open_dataset(folder: str | Path) -> Any:
    """The data-set view of ``folder``: :class:`UEADL` or :class:`MotFolder`.

    A folder with ``subjects.csv`` and ``.mot`` (or ``.sto``) files is a :class:`MotFolder`;
    otherwise a folder of participant folders (``ADLinfo.xlsx`` optional) is a
    :class:`UEADL`. The view is cached per resolved path in this process (until one of the
    folder's own files changes), so its per-participant calibrations are computed once per
    process (worker processes each keep their own).

    Raises:
        DatasetError: Not a path, not a folder, or no known layout.
    """
    if not isinstance(folder, str | Path):
        raise DatasetError(f"folder: expected a path (str or Path), got {type(folder).__name__}")
    path = Path(folder).resolve()
    return _open(str(path), _stamp(path))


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
def _open(folder: str, stamp: tuple[tuple[str, int, int], ...] = ()) -> Any:
    path = Path(folder)
    if not path.is_dir():
        raise DatasetError(f"{path}: not a folder")
    # the same rule in rhubm_qp.cli.common.measurement_modules (before the data sets import)
    if (path / "subjects.csv").is_file() and (any(path.glob("*.mot")) or any(path.glob("*.sto"))):
        return MotFolder(path)
    dataset = UEADL(path)
    if not dataset.participants:
        raise DatasetError(
            f"{path}: neither a UE ADL layout (participant folders with <PID><A|C|D|F><R|L><n>"
            ".csv[.gz] trials) nor a folder of .mot files with subjects.csv"
        )
    return dataset
