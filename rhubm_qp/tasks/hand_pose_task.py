"""The hand pose task: bring the palm centre to a target pose."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from rhubm_qp.body.rotations import pose_error
from rhubm_qp.body.validation import as_vector
from rhubm_qp.exceptions import QPError, TaskDefinitionError
from rhubm_qp.tasks.task import Array, Task

if TYPE_CHECKING:
    from rhubm_qp.body.kinematics import PostureKinematics
    from rhubm_qp.body.model import UpperBodyModel
    from rhubm_qp.criteria.step_state import StepState


class HandPoseTask(Task):
    r"""The hand's pose error, as a soft cost or (``hard=True``) an equality the QP holds exactly.

    The error is the negative of the base-frame pose error that the step should remove,
    ``e = -[p_T - p_C; log(R_T R_C^T)]`` [m; rad] (:func:`rhubm_qp.body.rotations.pose_error`), and
    ``J`` is the hand's geometric Jacobian (6, 10) in the base frame, so that the first-order
    step ``J dq = -gain e`` moves the hand onto the target. Used

    * **soft** (a cost): ``1/2 |C (J dq - gain error6)|^2`` with
      ``C = diag(position_cost [1/m] x3, orientation_cost [1/rad] x3)``;
    * **hard** (``hard=True``; or in mink's ``constraints=``): ``J dq = gain error6``. With the
      joint-weight cost ``1/2 dq^T W dq`` and no active inequality, that QP's solution is the
      weighted least-norm step ``W^-1 J^T (J W^-1 J^T)^-1 error6`` (eqs. 6.9, 6.10). When the
      QP has no solution, :class:`rhubm_qp.ik.QPMethod` relaxes it to the soft form, its costs
      scaled (the soft fallback): so the costs of a hard task set that fallback's units.

    The error is the step's (``state.error6``: the tracker's subdivided error, which does not
    depend on ``q``) when the QP method passes one; else a fixed error (:meth:`set_error`) or
    the error to a target pose (:meth:`set_target`), for use on its own or with mink.

    Args:
        model: The model, for :func:`mink.solve_ik` only (see :class:`Task`).
        position_cost: Cost of the position error [1/m], scalar or (3,).
        orientation_cost: Cost of the orientation error [1/rad], scalar or (3,).
        gain: Fraction of the error removed per step, in [0, 1].
        lm_damping: Levenberg-Marquardt damping (mink's; soft use only).
        hard: Held exactly by the QP (an equality) instead of a cost.
    """

    k: int = 6

    def __init__(
        self,
        model: UpperBodyModel | None = None,
        position_cost: float | Array = 1.0,
        orientation_cost: float | Array = 1.0,
        gain: float = 1.0,
        lm_damping: float = 0.0,
        *,
        hard: bool = False,
    ) -> None:
        cost = np.concatenate(
            [
                as_vector(position_cost, 3, "position_cost", TaskDefinitionError),
                as_vector(orientation_cost, 3, "orientation_cost", TaskDefinitionError),
            ]
        )
        super().__init__(model, cost, gain=gain, lm_damping=lm_damping)
        self.hard = bool(hard)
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
        """A fixed pose error (6,) [m; rad] to remove (base frame), replacing any target (for
        use on its own; in a QP method's step, the step's error comes with the state)."""
        self._error6 = np.asarray(error6, dtype=float).reshape(6)

    def error6(self, kinematics: PostureKinematics, state: StepState | None = None) -> Array:
        """The base-frame pose error [m; rad] (6,) the step should remove."""
        if state is not None and state.error6 is not None:
            return state.error6
        if self._error6 is not None:
            return self._error6
        if self.transform_target_to_base is None:
            raise QPError("HandPoseTask: no target; call set_target(pose) or set_error(error6)")
        return pose_error(kinematics.hand, self.transform_target_to_base).error6

    def error_and_jacobian(
        self, kinematics: PostureKinematics, state: StepState | None = None
    ) -> tuple[Array, Array]:
        return -self.error6(kinematics, state), kinematics.jacobian

    def is_equality(self) -> bool:
        return self.hard

    def equality(
        self, kinematics: PostureKinematics, state: StepState | None = None
    ) -> tuple[Array, Array]:
        """The hard form ``A dq = b``: ``A = J``, ``b = gain error6``."""
        return kinematics.jacobian, self.gain * self.error6(kinematics, state)

    def __repr__(self) -> str:
        kind = ", hard=True" if self.hard else ""
        return f"HandPoseTask(cost={self.cost.tolist()}, gain={self.gain}{kind})"


class HandPositionTask(HandPoseTask):
    """The hand task's three position rows only: the palm centre held (or pulled) to its
    target, the orientation left to the other terms (a hand path without orientation,
    :func:`rhubm_qp.ik.cold_start.position_only_method`)."""

    k: int = 3

    def __init__(
        self, position_cost: float | Array = 1.0, gain: float = 1.0, *, hard: bool = False
    ) -> None:
        super().__init__(position_cost=position_cost, orientation_cost=1.0, gain=gain, hard=hard)
        self.cost = self.cost[:3].copy()

    def error_and_jacobian(
        self, kinematics: PostureKinematics, state: StepState | None = None
    ) -> tuple[Array, Array]:
        return -self.error6(kinematics, state)[:3], kinematics.jacobian[:3]

    def equality(
        self, kinematics: PostureKinematics, state: StepState | None = None
    ) -> tuple[Array, Array]:
        return kinematics.jacobian[:3], self.gain * self.error6(kinematics, state)[:3]

    def __repr__(self) -> str:
        kind = ", hard=True" if self.hard else ""
        return f"HandPositionTask(cost={self.cost.tolist()}, gain={self.gain}{kind})"
