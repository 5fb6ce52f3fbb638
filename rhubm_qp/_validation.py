"""One shared helper for validating inputs at the package's boundaries."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rhubm_qp.exceptions import InvalidConfigurationError
from rhubm_qp.joints import NUM_JOINTS

__all__ = ["NUM_JOINTS", "as_configuration", "positive_finite"]


def positive_finite(value: Any, field: str, error: type[Exception]) -> float:
    """Return ``value`` as a float, raising ``error(field, ...)`` unless finite and > 0."""
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise error(field, f"expected a number, got {value!r}") from None
    if not math.isfinite(number):
        raise error(field, f"expected a finite number, got {number!r}")
    if number <= 0.0:
        raise error(field, f"expected a positive value, got {number!r}")
    return number


def as_configuration(q: Any, name: str = "q") -> tuple[NDArray[np.float64], bool]:
    """Validate a joint configuration.

    Args:
        q: Joint angles [rad], shape (10,) or (N, 10).
        name: Name used in error messages.

    Returns:
        The configuration as a float array of shape (N, 10) and whether the input was a single
        configuration (shape (10,)).

    Raises:
        InvalidConfigurationError: Wrong shape, non-finite values, or values so large they
            can only be degrees (|q| > 4 pi).
    """
    try:
        arr = np.asarray(q, dtype=float)
    except (TypeError, ValueError):
        raise InvalidConfigurationError(
            f"{name}: expected numbers, got {type(q).__name__}"
        ) from None
    single = arr.ndim == 1
    if single:
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != NUM_JOINTS:
        raise InvalidConfigurationError(
            f"{name}: expected shape (10,) or (N, 10), got {np.shape(q)}"
        )
    if not np.all(np.isfinite(arr)):
        bad = np.unique(np.nonzero(~np.isfinite(arr))[0])
        raise InvalidConfigurationError(
            f"{name}: non-finite joint angles in {bad.size} configuration(s), first at index "
            f"{int(bad[0])}"
        )
    if np.any(np.abs(arr) > 4.0 * np.pi):
        raise InvalidConfigurationError(
            f"{name}: |angle| up to {np.abs(arr).max():.1f} rad; angles are radians, "
            "these look like degrees (use numpy.deg2rad)"
        )
    return arr, single
