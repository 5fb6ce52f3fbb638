"""Forward kinematics and the hand Jacobian of the chain: batched, and for one posture.

The model's kinematic methods (:meth:`~rhubm_qp.body.model.UpperBodyModel.hand_pose`,
:meth:`~rhubm_qp.body.model.UpperBodyModel.jacobian`, ...) validate their input and call the batched
functions here (:func:`dh_frames`, :func:`hand_jacobian`: (N, 10) postures at once, no loop over
postures). :class:`PostureKinematics` (``model.single_kinematics()``) is the same chain for one
posture at a time with every buffer preallocated: the hot path of the tracking loop, of the QP
step and of the WLN_CWM weights (about 15 us instead of 85 us for hand pose plus Jacobian).

Both compute, with ``theta_i = offset_i + sign_i q_i`` and the modified-DH links
``T_{i-1,i} = RotX(alpha_{i-1}) TransX(a_{i-1}) RotZ(theta_i) TransZ(d_i)``::

    frame_0 = transform_base_to_dh0,    frame_i = frame_{i-1} T_{i-1,i}    (i = 1..10)
    hand = frame_10 transform_10_to_hand
    z_i = sign_i (frame_i z axis),  o_i = frame_i origin,  p = hand origin (palm centre)
    J = [z_i x (p - o_i); z_i]   (6, 10), base frame: rows linear [m/rad] then angular [1]

and for one posture the kinematic Hessian ``d J / d q`` (:func:`chain_hessian`, cached by
:meth:`PostureKinematics.hessian`), from which the criteria's gradients are contractions.

=============================  ===============================================================
module                         contents
=============================  ===============================================================
``kinematics.batched``         :func:`dh_frames`, :func:`hand_jacobian` (validated (N, 10))
``kinematics.posture``         :class:`PostureKinematics` (one posture, no validation)
``kinematics.hessian``         :func:`chain_hessian`, :class:`ChainHessian`, :func:`cross_rows`
=============================  ===============================================================

They read the chain's geometry record (:class:`rhubm_qp.body.geometry.ChainGeometry`,
``model.geometry``: the DH parameters and the link constants precomputed from them).
"""

from __future__ import annotations

from rhubm_qp.body.kinematics.batched import dh_frames, geometry_of, hand_jacobian
from rhubm_qp.body.kinematics.hessian import LEVI_CIVITA_9, ChainHessian, chain_hessian, cross_rows
from rhubm_qp.body.kinematics.posture import PostureKinematics

__all__ = [
    "LEVI_CIVITA_9",
    "ChainHessian",
    "PostureKinematics",
    "chain_hessian",
    "cross_rows",
    "dh_frames",
    "geometry_of",
    "hand_jacobian",
]
