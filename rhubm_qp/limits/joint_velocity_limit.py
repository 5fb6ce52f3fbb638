"""Joint velocity limits."""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np

from rhubm_qp.body.joints import JOINT_INDEX, JOINT_NAMES, NUM_JOINTS
from rhubm_qp.exceptions import TaskDefinitionError
from rhubm_qp.limits.limit import Bounds, Constraint, Limit, box_constraint

if TYPE_CHECKING:
    from rhubm_qp.body.kinematics import PostureKinematics
    from rhubm_qp.body.model import UpperBodyModel
    from rhubm_qp.criteria.step_state import StepState


class JointVelocityLimit(Limit):
    r"""``|dq_i| <= max_velocity_i dt``: no joint faster than its maximum velocity.

    ``dt`` [s] is the duration of the step: the one :func:`mink.solve_ik` gets, or the ``dt``
    of :class:`rhubm_qp.ik.QPMethod` (1 by default, making ``max_velocity`` a bound per step
    [rad]). The box contains ``dq = 0``, so it never makes the QP infeasible on its own. (A
    bound on the step, not on a function of ``q``: no :meth:`constraint_values`.)

    Args:
        model: The model, for :func:`mink.solve_ik` only (see :class:`~rhubm_qp.limits.Limit`).
        max_velocity: Maximum joint speeds [rad/s] > 0: a number, (10,), or a mapping from joint
            names to speeds (other joints unbounded).
    """

    def __init__(self, model: UpperBodyModel | None = None, max_velocity: Any = None) -> None:
        super().__init__(model)
        if max_velocity is None:
            raise TaskDefinitionError("JointVelocityLimit: max_velocity [rad/s] is required")
        if isinstance(max_velocity, Mapping):
            unknown = sorted(set(max_velocity) - set(JOINT_NAMES))
            if unknown:
                raise TaskDefinitionError(
                    f"JointVelocityLimit: unknown joints {unknown}; valid names are "
                    f"{list(JOINT_NAMES)}"
                )
            speed = np.full(NUM_JOINTS, np.inf)
            for name, value in max_velocity.items():
                speed[JOINT_INDEX[name]] = float(value)
        else:
            try:
                speed = np.broadcast_to(np.asarray(max_velocity, dtype=float), (NUM_JOINTS,))
            except (TypeError, ValueError):
                raise TaskDefinitionError(
                    f"JointVelocityLimit: expected a speed, 10 speeds or a mapping by joint "
                    f"name [rad/s], got {max_velocity!r}"
                ) from None
            speed = speed.copy()
        if np.any(np.isnan(speed)) or np.any(speed <= 0.0):
            raise TaskDefinitionError(f"JointVelocityLimit: speeds must be > 0 rad/s, got {speed}")
        self.max_velocity = speed

    def bounds(
        self, kinematics: PostureKinematics, dt: float, state: StepState | None = None
    ) -> Bounds:
        step = self.max_velocity * dt
        return Bounds(-step, step)

    def inequalities(
        self, kinematics: PostureKinematics, dt: float, state: StepState | None = None
    ) -> Constraint:
        return box_constraint(self.bounds(kinematics, dt, state))

    def __repr__(self) -> str:
        return f"JointVelocityLimit(max_velocity={self.max_velocity.tolist()})"
