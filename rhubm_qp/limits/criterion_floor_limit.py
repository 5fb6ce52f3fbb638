"""A criterion kept above a floor (or below a ceiling), as a barrier inequality."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any, Literal

import numpy as np

from rhubm_qp.criteria.criterion import Criterion
from rhubm_qp.criteria.registry import as_criterion
from rhubm_qp.exceptions import CriterionError, QPError, TaskDefinitionError
from rhubm_qp.limits.limit import Array, Constraint, Limit

if TYPE_CHECKING:
    from rhubm_qp.body.kinematics import PostureKinematics
    from rhubm_qp.body.model import UpperBodyModel
    from rhubm_qp.criteria import CriterionContext
    from rhubm_qp.criteria.step_state import StepState


class CriterionFloorLimit(Limit):
    r"""Keep a criterion ``f`` above ``bound`` (``side="above"``) or below it (``"below"``).

    The barrier of pink's ``barriers`` (a control barrier function) on ``b(q) = f(q) - bound``
    (``bound - f(q)`` below): the step may use at most the fraction ``gain`` of the margin::

        b(q) + grad b^T dq >= (1 - gain) b(q)    <=>    -grad b^T dq <= gain b(q)

    With ``gain = 1`` this is the linearised ``f(q + dq) >= bound``; smaller gains approach the
    floor more slowly (never crossing it to first order). At a posture already past the bound
    (``b < 0``) the inequality demands a step back of ``gain |b|``; if the hand task cannot
    allow it the QP is infeasible and :class:`rhubm_qp.ik.QPMethod` falls back (its docs).

    Args:
        model: The model, for :func:`mink.solve_ik` only (see :class:`~rhubm_qp.limits.Limit`).
        criterion: A :class:`~rhubm_qp.criteria.Criterion` or its name.
        bound: The floor (or ceiling) [unit of f].
        gain: Fraction of the margin one step may use, in (0, 1].
        context: The criterion's context; None: the step state's.
        side: ``"above"`` (a floor) or ``"below"`` (a ceiling).
    """

    uses_criterion = True

    def __init__(
        self,
        model: UpperBodyModel | None = None,
        criterion: Any = None,
        bound: float = math.nan,
        gain: float = 1.0,
        context: CriterionContext | None = None,
        side: Literal["above", "below"] = "above",
    ) -> None:
        super().__init__(model)
        try:
            resolved = as_criterion(criterion)
        except CriterionError as exc:
            raise TaskDefinitionError(f"CriterionFloorLimit: {exc}") from None
        if not 0.0 < gain <= 1.0:
            raise TaskDefinitionError(f"CriterionFloorLimit gain: expected in (0, 1], got {gain!r}")
        if side not in ("above", "below"):
            raise TaskDefinitionError(
                f"CriterionFloorLimit side: expected 'above' or 'below', got {side!r}"
            )
        if not np.isfinite(bound):
            raise TaskDefinitionError(
                f"CriterionFloorLimit bound: expected a finite number, got {bound!r}"
            )
        self.criterion: Criterion = resolved
        self.bound = float(bound)
        self.gain = float(gain)
        self.context = context
        self.side = side

    def barrier(
        self, kinematics: PostureKinematics, state: StepState | None = None
    ) -> tuple[float, Array]:
        """``b(q)`` (>= 0 where the limit holds) and its gradient (10,) at the posture
        ``kinematics`` holds."""
        context = self.context
        if context is None and state is not None:
            context = state.context
        model, criterion = kinematics.model, self.criterion
        value = criterion.value_at(model, kinematics, context)
        grad = criterion.gradient_at(model, kinematics, context)
        if grad.shape != (10,) or not np.all(np.isfinite(grad)) or not math.isfinite(value):
            raise QPError(f"criterion {criterion.name!r}: value or gradient not finite")
        if self.side == "above":
            return value - self.bound, grad
        return self.bound - value, -grad

    def inequalities(
        self, kinematics: PostureKinematics, dt: float, state: StepState | None = None
    ) -> Constraint:
        b, grad = self.barrier(kinematics, state)
        return Constraint(G=-grad[None, :], h=np.array([self.gain * b]))

    def constraint_values(
        self, kinematics: PostureKinematics, state: StepState | None = None
    ) -> Array:
        """``[-b(q)]``: the row ``-grad b`` is its derivative."""
        return np.array([-self.barrier(kinematics, state)[0]])

    def __repr__(self) -> str:
        return (
            f"CriterionFloorLimit({self.criterion.name} {self.side} {self.bound}, gain={self.gain})"
        )
