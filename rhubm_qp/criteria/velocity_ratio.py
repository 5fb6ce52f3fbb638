"""Velocity ratio along the direction of motion: linear (LVR) and angular (AVR) (section 2.3.3).

Dubey and Luh's velocity ratio with ``W_x = I`` and ``W_theta = W`` (the link weights, eq. 2.13):

    VR = (xdot^T xdot) / (qdot^T W qdot),   qdot = W^-1 J^T (J W^-1 J^T)^-1 xdot   (eq. 2.14)

with ``J`` the linear (``Jv``, LVR) or angular (``Jw``, AVR) 3 x 10 block of the hand Jacobian
and ``xdot`` along the unit direction ``u`` of the hand's motion. Substituting gives the closed
form used here: ``VR = 1 / (u^T B^-1 u)`` with ``B = J W^-1 J^T``.
Units: LVR [m^2 / (kg rad^2)], AVR [1 / kg] (weights in kg).

Gradient (analytic, from the kinematic Hessian): with ``y = B^-1 u`` and ``v = W^-1 J^T y``,
``dVR/dq_j = 2 VR^2 y^T (dJ/dq_j) v``.

Defined cases: a zero direction of motion (the hand not moving, shorter than
``ZERO_DIRECTION``) gives VR = 0 with a zero gradient, so the criterion adds no gradient
weight; a singular ``B`` gives 0 (the limit for every direction with a component the arm has
lost) and a zero gradient.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from rhubm_qp.criteria._directional import DirectionalCriterion
from rhubm_qp.criteria._kinematics import (
    VELOCITY_RATIO_GRADIENT,
    contract_hessian,
    gram,
    gram_adjugate_single,
    gram_inverse,
    hand_axes_columns,
    jacobian_block,
)
from rhubm_qp.criteria.context import (
    CriterionContext,
    joint_weights,
    unit_direction,
    unit_directions,
)

if TYPE_CHECKING:
    from rhubm_qp.body.kinematics import PostureKinematics
    from rhubm_qp.body.model import UpperBodyModel

Array = NDArray[np.float64]


class VelocityRatio(DirectionalCriterion):
    """Weighted velocity ratio along the direction of motion (maximised).

    Args:
        name: Criterion name.
        part: ``"linear"`` (LVR) or ``"angular"`` (AVR): which Jacobian block and which half of
            a 6-vector direction.

    Needs ``context.direction``; ``context.weights`` (default: the model's link weights) is W.
    """

    _gradient_kernel = VELOCITY_RATIO_GRADIENT

    def _terms(
        self, model: UpperBodyModel, q: Array, context: CriterionContext | None, columns: Array
    ) -> tuple[Array, Array, Array, Array]:
        """VR (N,), ``y = B^-1 u`` (N, 3), ``W^-1`` (10,), the defined-mask (N,)."""
        unit, moving = unit_directions(context, self.part, q.shape[0], self.name)
        inverse_weights = 1.0 / joint_weights(model, context)
        inverse, _, regular = gram_inverse(gram(columns, inverse_weights))  # 0 where singular
        y = np.einsum("nab,nb->na", inverse, unit)
        denominator = np.einsum("na,na->n", unit, y)
        ok = moving & regular & (denominator > 0.0)
        value = np.where(ok, 1.0 / np.where(ok, denominator, 1.0), 0.0)
        return value, y, inverse_weights, ok

    def evaluate_gradient(
        self, model: UpperBodyModel, q: Array, context: CriterionContext | None
    ) -> Array:
        axes, columns = hand_axes_columns(model, q, self.part)
        value, y, inverse_weights, ok = self._terms(model, q, context, columns)
        v = np.einsum("nia,na->ni", columns, y) * inverse_weights  # W^-1 J^T y
        k = v[:, :, None] * (y * (2.0 * value**2)[:, None])[:, None, :]  # 2 VR^2 v_i y
        return np.where(ok[:, None], contract_hessian(axes, columns, k, self.part), 0.0)

    def _terms_single(
        self,
        model: UpperBodyModel,
        kinematics: PostureKinematics,
        context: CriterionContext | None = None,
    ) -> tuple[float, Array, Array, Array]:
        """:meth:`_terms` for one posture: VR, ``y`` (3,), ``W^-1`` (10,), ``Jv|Jw`` (3, 10)."""
        unit, moving = unit_direction(context, self.part, self.name)
        inverse_weights = 1.0 / joint_weights(model, context)
        block = jacobian_block(kinematics, self.part)
        adjugate, det, regular = gram_adjugate_single((block * inverse_weights) @ block.T)
        y = adjugate @ (unit * (1.0 / det)) if regular else np.zeros(3)  # B^-1 u
        denominator = float(unit @ y)
        ok = moving and regular and denominator > 0.0
        return (1.0 / denominator if ok else 0.0), y, inverse_weights, block

    def _numpy_gradient_at(
        self,
        model: UpperBodyModel,
        kinematics: PostureKinematics,
        context: CriterionContext | None = None,
    ) -> Array:
        """:meth:`gradient_at` in numpy (without numba; the tests compare the two)."""
        value, y, inverse_weights, block = self._terms_single(model, kinematics, context)
        if value == 0.0:
            return np.zeros(block.shape[1])
        v = (y @ block) * inverse_weights  # W^-1 J^T y
        k = np.outer(y * (2.0 * value**2), v)  # 2 VR^2 y v_i, (3, 10)
        return kinematics.hessian(self.part).contract(k)


LVR = VelocityRatio("LVR", "linear")
AVR = VelocityRatio("AVR", "angular")
