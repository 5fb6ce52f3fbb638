"""The ``lookup`` reference method: postures from a table of measured frames, no IK.

It answers the question every report should ask of an IK: does it add anything over a table?
For each hand pose it returns the mean posture of the 5 most alike measured frames of the same
task (:mod:`rhubm_qp.prior.lookup`). It does not track the hand: its hand-pose errors are what
the table's postures give, and the frames where they exceed the tolerances are reported as not
converged (``TrackResult.messages`` says why).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from rhubm_qp.body.rotations import pose_error
from rhubm_qp.criteria.step_state import StepState
from rhubm_qp.exceptions import TrackingError
from rhubm_qp.ik.result import TrackResult
from rhubm_qp.ik.state import Status, StepResult
from rhubm_qp.prior.lookup import LOOKUP_NEIGHBOURS, LookupTable

if TYPE_CHECKING:
    from rhubm_qp.body.model import UpperBodyModel

Array = NDArray[np.float64]

__all__ = ["LookupMethod"]


class LookupMethod:
    """The nearest-neighbour lookup as a method of :func:`rhubm_qp.ik.track` (module docstring).

    Args:
        table: The lookup table (the prior file's).
        k: Neighbours averaged (>= 1).
        name: The method's name.
        training_participants: Who the table's frames are of (the evaluation marks results on
            them as training data).
    """

    uses_criterion = False
    hard_limits = False
    #: It predicts postures directly (:meth:`predict_trajectory`); it does not track the hand.
    tracks_hand = False

    def __init__(
        self,
        table: LookupTable,
        k: int = LOOKUP_NEIGHBOURS,
        *,
        name: str = "lookup",
        training_participants: tuple[str, ...] = (),
    ) -> None:
        if isinstance(k, bool) or not isinstance(k, int | np.integer) or k < 1:
            raise TrackingError(f"lookup k: expected an integer >= 1, got {k!r}")
        self.table = table
        self.k = int(k)
        self.name = str(name)
        self.training_participants = tuple(training_participants or table.participants)

    def step(self, model: UpperBodyModel, q: Array, error6: Array, state: StepState) -> StepResult:
        raise TrackingError(
            "lookup predicts postures directly (rhubm_qp.ik.track calls predict_trajectory); "
            "it has no IK step"
        )

    def predict_trajectory(
        self,
        model: UpperBodyModel,
        hand: Array,
        q0: Array,
        tol_p: float,
        tol_r: float,
        *,
        time: Any = None,
        task: str | None = None,
    ) -> TrackResult:
        """The table's postures for hand poses (N, 4, 4), as a :class:`TrackResult`."""
        n = hand.shape[0]
        q = self.table.predict(model, hand, task, self.k)
        err = pose_error(model.hand_pose(q), hand)
        converged = (err.position_error <= tol_p) & (err.angle_error <= tol_r)
        outside = np.any((q < model.lower) | (q > model.upper), axis=1)
        task_note = task if task in self.table.tasks else "all tasks"
        messages = (
            f"lookup: postures of the {self.k} nearest measured frames ({task_note}), no IK; "
            f"the hand is within the tolerances on {int(converged.sum())} of {n} points",
        )
        return TrackResult(
            q=q,
            converged=converged,
            position_error=np.asarray(err.position_error, dtype=float),
            angle_error=np.asarray(err.angle_error, dtype=float),
            iterations=np.zeros(n, dtype=np.int64),
            weights=np.full((n, 3, 10), np.nan),
            flags=~converged,
            damped=np.zeros(n, dtype=bool),
            outside_limits=outside,
            status=tuple(Status.OK if c else Status.NOT_CONVERGED for c in converged),
            phase=(None,) * n,
            criterion=(None,) * n,
            method=self.name,
            schedule=None,
            start_violations=(),
            messages=messages,
            errors=("",) * n,
        )

    def __repr__(self) -> str:
        return f"LookupMethod(k={self.k}, frames={self.table.task.size})"
