"""A linear limit on the joint angles: ``lower <= c . q <= upper`` (the shoulder's axial
rotation ``q4 + q6``)."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

from rhubm_qp.body.anatomical_ranges import AXIAL_ROTATION_DEG, AXIAL_ROTATION_JOINTS
from rhubm_qp.body.joints import NUM_JOINTS
from rhubm_qp.exceptions import TaskDefinitionError
from rhubm_qp.limits.limit import Array, Constraint, Limit, empty_constraint

if TYPE_CHECKING:
    from rhubm_qp.body.kinematics import PostureKinematics
    from rhubm_qp.body.model import UpperBodyModel
    from rhubm_qp.criteria.step_state import StepState

#: Slack [rad] on the linear limit when counting postures outside it (the solver's tolerance).
LINEAR_LIMIT_TOL = 1e-9


class LinearJointLimit(Limit):
    r"""Keep a linear combination of the joints in a range: ``lower <= c . (q + dq) <= upper``.

    Two rows ``[c; -c] dq <= [upper - c.q; c.q - lower]``; as for
    :class:`~rhubm_qp.limits.JointPositionLimit`, a posture already outside may stay or move
    back, never further out (the right-hand side is at least 0), so the limit alone never makes
    the QP infeasible. :func:`axial_rotation_limit` is the shoulder's axial rotation.

    Args:
        model: The model, for :func:`mink.solve_ik` only (see :class:`~rhubm_qp.limits.Limit`).
        coefficients: ``c`` (10,), finite, not all zero.
        lower, upper: The range of ``c . q`` [rad], ``lower < upper`` (either may be infinite).
        name: What the combination is (messages).
        activation: Give the rows only when ``c . q`` is within this distance [rad] of a bound
            (None: always). Exact as long as no step changes ``c . q`` by more (the QP then
            skips rows that cannot bind): with velocity limits it is known, e.g. ``qp_human``'s
            shoulder changes ``q4 + q6`` by at most 8.4 deg per point.
    """

    def __init__(
        self,
        model: UpperBodyModel | None = None,
        coefficients: Any = None,
        lower: float = -math.inf,
        upper: float = math.inf,
        name: str = "linear",
        activation: float | None = None,
    ) -> None:
        super().__init__(model)
        try:
            c = np.asarray(coefficients, dtype=float).reshape(NUM_JOINTS)
        except (TypeError, ValueError):
            raise TaskDefinitionError(
                f"LinearJointLimit coefficients: expected 10 numbers, got {coefficients!r}"
            ) from None
        if not np.all(np.isfinite(c)) or not np.any(c):
            raise TaskDefinitionError(
                f"LinearJointLimit coefficients: expected finite, not all zero, got {c}"
            )
        lo, hi = float(lower), float(upper)
        if math.isnan(lo) or math.isnan(hi) or not lo < hi:
            raise TaskDefinitionError(
                f"LinearJointLimit: expected lower < upper, got {lower!r}, {upper!r}"
            )
        if activation is not None and not (math.isfinite(activation) and activation > 0):
            raise TaskDefinitionError(
                f"LinearJointLimit activation: expected a distance > 0 [rad] or None, got "
                f"{activation!r}"
            )
        self.coefficients = c
        self.lower, self.upper = lo, hi
        self.name = str(name)
        self.activation = activation
        self._rows = np.vstack([c, -c])
        self._empty = empty_constraint()

    def value(self, q: Any) -> Array:
        """``c . q`` [rad] of postures (..., 10)."""
        return np.asarray(q, dtype=float) @ self.coefficients

    def outside(self, q: Any, tol: float = LINEAR_LIMIT_TOL) -> Any:
        """True for the postures (..., 10) outside the range (beyond ``tol``)."""
        v = self.value(q)
        return (v < self.lower - tol) | (v > self.upper + tol)

    def inequalities(
        self, kinematics: PostureKinematics, dt: float, state: StepState | None = None
    ) -> Constraint:
        v = float(self.coefficients @ kinematics.q)
        up, down = self.upper - v, v - self.lower
        if self.activation is not None and min(up, down) > self.activation:
            return self._empty  # far from both bounds: no step of this size can reach one
        h = np.array([max(0.0, up), max(0.0, down)])
        return Constraint(G=self._rows.copy(), h=h)

    def constraint_values(
        self, kinematics: PostureKinematics, state: StepState | None = None
    ) -> Array:
        """``[c.q; -c.q]``: the rows ``[c; -c]`` are their derivatives."""
        v = float(self.coefficients @ kinematics.q)
        return np.array([v, -v])

    def __repr__(self) -> str:
        return (
            f"LinearJointLimit({self.name}: {math.degrees(self.lower):.1f} <= c.q <= "
            f"{math.degrees(self.upper):.1f} deg)"
        )


def axial_rotation_limit(
    lower_deg: float = AXIAL_ROTATION_DEG[0],
    upper_deg: float = AXIAL_ROTATION_DEG[1],
    activation: float | None = None,
) -> LinearJointLimit:
    """The humeral axial rotation ``q4 + q6`` kept between ``lower_deg`` and ``upper_deg``
    (default: AAOS external 90, internal 70; :mod:`rhubm_qp.body.anatomical_ranges`);
    ``activation`` as :class:`LinearJointLimit`'s [rad]."""
    c = np.zeros(NUM_JOINTS)
    c[list(AXIAL_ROTATION_JOINTS)] = 1.0
    return LinearJointLimit(
        coefficients=c,
        lower=math.radians(lower_deg),
        upper=math.radians(upper_deg),
        name="shoulder axial rotation q4 + q6",
        activation=activation,
    )


__all__ = ["LINEAR_LIMIT_TOL", "LinearJointLimit", "axial_rotation_limit"]
