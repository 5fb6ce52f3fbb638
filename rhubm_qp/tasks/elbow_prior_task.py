"""The learned elbow-position task: the elbow centre where the posture prior puts it."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

from rhubm_qp.body.joints import LANDMARK_FRAME
from rhubm_qp.exceptions import TaskDefinitionError
from rhubm_qp.prior.gains import DEFAULT_GAINS
from rhubm_qp.tasks.frame_prior import FramePrior, as_frame_prior
from rhubm_qp.tasks.posture_prior_task import DEFAULT_ALPHA
from rhubm_qp.tasks.task import Array, Task

if TYPE_CHECKING:
    from rhubm_qp.body.kinematics import PostureKinematics
    from rhubm_qp.body.model import UpperBodyModel
    from rhubm_qp.criteria.step_state import StepState

#: Default elbow cost [1/m^2] in units where the shoulder joints' prior weight is 1 [1/rad^2].
DEFAULT_ELBOW_COST = DEFAULT_GAINS.elbow_cost

_ELBOW = LANDMARK_FRAME["elbow"]


class ElbowPriorTask(Task):
    r"""A position cost on the elbow centre toward the prior's elbow: ``c_E |E(q + dq) - E_t|^2``.

    The prior also predicts the elbow centre relative to the shoulder, scaled by the arm
    length; placed at the shoulder of the point's start posture it gives ``E*``, and the
    target is the blend ``E_t = E_start + alpha (E* - E_start)`` (formed once per point, like
    :class:`~rhubm_qp.tasks.PosturePriorTask`'s). The elbow position does not depend on the
    angle convention and is defined where the shoulder's plane of elevation is not (the hanging
    arm). Error ``e = E(q) - E_t`` [m] (3,), Jacobian the elbow centre's linear Jacobian
    (3, 10), cost ``sqrt(c_E)`` per axis. Worth little on the shipped data (the issue-11
    research: 4.28 vs 4.33 deg mean arm RMS) but cheap.

    Args:
        model: The model, for :func:`mink.solve_ik` only (see :class:`~rhubm_qp.tasks.Task`).
        prior: A :class:`~rhubm_qp.prior.PosturePrior`, its file, or a
            :class:`~rhubm_qp.tasks.FramePrior` (shared with the posture-prior task).
        cost: ``c_E`` >= 0 [1/m^2].
        alpha: Blend per point in (0, 1].
    """

    k: int = 3

    def __init__(
        self,
        model: UpperBodyModel | None = None,
        prior: Any = None,
        cost: float = DEFAULT_ELBOW_COST,
        alpha: float = DEFAULT_ALPHA,
    ) -> None:
        if not (isinstance(cost, int | float) and math.isfinite(cost) and cost >= 0.0):
            raise TaskDefinitionError(f"ElbowPriorTask cost: expected a number >= 0, got {cost!r}")
        if not (isinstance(alpha, int | float) and 0.0 < alpha <= 1.0):
            raise TaskDefinitionError(f"ElbowPriorTask alpha: expected in (0, 1], got {alpha!r}")
        super().__init__(model, np.full(3, math.sqrt(cost)))
        self.frame_prior: FramePrior = as_frame_prior(prior)
        self.elbow_cost = float(cost)
        self.alpha = float(alpha)
        self._for: Any = None  # the prediction the cached target was blended from
        self._target_cache = np.zeros(3)

    def __getstate__(self) -> dict[str, Any]:
        state = super().__getstate__()
        state["_for"] = None
        return state

    def target(self, kinematics: PostureKinematics, state: StepState | None = None) -> Array:
        """The blended elbow target ``E_t`` [m] (3,) of the point."""
        value = self.frame_prior.at(kinematics, state)
        if value is self._for:
            return self._target_cache
        _, elbow_star, _, elbow_start = value
        self._target_cache = elbow_start + self.alpha * (elbow_star - elbow_start)
        self._for = value
        return self._target_cache

    def error_and_jacobian(
        self, kinematics: PostureKinematics, state: StepState | None = None
    ) -> tuple[Array, Array]:
        elbow = kinematics.point(_ELBOW)
        error = elbow - self.target(kinematics, state)
        return error, elbow_jacobian(kinematics, elbow)

    def __repr__(self) -> str:
        return f"ElbowPriorTask(cost={self.elbow_cost}, alpha={self.alpha})"


def elbow_jacobian(kinematics: PostureKinematics, elbow: Array) -> Array:
    """Linear Jacobian [m/rad] (3, 10) of the elbow centre ``elbow`` (3,): column ``j`` is
    ``z_j x (E - o_j)`` for the joints that move it (``j < 6``), else 0 (what
    :meth:`~rhubm_qp.body.kinematics.PostureKinematics.point_jacobian` gives, the cross product
    written out: numpy's ``cross`` costs more than the rest of the task)."""
    axes = kinematics.axes[:_ELBOW]
    lever = elbow - kinematics.origins[:_ELBOW]
    jac = np.zeros((3, 10))
    ax, ay, az = axes[:, 0], axes[:, 1], axes[:, 2]
    lx, ly, lz = lever[:, 0], lever[:, 1], lever[:, 2]
    jac[0, :_ELBOW] = ay * lz - az * ly
    jac[1, :_ELBOW] = az * lx - ax * lz
    jac[2, :_ELBOW] = ax * ly - ay * lx
    return jac


__all__ = ["DEFAULT_ELBOW_COST", "ElbowPriorTask", "elbow_jacobian"]
