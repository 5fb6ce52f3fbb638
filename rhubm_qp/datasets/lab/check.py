"""``rhubm-qp markerset check``: a lab folder checked against its marker set before any work.

Per trial file (the static trials included, for a cluster set): whether it holds every marker
the set needs there (a static trial: every marker of the set; a movement trial: the clusters
and the landmarks not ``static_only``; an anatomical set: all its markers), the missing and the
extra markers by name, the declared units and the frame rate. A file that cannot be read is
reported with the reader's reason. Nothing is measured or written.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from rhubm_qp.datasets.io import read_markers
from rhubm_qp.datasets.mocap.markersets import MarkerSet
from rhubm_qp.exceptions import RhubmError

from ..ue_adl.layout import SIDES
from .view import LabDataset


@dataclass(frozen=True)
class FileCheck:
    """One file's check."""

    path: Path
    participant: str
    kind: str  # "static" or "<task> <side><n>"
    side: str
    missing: tuple[str, ...] = ()
    extra: tuple[str, ...] = ()
    units: str = ""
    rate: float | None = None
    frames: int = 0
    error: str | None = None

    @property
    def complete(self) -> bool:
        """True if the file reads and holds every marker it needs."""
        return self.error is None and not self.missing


def check_folder(folder: str | Path, markerset: str | None = None) -> list[FileCheck]:
    """Every trial file of a lab folder checked (module docstring), by participant.

    Args:
        folder: The lab folder.
        markerset: A marker-set file or shipped name(s), comma-separated; None: the
            folder's ``markerset.toml``.

    Raises:
        DatasetError: Not a lab folder with a marker set.
        MarkerSetError: The marker set is not valid.
    """
    chosen = None if markerset is None else [m.strip() for m in markerset.split(",") if m.strip()]
    dataset = LabDataset(folder, markerset=chosen)
    out: list[FileCheck] = []
    for pid in dataset.participants:
        for side in SIDES:
            files = dataset.trial_files([pid], side=side)
            if not files:
                continue
            ms = dataset.markerset_for(side) if side in dataset.markersets else None
            if ms is None:
                out += [
                    FileCheck(
                        f.path,
                        pid,
                        f"{f.task} {side}{f.number}",
                        side,
                        error=f"the marker set has no side {side}",
                    )
                    for f in files
                ]
                continue
            if isinstance(ms, MarkerSet):
                try:
                    static = dataset.static_path(pid)
                except RhubmError as exc:
                    out.append(FileCheck(Path(folder) / pid, pid, "static", side, error=str(exc)))
                else:
                    out.append(_check(static, pid, "static", side, ms.static_markers))
                needed = ms.movement_markers
            else:
                needed = ms.markers
            out += [_check(f.path, pid, f"{f.task} {side}{f.number}", side, needed) for f in files]
    return out


def _check(path: Path, pid: str, kind: str, side: str, needed: tuple[str, ...]) -> FileCheck:
    try:
        trial = read_markers(path, check_units=False)
    except (RhubmError, OSError) as exc:
        return FileCheck(path, pid, kind, side, error=str(exc))
    have = set(trial.names) | set(trial.full_names)
    missing = tuple(n for n in needed if n not in have)
    extra = tuple(n for n in trial.names if n not in set(needed))
    return FileCheck(path, pid, kind, side, missing, extra, trial.units, trial.rate, trial.n_frames)


def report_lines(checks: list[FileCheck], folder: Path) -> list[str]:
    """The check as text: one line per file, then the totals."""
    lines = []
    for c in checks:
        name = c.path.relative_to(folder) if c.path.is_relative_to(folder) else c.path
        if c.error is not None:
            lines.append(f"FAIL  {name}: {c.error}")
            continue
        status = "ok  " if c.complete else "MISS"
        text = f"{status}  {name}: {c.frames} frames at {c.rate:g} Hz, units {c.units}"
        if c.missing:
            text += f"; missing {len(c.missing)}: {', '.join(c.missing)}"
        if c.extra:
            text += f"; extra {len(c.extra)}: {', '.join(c.extra)}"
        lines.append(text)
    bad = [c for c in checks if not c.complete]
    lines.append(
        f"{len(checks) - len(bad)} of {len(checks)} files hold every marker the set needs"
        + (f"; {len(bad)} do not (listed MISS/FAIL above)" if bad else "")
    )
    return lines
