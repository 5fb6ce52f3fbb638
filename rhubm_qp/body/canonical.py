"""Canonical measured joint angles: the shoulder's elevation >= 0, every angle continuous in time.

The shoulder's Y-X-Y sequence ``R = Ry(q4) Rx(-q5) Ry(q6)`` (:mod:`rhubm_qp.body.conventions`)
has two solutions for every humerus orientation off the hanging arm:
``(q4, q5, q6)`` and ``(q4 + pi, -q5, q6 + pi)``, since ``Ry(pi) Rx(a) Ry(pi) = Rx(-a)``. They are
the same posture, yet joint RMS counts them 180 deg apart in two angles. A marker fit started
on the ``q5 >= 0`` branch (:func:`~rhubm_qp.body.conventions.shoulder_angles`) can still cross
to ``q5 < 0`` where the arm passes near the hanging posture, and an angle can run past +-180 deg.

:func:`canonical_angles` makes one choice for every source of measured angles (the UE ADL
pipeline, a folder of ``.mot`` files, a cache entry):

1. **elevation >= 0**: a frame with ``q5 < 0`` takes the other solution (the same humerus
   orientation, so the same joint centres and segment orientations);
2. **continuous along the trial**: each joint is unwrapped in time over its finite frames
   (:func:`numpy.unwrap`: no step of more than pi between frames), then shifted by the whole
   turn (a multiple of 2 pi) that puts the most of its frames inside the anatomical ranges
   (:func:`~rhubm_qp.body.anatomical_ranges.anatomical_ranges`, the widest ranges the package
   holds human); among equals, the one whose median over the trial lies in [-pi, pi). So a
   forearm pronated past 180 deg reads as 182 deg (inside the anatomical -10..190), not as
   -178 deg, which no range holds and a prior trained on +150..+180 deg scores 360 deg away.
   A trial whose angle really turns further keeps frames beyond +-180 deg: continuity first
   (a posture prior averages angles, and a jump of 360 deg would be scored as a motion).

Where the arm passes through the hanging posture the canonical plane of elevation and axial
rotation jump by 180 deg (the chart is discontinuous there, the posture is not); the
convention-free errors of :mod:`rhubm_qp.evaluate.measures` are unaffected by the choice.

On angles already canonical the result is the input, bit for bit: 126 of the 128 shipped UE
ADL trials (elevation 12-109 deg, continuous); the two others are ADL001's right forward reach
(trials 1 and 2), whose pronation the marker pipeline centred at -178 deg (median within 180 deg
of the Table 3.8 range's centre) and which read +182 deg here.

Applied where a trial is read for evaluation, training and measuring
(:func:`rhubm_qp.datasets.trial_cache.load_trial`), not inside the marker pipeline, so that the
measured-trial cache's keys, which hash the pipeline's code, stay valid.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from rhubm_qp.exceptions import ConventionError

Array = NDArray[np.float64]

#: The shoulder's plane of elevation, elevation and axial rotation (0-based columns of q).
PLANE, ELEVATION, AXIAL = 3, 4, 5


def canonical_angles(q: Array) -> Array:
    """Canonical joint angles (module docstring) of a trial's postures (N, 10) [rad] in time
    order; NaN rows stay NaN. A new array; the input is not changed.

    Raises:
        ConventionError: ``q`` is not (N, 10).
    """
    arr = np.array(q, dtype=float)
    if arr.ndim != 2 or arr.shape[1] != 10:
        raise ConventionError(f"canonical_angles: expected postures (N, 10), got {arr.shape}")
    from rhubm_qp.body.anatomical_ranges import anatomical_ranges

    ranges = anatomical_ranges()
    lower, upper = ranges.lower, ranges.upper
    flip = arr[:, ELEVATION] < 0.0  # NaN compares False
    if flip.any():
        arr[flip, PLANE] += np.pi
        arr[flip, ELEVATION] *= -1.0
        arr[flip, AXIAL] += np.pi
    for j in range(arr.shape[1]):
        column = arr[:, j]
        ok = np.isfinite(column)
        if not ok.any():
            continue
        values = np.unwrap(column[ok])
        turns = np.floor((np.median(values) + np.pi) / (2.0 * np.pi))
        inside = {
            k: int(np.count_nonzero((values - 2.0 * np.pi * k >= lower[j]) &
                                    (values - 2.0 * np.pi * k <= upper[j])))
            for k in (turns, turns - 1.0, turns + 1.0)
        }  # fmt: skip
        turns = max(inside, key=lambda k: inside[k])  # the first (the median's) among equals
        if turns:
            values = values - 2.0 * np.pi * turns
        column[ok] = values
    return arr


def needs_canonical(q: Array) -> bool:
    """True if :func:`canonical_angles` would change ``q`` (N, 10)."""
    arr = np.asarray(q, dtype=float)
    return not np.array_equal(canonical_angles(arr), arr, equal_nan=True)


__all__ = ["canonical_angles", "needs_canonical"]
