"""QP limits (mink limits of the 10-joint model): one module per limit, on :class:`Limit`.

* :class:`JointPositionLimit`: hard joint ranges (a box on ``dq``);
* :class:`JointVelocityLimit`: maximum joint speeds (a box on ``dq``);
* :class:`CriterionFloorLimit`: a criterion kept above a floor (a barrier inequality);
* :class:`FrameVelocityLimit`: maximum joint speeds over a trajectory point's total change
  (a box on ``dq``, the human limits of :mod:`rhubm_qp.body.joint_speeds` by default);
* :class:`LinearJointLimit`: ``lower <= c . q <= upper`` (:func:`axial_rotation_limit`: the
  shoulder's axial rotation ``q4 + q6``).
"""

from __future__ import annotations

from rhubm_qp.limits.criterion_floor_limit import CriterionFloorLimit
from rhubm_qp.limits.frame_velocity_limit import FrameVelocityLimit
from rhubm_qp.limits.joint_position_limit import JointPositionLimit
from rhubm_qp.limits.joint_velocity_limit import JointVelocityLimit
from rhubm_qp.limits.limit import Bounds, Constraint, Limit, empty_constraint
from rhubm_qp.limits.linear_joint_limit import LinearJointLimit, axial_rotation_limit

__all__ = [
    "Bounds",
    "Constraint",
    "CriterionFloorLimit",
    "FrameVelocityLimit",
    "JointPositionLimit",
    "JointVelocityLimit",
    "Limit",
    "LinearJointLimit",
    "axial_rotation_limit",
    "empty_constraint",
]
