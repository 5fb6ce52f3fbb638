"""QP tasks (mink tasks of the 10-joint model): one module per task, on :class:`Task`.

The extension point for cost terms: subclass :class:`Task` in your own module (README, "Writing
a task") and hand it to :class:`rhubm_qp.ik.QPMethod` in a recipe.

* :class:`HandPoseTask`: the hand's pose error (soft cost, or ``hard=True``: an equality);
  :class:`HandPositionTask` its three position rows alone (a hand path without orientation);
* :class:`JointWeightTask`: ``1/2 dq^T W dq`` with link, joint-limit and gradient weights;
* :class:`CriterionTask`: any criterion's gradient as a linear cost;
* :class:`JointLimitPotentialTask`: the joint-limit potential of eq. 6.12 as a cost;
* :class:`PostureTask`: a cost toward a target posture;
* :class:`PosturePriorTask`: toward the posture a learned prior predicts for the point's hand
  pose (:mod:`rhubm_qp.prior`), blended per point; :class:`ElbowPriorTask`: the elbow centre
  toward the prior's; both read one :class:`FramePrior` per point.
"""

from __future__ import annotations

from rhubm_qp.tasks.criterion_task import CriterionTask
from rhubm_qp.tasks.elbow_prior_task import ElbowPriorTask
from rhubm_qp.tasks.frame_prior import FramePrior
from rhubm_qp.tasks.hand_pose_task import HandPoseTask, HandPositionTask
from rhubm_qp.tasks.joint_limit_potential_task import JointLimitPotentialTask
from rhubm_qp.tasks.joint_weight_task import JointWeightTask
from rhubm_qp.tasks.posture_prior_task import PosturePriorTask
from rhubm_qp.tasks.posture_task import PostureTask
from rhubm_qp.tasks.task import (
    HAND_SITE,
    Objective,
    Task,
    configuration_for,
    least_squares,
)

__all__ = [
    "HAND_SITE",
    "CriterionTask",
    "ElbowPriorTask",
    "FramePrior",
    "HandPoseTask",
    "HandPositionTask",
    "JointLimitPotentialTask",
    "JointWeightTask",
    "Objective",
    "PosturePriorTask",
    "PostureTask",
    "Task",
    "configuration_for",
    "least_squares",
]
