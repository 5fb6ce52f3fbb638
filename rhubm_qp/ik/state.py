"""The interface every IK step method implements (closed form and QP alike).

A method turns the hand's remaining pose error into one joint step::

    result = method.step(model, q, error6, state)
    q = q + result.dq

``error6`` is ``[p_T - p_C; log(R_T R_C^T)]`` [m; rad] in the base frame (see
:func:`rhubm_qp.body.rotations.pose_error`), already capped by the tracker to the part of the error
this step should remove (section 3.5's subdivision). :class:`StepState` is what the step may
need besides ``q`` and the error; the QP method hands its tasks and limits the same record, with
the step's error filled in (:meth:`StepState.for_terms`), as an argument: a task is never told
about the step by mutating it. :class:`StepState` itself lives below the terms, in
:mod:`rhubm_qp.criteria.step_state` (the tasks and limits annotate it without importing the IK
core); it is re-exported here and from :mod:`rhubm_qp.ik`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from rhubm_qp.criteria.step_state import StepState

if TYPE_CHECKING:
    from rhubm_qp.body.model import UpperBodyModel
    from rhubm_qp.criteria.weights import WeightComponents

Array = NDArray[np.float64]

__all__ = ["Status", "StepMethod", "StepResult", "StepState", "jacobian_at"]


class Status(str, Enum):
    """The status of a step (:attr:`StepResult.status`) and of a tracked point
    (:attr:`rhubm_qp.ik.TrackResult.status`). A ``str``: ``Status.OK == "ok"``.

    Members:
        OK: A plain step; a converged point.
        DAMPED: Damping was on (near-singular weighted Jacobian); a converged point that used it.
        QP_FAILED_FALLBACK: The QP with its equality tasks held exactly had no solution; the
            step solved it with them relaxed to costs (the soft fallback of
            :class:`rhubm_qp.ik.QPMethod`). The point is flagged.
        NOT_CONVERGED: A point not within the tolerances after ``max_iter`` steps (flagged).
        STEP_FAILED: A step raised or returned a non-finite step; the reason is in
            :attr:`rhubm_qp.ik.TrackResult.errors` (flagged).
        RESTARTED: A point that a hard-limit method could not reach from the previous point's
            posture (trapped at its joint limits), solved again from another start and
            converged there (:func:`rhubm_qp.ik.track`'s ``restarts``): the posture jumps at
            this point, which is flagged.
    """

    OK = "ok"
    DAMPED = "damped"
    QP_FAILED_FALLBACK = "qp_failed_fallback"
    NOT_CONVERGED = "not_converged"
    STEP_FAILED = "step_failed"
    RESTARTED = "restarted"

    # Hash and print like the string, so that "ok" in {Status.OK} and f"{status}" behave.
    __hash__ = str.__hash__

    def __str__(self) -> str:
        return self.value

    def __format__(self, spec: str) -> str:
        return format(self.value, spec)

    @property
    def plain(self) -> bool:
        """True for the statuses that are not a fallback or a failure (ok, damped)."""
        return self in (Status.OK, Status.DAMPED)


@dataclass(frozen=True)
class StepResult:
    """One IK step.

    Attributes:
        dq: Joint step [rad] (10,), always finite (a method raises rather than return NaN).
        weights: The weight components the step used, or None (LN).
        damped: True if damping was switched on (near-singular weighted Jacobian).
        status: A :class:`Status` (``Status.OK``, ``Status.DAMPED``,
            ``Status.QP_FAILED_FALLBACK``); anything but ok/damped flags the point.
        min_singular_value: Smallest singular value of ``J W^-1/2`` at this step (NaN if the
            method does not compute it).
    """

    dq: Array
    weights: WeightComponents | None = None
    damped: bool = False
    status: Status | str = Status.OK
    min_singular_value: float = math.nan


@runtime_checkable
class StepMethod(Protocol):
    """An IK step method: LN, WLN, WLN_CWM, a QP, or yours.

    Everything the tracker reads is declared here:

    Attributes:
        name: The method's name (``TrackResult.method``).
        uses_criterion: Whether a step reads ``state.criterion`` / ``state.context`` (the
            tracker builds the per-point criterion context only for methods that do).
        hard_limits: Whether every step keeps ``q`` inside the model's joint limits (the
            tracker then starts from ``q0`` clipped into them, and reports it).
    """

    name: str
    uses_criterion: bool
    hard_limits: bool

    def step(self, model: UpperBodyModel, q: Array, error6: Array, state: StepState) -> StepResult:
        """One joint step [rad] that removes ``error6`` [m; rad] to first order."""
        ...


def jacobian_at(model: Any, q: Array, state: StepState) -> Array:
    """``state.jacobian`` if set, else the model's Jacobian at ``q`` (unchecked, (6, 10))."""
    if state.jacobian is not None:
        return state.jacobian
    from rhubm_qp.body.kinematics import hand_jacobian

    return hand_jacobian(model.geometry, np.asarray(q, dtype=float).reshape(1, -1))[0]
