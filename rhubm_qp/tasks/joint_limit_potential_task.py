"""The joint-limit potential ``H(q)`` of eq. 6.12 as a soft cost."""

from __future__ import annotations

from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from rhubm_qp.exceptions import TaskDefinitionError
from rhubm_qp.tasks.task import Array, Kinematics, Objective, Task

if TYPE_CHECKING:
    from rhubm_qp.model import UpperBodyModel


class PotentialDerivatives(NamedTuple):
    """``H(q)`` summed over the joints, and its per-joint first and second derivatives."""

    value: float
    gradient: Array
    curvature: Array


def potential_derivatives(q: Array, lower: Array, upper: Array) -> PotentialDerivatives:
    r"""The Chan-Dubey potential and its derivatives (eqs. 6.12, 6.14) [1, 1/rad, 1/rad^2].

    With ``r = qmax - qmin``, ``u = qmax - q``, ``v = q - qmin`` and ``f = 2q - qmax - qmin``::

        H_i    = r^2 / (4 u v)
        H_i'   = r^2 f / (4 u^2 v^2)                         (eq. 6.14)
        H_i''  = r^2 (u v + f^2) / (2 u^3 v^3)  > 0 inside the range

    (``q`` strictly inside the limits.)
    """
    r2 = (upper - lower) ** 2
    u = upper - q
    v = q - lower
    f = 2.0 * q - upper - lower
    uv = u * v
    value = float(np.sum(r2 / (4.0 * uv)))
    return PotentialDerivatives(value, r2 * f / (4.0 * uv * uv), r2 * (uv + f * f) / (2.0 * uv**3))


class JointLimitPotentialTask(Task):
    r"""``weight H(q + dq)`` to second order: ``1/2 dq^T (weight diag H'') dq + weight H'^T dq``.

    ``H = sum_i 1/4 (qmax-qmin)^2 / ((qmax-q_i)(q_i-qmin))`` (eq. 6.12 in the form whose
    derivative is eq. 6.14; method.md section 5) is 1 per joint at mid-range and grows without
    bound at a limit, so this cost pushes joints away from their limits softly, as a term of the
    QP rather than as the joint-limit weights of eq. 6.15. ``H`` is convex on each range, so the
    term is positive semi-definite.

    **At or outside a limit** ``H`` is undefined; ``q`` is first clamped to
    ``[qmin + margin r, qmax - margin r]``, so the term there is that of a posture just inside
    the range: a strong push back in.

    As a mink task its error and Jacobian are ``e = D^-1/2 H'`` and ``J = D^1/2`` with
    ``D = weight diag H''``; it gives mink the dense objective above.

    Args:
        model: The model (its limits [rad]).
        weight: Weight of the potential >= 0.
        margin: Fraction of each range kept as the clamping margin, in (0, 0.5).
    """

    k: int = 10

    def __init__(self, model: UpperBodyModel, weight: float = 1.0, margin: float = 1e-3) -> None:
        super().__init__(model, np.ones(10))
        if not (np.isfinite(weight) and weight >= 0.0):
            raise TaskDefinitionError(
                f"JointLimitPotentialTask weight: expected >= 0, got {weight!r}"
            )
        if not 0.0 < margin < 0.5:
            raise TaskDefinitionError(
                f"JointLimitPotentialTask margin: expected in (0, 0.5), got {margin!r}"
            )
        self.weight = float(weight)
        self.margin = float(margin)
        self.lower = model.lower
        self.upper = model.upper
        span = self.upper - self.lower
        self._low = self.lower + margin * span
        self._high = self.upper - margin * span

    def derivatives(self, q: Array) -> PotentialDerivatives:
        """:func:`potential_derivatives` at ``q`` clamped into the range (see the class)."""
        return potential_derivatives(np.clip(q, self._low, self._high), self.lower, self.upper)

    def objective(self, kinematics: Kinematics) -> Objective:
        d = self.derivatives(kinematics.q)
        return Objective(np.diag(self.weight * d.curvature), self.weight * d.gradient)

    def error_and_jacobian(self, kinematics: Kinematics) -> tuple[Array, Array]:
        d = self.derivatives(kinematics.q)
        root = np.sqrt(self.weight * d.curvature)
        safe = np.where(root > 0.0, root, 1.0)
        return np.where(root > 0.0, self.weight * d.gradient / safe, 0.0), np.diag(root)

    def __repr__(self) -> str:
        return f"JointLimitPotentialTask(weight={self.weight}, margin={self.margin})"
