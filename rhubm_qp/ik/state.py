"""The interface every IK step method implements (closed form and QP alike).

A method turns the hand's remaining pose error into one joint step::

    result = method.step(model, q, error6, state)
    q = q + result.dq

``error6`` is ``[p_T - p_C; log(R_T R_C^T)]`` [m; rad] in the base frame (see
:func:`rhubm_qp.rotations.pose_error`), already capped by the tracker to the part of the error
this step should remove (section 3.5's subdivision). :class:`StepState` is what the step may
need besides ``q`` and the error; the QP method hands its tasks and limits the same record, with
the step's error filled in (:meth:`StepState.for_terms`), as an argument: a task is never told
about the step by mutating it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    from rhubm_qp.criteria import Criterion, CriterionContext
    from rhubm_qp.kinematics import PostureKinematics
    from rhubm_qp.model import UpperBodyModel
    from rhubm_qp.weights import WeightComponents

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


@dataclass(slots=True)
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
        kinematics: The caller's single-posture kinematics
            (:class:`~rhubm_qp.kinematics.PostureKinematics`) at ``q``, or None. A method that
            needs the DH frames (the gradient weights) calls ``kinematics.at(q)``, which
            reuses what the caller computed at ``q`` and recomputes only for another posture.
        error6: The pose error [m; rad] (6,) this step removes: set in the record the QP method
            hands its tasks (:meth:`for_terms`); None in the tracker's.
        equalities: The tasks the QP being built holds exactly (empty in the tracker's record
            and when the QP relaxes them to costs: its soft fallback).
        frame: Index of the trajectory point being tracked (-1 outside the tracker).
        frame_target: That point's target hand pose (4, 4) [m] in the base frame, or None.
        frame_start: The posture [rad] (10,) the point started from (the previous point's
            result; ``q0`` at the first), or None: what per-frame terms (the posture prior's
            blended target, the velocity limits on the frame's total change) are relative to.
        frame_dt: Time [s] from the previous point to this one (from the trajectory's times
            when the tracker has them), or None.
        task: The trial's task name when the caller knows it, or None.
        targets: The whole trajectory's target hand poses (N, 4, 4) [m] (``frame_target`` is
            ``targets[frame]``), or None: what a term that depends only on the targets may
            compute once for all points (the posture prior, vectorised).
    """

    q_prev: Array | None = None
    criterion: Criterion | None = None
    context: CriterionContext | None = None
    phase: str | None = None
    jacobian: Array | None = None
    kinematics: PostureKinematics | None = None
    error6: Array | None = None
    equalities: tuple[Any, ...] = ()
    frame: int = -1
    frame_target: Array | None = None
    frame_start: Array | None = None
    frame_dt: float | None = None
    task: str | None = None
    targets: Array | None = None

    def for_terms(
        self, kinematics: PostureKinematics, error6: Array, equalities: tuple[Any, ...]
    ) -> StepState:
        """A new record for the terms of one QP: this step's state with the kinematics at
        ``q``, the error to remove and the tasks held exactly."""
        return StepState(
            self.q_prev,
            self.criterion,
            self.context,
            self.phase,
            kinematics.jacobian,
            kinematics,
            error6,
            equalities,
            self.frame,
            self.frame_target,
            self.frame_start,
            self.frame_dt,
            self.task,
            self.targets,
        )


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
    from rhubm_qp.kinematics import hand_jacobian

    return hand_jacobian(model.geometry, np.asarray(q, dtype=float).reshape(1, -1))[0]
