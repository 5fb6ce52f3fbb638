"""Convention-free arm-posture measures: the swivel angle and the elbow-position error.

The **swivel angle** is the rotation of the arm plane (shoulder, elbow, wrist centres) about the
shoulder-wrist axis (Kim and Rosen's redundancy parameter). With the hand's pose fixed, it is
the one redundant degree of freedom of the arm, so its error is what a posture prior gets
right or wrong inside an IK that tracks the hand; it does not depend on the joint-angle
convention and does not blow up at the shoulder's hanging-arm singularity, where the plane of
elevation is undefined.

* :func:`swivel_angle`: the angle [rad] of the elbow about ``u = (wrist - shoulder) / |.|``,
  measured from a reference direction projected on the plane normal to ``u`` (default: down,
  ``-y`` of the base frame), positive counter-clockwise about ``u`` (right hand). It is
  undefined where ``u`` is parallel to the reference (arm straight down) or the elbow lies on
  the axis (arm straight): those rows are NaN.
* :func:`swivel_error`: the signed angle [rad] from the measured to the predicted arm plane
  about the *measured* shoulder-wrist axis (both elbow directions projected on the plane normal
  to it); it needs no reference direction. NaN where an elbow lies on the axis.
* :func:`elbow_error`: the distance [m] between the measured and predicted elbow centres.

All take landmark arrays (N, 3) in one frame (the model's base frame), e.g. from
``model.landmarks(q)``.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]

#: Rows whose projected length is below this [m] are NaN (elbow on the axis, arm straight).
_MIN_NORM = 1e-9


def _rows(a: Any) -> Array:
    arr = np.asarray(a, dtype=float)
    return arr[None] if arr.ndim == 1 else arr


def _unit_axis(shoulder: Array, wrist: Array) -> Array:
    u = wrist - shoulder
    n = np.linalg.norm(u, axis=-1, keepdims=True)
    return u / np.where(n > _MIN_NORM, n, np.nan)


def _perpendicular(v: Array, u: Array) -> Array:
    p = v - np.sum(v * u, axis=-1, keepdims=True) * u
    n = np.linalg.norm(p, axis=-1, keepdims=True)
    return p / np.where(n > _MIN_NORM, n, np.nan)


def swivel_angle(shoulder: Any, elbow: Any, wrist: Any, reference: Any = (0.0, -1.0, 0.0)) -> Array:
    """Swivel angle [rad] in (-pi, pi] per row (module docstring); (N,) for (N, 3) input."""
    s, e, w = _rows(shoulder), _rows(elbow), _rows(wrist)
    u = _unit_axis(s, w)
    a = _perpendicular(np.broadcast_to(np.asarray(reference, float), u.shape), u)
    b = _perpendicular(e - s, u)
    return np.arctan2(np.sum(np.cross(a, b) * u, axis=-1), np.sum(a * b, axis=-1))


def swivel_error(measured: Any, predicted: Any) -> Array:
    """Signed swivel error [rad] per row from ``measured`` to ``predicted`` arm planes.

    Args:
        measured, predicted: ``(shoulder, elbow, wrist)`` landmark arrays, each (N, 3) [m].
    """
    s_m, e_m, w_m = (_rows(x) for x in measured)
    s_p, e_p, _ = (_rows(x) for x in predicted)
    u = _unit_axis(s_m, w_m)
    a = _perpendicular(e_m - s_m, u)
    b = _perpendicular(e_p - s_p, u)
    return np.arctan2(np.sum(np.cross(a, b) * u, axis=-1), np.sum(a * b, axis=-1))


def elbow_error(measured_elbow: Any, predicted_elbow: Any) -> Array:
    """Distance [m] per row between measured and predicted elbow centres."""
    return np.linalg.norm(_rows(predicted_elbow) - _rows(measured_elbow), axis=-1)


def arm_landmarks(model: Any, q: Any) -> tuple[Array, Array, Array]:
    """``(shoulder, elbow, wrist)`` centres (N, 3) [m] of postures ``q`` (N, 10) of ``model``."""
    lm = model.landmarks(np.atleast_2d(np.asarray(q, dtype=float)))
    return lm["shoulder"], lm["elbow"], lm["wrist"]
