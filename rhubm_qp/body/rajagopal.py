"""The Rajagopal 2016 OpenSim model's coordinate ranges, the in-range choice among equivalent
coordinate sets, and a report of the frames that stay outside.

**Ranges.** :data:`RAJAGOPAL_RANGES` holds the right-side ``range`` and ``locked`` properties
of ``Models/Rajagopal/Rajagopal2016.osim`` (opensim-org/opensim-models; Rajagopal et al. 2016,
IEEE TBME 63(10)), copied here because the model is not available offline:

====================  =================  ========================
coordinate            range [deg]        note
====================  =================  ========================
lumbar_extension      -90 .. 90
lumbar_bending        -90 .. 90
lumbar_rotation       -90 .. 90
arm_flex_r            -90 .. 90
arm_add_r             -120 .. 90         negative: abduction
arm_rot_r             -90 .. 90
elbow_flex_r          0 .. 150
pro_sup_r             0 .. 90            0: palm forward
wrist_flex_r          -70 .. 70          locked at 0
wrist_dev_r           -25 .. 35          locked at 0
====================  =================  ========================

Every coordinate is ``clamped``: OpenSim's ``Coordinate.setValue`` and the AnalyzeTool move a
value outside its range onto the bound, and a locked coordinate stays at 0 whatever a motion
file says (unlock it in the GUI's Coordinates panel to see the wrist).

**Equivalent coordinates.** The torso (``lumbar_*``) and the humerus (``arm_*``) are body-fixed
Z-X-Y sequences ``R = Rz(a) Rx(b) Ry(c)``. Every (a, b, c) giving the same R is one of
``(a + 2 pi i, b + 2 pi j, c + 2 pi k)`` or ``(a + pi + 2 pi i, pi - b + 2 pi j, c + pi + 2 pi k)``,
and at ``b = +-pi/2`` (gimbal lock) only ``a + c`` (``b = pi/2``) or ``a - c`` (``b = -pi/2``)
is fixed. :func:`in_range_zxy` searches all of them (i, j, k in -1, 0, 1, both branches, and the
even split at gimbal lock) and keeps the set with the least excursion beyond the ranges, the
principal branch first among ties. An arm abducted 110 deg in the frontal plane is thus
written ``arm_flex_r = 0, arm_add_r = -110, arm_rot_r = 0`` instead of the principal branch's
``180, -70, 180``, which OpenSim would clamp to ``90, -70, 90``. Single-axis coordinates
(elbow, pronation, wrist) are equivalent only up to 2 pi, searched the same way. Where no
equivalent lies inside (pronation past 90 deg, the locked wrist), the value is kept and
:func:`range_excursions` says where.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np
from numpy.typing import ArrayLike, NDArray

Array = NDArray[np.float64]

#: (lower, upper) [rad] of the right-side coordinates of Rajagopal2016.osim (module docstring).
RAJAGOPAL_RANGES: Mapping[str, tuple[float, float]] = MappingProxyType(
    {
        "lumbar_extension": (-1.57079633, 1.57079633),
        "lumbar_bending": (-1.57079633, 1.57079633),
        "lumbar_rotation": (-1.57079633, 1.57079633),
        "arm_flex_r": (-1.57079633, 1.57079633),
        "arm_add_r": (-2.0943951, 1.57079633),
        "arm_rot_r": (-1.57079633, 1.57079633),
        "elbow_flex_r": (0.0, 2.618),
        "pro_sup_r": (0.0, 1.57079633),
        "wrist_flex_r": (-1.22173048, 1.22173048),
        "wrist_dev_r": (-0.43633231, 0.61086524),
    }
)
#: Coordinates locked (at 0) in Rajagopal2016.osim.
RAJAGOPAL_LOCKED: frozenset[str] = frozenset({"wrist_flex_r", "wrist_dev_r"})

#: |cos b| below which a Z-X-Y triple counts as gimbal-locked: re-splitting a and c there moves
#: the segment by at most 2 pi times this [rad].
GIMBAL_COS = 1e-10

_SHIFTS = np.array([0.0, -2.0 * np.pi, 2.0 * np.pi])


def _excess(values: Array, lower: Array, upper: Array) -> Array:
    """Distance [rad] of each value beyond [lower, upper] (0 inside), summed on the last axis."""
    return np.sum(np.maximum(lower - values, 0.0) + np.maximum(values - upper, 0.0), axis=-1)


def in_range_zxy(angles: ArrayLike, lower: ArrayLike, upper: ArrayLike) -> Array:
    """The equivalent Z-X-Y triple closest to the ranges, per frame.

    Args:
        angles: (N, 3) or (3,) body-fixed Z-X-Y angles (a, b, c) [rad] of ``Rz(a) Rx(b) Ry(c)``.
        lower, upper: (3,) ranges [rad].

    Returns:
        (N, 3) or (3,) angles of the same rotation (to rounding; at gimbal lock to
        ``2 pi GIMBAL_COS``) with the least summed excursion beyond the ranges; the input
        itself where it is already inside or nothing is better.
    """
    arr = np.asarray(angles, dtype=float)
    single = arr.ndim == 1
    abc = np.atleast_2d(arr)
    lo, hi = np.asarray(lower, float), np.asarray(upper, float)
    # the principal branch wins every tie, so frames already inside keep it: search the others
    outside = ~(_excess(abc, lo, hi) == 0.0)
    if not outside.all():
        out = abc.copy()
        if outside.any():
            out[outside] = in_range_zxy(abc[outside], lo, hi)
        return out[0] if single else out
    a, b, c = abc[:, 0], abc[:, 1], abc[:, 2]
    branches = [np.stack([a, b, c], -1), np.stack([a + np.pi, np.pi - b, c + np.pi], -1)]
    # gimbal lock: b = +pi/2 fixes a + c, b = -pi/2 fixes a - c; split it evenly
    sign = np.sign(np.sin(b))
    fixed = _wrap(a + sign * c)
    branches.append(np.stack([fixed / 2.0, b, sign * fixed / 2.0], -1))
    candidates = []
    for k, base in enumerate(branches):
        for da in _SHIFTS:
            for db in _SHIFTS:
                for dc in _SHIFTS:
                    cand = base + np.array([da, db, dc])
                    if k == 2:  # only where the lock is exact enough
                        cand = np.where((np.abs(np.cos(b)) < GIMBAL_COS)[:, None], cand, np.nan)
                    candidates.append(cand)
    stack = np.stack(candidates, 1)  # (N, C, 3), principal first
    cost = np.where(np.isnan(stack[..., 0]), np.inf, _excess(stack, lo, hi))
    best = np.argmin(cost, axis=1)  # first minimum: the principal branch wins ties
    out = stack[np.arange(abc.shape[0]), best]
    return out[0] if single else out


def in_range_single(values: ArrayLike, lower: float, upper: float) -> Array:
    """``values`` [rad] shifted by a multiple of 2 pi into [lower, upper] where that helps."""
    v = np.asarray(values, dtype=float)
    stack = v[..., None] + _SHIFTS
    cost = _excess(stack[..., None], np.array([lower]), np.array([upper]))
    pick = np.argmin(cost, axis=-1)
    return np.take_along_axis(stack, pick[..., None], -1)[..., 0]


def _wrap(a: Array) -> Array:
    return (np.asarray(a) + np.pi) % (2.0 * np.pi) - np.pi


def as_shown(values: ArrayLike, names: Sequence[str]) -> Array:
    """What ``Rajagopal2016.osim`` shows of coordinates (..., K) [rad] named ``names`` (e.g.
    :data:`rhubm_qp.body.conventions.OPENSIM_NAMES`): each value clamped onto its range
    (``clamped = true``, as ``Coordinate.setValue`` and the AnalyzeTool do) and the locked
    wrist at 0; columns without a range are kept."""
    v = np.array(values, dtype=float)
    for j, name in enumerate(names):
        if name in RAJAGOPAL_LOCKED:
            v[..., j] = 0.0
        elif name in RAJAGOPAL_RANGES:
            lo, hi = RAJAGOPAL_RANGES[name]
            v[..., j] = np.clip(v[..., j], lo, hi)
    return v


@dataclass(frozen=True)
class RangeExcursion:
    """Frames of one coordinate outside a model's range (or the coordinate locked there).

    Attributes:
        coordinate: The coordinate's name.
        lower, upper: Its range [rad].
        locked: True when the model locks the coordinate (at 0).
        frames: How many frames lie outside the range.
        total: How many frames there are.
        minimum, maximum: Extremes of the values [rad].
        intervals: Time intervals [s] (first, last frame time) of consecutive frames outside.
    """

    coordinate: str
    lower: float
    upper: float
    locked: bool
    frames: int
    total: int
    minimum: float
    maximum: float
    intervals: tuple[tuple[float, float], ...]

    def describe(self) -> str:
        """One line, degrees, without '=' (it goes into .mot headers)."""
        lo, hi = np.rad2deg([self.lower, self.upper])
        vmin, vmax = np.rad2deg([self.minimum, self.maximum])
        text = (
            f"{self.coordinate}: {self.frames} of {self.total} frames outside {lo:.0f}..{hi:.0f} "
            f"deg (values {vmin:.1f}..{vmax:.1f} deg)"
        )
        if self.intervals:
            spans = [f"{t0:.2f}-{t1:.2f}" for t0, t1 in self.intervals[:6]]
            more = f" and {len(self.intervals) - 6} more" if len(self.intervals) > 6 else ""
            text += ", t " + ", ".join(spans) + more + " s"
        if self.locked:
            text += "; locked at 0 in the model, so every frame shows 0 unless it is unlocked"
        return text


def range_excursions(
    time: ArrayLike,
    values: ArrayLike,
    names: Sequence[str],
    ranges: Mapping[str, tuple[float, float]],
    locked: Iterable[str] = (),
    tol: float = 1e-9,
) -> list[RangeExcursion]:
    """The coordinates of ``values`` that leave ``ranges`` or are locked, in column order.

    Args:
        time: (N,) [s].
        values: (N, K) [rad], columns named by ``names``.
        ranges: (lower, upper) [rad] per coordinate; columns without a range are skipped.
        locked: Coordinates the model locks; listed even where inside the range.
        tol: Slack [rad] on the bounds (values written with 12 digits stay inside).
    """
    t = np.asarray(time, dtype=float)
    v = np.asarray(values, dtype=float)
    locked = set(locked)
    out = []
    for j, name in enumerate(names):
        if name not in ranges:
            continue
        lo, hi = ranges[name]
        outside = (v[:, j] < lo - tol) | (v[:, j] > hi + tol)
        if not outside.any() and name not in locked:
            continue
        out.append(
            RangeExcursion(
                coordinate=name,
                lower=float(lo),
                upper=float(hi),
                locked=name in locked,
                frames=int(np.count_nonzero(outside)),
                total=int(v.shape[0]),
                minimum=float(np.min(v[:, j])) if v.size else np.nan,
                maximum=float(np.max(v[:, j])) if v.size else np.nan,
                intervals=_intervals(t, outside),
            )
        )
    return out


def _intervals(t: Array, mask: NDArray[np.bool_]) -> tuple[tuple[float, float], ...]:
    if not mask.any():
        return ()
    edges = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    starts, stops = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1
    return tuple((float(t[s]), float(t[e])) for s, e in zip(starts, stops, strict=True))
