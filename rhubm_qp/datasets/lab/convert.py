"""Data sets written in the lab layout (``rhubm-qp convert``): the general path proven on data
whose answer is known.

* :func:`convert_ue_adl`: a UE ADL folder -> ``participants.csv`` from ``ADLinfo.xlsx``
  (height, mass and the tapes, mm -> m), every movement and static trial as TRC or C3D
  (:mod:`rhubm_qp.datasets.io.marker_writers`), and ``markerset.toml``: the shipped
  ``ue_adl_R.toml`` and ``ue_adl_L.toml`` in one file, every name in full. ``evaluate`` on the
  result gives the ``rms.csv`` of ``evaluate`` on the source: the same bytes from TRC (the
  markers read back bit for bit); from C3D the float32 coordinates move the angles by far less
  than the table's digits (``docs/lab_data.md`` has the numbers).
* :func:`convert_box_lifting`: the pyomeca box-lifting c3d -> one participant's trial
  (``P01/P01_box_lifting_R_1.c3d`` or ``.trc``) with the shipped ``pyomeca_boxlifting`` set.

Trials are named ``<p>_<task>_<side>_<n>`` with the UE ADL task names (``drink`` ...).
The processed ``...angles.csv.gz`` files have no place in the layout and are not copied.
"""

from __future__ import annotations

import shutil
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

from rhubm_qp.datasets.io import MarkerTrial, read_c3d, read_vicon_csv
from rhubm_qp.datasets.io.marker_writers import write_c3d, write_trc
from rhubm_qp.datasets.mocap.markersets import load_markersets, markerset_toml
from rhubm_qp.exceptions import RhubmError

from ..trials import DatasetError
from ..ue_adl.layout import SIDES, Layout
from .layout import MARKERSET_FILE, PARTICIPANTS_FILE, REQUIRED_COLUMNS, TAPE_COLUMNS

Format = Literal["trc", "c3d"]
FORMATS: tuple[Format, ...] = ("trc", "c3d")


@dataclass(frozen=True)
class Converted:
    """What a conversion wrote: the files, and the source files it could not read (why)."""

    written: tuple[Path, ...]
    skipped: tuple[tuple[Path, str], ...]


def _writer(fmt: str) -> Callable[[Path, MarkerTrial], Path]:
    if fmt not in FORMATS:
        raise RhubmError(f"--format: expected one of {', '.join(FORMATS)}, got {fmt!r}")
    return write_trc if fmt == "trc" else write_c3d


def check_target(out: Path) -> None:
    """Refuse an output that exists and is not an empty folder (nothing is overwritten).

    Raises:
        RhubmError: ``out`` is a file or a folder holding something.
    """
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise RhubmError(f"--out {out}: exists and is not an empty folder; choose a new one")


def convert_ue_adl(
    source: str | Path,
    out: str | Path,
    fmt: str = "trc",
    participants: Sequence[str] | None = None,
) -> Converted:
    """Write the UE ADL folder ``source`` in the lab layout at ``out`` (module docstring);
    ``participants``: only these (default: all).

    Raises:
        RhubmError: A bad format, or ``out`` is not new or empty.
        DatasetError: ``source`` holds no UE ADL participant.
        DataFormatError: ``ADLinfo.xlsx`` cannot be read.
    """
    write = _writer(fmt)
    src, dst = Path(source), Path(out)
    check_target(dst)
    layout = Layout(src)
    known = layout.participants
    if participants is not None:
        unknown = [p for p in participants if p not in known]
        if unknown:
            raise DatasetError(f"participant(s) {unknown} not in {src}; known: {known}")
    participants = known if participants is None else tuple(participants)
    if not participants:
        raise DatasetError(
            f"{src}: no UE ADL participant folder (<PID>/<PID><A|C|D|F><R|L><n>.csv)"
        )
    dst.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    skipped: list[tuple[Path, str]] = []
    sets = {**load_markersets("ue_adl_R"), **load_markersets("ue_adl_L")}
    (dst / MARKERSET_FILE).write_text(markerset_toml(sets, "ue_adl"), encoding="utf-8")
    written.append(dst / MARKERSET_FILE)
    written.append(_participants_csv(src / "ADLinfo.xlsx", participants, dst / PARTICIPANTS_FILE))
    for pid in participants:
        (dst / pid).mkdir(exist_ok=True)
        jobs: list[tuple[Path, str]] = []
        try:
            jobs.append((layout.static_path(pid), f"{pid}_static"))
        except RhubmError as exc:
            skipped.append((src / pid, str(exc)))
        for side in SIDES:
            for tf in layout.trial_files([pid], None, side):
                jobs.append((tf.path, f"{pid}_{tf.task}_{tf.side}_{tf.number}"))
        for path, stem in jobs:
            try:
                trial = read_vicon_csv(path, expected_units=None)
            except (RhubmError, OSError) as exc:
                skipped.append((path, str(exc)))
                continue
            written.append(write(dst / pid / f"{stem}.{fmt}", trial))
    return Converted(tuple(written), tuple(skipped))


def _participants_csv(adlinfo: Path, participants: Sequence[str], out: Path) -> Path:
    """``participants.csv`` from ``ADLinfo.xlsx`` (empty cells where it has none): heights and
    masses as read, tapes mm -> m, each number the shortest text that reads back to it."""
    from rhubm_qp.body.adlinfo import read_adlinfo

    table = read_adlinfo(adlinfo) if adlinfo.is_file() else {}
    source = {
        "height_m": ("Height", 1.0),
        "mass_kg": ("Weight", 1.0),
        "upper_arm_R_m": ("RUA", 1000.0),
        "forearm_R_m": ("RLA", 1000.0),
        "upper_arm_L_m": ("LUA", 1000.0),
        "forearm_L_m": ("LLA", 1000.0),
    }
    lines = [",".join((*REQUIRED_COLUMNS, *TAPE_COLUMNS))]
    for pid in participants:
        row = table.get(pid)
        if row is None:
            continue
        cells = [pid]
        for column in (*REQUIRED_COLUMNS[1:], *TAPE_COLUMNS):
            key, per = source[column]
            try:
                value = float(row.get(key)) / per  # type: ignore[arg-type]
            except (TypeError, ValueError):
                cells.append("")
                continue
            cells.append(repr(value) if value > 0 else "")
        lines.append(",".join(cells))
    out.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return out


#: The box-lifting trial's participant id and task in the lab layout.
BOX_PARTICIPANT = "P01"
BOX_TASK = "box_lifting"


def convert_box_lifting(source: str | Path, out: str | Path, fmt: str = "c3d") -> Converted:
    """Write the box-lifting c3d (``source``: the file, or the folder holding
    ``markers_analogs.c3d``) in the lab layout: ``P01/P01_box_lifting_R_1.<fmt>`` (the c3d
    copied as it is, or its markers as TRC), ``markerset.toml`` (the shipped
    ``pyomeca_boxlifting`` set) and a ``participants.csv`` without height or mass (the data
    set gives none: the subject's defaults, noted).

    Raises:
        RhubmError: A bad format, or ``out`` is not new or empty.
        DataFormatError: The c3d cannot be read.
    """
    from ..box_lifting import C3D_NAME

    write = _writer(fmt)
    src, dst = Path(source), Path(out)
    if src.is_dir():
        src = src / C3D_NAME
    check_target(dst)
    trial = read_c3d(src)  # read first: a bad source writes nothing
    folder = dst / BOX_PARTICIPANT
    folder.mkdir(parents=True, exist_ok=True)
    target = folder / f"{BOX_PARTICIPANT}_{BOX_TASK}_R_1.{fmt}"
    if fmt == "c3d":
        shutil.copyfile(src, target)
    else:
        write(target, trial)
    sets = load_markersets("pyomeca_boxlifting")
    (dst / MARKERSET_FILE).write_text(markerset_toml(sets, "pyomeca_boxlifting"), encoding="utf-8")
    header = ",".join((*REQUIRED_COLUMNS, *TAPE_COLUMNS))
    (dst / PARTICIPANTS_FILE).write_text(f"{header}\n{BOX_PARTICIPANT},,\n", encoding="utf-8")
    return Converted((dst / MARKERSET_FILE, dst / PARTICIPANTS_FILE, target), ())
