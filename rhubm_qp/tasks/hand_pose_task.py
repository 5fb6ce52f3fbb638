"""The hand pose task: bring the palm centre to a target pose."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from rhubm_qp.exceptions import QPError, TaskDefinitionError
from rhubm_qp.rotations import pose_error
from rhubm_qp.tasks.task import Array, Kinematics, Task, _as_vector

if TYPE_CHECKING:
    from rhubm_qp.model import UpperBodyModel


class HandPoseTask(Task):
    r"""The hand's pose error, as a soft cost or (through ``constraints=``) a hard equality.

    The error is the negative of the base-frame pose error that the step should remove,
    ``e = -[p_T - p_C; log(R_T R_C^T)]`` [m; rad] (:func:`rhubm_qp.rotations.pose_error`), and
    ``J`` is the hand's geometric Jacobian (6, 10) in the base frame, so that the first-order
    step ``J dq = -gain e`` moves the hand onto the target. Used

    * **soft**, in ``tasks``: the cost ``1/2 |C (J dq - gain error6)|^2`` with
      ``C = diag(position_cost [1/m] x3, orientation_cost [1/rad] x3)``;
    * **hard**, in mink's ``constraints=`` (or ``QPMethod(hand="hard")``): ``J dq = gain error6``.
      With the joint-weight cost ``1/2 dq^T W dq`` and no active inequality, that QP's solution
      is the weighted least-norm step ``W^-1 J^T (J W^-1 J^T)^-1 error6`` (eqs. 6.9, 6.10).

    The error comes from a target pose (:meth:`set_target`) or is given directly
    (:meth:`set_error`, the tracker's subdivided step, which does not depend on ``q``).

    Args:
        model: The model.
        position_cost: Cost of the position error [1/m], scalar or (3,).
        orientation_cost: Cost of the orientation error [1/rad], scalar or (3,).
        gain: Fraction of the error removed per step, in [0, 1].
        lm_damping: Levenberg-Marquardt damping (mink's; soft use only).
    """

    k: int = 6

    def __init__(
        self,
        model: UpperBodyModel,
        position_cost: float | Array = 1.0,
        orientation_cost: float | Array = 1.0,
        gain: float = 1.0,
        lm_damping: float = 0.0,
    ) -> None:
        cost = np.concatenate(
            [
                _as_vector(position_cost, 3, "position_cost"),
                _as_vector(orientation_cost, 3, "orientation_cost"),
            ]
        )
        if np.any(cost < 0.0):
            raise TaskDefinitionError(f"HandPoseTask: costs must be >= 0, got {cost.tolist()}")
        super().__init__(model, cost, gain=gain, lm_damping=lm_damping)
        self.transform_target_to_base: Array | None = None
        self._error6: Array | None = None

    def set_target(self, transform_target_to_base: Array) -> None:
        """Target hand pose (4, 4) in the base frame [m]; the error follows ``q``."""
        target = np.asarray(transform_target_to_base, dtype=float)
        if target.shape != (4, 4) or not np.all(np.isfinite(target)):
            raise TaskDefinitionError(
                f"HandPoseTask: expected a finite (4, 4) pose, got {target.shape}"
            )
        self.transform_target_to_base = target.copy()
        self._error6 = None

    def set_error(self, error6: Array) -> None:
        """A fixed pose error (6,) [m; rad] to remove (base frame), replacing any target."""
        self._error6 = np.asarray(error6, dtype=float).reshape(6)

    def error6(self, kinematics: Kinematics) -> Array:
        """The base-frame pose error [m; rad] (6,) the step should remove."""
        if self._error6 is not None:
            return self._error6
        if self.transform_target_to_base is None:
            raise QPError("HandPoseTask: no target; call set_target(pose) or set_error(error6)")
        if kinematics.transform_hand_to_base is None:
            raise QPError(
                "HandPoseTask: the kinematics carry no hand pose to compare the target with"
            )
        return pose_error(kinematics.transform_hand_to_base, self.transform_target_to_base).error6

    def error_and_jacobian(self, kinematics: Kinematics) -> tuple[Array, Array]:
        return -self.error6(kinematics), kinematics.jacobian

    def equality(self, kinematics: Kinematics) -> tuple[Array, Array]:
        """The hard form ``A dq = b``: ``A = J``, ``b = gain error6``."""
        return kinematics.jacobian, self.gain * self.error6(kinematics)

    def __repr__(self) -> str:
        return f"HandPoseTask(cost={self.cost.tolist()}, gain={self.gain})"
