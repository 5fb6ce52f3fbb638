"""Performance criteria of human arm motion (dissertation sections 2.3 and 6.1.2.3).

=====  ==================================================  ==========  =====================
name   criterion                                           goal        module
=====  ==================================================  ==========  =====================
LM     linear manipulability, sqrt(det(Jv Jv^T))           maximise    ``manipulability``
AM     angular manipulability, sqrt(det(Jw Jw^T))          maximise    ``manipulability``
LVR    linear velocity ratio along the motion              maximise    ``velocity_ratio``
AVR    angular velocity ratio along the motion             maximise    ``velocity_ratio``
LMA    linear mechanical advantage along the motion        maximise    ``mechanical_advantage``
AMA    angular mechanical advantage along the motion       maximise    ``mechanical_advantage``
GL     norm of the gravity and payload torques             minimise    ``gravity_load``
=====  ==================================================  ==========  =====================

Every criterion has an analytic gradient (from the kinematic Hessian) and the central-difference
one of eq. 6.19 (:meth:`Criterion.numeric_gradient`), for batches (``value``, ``gradient``) and
for the one posture a :class:`~rhubm_qp.body.kinematics.PostureKinematics` holds (``value_at``,
``gradient_at``). To add a criterion: subclass :class:`Criterion` (in your own module; in the
package, add its instance to :data:`CRITERIA` in :mod:`rhubm_qp.criteria.registry`).
"""

from __future__ import annotations

from rhubm_qp.criteria.context import PAYLOADS, CriterionContext
from rhubm_qp.criteria.criterion import Criterion
from rhubm_qp.criteria.gravity_load import GL, GravityLoad, gravity_torques
from rhubm_qp.criteria.manipulability import AM, LM, Manipulability
from rhubm_qp.criteria.mechanical_advantage import AMA, LMA, MechanicalAdvantage
from rhubm_qp.criteria.registry import CRITERIA, as_criterion, get_criterion
from rhubm_qp.criteria.velocity_ratio import AVR, LVR, VelocityRatio

__all__ = [
    "AM",
    "AMA",
    "AVR",
    "CRITERIA",
    "GL",
    "LM",
    "LMA",
    "LVR",
    "PAYLOADS",
    "Criterion",
    "CriterionContext",
    "GravityLoad",
    "Manipulability",
    "MechanicalAdvantage",
    "VelocityRatio",
    "as_criterion",
    "get_criterion",
    "gravity_torques",
]
