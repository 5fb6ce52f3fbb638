"""Any performance criterion as a QP term: its gradient as a linear cost."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from rhubm_qp.body.validation import nonnegative
from rhubm_qp.criteria.criterion import Criterion
from rhubm_qp.criteria.registry import as_criterion
from rhubm_qp.exceptions import CriterionError, QPError, TaskDefinitionError
from rhubm_qp.tasks.task import Array, Objective, Task

if TYPE_CHECKING:
    from rhubm_qp.body.kinematics import PostureKinematics
    from rhubm_qp.body.model import UpperBodyModel
    from rhubm_qp.criteria import CriterionContext
    from rhubm_qp.criteria.step_state import StepState
    from rhubm_qp.tasks.joint_weight_task import JointWeightTask


class CriterionTask(Task):
    r"""The linear cost ``c^T dq`` that moves a criterion ``f`` the way it should go.

    ``c = -s weight grad f(q)`` with ``s = +1`` for a criterion to maximise (manipulability,
    velocity ratio, mechanical advantage) and ``s = -1`` for one to minimise (gravity load), so
    minimising ``c^T dq`` is a first-order step up (or down) ``f``. The criterion is a
    :class:`~rhubm_qp.criteria.Criterion` (or a name); its gradient is analytic where it has
    one, else the base class's central differences [unit of f per rad], evaluated on the step's
    kinematics (``value_at``, ``gradient_at``).

    **Null-space projection.** With ``null_space_of`` (the hand task), ``c`` is replaced by
    ``N_W^T c`` with the weighted null-space projector ``N_W = I - W^-1 J^T (J W^-1 J^T)^-1 J``
    (``W`` from ``metric``, identity if None), unless the QP being built holds that task exactly
    (it is in ``state.equalities``): then the equality already projects. Under a soft hand task
    with ``P = W + J^T C J`` the projection makes the criterion's share of the step
    ``-N_W W^-1 c`` exactly a null-space motion (``J dq_c = 0``): the criterion never pulls the
    hand off its target.

    As a mink task it contributes only that linear cost (``compute_qp_residual`` is None);
    ``compute_error`` and ``compute_jacobian`` return ``[f(q)]`` and ``grad f`` for inspection.

    Args:
        model: The model, for :func:`mink.solve_ik` only (see :class:`~rhubm_qp.tasks.Task`).
        criterion: The criterion (or its name); None: the step state's dominant criterion (no
            cost without one).
        weight: Weight of the term [cost per unit of f] >= 0.
        context: The criterion's context; None: the step state's.
        null_space_of: The hand task whose null space the gradient is projected into, or None.
        metric: The joint-weight task giving ``W`` of the projection, or None (``W = I``).
    """

    k: int = 1
    uses_criterion = True

    def __init__(
        self,
        model: UpperBodyModel | None = None,
        criterion: Any = None,
        weight: float = 1.0,
        context: CriterionContext | None = None,
        null_space_of: Task | None = None,
        metric: JointWeightTask | None = None,
    ) -> None:
        super().__init__(model, np.ones(1))
        self.weight = nonnegative(weight, "CriterionTask weight", TaskDefinitionError)
        if criterion is not None:
            try:
                criterion = as_criterion(criterion)
            except CriterionError as exc:
                raise TaskDefinitionError(f"CriterionTask: {exc}") from None
        self.criterion: Criterion | None = criterion
        self.context = context
        self.null_space_of = null_space_of
        self.metric = metric

    # -------------------------------------------------------------- helpers
    def _resolve(self, state: StepState | None) -> tuple[Criterion | None, CriterionContext | None]:
        criterion, context = self.criterion, self.context
        if state is not None:
            criterion = criterion if criterion is not None else state.criterion
            context = context if context is not None else state.context
        return criterion, context

    def gradient(self, kinematics: PostureKinematics, state: StepState | None = None) -> Array:
        """``grad f`` (10,) at the posture ``kinematics`` holds [unit of f per rad]; zeros
        without a criterion."""
        criterion, context = self._resolve(state)
        if criterion is None:
            return np.zeros(10)
        return criterion_gradient(criterion, kinematics, context)

    def linear_cost(self, kinematics: PostureKinematics, state: StepState | None = None) -> Array:
        """``c`` (10,) of the cost ``c^T dq`` (projected, see the class docstring)."""
        criterion, _ = self._resolve(state)
        if criterion is None or self.weight == 0.0:
            return np.zeros(10)
        sign = 1.0 if criterion.maximize else -1.0
        c = -sign * self.weight * self.gradient(kinematics, state)
        hand = self.null_space_of
        if hand is not None and (state is None or hand not in state.equalities):
            _, jacobian = hand.error_and_jacobian(kinematics, state)
            metric = self.metric
            inv_w = np.ones(10) if metric is None else 1.0 / metric.weights(kinematics, state)
            c = project_cost(c, jacobian, inv_w)
        return c

    # ------------------------------------------------------------ task API
    def error_and_jacobian(
        self, kinematics: PostureKinematics, state: StepState | None = None
    ) -> tuple[Array, Array]:
        criterion, context = self._resolve(state)
        if criterion is None:
            return np.zeros(1), np.zeros((1, 10))
        value = criterion.value_at(kinematics.model, kinematics, context)
        return np.array([value]), criterion_gradient(criterion, kinematics, context)[None, :]

    def objective(self, kinematics: PostureKinematics, state: StepState | None = None) -> Objective:
        return Objective(np.zeros((10, 10)), self.linear_cost(kinematics, state))

    def __repr__(self) -> str:
        name = getattr(self.criterion, "name", None) or "the phase's criterion"
        return f"CriterionTask({name}, weight={self.weight})"


def project_cost(c: Array, jacobian: Array, inv_w: Array) -> Array:
    """``N_W^T c = c - J^T (J W^-1 J^T)^-1 J W^-1 c`` (``W^-1 = diag(inv_w)``)."""
    jw = jacobian * inv_w
    try:
        y = np.linalg.solve(jw @ jacobian.T, jw @ c)
    except np.linalg.LinAlgError:
        # Singular hand Jacobian: least squares gives the minimum-norm projection.
        y = np.linalg.lstsq(jw @ jacobian.T, jw @ c, rcond=None)[0]
    return c - jacobian.T @ y


def criterion_gradient(
    criterion: Criterion, kinematics: PostureKinematics, context: CriterionContext | None
) -> Array:
    """``grad f`` (10,) at the posture ``kinematics`` holds
    (:meth:`~rhubm_qp.criteria.Criterion.gradient_at`), checked to be 10 finite values."""
    out = criterion.gradient_at(kinematics.model, kinematics, context)
    if out.shape != (10,) or not np.all(np.isfinite(out)):
        raise QPError(
            f"criterion {criterion.name!r}: gradient must be 10 finite values, got "
            f"{np.array2string(np.asarray(out), precision=3)}"
        )
    return out
