"""Reader of C3D marker data through ``ezc3d`` (imported lazily)."""

from __future__ import annotations

from typing import Any, Literal

import numpy as np

from rhubm_qp.exceptions import DataFormatError

from ._text import PathLike
from .trial import MarkerTrial, make_trial

#: Byte 2 of every C3D file (the header's parameter-block key).
C3D_KEY = 0x50


def looks_like_c3d(head: bytes) -> bool:
    """True if the first bytes are a C3D header: a block number (1..31), then 0x50."""
    return len(head) >= 2 and 0 < head[0] < 0x20 and head[1] == C3D_KEY


def read_c3d(
    path: PathLike, *, expected_units: str | None = None, check_units: bool = True
) -> MarkerTrial:
    """Read the 3-D points of a C3D file.

    A point is a gap where its residual is negative (ezc3d then reports NaN) or where its
    three coordinates are exactly zero (the "missing" code of several writers). Units come from
    ``POINT:UNITS``, the rate from ``POINT:RATE`` (header rate as fallback), names from
    ``POINT:LABELS`` (+ ``LABELS2``, ...). Frames are 1-based, ``time = (frame - 1) / rate``.

    Args:
        path: The ``.c3d`` file.
        expected_units: If given (e.g. ``"mm"``), the unit the file must declare.
        check_units: Check that the values are plausible for the declared unit.

    Returns:
        The trial in metres; subject prefixes (``Daphnee:``) are stripped from the names.

    Raises:
        DataFormatError: Not a C3D file, or ``POINT:UNITS``/labels missing or inconsistent.
        UnitError: Unknown unit, not ``expected_units``, or implausible values.
        OSError: The file cannot be opened.
    """
    from rhubm_qp._plumbing.fingerprint import open_regular

    with open_regular(path) as handle:  # a FIFO or a device is refused, never waited on
        head = handle.read(512)
        handle.seek(max(head[0] - 1, 0) * 512 + 3 if head else 0)
        processor = handle.read(1)
    if not looks_like_c3d(head):
        raise DataFormatError(
            path, "not a C3D file (expected a parameter-block number, then 0x50, in bytes 1-2)"
        )
    import ezc3d  # lazy: importing the swig module costs time and is needed only here

    try:
        c3d = ezc3d.c3d(str(path))
    except Exception as exc:  # ezc3d raises bare RuntimeError/IOError from C++
        raise DataFormatError(path, f"ezc3d cannot read the file: {exc}") from None
    point = c3d["parameters"].get("POINT", {})
    points = np.asarray(c3d["data"]["points"], dtype=np.float64)  # (4, M, N)
    n_markers, n_frames = points.shape[1], points.shape[2]
    announced = _announced_frames(head, processor)
    if announced is not None and n_frames < announced:
        raise DataFormatError(
            path,
            f"the header announces {announced} frames but the file holds {n_frames}: "
            "the file is truncated",
        )

    units = _first_string(point, "UNITS")
    if units is None:
        raise DataFormatError(path, "POINT:UNITS is missing; expected 'mm' or 'm'")
    labels = _labels(point)
    if len(labels) < n_markers:
        raise DataFormatError(
            path, f"POINT:LABELS holds {len(labels)} names for {n_markers} points"
        )
    rate = _first_number(point, "RATE") or float(c3d["header"]["points"]["frame_rate"])

    xyz = np.transpose(points[:3], (2, 1, 0))  # (N, M, 3)
    residuals = c3d["data"]["meta_points"].get("residuals")
    gaps = np.all(xyz == 0.0, axis=-1)
    if residuals is not None and np.size(residuals):
        gaps |= np.asarray(residuals, dtype=np.float64)[0].T < 0
    first = int(c3d["header"]["points"]["first_frame"]) + 1
    frames = first + np.arange(n_frames, dtype=np.int64)
    subjects = c3d["parameters"].get("SUBJECTS", {})
    return make_trial(
        xyz,
        labels[:n_markers],
        rate=rate,
        units=units,
        frames=frames,
        time=(frames - 1) / rate,
        source=path,
        metadata={
            "format": "c3d",
            "subjects": ",".join(_strings(subjects, "NAMES")),
            "analog_channels": str(c3d["header"]["analogs"]["size"]),
        },
        gaps=gaps,
        expected_units=expected_units,
        check_units=check_units,
    )


def _announced_frames(head: bytes, processor: bytes) -> int | None:
    """Frame count from the raw header words 4-5 (ezc3d reports what it could read instead)."""
    if len(head) < 10 or len(processor) != 1 or processor[0] not in (84, 85, 86):
        return None
    order: Literal["little", "big"] = "big" if processor[0] == 86 else "little"  # 86: MIPS
    first = int.from_bytes(head[6:8], order)
    last = int.from_bytes(head[8:10], order)
    if last == 0xFFFF or last < first:  # long files keep their frame count in TRIAL instead
        return None
    return last - first + 1


def _strings(group: Any, name: str) -> list[str]:
    entry = group.get(name) if hasattr(group, "get") else None
    if not entry:
        return []
    value = entry.get("value", [])
    return [str(v).strip() for v in np.atleast_1d(np.asarray(value, dtype=object))]


def _first_string(group: Any, name: str) -> str | None:
    values = [v for v in _strings(group, name) if v]
    return values[0] if values else None


def _first_number(group: Any, name: str) -> float | None:
    entry = group.get(name) if hasattr(group, "get") else None
    if not entry:
        return None
    try:
        values = np.atleast_1d(np.asarray(entry.get("value", []), dtype=np.float64))
    except (TypeError, ValueError):
        return None
    return float(values[0]) if values.size and values[0] > 0 else None


def _labels(point: Any) -> list[str]:
    labels = _strings(point, "LABELS")
    k = 2
    while f"LABELS{k}" in point:  # more than 255 points spill into LABELS2, LABELS3, ...
        labels += _strings(point, f"LABELS{k}")
        k += 1
    return labels
