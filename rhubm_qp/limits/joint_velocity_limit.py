"""Joint velocity limits."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from rhubm_qp.exceptions import TaskDefinitionError
from rhubm_qp.limits.limit import Bounds, Constraint, Limit, box_constraint
from rhubm_qp.tasks.task import Kinematics

if TYPE_CHECKING:
    from rhubm_qp.model import UpperBodyModel


class JointVelocityLimit(Limit):
    r"""``|dq_i| <= max_velocity_i dt``: no joint faster than its maximum velocity.

    ``dt`` [s] is the duration of the step: the one :func:`mink.solve_ik` gets, or the ``dt``
    of :class:`rhubm_qp.qp.QPMethod` (1 by default, making ``max_velocity`` a bound per step
    [rad]). The box contains ``dq = 0``, so it never makes the QP infeasible on its own.

    Args:
        model: The model.
        max_velocity: Maximum joint speeds [rad/s] > 0: a number, (10,), or a mapping from joint
            names to speeds (other joints unbounded).
    """

    def __init__(self, model: UpperBodyModel, max_velocity: Any) -> None:
        super().__init__(model)
        names = model.joint_names
        if isinstance(max_velocity, dict):
            unknown = sorted(set(max_velocity) - set(names))
            if unknown:
                raise TaskDefinitionError(
                    f"JointVelocityLimit: unknown joints {unknown}; valid names are {list(names)}"
                )
            speed = np.array([float(max_velocity.get(name, np.inf)) for name in names])
        else:
            speed = np.broadcast_to(np.asarray(max_velocity, dtype=float), (10,)).copy()
        if np.any(np.isnan(speed)) or np.any(speed <= 0.0):
            raise TaskDefinitionError(f"JointVelocityLimit: speeds must be > 0 rad/s, got {speed}")
        self.max_velocity = speed

    def bounds(self, kinematics: Kinematics, dt: float) -> Bounds:
        step = self.max_velocity * dt
        return Bounds(-step, step)

    def inequalities(self, kinematics: Kinematics, dt: float) -> Constraint:
        return box_constraint(self.bounds(kinematics, dt))

    def __repr__(self) -> str:
        return f"JointVelocityLimit(max_velocity={self.max_velocity.tolist()})"
