"""The shared frame of the criteria along the direction of motion (LVR, AVR, LMA, AMA).

Each is a function of the hand's linear or angular Jacobian block and the unit direction ``u``
of the hand's motion (``context.direction``). A subclass writes its terms once for a batch
(:meth:`DirectionalCriterion._terms`) and once for one posture
(:meth:`DirectionalCriterion._terms_single`), the value first; the value methods follow here and
the subclass writes the gradients from the same terms.
"""

from __future__ import annotations

from abc import abstractmethod
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from rhubm_qp.body.joints import NUM_JOINTS
from rhubm_qp.criteria._kinematics import compiled_jacobian, hand_axes_columns
from rhubm_qp.criteria.context import CriterionContext, Part, direction_row, joint_weights
from rhubm_qp.criteria.criterion import Criterion

if TYPE_CHECKING:
    from rhubm_qp.body.kinematics import PostureKinematics
    from rhubm_qp.body.model import UpperBodyModel

Array = NDArray[np.float64]


class DirectionalCriterion(Criterion):
    """A criterion of one Jacobian block along the direction of motion (maximised).

    Args:
        name: Criterion name.
        part: ``"linear"`` or ``"angular"``: which Jacobian block and which half of a 6-vector
            direction.
    """

    maximize = True
    #: The subclass's compiled gradient (a kernel of :mod:`rhubm_qp.criteria._kinematics`
    #: taking ``(jacobian, linear, direction, offset, weights, out)``), or None: the numpy code.
    _gradient_kernel: Any = None

    def __init__(self, name: str, part: Part) -> None:
        self.name = name
        self.part: Part = part

    def gradient_at(
        self,
        model: UpperBodyModel,
        kinematics: PostureKinematics,
        context: CriterionContext | None = None,
    ) -> Array:
        """The gradient at the posture ``kinematics`` holds: one compiled pass
        (:attr:`_gradient_kernel`, the numba kernels) where numba is there, else
        :meth:`_numpy_gradient_at` (the same operations; sums may differ in the last bits)."""
        kernel = self._gradient_kernel
        jacobian = None if kernel is None else compiled_jacobian(kinematics)
        if jacobian is None:
            return self._numpy_gradient_at(model, kinematics, context)
        direction, offset = direction_row(context, self.part, self.name)
        out = np.empty(NUM_JOINTS)
        kernel.dispatcher(
            jacobian, self.part == "linear", direction, offset, joint_weights(model, context), out
        )
        return out

    def _numpy_gradient_at(
        self,
        model: UpperBodyModel,
        kinematics: PostureKinematics,
        context: CriterionContext | None = None,
    ) -> Array:
        """:meth:`gradient_at` in numpy (without numba; the tests compare the two). Default:
        :meth:`Criterion.gradient_at <rhubm_qp.criteria.Criterion.gradient_at>`."""
        return Criterion.gradient_at(self, model, kinematics, context)

    @abstractmethod
    def _terms(
        self, model: UpperBodyModel, q: Array, context: CriterionContext | None, columns: Array
    ) -> tuple[Array, Array, Array, Array]:
        """The values (N,) and the terms the batched gradient needs, from the block's
        ``columns`` (N, 10, 3) at postures ``q`` (N, 10)."""

    @abstractmethod
    def _terms_single(
        self,
        model: UpperBodyModel,
        kinematics: PostureKinematics,
        context: CriterionContext | None = None,
    ) -> tuple[float, Array, Array, Array]:
        """:meth:`_terms` for the one posture ``kinematics`` holds: the value first."""

    def evaluate(self, model: UpperBodyModel, q: Array, context: CriterionContext | None) -> Array:
        return self._terms(model, q, context, hand_axes_columns(model, q, self.part)[1])[0]

    def value_at(
        self,
        model: UpperBodyModel,
        kinematics: PostureKinematics,
        context: CriterionContext | None = None,
    ) -> float:
        return self._terms_single(model, kinematics, context)[0]


__all__ = ["DirectionalCriterion"]
