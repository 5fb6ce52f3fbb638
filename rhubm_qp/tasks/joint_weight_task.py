"""The joint-weight term ``1/2 dq^T W dq`` of the weighted least-norm step."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any, Literal

import numpy as np

from rhubm_qp.body.validation import joint_weights, nonnegative
from rhubm_qp.exceptions import QPError, TaskDefinitionError
from rhubm_qp.tasks.task import Array, Objective, Task

if TYPE_CHECKING:
    from rhubm_qp.body.kinematics import PostureKinematics
    from rhubm_qp.body.model import UpperBodyModel
    from rhubm_qp.criteria import Criterion, CriterionContext
    from rhubm_qp.criteria.step_state import StepState
    from rhubm_qp.criteria.weights import CombinedWeights, WeightComponents

WeightMode = Literal["identity", "link", "cwm"]
WEIGHT_MODES: tuple[str, ...] = ("identity", "link", "cwm")


class JointWeightTask(Task):
    r"""The cost ``1/2 dq^T W dq``, ``W = diag(w)``, with ``w`` from
    :mod:`rhubm_qp.criteria.weights`.

    ``weights`` selects ``w``:

    * ``"identity"``: ``w = 1`` (the least-norm step, eq. 6.4);
    * ``"link"``: the static link weights [kg] of the model's subject (section 6.1.2.1);
    * ``"cwm"``: the combined weights of eq. 6.20, ``w = w_link + A w_joint_limit + B w_gradient``,
      recomputed at every step from ``q``, the previous posture ``state.q_prev`` (joint-limit
      weights, eqs. 6.12-6.16) and the phase's dominant criterion ``state.criterion`` with
      ``state.context`` (gradient weights, eq. 6.19);
    * an array (10,) > 0: fixed weights.

    With a hard hand task and no active inequality, this cost gives exactly the closed-form
    WLN step with the same ``w`` (:mod:`rhubm_qp.ik.least_norm`). As a mink task its error is
    ``0`` and its Jacobian ``W^1/2`` (cost 1), so mink's ``1/2 |J dq|^2`` is the same term (a
    metric, not the derivative of an error: ``jacobian_is_derivative`` is False).

    Args:
        model: The model, for :func:`mink.solve_ik` only (see :class:`~rhubm_qp.tasks.Task`).
        weights: ``"identity"``, ``"link"``, ``"cwm"`` or fixed weights (10,).
        A: Factor of the joint-limit weights (``"cwm"``), >= 0.
        B: Factor of the gradient weights (``"cwm"``), >= 0.
        k: Joint-limit weight factor of eq. 6.15 (``"cwm"``), >= 0.
        criterion: Criterion of the gradient weights; None: the step state's dominant one.
        context: Its context; None: the step state's.
    """

    k: int = 10
    jacobian_is_derivative = False

    def __init__(
        self,
        model: UpperBodyModel | None = None,
        weights: WeightMode | Any = "link",
        A: float = 1.0,
        B: float = 1.0,
        k: float = 1.0,
        criterion: Criterion | None = None,
        context: CriterionContext | None = None,
    ) -> None:
        super().__init__(model, np.ones(10))
        self._fixed: Array | None = None
        if isinstance(weights, str):
            if weights not in WEIGHT_MODES:
                raise TaskDefinitionError(
                    f"JointWeightTask weights: expected one of {WEIGHT_MODES} or 10 values, "
                    f"got {weights!r}"
                )
            self.mode: str = weights
        else:
            fixed = joint_weights(weights, "JointWeightTask weights", TaskDefinitionError)
            if not np.all(np.isfinite(fixed)):
                raise TaskDefinitionError(
                    f"JointWeightTask weights: expected 10 finite values > 0, got {fixed}"
                )
            self.mode, self._fixed = "fixed", fixed
        self.A = nonnegative(A, "A", TaskDefinitionError)
        self.B = nonnegative(B, "B", TaskDefinitionError)
        self.weight_factor = nonnegative(k, "k", TaskDefinitionError)
        self.criterion = criterion
        self.context = context
        self._cwm = self.uses_criterion = self.mode == "cwm"
        # caches, per model: the static weights, the combined-weights evaluator, the last call
        self._static: tuple[Array, WeightComponents | None] = (np.ones(10), None)
        self._static_for: Any = None  # the model of the static weights (never set for "cwm")
        self._static_subject: Any = None
        self._combined: CombinedWeights | None = None
        self._cache_key: tuple[Any, ...] | None = None
        self._cache: tuple[Array, WeightComponents | None] = (np.ones(10), None)
        self._seen: tuple[Any, Any, Any, Any] = (None, None, None, None)

    def weights_and_components(
        self, kinematics: PostureKinematics, state: StepState | None = None
    ) -> tuple[Array, WeightComponents | None]:
        """The weights ``w`` (10,) at the posture ``kinematics`` holds, and their components
        (None for ``"identity"``). The gradient weights reuse the kinematics' frames."""
        if not self._cwm:
            model = kinematics.model
            if self._static_for is not model or model.subject is not self._static_subject:
                self._static = self._static_weights(model)  # once per model (and subject)
                self._static_for, self._static_subject = model, model.subject
            return self._static
        criterion = self.criterion
        context = self.context
        q_prev = None
        if state is not None:
            q_prev = state.q_prev
            criterion = criterion if criterion is not None else state.criterion
            context = context if context is not None else state.context
        posture = kinematics.key
        # Key on the values (a tracker updates its state in place), not on the state object.
        key = (
            posture,
            None if q_prev is None else np.asarray(q_prev, dtype=float).tobytes(),
            id(criterion),
            id(context),
            id(kinematics.model),
        )
        if key == self._cache_key:
            return self._cache
        model = kinematics.model
        combined = self._combined
        if combined is None or combined.model is not model:
            from rhubm_qp.criteria.weights import CombinedWeights

            combined = self._combined = CombinedWeights(model, self.A, self.B, self.weight_factor)
        components = combined(kinematics.q, q_prev, criterion, context, kinematics)
        w = np.asarray(components.total, dtype=float)
        if not (np.minimum.reduce(w) > 0.0 and math.isfinite(np.add.reduce(w))):
            raise QPError(f"JointWeightTask: combined weights must be finite and > 0, got {w}")
        self._cache_key, self._cache = key, (w, components)
        self._seen = (posture, q_prev, criterion, context)  # the objects of this evaluation
        return w, components

    def weights(self, kinematics: PostureKinematics, state: StepState | None = None) -> Array:
        """The weights ``w`` (10,) at the posture ``kinematics`` holds (see
        :meth:`weights_and_components`)."""
        return self.weights_and_components(kinematics, state)[0]

    def weight_components(
        self, kinematics: PostureKinematics, state: StepState | None = None
    ) -> WeightComponents | None:
        """The components of :meth:`weights_and_components`. Asked right after an evaluation
        with the same objects (the QP method reports the weights of the QP it just built),
        they are that evaluation's, found by identity: no second key."""
        if self._cwm and state is not None:
            posture, q_prev, criterion, context = self._seen
            if (
                posture is kinematics.key
                and q_prev is state.q_prev
                and criterion is (self.criterion if self.criterion is not None else state.criterion)
                and context is (self.context if self.context is not None else state.context)
            ):
                return self._cache[1]
        return self.weights_and_components(kinematics, state)[1]

    def _static_weights(self, model: UpperBodyModel) -> tuple[Array, WeightComponents | None]:
        from rhubm_qp.criteria.weights import WeightComponents

        if self.mode == "identity":
            return np.ones(10), None
        w = self._fixed if self._fixed is not None else np.asarray(model.link_weights, float)
        zeros = np.zeros(10)
        return w, WeightComponents(link=w, joint_limit=zeros, gradient=zeros, A=0.0, B=0.0)

    def error_and_jacobian(
        self, kinematics: PostureKinematics, state: StepState | None = None
    ) -> tuple[Array, Array]:
        return np.zeros(10), np.diag(np.sqrt(self.weights(kinematics, state)))

    def objective(self, kinematics: PostureKinematics, state: StepState | None = None) -> Objective:
        return Objective(np.diag(self.weights(kinematics, state)), np.zeros(10))

    def is_least_squares(self) -> bool:
        return True  # objective() is the least-squares form, written out for speed

    def __getstate__(self) -> dict[str, Any]:
        state = super().__getstate__()
        state["_static_for"] = state["_combined"] = state["_cache_key"] = None  # per-model caches
        state["_seen"] = (None, None, None, None)
        return state

    def __repr__(self) -> str:
        return f"JointWeightTask(weights={self.mode!r})"
