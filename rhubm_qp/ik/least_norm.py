"""Least-norm and weighted-least-norm IK steps (dissertation sections 6.1.1-6.1.2).

LN (eqs. 6.2-6.4)::

    dq = J^+ dx,    J^+ = J^T (J J^T)^-1

WLN (Whitney; Chan and Dubey; eqs. 6.9-6.10), with ``W = diag(w)`` [kg] and ``w > 0``::

    dq = W^-1 J^T (J W^-1 J^T)^-1 dx

which minimises ``dq^T W dq`` subject to ``J dq = dx``. ``dx`` is the 6-vector ``[m; rad]``
of :func:`rhubm_qp.body.rotations.pose_error`; ``J`` the geometric hand Jacobian (linear rows
first).
A weight of ``inf`` freezes its joint (``W^-1 = 0``).

**Damping near singularities.** Let ``s_min`` be the smallest singular value of the weighted
Jacobian ``J W^-1/2`` (of ``J`` for LN). Below :data:`DAMPING_THRESHOLD` (eps) the inverse is
replaced by the damped least-squares one ``(J W^-1 J^T + lambda^2 I)^-1`` with the variable
damping of Nakamura and Hanafusa (1986) / Maciejewski and Klein (1988)::

    lambda^2 = (1 - (s_min / eps)^2) lambda_max^2    for s_min < eps,  0 otherwise

with ``lambda_max =`` :data:`DAMPING_MAX`. So away from singularities the step is exactly eq.
6.4 / 6.10, and at a singularity its size stays bounded (``|dq_W| <= |dx| / (2 lambda)``).
The singular values carry the Jacobian's mixed units (m/rad for the linear rows, 1 for the
angular rows, divided by sqrt(kg) when weighted). Over 20 000 uniform random postures inside
the default limits (1.75 m, 70 kg), ``s_min`` of ``J`` had its 0.1 % quantile at 0.044 and of
``J W_link^-1/2`` at 0.020: eps = 0.02 damps only the genuinely near-singular ones.

The step is solved through one symmetric eigen-decomposition of the 6 x 6 matrix
``J W^-1 J^T`` (the LAPACK routine of ``numpy.linalg.eigh``, about 4 us), which gives ``s_min``
for the switch and the (damped) inverse together; no pseudo-inverse or SVD of ``J``. Without damping
(``damping=None``), ``s_min <= SINGULAR_RCOND s_max`` raises instead of returning a huge step.

This module is the closed-form math; the step methods on it, :class:`~rhubm_qp.ik.LN`,
:class:`~rhubm_qp.ik.WLN` and :class:`~rhubm_qp.ik.WLNCWM`, are :mod:`rhubm_qp.ik.closed_form`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from rhubm_qp.exceptions import TrackingError

Array = NDArray[np.float64]

__all__ = [
    "DAMPING_MAX",
    "DAMPING_THRESHOLD",
    "SINGULAR_RCOND",
    "VARIABLE_DAMPING",
    "Damping",
    "DampingSpec",
    "StepSolution",
    "inverse_weights",
    "ln_step",
    "solve_step",
    "solve_unchecked",
    "wln_step",
]

#: eps: damping switches on when the smallest singular value of J W^-1/2 is below this.
DAMPING_THRESHOLD = 0.02
#: lambda_max: the damping factor reached at s_min = 0.
DAMPING_MAX = 0.05
#: Without damping, s_min <= SINGULAR_RCOND * s_max is a singular Jacobian (raises).
SINGULAR_RCOND = 1e-6


@dataclass(frozen=True)
class Damping:
    """Variable damping ``lambda^2 = (1 - (s_min / eps)^2) lambda_max^2`` for ``s_min < eps``.

    Attributes:
        threshold: eps, in the units of the singular values of ``J W^-1/2``.
        lambda_max: Damping factor at ``s_min = 0``.
    """

    threshold: float = DAMPING_THRESHOLD
    lambda_max: float = DAMPING_MAX

    def __post_init__(self) -> None:
        if not (self.threshold > 0.0 and self.lambda_max > 0.0):
            raise TrackingError(
                f"Damping: threshold and lambda_max must be > 0, got {self.threshold!r}, "
                f"{self.lambda_max!r}"
            )

    def lambda_squared(self, s_min: float) -> float:
        """``lambda^2`` for a smallest singular value ``s_min`` (0 at or above eps)."""
        if s_min >= self.threshold:
            return 0.0
        ratio = s_min / self.threshold
        return (1.0 - ratio * ratio) * self.lambda_max * self.lambda_max


#: The damping the method objects use by default.
VARIABLE_DAMPING = Damping()

#: None: exact eq. 6.4/6.10; a float: constant damping factor lambda; a Damping: variable.
DampingSpec = Damping | float | None


class StepSolution(NamedTuple):
    """A solved step: ``dq`` [rad], whether damping was on, ``s_min`` and ``lambda^2``."""

    dq: Array
    damped: bool
    min_singular_value: float
    lambda_squared: float


def solve_unchecked(j: Array, dx: Array, inv_w: Array | None, damping: DampingSpec) -> StepSolution:
    """:func:`solve_step` for a validated Jacobian (6, 10), error (6,) and inverse weights
    ``W^-1`` (10,) (None: all ones): the step methods' hot path, no input checks."""
    jw = j if inv_w is None else j * inv_w  # J W^-1
    gram = jw @ j.T  # J W^-1 J^T = (J W^-1/2)(J W^-1/2)^T: eigenvalues s_i^2
    # numpy's public eigh, not its private LAPACK gufunc: about 3 us slower per step, but it
    # raises on failure instead of returning NaN, and no private numpy API can break it.
    try:
        s2, vectors = np.linalg.eigh(gram)
    except np.linalg.LinAlgError:
        raise TrackingError(
            "eigen-decomposition of J W^-1 J^T failed (non-finite Jacobian or weights?)"
        ) from None
    s_min = math.sqrt(max(float(s2[0]), 0.0))
    if damping is None:
        if not s_min > SINGULAR_RCOND * math.sqrt(max(float(s2[-1]), 0.0)):
            raise TrackingError(
                f"the (weighted) Jacobian is singular (smallest singular value {s_min:.2e}): "
                "J W^-1 J^T cannot be inverted; use damping (the method objects' default)"
            )
        lam2 = 0.0
    elif isinstance(damping, Damping):
        lam2 = damping.lambda_squared(s_min)
    else:
        lam2 = float(damping) ** 2
    y = vectors @ ((dx @ vectors) / (s2 + lam2))
    dq = jw.T @ y
    solution = StepSolution(dq, lam2 > 0.0, s_min, lam2)
    # One sum catches any NaN/inf in dq (a step is never silently zeroed or NaN).
    if not math.isfinite(float(dq.sum())):
        raise TrackingError(
            "the step is not finite (singular Jacobian without damping, or non-finite "
            "Jacobian, error or weights)"
        )
    return solution


def _check(j: Any, dx: Any) -> tuple[Array, Array]:
    jac = np.asarray(j, dtype=float)
    err = np.asarray(dx, dtype=float).reshape(-1)
    if jac.ndim != 2 or err.shape != (jac.shape[0],):
        raise TrackingError(
            f"expected J of shape (m, n) and dx of shape (m,), got {jac.shape} and {np.shape(dx)}"
        )
    if not (np.all(np.isfinite(jac)) and np.all(np.isfinite(err))):
        raise TrackingError("J and dx must be finite")
    return jac, err


def _weights(w: Any, n: int) -> Array:
    weights = np.asarray(w, dtype=float).reshape(-1)
    if weights.shape != (n,) or np.any(np.isnan(weights)) or np.any(weights <= 0.0):
        raise TrackingError(
            f"weights: expected {n} values > 0 (inf freezes a joint), got "
            f"{np.array2string(weights)}"
        )
    return weights


def inverse_weights(weights: Array) -> Array:
    """``W^-1`` diagonal; an infinite weight gives 0 (a frozen joint)."""
    with np.errstate(divide="ignore"):
        return 1.0 / weights


def solve_step(
    j: Any, dx: Any, w: Any = None, damping: DampingSpec = VARIABLE_DAMPING
) -> StepSolution:
    """The (weighted, damped) least-norm step with its diagnostics.

    Args:
        j: Jacobian (m, n).
        dx: Task-space error (m,) [m; rad].
        w: Joint weights (n,) > 0, or None for LN.
        damping: None (exact eqs. 6.4/6.10; raises at a singularity), a constant damping
            factor lambda, or a :class:`Damping` (variable, the default).

    Raises:
        TrackingError: Bad shapes, non-finite inputs, non-positive weights, or a singular
            Jacobian with ``damping=None``.
    """
    jac, err = _check(j, dx)
    inv_w = None if w is None else inverse_weights(_weights(w, jac.shape[1]))
    return solve_unchecked(jac, err, inv_w, damping)


def ln_step(j: Any, dx: Any, damping: DampingSpec = None) -> Array:
    """LN step ``J^T (J J^T)^-1 dx`` [rad] (eq. 6.4); see :func:`solve_step` for ``damping``."""
    return solve_step(j, dx, None, damping).dq


def wln_step(j: Any, dx: Any, w: Any, damping: DampingSpec = None) -> Array:
    """WLN step ``W^-1 J^T (J W^-1 J^T)^-1 dx`` [rad], ``W = diag(w)`` (eq. 6.10)."""
    return solve_step(j, dx, w, damping).dq
