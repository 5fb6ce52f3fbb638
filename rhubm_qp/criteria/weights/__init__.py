"""Joint weights of the weighted least-norm solution (dissertation section 6.1.2).

``qdot = W^-1 J^T (J W^-1 J^T)^-1 xdot`` (eq. 6.9) with a diagonal ``W``: a large weight slows a
joint. The weights: link (6.1.2.1, static), joint-limit avoidance (6.1.2.2), the gradient of the
phase's dominant criterion (6.1.2.3), and their combination ``W_link + A W_jl + B W_grad``
(6.1.2.4, eq. 6.20; WLN_CWM). All accept (10,) or (N, 10) postures.

==========================  ==================================================================
module                      contents
==========================  ==================================================================
``weights.joint_limit``     the joint-limit potential and weights (eqs. 6.12-6.17)
``weights.combined``        link and gradient weights, :class:`WeightComponents`,
                            :func:`combined_weights` (checked input, batches)
``weights.single``          :class:`CombinedWeights`: the same weights for one posture at a
                            time, bound to a model, reusing the caller's kinematics (the
                            WLN_CWM and QP hot path)
==========================  ==================================================================
"""

from __future__ import annotations

from rhubm_qp.criteria.weights.combined import (
    WeightComponents,
    WeightShares,
    combined_weights,
    gradient_weights,
    link_weights,
)
from rhubm_qp.criteria.weights.joint_limit import (
    JOINT_LIMIT_WEIGHT_CAP,
    JointLimitPotential,
    joint_limit_potential,
    joint_limit_weights,
)
from rhubm_qp.criteria.weights.single import CombinedWeights

__all__ = [
    "JOINT_LIMIT_WEIGHT_CAP",
    "CombinedWeights",
    "JointLimitPotential",
    "WeightComponents",
    "WeightShares",
    "combined_weights",
    "gradient_weights",
    "joint_limit_potential",
    "joint_limit_weights",
    "link_weights",
]
