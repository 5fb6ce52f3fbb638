"""The UE ADL database's own processed angles, aligned with the raw trials.

The processed files (``<PID><X><R|L><n>angles.csv.gz``) have no time column: they were cut at
3 % finger-velocity onset and offset and low-pass filtered (README). Their first column,
``Finger Velocity``, equals ``|RFTP(i+1) - RFTP(i-1)|`` in mm (PROVENANCE.md), so the offset of
row 0 in the raw trial is found by cross-correlating it with the same quantity computed from the
raw fingertip marker (:func:`align_processed`); row ``k`` then matches raw frame
``offset + k``. A correlation far below 1 at the best offset means the processed file does not
belong to the raw trial (ADL004 CR1: r = 0.21).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from rhubm_qp.datasets.io import AngleTable, MarkerTrial
from rhubm_qp.datasets.mocap.initial import fill_invalid
from rhubm_qp.exceptions import DataFormatError

Array = NDArray[np.float64]

#: The processed files' elbow column.
ELBOW_COLUMN = "elbow flexion-extension"


def finger_speed(trial: MarkerTrial, marker: str = "RFTP") -> Array:
    """``|p(i+1) - p(i-1)|`` of a marker [mm] (the processed files' ``Finger Velocity``);
    (N,), NaN at both ends."""
    tip = trial.marker(marker) * 1000.0
    out = np.full(trial.n_frames, np.nan)
    out[1:-1] = np.linalg.norm(tip[2:] - tip[:-2], axis=1)
    return out


@dataclass(frozen=True)
class Alignment:
    """Where a processed angle file starts in its raw trial.

    Attributes:
        offset: Raw frame (0-based) of the processed file's row 0.
        r: Correlation of the finger speeds at that offset.
    """

    offset: int
    r: float


def align_processed(trial: MarkerTrial, angles: AngleTable, marker: str = "RFTP") -> Alignment:
    """Offset of a processed file in its raw trial, by cross-correlating the finger speeds.

    Args:
        trial: The raw trial.
        angles: Its processed file.
        marker: The fingertip marker (``"RFTP"``, or ``"LFTP"`` for a left arm).

    Raises:
        DataFormatError: The processed file is longer than the raw trial (or < 3 rows).
    """
    speed = finger_speed(trial, marker)
    speed = fill_invalid(speed, np.isfinite(speed))
    fv = np.nan_to_num(angles.column("Finger Velocity"))
    k = fv.shape[0]
    if k > speed.shape[0] or k < 3:
        raise DataFormatError(
            angles.source,
            f"{k} rows; expected 3 to {speed.shape[0]} (the raw trial's frame count)",
        )
    windows = np.lib.stride_tricks.sliding_window_view(speed, k)  # (N - k + 1, k)
    w = windows - windows.mean(axis=1, keepdims=True)
    a = fv - fv.mean()
    denom = np.linalg.norm(w, axis=1) * np.linalg.norm(a)
    with np.errstate(invalid="ignore", divide="ignore"):
        r = np.where(denom > 0, (w @ a) / denom, np.nan)
    if not np.any(np.isfinite(r)):
        return Alignment(offset=0, r=float("nan"))
    best = int(np.nanargmax(r))
    return Alignment(offset=best, r=float(r[best]))


def elbow_correlation(
    q: Array, trial: MarkerTrial, angles: AngleTable, marker: str = "RFTP"
) -> tuple[float, Alignment]:
    """Pearson r between our elbow flexion ``q[:, 6]`` and the processed elbow angle, over the
    processed file's frames, and the alignment used."""
    align = align_processed(trial, angles, marker)
    theirs = angles.column(ELBOW_COLUMN)
    ours = np.asarray(q)[align.offset : align.offset + theirs.shape[0], 6]
    return float(np.corrcoef(ours, theirs)[0, 1]), align
