"""The learned posture-prior task: the posture people take, in the hand task's null space."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from rhubm_qp.body.joints import NUM_JOINTS
from rhubm_qp.body.validation import as_vector
from rhubm_qp.exceptions import TaskDefinitionError
from rhubm_qp.prior.gains import DEFAULT_GAINS
from rhubm_qp.tasks.frame_prior import FramePrior, as_frame_prior
from rhubm_qp.tasks.posture_task import PostureTask, wrap

if TYPE_CHECKING:
    from rhubm_qp.body.kinematics import PostureKinematics
    from rhubm_qp.body.model import UpperBodyModel
    from rhubm_qp.criteria.step_state import StepState

Array = np.ndarray

#: Default blend toward the prior per point (:data:`rhubm_qp.prior.gains.DEFAULT_GAINS`: the
#: median of the issue-11 research's folds' inner-CV picks, rounded).
DEFAULT_ALPHA = DEFAULT_GAINS.alpha
#: Default per-joint weights ``w`` [1/rad^2] relative to the shoulder's: torso 60 (x3),
#: shoulder 1 (x3), elbow 4, pronation 0.01 (the prior's least reliable joint), wrist 5 (x2).
DEFAULT_WEIGHTS: tuple[float, ...] = DEFAULT_GAINS.weights


class PosturePriorTask(PostureTask):
    r"""Stay near the posture a learned prior predicts for the point's hand pose.

    Per trajectory point the prior (:mod:`rhubm_qp.prior`) predicts the posture ``q*`` people
    take for the point's *target* hand pose, and the task's target is the blend

    .. math:: q_t = q_{start} + \alpha\, \mathrm{wrap}(q^* - q_{start})

    from the posture the point started from (the previous point's result), formed once per
    point, not per iteration (so the result does not depend on the iteration count). The cost
    is :class:`PostureTask`'s with ``c_j = sqrt(w_j)``: ``1/2 sum_j w_j (q_j + dq_j - qt_j)^2``.
    With the hand task hard it acts in the hand's null space (the torso and the arm's swivel
    about the shoulder-wrist axis): the step is the weighted least-norm step plus
    ``(I - J_W^+ J)(q_t - q)`` (``J_W^+ = W^-1 J^T (J W^-1 J^T)^-1``, the sketch of
    ``docs/human_prior.md``). ``alpha`` < 1 is a first-order low-pass of the prior along the
    trajectory; the weights say how strongly each joint is held to it.

    Outside a tracker (no point in the step state) the prior sees the current hand pose and the
    target is blended from the current posture, held fixed for the step.

    Args:
        model: The model, for :func:`mink.solve_ik` only (see :class:`~rhubm_qp.tasks.Task`).
        prior: A :class:`~rhubm_qp.prior.PosturePrior`, its file, or a
            :class:`~rhubm_qp.tasks.FramePrior` (shared with an
            :class:`~rhubm_qp.tasks.ElbowPriorTask`).
        alpha: Blend per point in (0, 1].
        weights: Per-joint weights ``w`` (10,) >= 0 [1/rad^2], or a number.
    """

    def __init__(
        self,
        model: UpperBodyModel | None = None,
        prior: Any = None,
        alpha: float = DEFAULT_ALPHA,
        weights: Any = DEFAULT_WEIGHTS,
    ) -> None:
        w = as_vector(weights, NUM_JOINTS, "PosturePriorTask weights", TaskDefinitionError)
        if np.any(w < 0.0):
            raise TaskDefinitionError(f"PosturePriorTask weights: expected >= 0, got {w}")
        if not (isinstance(alpha, int | float) and 0.0 < alpha <= 1.0):
            raise TaskDefinitionError(f"PosturePriorTask alpha: expected in (0, 1], got {alpha!r}")
        # the blended target is within one point's motion of the posture: no wrap needed
        super().__init__(model, cost=np.sqrt(w), wrapped=False)
        self.frame_prior: FramePrior = as_frame_prior(prior)
        self.alpha = float(alpha)
        self.weights = w
        self._for: Any = None  # the prediction the cached target was blended from
        self._target_cache = np.zeros(NUM_JOINTS)

    def __getstate__(self) -> dict[str, Any]:
        state = super().__getstate__()
        state["_for"] = None
        return state

    def target(self, kinematics: PostureKinematics, state: StepState | None = None) -> Array:
        """The blended target ``q_t`` [rad] (10,) of the point (class docstring)."""
        value = self.frame_prior.at(kinematics, state)
        if value is self._for:
            return self._target_cache  # the same point: the blend is formed once
        q_star = value[0]
        start = self.frame_prior.start(kinematics, state)
        self._target_cache = start + self.alpha * wrap(q_star - start)
        self._for = value
        return self._target_cache

    def __repr__(self) -> str:
        return f"PosturePriorTask(alpha={self.alpha}, weights={np.round(self.weights, 4).tolist()})"


__all__ = ["DEFAULT_ALPHA", "DEFAULT_WEIGHTS", "PosturePriorTask"]
