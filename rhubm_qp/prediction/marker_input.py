"""The hand path from a marker file: ``rhubm-qp predict TRIAL.trc|.c3d --markerset SET``.

A lab with motion capture gives the hand through markers, named by a marker set file
(:mod:`rhubm_qp.datasets.mocap.markersets`: the shipped ``ue_adl_R``, ``isb_wu2005_R``... or a
file of yours). :func:`read_hand_markers` measures the file as a lab folder of one trial
(:mod:`rhubm_qp.datasets.lab`, with ``--static FILE`` as the participant's static trial for a
cluster set): the hand pose is then the one ``evaluate`` would track for that trial, in the base
frame of the HAND CSV (:mod:`rhubm_qp.prediction.hand_input`), a left hand in the same frame as
a right one. The markers of the arm that the set names are read to place the hand and the
base frame; **nothing of the measured arm reaches the prediction**: it gets the hand path, and
the person from ``--height`` and ``--mass`` (and any lengths given), as for a CSV. A frame the
measurement flags (a marker gap, a misfit) keeps its hand pose; the notes count them.

Units come from the file (TRC ``Units``, C3D ``POINT:UNITS``), and a marker the set names but
the file lacks is an error naming the file and the markers, as for ``evaluate``.
"""

from __future__ import annotations

import csv
import os
import shutil
import tempfile
from pathlib import Path

import numpy as np

from rhubm_qp.exceptions import DataFormatError, RhubmError
from rhubm_qp.prediction.hand_input import HandPath, hand_path

#: The file suffixes read as markers (anything else is a HAND CSV).
MARKER_SUFFIXES = (".trc", ".c3d")
#: The task name of the staged trial (the prediction's own ``--task`` is separate).
STAGED_TASK = "hand"


def is_marker_file(path: str | Path) -> bool:
    """True for a ``.trc`` or ``.c3d`` file name."""
    return Path(path).suffix.lower() in MARKER_SUFFIXES


def _stage(src: Path, dest: Path) -> None:
    try:
        os.symlink(src.resolve(), dest)
    except OSError:  # a file system without symbolic links
        shutil.copyfile(src, dest)


def read_hand_markers(
    path: str | Path,
    markerset: str | Path,
    *,
    side: str = "R",
    static: str | Path | None = None,
    height: float | None = None,
    mass: float | None = None,
    position_only: bool = False,
) -> tuple[HandPath, tuple[str, ...]]:
    """The hand path of a marker file, and the measurement's notes (module docstring).

    Args:
        path: A ``.trc`` or ``.c3d`` file.
        markerset: A marker-set file or a shipped name.
        side: The arm whose hand the file holds (``R`` or ``L``).
        static: The static trial (cluster marker sets only).
        height, mass: Written to the staged folder's ``participants.csv`` (the calibration's
            own subject; the prediction's person is given separately).
        position_only: Keep the palm centre only (a path without the hand's orientation).

    Raises:
        DataFormatError: Not a marker file, or one the marker set cannot measure (the message
            names the file and what is missing).
        MarkerSetError: The marker set is not valid.
    """
    from rhubm_qp.datasets.lab import LabDataset
    from rhubm_qp.prediction.hand_input import MIRROR

    source = Path(path)
    if not is_marker_file(source):
        raise DataFormatError(source, "expected a .trc or .c3d marker file")
    if not source.is_file():
        raise DataFormatError(source, "no such file")
    side = str(side).upper()
    if side not in ("R", "L"):
        raise RhubmError(f"side: expected 'R' or 'L', got {side!r}")
    with tempfile.TemporaryDirectory(prefix="rhubm-hand-") as tmp:
        pid = "subject"
        folder = Path(tmp) / pid
        folder.mkdir()
        _stage(source, folder / f"{pid}_{STAGED_TASK}_{side}_1{source.suffix.lower()}")
        if static is not None:
            static_path = Path(static)
            if not is_marker_file(static_path) or not static_path.is_file():
                raise DataFormatError(static_path, "--static: expected a .trc or .c3d file")
            _stage(static_path, folder / f"{pid}_static{static_path.suffix.lower()}")
        with (Path(tmp) / "participants.csv").open("w", newline="", encoding="utf-8") as f:
            w = csv.writer(f)
            w.writerow(["participant", "height_m", "mass_kg"])
            w.writerow([pid, "" if height is None else height, "" if mass is None else mass])
        try:
            dataset = LabDataset(tmp, markerset, side=side)  # type: ignore[arg-type]
            trial = dataset.load(pid, STAGED_TASK, 1, side)  # type: ignore[arg-type]
        except RhubmError as exc:
            text = str(exc).replace(str(folder / f"{pid}_{STAGED_TASK}_{side}_1"), str(source))
            raise DataFormatError(source, f"the hand cannot be measured: {text}") from None
        poses = np.asarray(trial.hand, dtype=float)
        time = np.asarray(trial.time, dtype=float)
        flagged = int(np.count_nonzero(trial.flags))
    if side == "L":  # measured mirrored into the right-arm model: back to the base frame
        poses = poses.copy()
        poses[:, :3, :3] = MIRROR @ poses[:, :3, :3] @ MIRROR
        poses[:, :3, 3] = poses[:, :3, 3] @ MIRROR
    notes: list[str] = [
        f"hand from the markers of {source.name} (marker set {markerset}, side {side}"
        + (f", static trial {Path(static).name}" if static is not None else "")
        + "): the pose the measurement puts the hand in; nothing of the measured arm is used"
    ]
    if flagged:
        notes.append(
            f"{flagged} of {time.size} frames of {source.name} are flagged by the marker "
            "measurement (gaps or a misfit): their hand pose is kept"
        )
    rotation = None if position_only else poses[:, :3, :3]
    out = hand_path(time, poses[:, :3, 3], rotation=rotation, source=str(source))
    return out, tuple(notes)


__all__ = ["MARKER_SUFFIXES", "is_marker_file", "read_hand_markers"]
