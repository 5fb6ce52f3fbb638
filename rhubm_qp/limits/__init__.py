"""QP limits (mink limits of the 10-joint model): one module per limit, on :class:`Limit`.

* :class:`JointPositionLimit`: hard joint ranges (a box on ``dq``);
* :class:`JointVelocityLimit`: maximum joint speeds (a box on ``dq``);
* :class:`CriterionFloorLimit`: a criterion kept above a floor (a barrier inequality).
"""

from __future__ import annotations

from rhubm_qp.limits.criterion_floor_limit import CriterionFloorLimit
from rhubm_qp.limits.joint_position_limit import JointPositionLimit
from rhubm_qp.limits.joint_velocity_limit import JointVelocityLimit
from rhubm_qp.limits.limit import Bounds, Constraint, Limit, empty_constraint

__all__ = [
    "Bounds",
    "Constraint",
    "CriterionFloorLimit",
    "JointPositionLimit",
    "JointVelocityLimit",
    "Limit",
    "empty_constraint",
]
