"""Joint-limit avoidance weights (dissertation section 6.1.2.2, eqs. 6.12-6.17)."""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from rhubm_qp.body.joints import NUM_JOINTS
from rhubm_qp.body.validation import as_configuration, nonnegative
from rhubm_qp.exceptions import JointLimitError

Array = NDArray[np.float64]

#: The finite stand-in for the "infinite" joint-limit weight of a joint at or beyond a limit
#: (cases C3 of eq. 6.17, and C1 ever closer to a limit) [same units as k |dH/dq|].
JOINT_LIMIT_WEIGHT_CAP = 1.0e6


class JointLimitPotential(NamedTuple):
    """``H`` (float or (N,)) and ``dH/dq`` ((10,) or (N, 10)) [1/rad] of eqs. 6.12 and 6.14."""

    value: Any
    gradient: Array


def _limits(lower: Any, upper: Any) -> tuple[Array, Array]:
    lo, hi = np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)
    if lo.shape != (NUM_JOINTS,) or hi.shape != (NUM_JOINTS,):
        raise JointLimitError(
            f"lower/upper: expected 10 limits each [rad], got shapes {lo.shape} and {hi.shape}"
        )
    bad = ~(np.isfinite(lo) & np.isfinite(hi) & (lo < hi))
    if np.any(bad):
        i = int(np.argmax(bad))
        raise JointLimitError(
            f"joint {i}: expected finite limits with lower < upper, got {lo[i]!r} .. {hi[i]!r}"
        )
    return lo, hi


def _slope(q: Array, lower: Array, upper: Array) -> tuple[Array, NDArray[np.bool_], Array]:
    """dH/dq (N, 10) (+-inf at or beyond a limit), the inside-mask and the gap
    ``(qmax - q)(q - qmin)``. Call under ``np.errstate`` (masked-out divisions may warn)."""
    gap = (upper - q) * (q - lower)
    inside = gap > 0.0
    centre = 2.0 * q - upper - lower
    span2 = (upper - lower) ** 2
    slope: Array = np.where(inside, span2 * centre / (4 * gap * gap), np.copysign(np.inf, centre))
    return slope, inside, gap


def joint_limit_potential(q: Any, lower: Any, upper: Any) -> JointLimitPotential:
    """Chan and Dubey's joint-limit potential and its gradient (eqs. 6.12, 6.14).

    ``H = sum_i 1/4 (qmax_i - qmin_i)^2 / ((qmax_i - q_i)(q_i - qmin_i))`` (the printed eq. 6.12
    squares ``(qmax - q)`` by mistake; this is the form whose derivative is eq. 6.14) and
    ``dH/dq_i = (qmax-qmin)^2 (2 q_i - qmax - qmin) / (4 (qmax-q_i)^2 (q_i-qmin)^2)``.
    ``dH/dq_i`` is 0 at mid-range and grows without bound toward either limit.

    Args:
        q: Joint angles [rad], (10,) or (N, 10).
        lower, upper: Joint limits [rad], (10,) each.

    Returns:
        ``(H, dH/dq)``; defined only strictly inside the limits: a joint at or beyond a limit
        makes ``H = inf`` and its ``dH/dq_i = +-inf`` (no NaN).

    Raises:
        JointLimitError: Limits not (10,), not finite or not ``lower < upper``.
    """
    arr, single = as_configuration(q)
    lo, hi = _limits(lower, upper)
    with np.errstate(divide="ignore", over="ignore", invalid="ignore"):
        slope, inside, gap = _slope(arr, lo, hi)
        terms = np.where(inside, 0.25 * (hi - lo) ** 2 / gap, np.inf)
    total = terms.sum(axis=1)
    if single:
        return JointLimitPotential(float(total[0]), slope[0])
    return JointLimitPotential(total, slope)


def _joint_limit_weights(
    q: Array, lower: Array, upper: Array, k: float, q_prev: Array | None
) -> Array:
    if k == 0.0:
        return np.zeros(q.shape)
    with np.errstate(divide="ignore", over="ignore", invalid="ignore"):
        slope, inside, _ = _slope(q, lower, upper)
        magnitude = np.abs(slope)  # +inf at or beyond a limit
        weights = np.minimum(k * magnitude, JOINT_LIMIT_WEIGHT_CAP)  # C1, eq. 6.15; C3 cap
        if q_prev is None:
            return weights
        previous = np.abs(_slope(q_prev, lower, upper)[0])
        moving_away = inside & (magnitude < previous)  # C2, eq. 6.16 (also: back inside)
        weights = np.where(moving_away, 0.0, weights)
        if not inside.all():  # C4: beyond a limit, but less far than before
            violation = np.maximum(np.maximum(lower - q, q - upper), 0.0)
            before = np.maximum(np.maximum(lower - q_prev, q_prev - upper), 0.0)
            weights = np.where(~inside & (violation < before), 0.0, weights)
    return weights


def joint_limit_weights(
    q: Any, lower: Any, upper: Any, k: float = 1.0, q_prev: Any = None
) -> Array:
    """Joint-limit-avoidance weights (section 6.1.2.2, eqs. 6.13-6.17), (10,) or (N, 10).

    Inside the limits, ``w_i = k |dH/dq_i|`` while ``|dH/dq_i|`` grows from ``q_prev`` to ``q``
    (the joint moves toward a limit, or stays put: C1, eq. 6.15) and ``w_i = 0`` while it shrinks
    (moving away: C2, eq. 6.16). Without ``q_prev`` every joint counts as approaching its limit
    (the cautious choice). Finite weights are capped at :data:`JOINT_LIMIT_WEIGHT_CAP`.

    At or beyond a limit (the dissertation's cases C3/C4, which its fine steps never met):
    ``w_i = JOINT_LIMIT_WEIGHT_CAP`` (a finite "infinity", C3) unless the joint is coming back
    (its distance beyond the limit shrank since ``q_prev``: C4, ``w_i = 0``). A joint coming
    back inside from beyond a limit is moving away from it: 0. Never inf or NaN.

    Args:
        q: Joint angles [rad], (10,) or (N, 10).
        lower, upper: Joint limits [rad], (10,).
        k: Gain >= 0 (eq. 6.15); 0 turns the term off (cap included).
        q_prev: The previous posture (10,) or like ``q``, or None.

    Raises:
        JointLimitError: Bad limits or ``k``.
    """
    arr, single = as_configuration(q)
    prev = _previous(q_prev, arr.shape[0])
    out = _joint_limit_weights(arr, *_limits(lower, upper), _gain(k, "k"), prev)
    return out[0] if single else out


def _previous(q_prev: Any, n: int) -> Array | None:
    if q_prev is None:
        return None
    prev = as_configuration(q_prev, "q_prev")[0]
    if prev.shape[0] not in (1, n):
        raise JointLimitError(f"q_prev: expected 1 or {n} postures, got {prev.shape[0]}")
    return prev


def _gain(value: Any, name: str, error: type[Exception] = JointLimitError) -> float:
    """A factor >= 0 (``A``, ``B``, ``k``): the one rule of
    :func:`rhubm_qp.body.validation.nonnegative`, raising ``error``."""
    return nonnegative(value, name, error)
