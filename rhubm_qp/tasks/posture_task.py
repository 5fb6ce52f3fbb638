"""The posture task: stay near a target posture, joint by joint."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

from rhubm_qp.body.joints import NUM_JOINTS
from rhubm_qp.body.validation import as_vector
from rhubm_qp.exceptions import QPError, TaskDefinitionError
from rhubm_qp.tasks.task import Array, Objective, Task

if TYPE_CHECKING:
    from rhubm_qp.body.kinematics import PostureKinematics
    from rhubm_qp.body.model import UpperBodyModel
    from rhubm_qp.criteria.step_state import StepState

_EYE = np.eye(NUM_JOINTS)
_EYE.setflags(write=False)


def wrap(angle: Any) -> Any:
    """Angles [rad] wrapped to [-pi, pi)."""
    return (np.asarray(angle, dtype=float) + math.pi) % (2.0 * math.pi) - math.pi


class PostureTask(Task):
    r"""A cost toward a target posture: ``1/2 sum_j c_j^2 (dq_j + gain (q_j - t_j))^2``.

    The error is ``e = wrap(q - t)`` [rad] (10,) and its Jacobian the identity, mink's
    ``PostureTask`` for hinge joints: with ``gain`` 1 and the hand task hard, the step moves the
    posture, inside the hand task's null space, as close to ``t`` as the metric ``diag(c^2)``
    allows. The target is fixed (:meth:`set_target`) or, in a subclass, computed per step
    (:meth:`target`, e.g. :class:`~rhubm_qp.tasks.PosturePriorTask`).

    Args:
        model: The model, for :func:`mink.solve_ik` only (see :class:`~rhubm_qp.tasks.Task`).
        target: The target posture [rad] (10,), or None (set it later).
        cost: Per-joint cost ``c`` [1/rad] (10,) or a number, >= 0.
        gain: Fraction of the error removed per step, in [0, 1].
        wrapped: Wrap the error to [-pi, pi) (False: ``q - t`` as it is, for a target that is
            always near the posture, as the prior task's blended one is).
    """

    k: int = NUM_JOINTS

    def __init__(
        self,
        model: UpperBodyModel | None = None,
        target: Any = None,
        cost: Any = 1.0,
        gain: float = 1.0,
        *,
        wrapped: bool = True,
    ) -> None:
        vector = as_vector(cost, NUM_JOINTS, "PostureTask cost", TaskDefinitionError)
        super().__init__(model, vector, gain=gain)
        self._target: Array | None = None
        self.wrapped = bool(wrapped)
        self._hessian: Array | None = None
        self._scaled = np.zeros(NUM_JOINTS)
        if target is not None:
            self.set_target(target)

    def set_target(self, target: Any) -> None:
        """The target posture [rad] (10,)."""
        t = as_vector(target, NUM_JOINTS, "PostureTask target", TaskDefinitionError)
        if not np.all(np.isfinite(t)):
            raise TaskDefinitionError(f"PostureTask target: expected finite angles, got {t}")
        self._target = t.copy()

    def target(self, kinematics: PostureKinematics, state: StepState | None = None) -> Array:
        """The target posture [rad] (10,) of this step."""
        if self._target is None:
            raise QPError("PostureTask: no target; call set_target(q)")
        return self._target

    def error_and_jacobian(
        self, kinematics: PostureKinematics, state: StepState | None = None
    ) -> tuple[Array, Array]:
        return self._error(kinematics, state), _EYE

    def _error(self, kinematics: PostureKinematics, state: StepState | None) -> Array:
        error = kinematics.q - self.target(kinematics, state)
        return wrap(error) if self.wrapped else error

    def objective(self, kinematics: PostureKinematics, state: StepState | None = None) -> Objective:
        # the least-squares form with J = I, written out: H = diag(c^2), c = gain c^2 e
        error = self._error(kinematics, state)
        hessian, scaled = self._diagonal()
        return Objective(hessian.copy(), scaled * error)

    def _diagonal(self) -> tuple[Array, Array]:
        """``diag(c^2)`` and ``gain c^2``, computed once (the cost and gain are fixed)."""
        if self._hessian is None:
            c2 = self.cost * self.cost
            self._hessian, self._scaled = np.diag(c2), self.gain * c2
        return self._hessian, self._scaled

    def is_least_squares(self) -> bool:
        return True  # objective() is the least-squares form, written out for speed

    def __repr__(self) -> str:
        return f"{type(self).__name__}(cost={np.round(self.cost, 4).tolist()}, gain={self.gain})"


__all__ = ["PostureTask", "wrap"]
