"""A criterion kept above a floor (or below a ceiling), as a barrier inequality."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Literal

import numpy as np

from rhubm_qp.criteria.criterion import as_criterion
from rhubm_qp.exceptions import CriterionError, TaskDefinitionError
from rhubm_qp.limits.limit import Constraint, Limit
from rhubm_qp.tasks.criterion_task import criterion_gradient, criterion_value
from rhubm_qp.tasks.task import Kinematics

if TYPE_CHECKING:
    from rhubm_qp.criteria import CriterionContext
    from rhubm_qp.kinematics import PostureKinematics
    from rhubm_qp.model import UpperBodyModel


class CriterionFloorLimit(Limit):
    r"""Keep a criterion ``f`` above ``bound`` (``side="above"``) or below it (``"below"``).

    The barrier of pink's ``barriers`` (a control barrier function) on ``b(q) = f(q) - bound``
    (``bound - f(q)`` below): the step may use at most the fraction ``gain`` of the margin::

        b(q) + grad b^T dq >= (1 - gain) b(q)    <=>    -grad b^T dq <= gain b(q)

    With ``gain = 1`` this is the linearised ``f(q + dq) >= bound``; smaller gains approach the
    floor more slowly (never crossing it to first order). At a posture already past the bound
    (``b < 0``) the inequality demands a step back of ``gain |b|``; if the hand task cannot
    allow it the QP is infeasible and :class:`rhubm_qp.qp.QPMethod` falls back (its docs).

    Args:
        model: The model.
        criterion: A :class:`~rhubm_qp.criteria.Criterion` or its name.
        bound: The floor (or ceiling) [unit of f].
        gain: Fraction of the margin one step may use, in (0, 1].
        context: The criterion's context; None: the step state's.
        side: ``"above"`` (a floor) or ``"below"`` (a ceiling).
    """

    def __init__(
        self,
        model: UpperBodyModel,
        criterion: Any,
        bound: float,
        gain: float = 1.0,
        context: CriterionContext | None = None,
        side: Literal["above", "below"] = "above",
    ) -> None:
        super().__init__(model)
        try:
            criterion = as_criterion(criterion)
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
        self.criterion = criterion
        self.bound = float(bound)
        self.gain = float(gain)
        self.context = context
        self.side = side

    def barrier(self, q: Any, posture: PostureKinematics | None = None) -> tuple[float, Any]:
        """``b(q)`` (>= 0 where the limit holds) and its gradient (10,).

        ``posture``: the model's single-posture kinematics at ``q``, if the caller has them.
        """
        context = self.context
        if context is None and self.step_state is not None:
            context = self.step_state.context
        value = criterion_value(self.criterion, self.model, q, context, posture)
        grad = criterion_gradient(self.criterion, self.model, q, context, posture)
        if self.side == "above":
            return value - self.bound, grad
        return self.bound - value, -grad

    def inequalities(self, kinematics: Kinematics, dt: float) -> Constraint:
        b, grad = self.barrier(kinematics.q, kinematics.posture)
        return Constraint(G=-grad[None, :], h=np.array([self.gain * b]))

    def __repr__(self) -> str:
        name = getattr(self.criterion, "name", type(self.criterion).__name__)
        return f"CriterionFloorLimit({name} {self.side} {self.bound}, gain={self.gain})"
