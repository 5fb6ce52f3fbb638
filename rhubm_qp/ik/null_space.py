"""A closed-form step of any cost tasks in the null space of the hard hand task.

For cost terms ``1/2 dq^T H dq + c^T dq`` (the sum of the tasks' objectives) and the hand task
held exactly, ``J dq = e``, the step is (the KKT system solved in closed form)::

    n  = -H^-1 c                                   the costs' own optimum
    dq = n + H^-1 J^T (J H^-1 J^T + lambda^2 I)^-1 (e - J n)

with the damping ``lambda^2`` of the dissertation's closed forms
(:class:`~rhubm_qp.ik.least_norm.Damping`, on the singular values of ``J H^-1/2``). With no
damping it is exactly the QP of the same tasks when no inequality binds: ``wln_human`` is this
method on ``qp_human``'s tasks, so a comparison of the two shows what the limits do, and
nothing else. For ``H = W`` diagonal and ``c = 0`` it is the WLN step (eq. 6.10).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from rhubm_qp.body.validation import damping_option
from rhubm_qp.criteria.step_state import StepState
from rhubm_qp.exceptions import TaskDefinitionError, TrackingError
from rhubm_qp.ik.least_norm import VARIABLE_DAMPING, Damping, DampingSpec
from rhubm_qp.ik.state import Status, StepResult, jacobian_at
from rhubm_qp.tasks import Task

if TYPE_CHECKING:
    from rhubm_qp.body.kinematics import PostureKinematics
    from rhubm_qp.body.model import UpperBodyModel

Array = NDArray[np.float64]

__all__ = ["NullSpaceMethod"]

#: Relative regularisation of ``H`` (a zero-weight joint must not make it singular).
H_REGULARISATION = 1e-12


class NullSpaceMethod:
    """The closed-form step of the module docstring (a :class:`~rhubm_qp.ik.StepMethod`).

    Args:
        tasks: Cost tasks (:class:`~rhubm_qp.tasks.Task`, not equalities: the hand task is
            the step's own).
        name: The method's name.
        damping: None (exact), a constant lambda, or a :class:`~rhubm_qp.ik.least_norm.Damping`.
        step_every_frame: Take at least one step at every trajectory point (the tasks' targets
            move with the point even where the hand is already on target).
    """

    uses_criterion = False
    hard_limits = False

    def __init__(
        self,
        tasks: Sequence[Task],
        *,
        name: str = "null_space",
        damping: DampingSpec = VARIABLE_DAMPING,
        step_every_frame: bool = True,
    ) -> None:
        self.tasks = tuple(tasks)
        for task in self.tasks:
            if not isinstance(task, Task) or task.is_equality():
                raise TaskDefinitionError(
                    f"NullSpaceMethod tasks: expected cost tasks, got {task!r}"
                )
        self.name = str(name)
        self.damping = damping_option(damping)
        self.step_every_frame = bool(step_every_frame)
        self._kinematics: dict[int, PostureKinematics] = {}
        self.uses_criterion = any(t.uses_criterion for t in self.tasks)

    def _at(self, model: UpperBodyModel, q: Array, state: StepState) -> PostureKinematics:
        given = state.kinematics
        if given is not None:
            return given.at(q)
        kin = self._kinematics.get(id(model))
        if kin is None or kin.model is not model:
            kin = self._kinematics[id(model)] = model.single_kinematics()
        return kin.at(q)

    def step(self, model: UpperBodyModel, q: Array, error6: Array, state: StepState) -> StepResult:
        """One step removing ``error6`` [m; rad] (module docstring)."""
        q_arr = np.asarray(q, dtype=float)
        kinematics = self._at(model, q_arr, state)
        terms = state.for_terms(kinematics, error6, ())
        hess = np.zeros((10, 10))
        lin = np.zeros(10)
        for task in self.tasks:
            h_task, c_task = task.objective(kinematics, terms)
            hess += h_task
            lin += c_task
        hess.flat[::11] += H_REGULARISATION * max(float(np.trace(hess)) / 10.0, 1.0)
        jac = jacobian_at(model, q_arr, state)
        try:
            solved = np.linalg.solve(hess, np.column_stack([lin, jac.T]))
        except np.linalg.LinAlgError:
            raise TrackingError(f"{self.name}: the tasks' Hessian is singular") from None
        null = -solved[:, 0]
        h_inv_jt = solved[:, 1:]  # H^-1 J^T (10, 6)
        gram = jac @ h_inv_jt
        s2, vectors = np.linalg.eigh(gram)
        s_min = float(np.sqrt(max(s2[0], 0.0)))
        lam2 = _lambda_squared(self.damping, s_min)
        residual = np.asarray(error6, dtype=float) - jac @ null
        if lam2 == 0.0 and s2[0] <= 1e-14 * max(s2[-1], 1e-300):
            raise TrackingError(f"{self.name}: singular hand Jacobian (no damping)")
        y = vectors @ ((vectors.T @ residual) / (s2 + lam2))
        dq = null + h_inv_jt @ y
        damped = lam2 > 0.0
        return StepResult(dq, None, damped, Status.DAMPED if damped else Status.OK, s_min)

    def __getstate__(self) -> dict[str, Any]:
        out = self.__dict__.copy()
        out["_kinematics"] = {}
        return out

    def __repr__(self) -> str:
        tasks = ", ".join(map(repr, self.tasks))
        return f"NullSpaceMethod(name={self.name!r}, tasks=[{tasks}])"


def _lambda_squared(damping: Damping | float | None, s_min: float) -> float:
    if damping is None:
        return 0.0
    if isinstance(damping, Damping):
        return damping.lambda_squared(s_min)
    return float(damping) ** 2
