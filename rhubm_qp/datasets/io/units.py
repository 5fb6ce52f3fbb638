"""Length units of marker files: conversion to metres and a plausibility check.

Files declare their unit (Vicon ``mm`` row, TRC ``Units``, C3D ``POINT:UNITS``); the readers
convert to metres with :func:`metres_per_unit` and then call :func:`check_plausible_units`,
which catches the classic mistake of millimetres declared as metres (and the reverse).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from rhubm_qp.exceptions import UnitError

from ._text import PathLike

#: Metres per declared unit; keys are lower-case spellings found in the wild.
METRES_PER_UNIT: dict[str, float] = {
    "mm": 1e-3,
    "millimeter": 1e-3,
    "millimeters": 1e-3,
    "millimetre": 1e-3,
    "millimetres": 1e-3,
    "cm": 1e-2,
    "centimeter": 1e-2,
    "centimeters": 1e-2,
    "centimetre": 1e-2,
    "centimetres": 1e-2,
    "m": 1.0,
    "meter": 1.0,
    "meters": 1.0,
    "metre": 1.0,
    "metres": 1.0,
}

#: A marker coordinate beyond this [m] is no laboratory: the unit is wrong.
MAX_COORDINATE_M = 100.0
#: A median distance between markers beyond this [m] is no body: the unit is wrong.
MAX_MEDIAN_DISTANCE_M = 10.0
#: A median distance between markers below this [m] (with a mm/cm file) means metres were written.
MIN_MEDIAN_DISTANCE_M = 1e-3
#: Frames sampled for the median inter-marker distance (keeps the check O(M^2 * 25)).
_SAMPLED_FRAMES = 25


def metres_per_unit(units: str, path: PathLike, line: int | None = None) -> float:
    """Return the factor that converts a declared length unit to metres.

    Args:
        units: The unit as written in the file (``"mm"``, ``"cm"``, ``"m"``; case-insensitive).
        path: The file, for the error message.
        line: The line declaring the unit, for the error message.

    Raises:
        UnitError: The unit is not a known length unit.
    """
    key = units.strip().lower()
    if key not in METRES_PER_UNIT:
        raise UnitError(
            path, f"unknown length unit {units!r}; expected one of 'mm', 'cm', 'm'", line=line
        )
    return METRES_PER_UNIT[key]


def check_expected_units(units: str, expected: str | None, path: PathLike) -> None:
    """Raise UnitError when the caller expects another unit than the file declares.

    Units are compared by their size, so ``"mm"`` and ``"millimeters"`` agree.
    """
    if expected is None:
        return
    if metres_per_unit(units, path) != metres_per_unit(expected, "expected_units"):
        raise UnitError(path, f"the file declares units {units!r}, expected {expected!r}")


def median_marker_distance(positions_m: NDArray[np.float64]) -> float:
    """Median distance between pairs of visible markers [m], over up to 25 sampled frames.

    Args:
        positions_m: (N, M, 3) positions [m], NaN for gaps.

    Returns:
        The median, or NaN when no frame shows two markers.
    """
    n_frames, n_markers = positions_m.shape[:2]
    if n_frames == 0 or n_markers < 2:
        return float("nan")
    picks = np.unique(np.linspace(0, n_frames - 1, min(n_frames, _SAMPLED_FRAMES)).astype(int))
    sample = positions_m[picks]  # (S, M, 3)
    diff = sample[:, :, None, :] - sample[:, None, :, :]
    dist = np.sqrt(np.sum(diff * diff, axis=-1))  # (S, M, M), NaN where a marker is missing
    rows, cols = np.triu_indices(n_markers, k=1)
    upper = dist[:, rows, cols]
    upper = upper[np.isfinite(upper)]
    return float(np.median(upper)) if upper.size else float("nan")


def check_plausible_units(
    positions_m: NDArray[np.float64], units: str, path: PathLike, names: Sequence[str] = ()
) -> None:
    """Raise UnitError when positions converted to metres cannot be human marker positions.

    Rules (all on finite values only, so gaps and empty trials pass):

    - a coordinate beyond ``MAX_COORDINATE_M`` = 100 m, or a median inter-marker distance
      beyond ``MAX_MEDIAN_DISTANCE_M`` = 10 m: the numbers are larger than the declared unit
      allows (typically millimetres declared as ``"m"``);
    - a file in mm or cm whose median inter-marker distance is positive but below
      ``MIN_MEDIAN_DISTANCE_M`` = 1 mm: the numbers are metres declared as mm/cm.

    Args:
        positions_m: (N, M, 3) positions already converted to metres [m].
        units: The unit the file declares, for the message.
        path: The file, for the message.
        names: Marker names, to name the marker holding the largest coordinate.
    """
    finite = np.isfinite(positions_m)
    if not finite.any():
        return
    magnitude = np.where(finite, np.abs(positions_m), 0.0)
    largest = float(magnitude.max())
    if largest > MAX_COORDINATE_M:
        marker = int(np.unravel_index(int(np.argmax(magnitude)), magnitude.shape)[1])
        who = f" (marker {names[marker]!r})" if marker < len(names) else ""
        raise UnitError(
            path,
            f"a coordinate reaches {largest:.4g} m{who} with units declared as {units!r}; "
            f"a laboratory is smaller than {MAX_COORDINATE_M:g} m: the values look like "
            "millimetres declared as metres",
        )
    median = median_marker_distance(positions_m)
    if not np.isfinite(median):
        return
    if median > MAX_MEDIAN_DISTANCE_M:
        raise UnitError(
            path,
            f"median distance between markers is {median:.4g} m with units declared as "
            f"{units!r}; expected less than {MAX_MEDIAN_DISTANCE_M:g} m: the values look like "
            "millimetres declared as metres",
        )
    if 0.0 < median < MIN_MEDIAN_DISTANCE_M and METRES_PER_UNIT[units.strip().lower()] < 1.0:
        raise UnitError(
            path,
            f"median distance between markers is {median * 1e3:.4g} mm with units declared as "
            f"{units!r}; expected at least {MIN_MEDIAN_DISTANCE_M * 1e3:g} mm: the values look "
            "like metres declared as millimetres or centimetres",
        )
