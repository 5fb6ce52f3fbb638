"""Filling short marker gaps; flagging long ones.

**The cap.** A gap (a run of consecutive frames where a marker is missing) of at most
:data:`MAX_GAP_FRAMES` = 10 frames (0.1 s at the UE ADL rate of 100 Hz) that has visible
samples on both sides is filled by interpolation; a longer gap, or one touching the start or
the end of the trial (which would need extrapolation), stays missing and is reported. In 0.1 s
a hand moving at 1 m/s travels 10 cm along a smooth path: a cubic through the neighbours
recovers it to about a millimetre, while over longer gaps the error grows with the cube of the
gap length. A cluster keeps its pose through a longer gap of one marker as long as three of
its markers stay visible (:mod:`rhubm_qp.datasets.mocap.rigid`), so long gaps of single markers cost
nothing.

Interpolation is per marker and coordinate: ``"cubic"`` (default) is a not-a-knot cubic spline
through the visible samples (SciPy ``CubicSpline``, needs at least four of them, else linear);
``"linear"`` joins the two neighbours.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from rhubm_qp.exceptions import DataFormatError

Array = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

#: Longest gap filled [frames]: 0.1 s at 100 Hz.
MAX_GAP_FRAMES = 10

GapMethod = Literal["cubic", "linear"]


@dataclass(frozen=True)
class GapFill:
    """Positions with short gaps filled.

    Attributes:
        positions: (N, M, 3) [m]; NaN where a gap was not filled.
        filled: (N, M) True where a value was interpolated.
        missing: (N, M) True where the marker is still missing (long or edge gaps).
        max_gap: The cap used [frames].
    """

    positions: Array
    filled: BoolArray
    missing: BoolArray
    max_gap: int


def gap_runs(missing: BoolArray) -> list[tuple[int, int]]:
    """Runs ``(start, stop)`` (stop exclusive) of True in a 1-D mask."""
    m = np.concatenate([[False], np.asarray(missing, dtype=bool), [False]])
    edges = np.flatnonzero(np.diff(m.astype(np.int8)))
    return [(int(a), int(b)) for a, b in zip(edges[::2], edges[1::2], strict=True)]


def fill_gaps(
    positions: Array, max_gap: int = MAX_GAP_FRAMES, method: GapMethod = "cubic"
) -> GapFill:
    """Interpolate interior gaps of at most ``max_gap`` frames (module docstring).

    Args:
        positions: (N, M, 3) marker positions [m], NaN where missing.
        max_gap: Longest gap filled [frames], >= 0 (0 fills nothing).
        method: ``"cubic"`` or ``"linear"``.

    Raises:
        DataFormatError: Wrong shape, a negative cap or an unknown method.
    """
    from scipy.interpolate import CubicSpline

    pos = np.array(positions, dtype=float)
    if pos.ndim != 3 or pos.shape[2] != 3:
        raise DataFormatError("fill_gaps", f"positions must be (N, M, 3), got {pos.shape}")
    if int(max_gap) != max_gap or max_gap < 0:
        raise DataFormatError("fill_gaps", f"max_gap must be an integer >= 0, got {max_gap!r}")
    if method not in ("cubic", "linear"):
        raise DataFormatError("fill_gaps", f"method must be 'cubic' or 'linear', got {method!r}")
    n, m = pos.shape[:2]
    missing = ~np.all(np.isfinite(pos), axis=-1)
    pos[missing] = np.nan
    filled = np.zeros((n, m), dtype=bool)
    frames = np.arange(n, dtype=float)
    for j in range(m):
        if not missing[:, j].any() or missing[:, j].all():
            continue
        fill_at = [
            np.arange(a, b)
            for a, b in gap_runs(missing[:, j])
            if a > 0 and b < n and b - a <= max_gap
        ]
        if not fill_at:
            continue
        idx = np.concatenate(fill_at)
        seen = ~missing[:, j]
        if method == "cubic" and seen.sum() >= 4:
            spline = CubicSpline(frames[seen], pos[seen, j], axis=0)
            pos[idx, j] = spline(frames[idx])
        else:
            for k in range(3):
                pos[idx, j, k] = np.interp(frames[idx], frames[seen], pos[seen, j, k])
        filled[idx, j] = True
    return GapFill(positions=pos, filled=filled, missing=missing & ~filled, max_gap=int(max_gap))
