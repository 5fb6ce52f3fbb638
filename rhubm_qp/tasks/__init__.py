"""QP tasks (mink tasks of the 10-joint model): one module per task, on :class:`Task`.

* :class:`HandPoseTask`: the hand's pose error (soft cost, or hard through ``constraints=``);
* :class:`JointWeightTask`: ``1/2 dq^T W dq`` with link, joint-limit and gradient weights;
* :class:`CriterionTask`: any criterion's gradient as a linear cost;
* :class:`JointLimitPotentialTask`: the joint-limit potential of eq. 6.12 as a cost.
"""

from __future__ import annotations

from rhubm_qp.tasks.criterion_task import CriterionTask
from rhubm_qp.tasks.hand_pose_task import HandPoseTask
from rhubm_qp.tasks.joint_limit_potential_task import JointLimitPotentialTask
from rhubm_qp.tasks.joint_weight_task import JointWeightTask
from rhubm_qp.tasks.task import HAND_SITE, Kinematics, Objective, Task, configuration_for

__all__ = [
    "HAND_SITE",
    "CriterionTask",
    "HandPoseTask",
    "JointLimitPotentialTask",
    "JointWeightTask",
    "Kinematics",
    "Objective",
    "Task",
    "configuration_for",
]
