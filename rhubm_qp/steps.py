"""The interface every IK step method implements (closed form and QP alike).

A method turns the hand's remaining pose error into one joint step::

    result = method.step(model, q, error6, state)
    q = q + result.dq

``error6`` is ``[p_T - p_C; log(R_T R_C^T)]`` [m; rad] in the base frame (see
:func:`rhubm_qp.rotations.pose_error`), already capped by the tracker to the part of the error
this step should remove (section 3.5's subdivision).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    from rhubm_qp.criteria import Criterion, CriterionContext
    from rhubm_qp.kinematics import PostureKinematics
    from rhubm_qp.model import UpperBodyModel
    from rhubm_qp.weights import WeightComponents

Array = NDArray[np.float64]


@dataclass
class StepState:
    """What a step may need besides ``q`` and the error; the tracker updates it in place.

    Attributes:
        q_prev: The configuration before the previous step [rad] (10,), or None at the start
            (joint-limit weights use it to see whether a joint moves toward its limit).
        criterion: The phase's dominant criterion, or None (no gradient weights).
        context: The criterion's context (direction of motion, payload), or None.
        phase: The phase's name, or None.
        jacobian: The hand Jacobian (6, 10) at ``q`` if the caller already has it (the tracker
            computes it with the pose); None makes the method compute it.
        kinematics: The caller's single-posture kinematics object
            (:meth:`~rhubm_qp.model.UpperBodyModel.single_kinematics`), or None. A method that
            needs the DH frames (the gradient weights) calls ``kinematics.at(q)``, which
            reuses what the caller computed at ``q`` and recomputes only for another posture.
    """

    q_prev: Array | None = None
    criterion: Criterion | None = None
    context: CriterionContext | None = None
    phase: str | None = None
    jacobian: Array | None = None
    kinematics: PostureKinematics | None = None


@dataclass(frozen=True)
class StepResult:
    """One IK step.

    Attributes:
        dq: Joint step [rad] (10,), always finite (a method raises rather than return NaN).
        weights: The weight components the step used, or None (LN).
        damped: True if damping was switched on (near-singular weighted Jacobian).
        status: ``"ok"``, ``"damped"``, ``"qp_failed_fallback"``, ...
        min_singular_value: Smallest singular value of ``J W^-1/2`` at this step (NaN if the
            method does not compute it).
    """

    dq: Array
    weights: WeightComponents | None = None
    damped: bool = False
    status: str = "ok"
    min_singular_value: float = math.nan


@runtime_checkable
class StepMethod(Protocol):
    """An IK step method: LN, WLN, WLN_CWM or a QP."""

    name: str

    def step(self, model: UpperBodyModel, q: Array, error6: Array, state: StepState) -> StepResult:
        """One joint step [rad] that removes ``error6`` [m; rad] to first order."""
        ...


def jacobian_at(model: Any, q: Array, state: StepState) -> Array:
    """``state.jacobian`` if set, else the model's Jacobian at ``q`` (fast path, (6, 10))."""
    if state.jacobian is not None:
        return state.jacobian
    from rhubm_qp.kinematics import hand_jacobian

    return hand_jacobian(model.geometry, np.asarray(q, dtype=float).reshape(1, -1))[0]
