"""The joint-limit potential ``H(q)`` of eq. 6.12 as a soft cost."""

from __future__ import annotations

from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from rhubm_qp.body.validation import nonnegative
from rhubm_qp.exceptions import TaskDefinitionError
from rhubm_qp.tasks.task import Array, Objective, Task

if TYPE_CHECKING:
    from rhubm_qp.body.joint_ranges import JointRanges
    from rhubm_qp.body.kinematics import PostureKinematics
    from rhubm_qp.body.model import UpperBodyModel
    from rhubm_qp.criteria.step_state import StepState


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
    term is positive semi-definite. The limits are those of the step's model
    (``kinematics.model``).

    **At or outside a limit** ``H`` is undefined; ``q`` is first clamped to
    ``[qmin + margin r, qmax - margin r]``, so the term there is that of a posture just inside
    the range: a strong push back in.

    As a mink task its error and Jacobian are ``e = D^-1/2 H'`` and ``J = D^1/2`` with
    ``D = weight diag H''`` (a Taylor model, not ``d e / d q``: ``jacobian_is_derivative`` is
    False); it gives mink the dense objective above.

    Args:
        model: The model, for :func:`mink.solve_ik` only (see :class:`~rhubm_qp.tasks.Task`).
        weight: Weight of the potential >= 0.
        margin: Fraction of each range kept as the clamping margin, in (0, 0.5).
    """

    k: int = 10
    jacobian_is_derivative = False

    def __init__(
        self, model: UpperBodyModel | None = None, weight: float = 1.0, margin: float = 1e-3
    ) -> None:
        super().__init__(model, np.ones(10))
        self.weight = nonnegative(weight, "JointLimitPotentialTask weight", TaskDefinitionError)
        if not 0.0 < margin < 0.5:
            raise TaskDefinitionError(
                f"JointLimitPotentialTask margin: expected in (0, 0.5), got {margin!r}"
            )
        self.margin = float(margin)
        self._ranges: JointRanges | None = None
        self._bounds = (np.zeros(10), np.ones(10), np.zeros(10), np.ones(10))

    def _limits(self, model: UpperBodyModel) -> tuple[Array, Array, Array, Array]:
        """The model's limits and the clamping bounds (computed once per set of ranges)."""
        if model.ranges is not self._ranges:
            lower, upper = model.lower, model.upper
            span = upper - lower
            self._bounds = (lower, upper, lower + self.margin * span, upper - self.margin * span)
            self._ranges = model.ranges
        return self._bounds

    def derivatives(self, q: Array, model: UpperBodyModel | None = None) -> PotentialDerivatives:
        """:func:`potential_derivatives` at ``q`` clamped into the range of ``model``'s limits
        (default: the task's model)."""
        chosen = self.model if model is None else model
        if chosen is None:
            raise TaskDefinitionError("JointLimitPotentialTask.derivatives: which model's limits?")
        lower, upper, low, high = self._limits(chosen)
        return potential_derivatives(np.clip(q, low, high), lower, upper)

    def objective(self, kinematics: PostureKinematics, state: StepState | None = None) -> Objective:
        d = self.derivatives(kinematics.q, kinematics.model)
        return Objective(np.diag(self.weight * d.curvature), self.weight * d.gradient)

    def error_and_jacobian(
        self, kinematics: PostureKinematics, state: StepState | None = None
    ) -> tuple[Array, Array]:
        d = self.derivatives(kinematics.q, kinematics.model)
        root = np.sqrt(self.weight * d.curvature)
        safe = np.where(root > 0.0, root, 1.0)
        return np.where(root > 0.0, self.weight * d.gradient / safe, 0.0), np.diag(root)

    def __repr__(self) -> str:
        return f"JointLimitPotentialTask(weight={self.weight}, margin={self.margin})"
