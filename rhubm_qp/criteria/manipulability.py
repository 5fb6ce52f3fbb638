"""Yoshikawa manipulability of the hand: linear (LM) and angular (AM) (section 2.3.1).

``m = sqrt(det(J J^T))`` (eq. 2.3) with ``J`` the linear rows ``Jv`` (LM) [m^3] or the angular
rows ``Jw`` (AM) [dimensionless] of the geometric Jacobian at the palm centre, base frame.

The gradient is analytic (the ``jacobm`` of robotics-toolbox-python, Haviland and Corke 2023,
eq. 56): with ``A = J J^T``,

    d m / d q_j = m * trace(A^-1 (dJ/dq_j J^T + J dJ/dq_j^T)) / 2 = m * <A^-1 J, dJ/dq_j>_F

At a singular posture (``det A`` below ``SINGULAR_RTOL`` relative to its scale) the value is
``sqrt(max(det A, 0))`` (0 up to round-off, never NaN) and the gradient is 0: ``m`` is not
differentiable there.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from rhubm_qp.body.joints import NUM_JOINTS
from rhubm_qp.criteria._kinematics import (
    MANIPULABILITY_GRADIENT,
    compiled_jacobian,
    contract_hessian,
    det3,
    gram,
    gram_adjugate_single,
    gram_inverse,
    hand_axes_columns,
    jacobian_block,
)
from rhubm_qp.criteria.context import CriterionContext, Part
from rhubm_qp.criteria.criterion import Criterion

if TYPE_CHECKING:
    from rhubm_qp.body.kinematics import PostureKinematics
    from rhubm_qp.body.model import UpperBodyModel

Array = NDArray[np.float64]


class Manipulability(Criterion):
    """Yoshikawa manipulability of the linear or angular Jacobian block (maximised).

    Args:
        name: Criterion name.
        part: ``"linear"`` (``Jv``, LM) or ``"angular"`` (``Jw``, AM).
    """

    maximize = True

    def __init__(self, name: str, part: Part) -> None:
        self.name = name
        self.part: Part = part

    def evaluate(self, model: UpperBodyModel, q: Array, context: CriterionContext | None) -> Array:
        _, columns = hand_axes_columns(model, q, self.part)
        det = np.linalg.det(gram(columns))
        return np.sqrt(np.maximum(det, 0.0))

    def evaluate_gradient(
        self, model: UpperBodyModel, q: Array, context: CriterionContext | None
    ) -> Array:
        axes, columns = hand_axes_columns(model, q, self.part)
        inverse, det, _ = gram_inverse(gram(columns))  # inverse 0 where singular
        value = np.sqrt(np.maximum(det, 0.0))
        weighted = np.einsum("nab,nib->nia", inverse, columns) * value[:, None, None]  # m A^-1 J
        return contract_hessian(axes, columns, weighted, self.part)

    def value_at(
        self,
        model: UpperBodyModel,
        kinematics: PostureKinematics,
        context: CriterionContext | None = None,
    ) -> float:
        block = jacobian_block(kinematics, self.part)
        return math.sqrt(max(det3(block @ block.T), 0.0))

    def gradient_at(
        self,
        model: UpperBodyModel,
        kinematics: PostureKinematics,
        context: CriterionContext | None = None,
    ) -> Array:
        """The gradient at the posture ``kinematics`` holds: one compiled pass
        (:mod:`rhubm_qp.criteria._kinematics`, the numba kernels) where numba is there, else
        :meth:`_numpy_gradient_at` (the same operations; sums may differ in the last bits)."""
        jacobian = compiled_jacobian(kinematics)
        if jacobian is not None:
            out = np.empty(NUM_JOINTS)
            MANIPULABILITY_GRADIENT.dispatcher(jacobian, self.part == "linear", out)
            return out
        return self._numpy_gradient_at(model, kinematics, context)

    def _numpy_gradient_at(
        self,
        model: UpperBodyModel,
        kinematics: PostureKinematics,
        context: CriterionContext | None = None,
    ) -> Array:
        """:meth:`gradient_at` in numpy (without numba; the tests compare the two)."""
        block = jacobian_block(kinematics, self.part)
        adjugate, det, regular = gram_adjugate_single(block @ block.T)
        if not regular:
            return np.zeros(block.shape[1])
        weighted = (adjugate @ block) * (1.0 / math.sqrt(det))  # m A^-1 J, m = sqrt(det A)
        return kinematics.hessian(self.part).contract(weighted)


LM = Manipulability("LM", "linear")
AM = Manipulability("AM", "angular")
