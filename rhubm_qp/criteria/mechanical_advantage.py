"""Mechanical advantage along the direction of motion: linear (LMA) and angular (AMA) (2.3.4).

Dubey and Luh's mechanical advantage (eqs. 2.15-2.19):

    MA = |f|_Wf / |tau|_Wtau,   |f|_Wf = sqrt(f^T Wf f),   |tau|_Wtau = sqrt(tau^T Wtau tau),
    tau = J^T f

Weights, as section 2.3.4 states them: ``Wf = I`` (the force side is unweighted, as ``W_x = I``
for the velocity ratio, eq. 2.13) and ``Wtau = W``, "a diagonal weight matrix that incorporates
consecutive segment weights": the link weights [kg] (or ``context.weights``; pass
``numpy.ones(10)`` for the unweighted ratio). Only the direction of ``f`` is known (the text:
"we are solely considering the direction of the force"): ``f = u``, the unit direction of the
hand's motion, a force for LMA (``J = Jv``) or a moment for AMA (``J = Jw``). So

    MA = 1 / sqrt(u^T J W J^T u)

Units: LMA [1 / (m sqrt(kg))], AMA [1 / sqrt(kg)]. Gradient (analytic): with ``tau = J^T u``,
``dMA/dq_j = -MA^3 sum_i W_i tau_i u^T (d J_i / d q_j)``.

Defined cases: a zero direction of motion gives MA = 0 with a zero gradient (no gradient
weight). A direction that needs no joint torque at all (``J^T u = 0``: the load is carried by
the structure, MA infinite in theory; it happens only at a singular posture) also gives 0 and a
zero gradient, so the value stays finite.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from rhubm_qp.criteria._directional import DirectionalCriterion
from rhubm_qp.criteria._kinematics import (
    MECHANICAL_ADVANTAGE_GRADIENT,
    NO_TORQUE_RTOL,
    contract_hessian,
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


class MechanicalAdvantage(DirectionalCriterion):
    """Weighted mechanical advantage along the direction of motion (maximised).

    Args:
        name: Criterion name.
        part: ``"linear"`` (LMA, a force) or ``"angular"`` (AMA, a moment).

    Needs ``context.direction``; ``context.weights`` (default: the model's link weights) is Wtau.
    """

    _gradient_kernel = MECHANICAL_ADVANTAGE_GRADIENT

    def _terms(
        self, model: UpperBodyModel, q: Array, context: CriterionContext | None, columns: Array
    ) -> tuple[Array, Array, Array, Array]:
        """MA (N,), ``W tau`` (N, 10), ``u`` (N, 3), the defined-mask (N,)."""
        unit, moving = unit_directions(context, self.part, q.shape[0], self.name)
        weights = joint_weights(model, context)
        tau = np.einsum("nia,na->ni", columns, unit)
        weighted_tau = weights * tau
        squared = np.einsum("ni,ni->n", weighted_tau, tau)
        scale = np.einsum("nia,nia,i->n", columns, columns, weights)
        ok = moving & (squared > NO_TORQUE_RTOL * scale)
        value = np.where(ok, 1.0 / np.sqrt(np.where(ok, squared, 1.0)), 0.0)
        return value, weighted_tau, unit, ok

    def evaluate_gradient(
        self, model: UpperBodyModel, q: Array, context: CriterionContext | None
    ) -> Array:
        axes, columns = hand_axes_columns(model, q, self.part)
        value, weighted_tau, unit, ok = self._terms(model, q, context, columns)
        k = weighted_tau[:, :, None] * (unit * (-(value**3))[:, None])[:, None, :]
        return np.where(ok[:, None], contract_hessian(axes, columns, k, self.part), 0.0)

    def _terms_single(
        self,
        model: UpperBodyModel,
        kinematics: PostureKinematics,
        context: CriterionContext | None = None,
    ) -> tuple[float, Array, Array, Array]:
        """:meth:`_terms` for one posture: MA, ``W tau`` (10,), ``u`` (3,), ``Jv|Jw`` (3, 10)."""
        unit, moving = unit_direction(context, self.part, self.name)
        weights = joint_weights(model, context)
        block = jacobian_block(kinematics, self.part)
        tau = unit @ block
        weighted_tau = weights * tau
        squared = float(weighted_tau @ tau)
        scale = float((block * block).sum(axis=0) @ weights)
        ok = moving and squared > NO_TORQUE_RTOL * scale
        return (1.0 / math.sqrt(squared) if ok else 0.0), weighted_tau, unit, block

    def _numpy_gradient_at(
        self,
        model: UpperBodyModel,
        kinematics: PostureKinematics,
        context: CriterionContext | None = None,
    ) -> Array:
        """:meth:`gradient_at` in numpy (without numba; the tests compare the two)."""
        value, weighted_tau, unit, block = self._terms_single(model, kinematics, context)
        if value == 0.0:
            return np.zeros(block.shape[1])
        k = np.outer(unit * -(value**3), weighted_tau)  # -MA^3 W_i tau_i u, (3, 10)
        return kinematics.hessian(self.part).contract(k)


LMA = MechanicalAdvantage("LMA", "linear")
AMA = MechanicalAdvantage("AMA", "angular")
