"""The state of one IK step as its terms see it: :class:`StepState`.

The tracker fills one record per trajectory point and updates it in place; a QP method hands
its tasks and limits a copy with the step's error filled in (:meth:`StepState.for_terms`). It
lives here, in the lowest layer the terms (:mod:`rhubm_qp.tasks`, :mod:`rhubm_qp.limits`) and
the joint weights share, because it carries the phase's criterion and its context: the terms
annotate it without importing the IK core above them. :mod:`rhubm_qp.ik` re-exports it
(``rhubm_qp.ik.StepState``), with the rest of the step protocol (``StepResult``, ``StepMethod``,
``Status`` in :mod:`rhubm_qp.ik.state`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    from rhubm_qp.body.kinematics import PostureKinematics
    from rhubm_qp.criteria.context import CriterionContext
    from rhubm_qp.criteria.criterion import Criterion

Array = NDArray[np.float64]

__all__ = ["StepState"]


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
            (:class:`~rhubm_qp.body.kinematics.PostureKinematics`) at ``q``, or None. A method that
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
