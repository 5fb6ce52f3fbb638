"""The joint-weight term ``1/2 dq^T W dq`` of the weighted least-norm step."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any, Literal

import numpy as np

from rhubm_qp.exceptions import QPError, TaskDefinitionError
from rhubm_qp.tasks.task import Array, Kinematics, Objective, Task

if TYPE_CHECKING:
    from rhubm_qp.criteria import Criterion, CriterionContext
    from rhubm_qp.kinematics import PostureKinematics
    from rhubm_qp.model import UpperBodyModel
    from rhubm_qp.weights import CombinedWeights, WeightComponents

WeightMode = Literal["identity", "link", "cwm"]
WEIGHT_MODES: tuple[str, ...] = ("identity", "link", "cwm")


class JointWeightTask(Task):
    r"""The cost ``1/2 dq^T W dq``, ``W = diag(w)``, with ``w`` from :mod:`rhubm_qp.weights`.

    ``weights`` selects ``w``:

    * ``"identity"``: ``w = 1`` (the least-norm step, eq. 6.4);
    * ``"link"``: the static link weights [kg] (section 6.1.2.1);
    * ``"cwm"``: the combined weights of eq. 6.20, ``w = w_link + A w_joint_limit + B w_gradient``,
      recomputed at every step from ``q``, the previous posture ``step_state.q_prev`` (joint-limit
      weights, eqs. 6.12-6.16) and the phase's dominant criterion ``step_state.criterion`` with
      ``step_state.context`` (gradient weights, eq. 6.19);
    * an array (10,) > 0: fixed weights.

    With a hard hand task and no active inequality, this cost gives exactly the closed-form
    WLN step with the same ``w`` (:mod:`rhubm_qp.closed_form`). As a mink task its error is
    ``0`` and its Jacobian ``W^1/2`` (cost 1), so mink's ``1/2 |J dq|^2`` is the same term.

    Args:
        model: The model.
        weights: ``"identity"``, ``"link"``, ``"cwm"`` or fixed weights (10,).
        A: Factor of the joint-limit weights (``"cwm"``).
        B: Factor of the gradient weights (``"cwm"``).
        k: Joint-limit weight factor of eq. 6.15 (``"cwm"``).
        criterion: Criterion of the gradient weights; None: the step state's dominant one.
        context: Its context; None: the step state's.
    """

    k: int = 10

    def __init__(
        self,
        model: UpperBodyModel,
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
            fixed = np.asarray(weights, dtype=float).reshape(-1)
            if fixed.shape != (10,) or not np.all(np.isfinite(fixed)) or np.any(fixed <= 0.0):
                raise TaskDefinitionError(
                    f"JointWeightTask weights: expected 10 finite values > 0, got {fixed}"
                )
            self.mode, self._fixed = "fixed", fixed
        for label, value in (("A", A), ("B", B), ("k", k)):
            if not (np.isfinite(value) and value >= 0.0):
                raise TaskDefinitionError(
                    f"JointWeightTask {label}: expected a finite value >= 0, got {value!r}"
                )
        self.A, self.B, self.weight_factor = float(A), float(B), float(k)
        self.criterion = criterion
        self.context = context
        self.components: WeightComponents | None = None
        self._static: Array | None = None
        self._cache_key: tuple[Any, ...] | None = None
        self._cache: Array = np.ones(10)
        self._combined: CombinedWeights | None = None

    def weights(self, q: Array, posture: PostureKinematics | None = None) -> Array:
        """The weights ``w`` (10,) at ``q`` [rad]; sets :attr:`components`.

        ``posture``: the model's single-posture kinematics at ``q`` if the caller has them
        (the gradient weights reuse its frames), else None.
        """
        if self.mode != "cwm":
            if self._static is None:
                self._static = self._static_weights()
            return self._static
        state = self.step_state
        criterion = self.criterion
        context = self.context
        q_prev = None
        if state is not None:
            q_prev = state.q_prev
            criterion = criterion if criterion is not None else state.criterion
            context = context if context is not None else state.context
        # The tracker updates its state in place: key on the values, not the state object.
        key = (
            np.asarray(q, dtype=float).tobytes(),
            None if q_prev is None else np.asarray(q_prev, dtype=float).tobytes(),
            id(criterion),
            id(context),
        )
        if key == self._cache_key:
            return self._cache
        if self._combined is None:
            from rhubm_qp.weights import CombinedWeights

            self._combined = CombinedWeights(self.model, self.A, self.B, self.weight_factor)
        components = self._combined(q, q_prev, criterion, context, posture)
        w = np.asarray(components.total, dtype=float)
        if not (np.minimum.reduce(w) > 0.0 and math.isfinite(np.add.reduce(w))):
            raise QPError(f"JointWeightTask: combined weights must be finite and > 0, got {w}")
        self.components = components
        self._cache_key, self._cache = key, w
        return w

    def _static_weights(self) -> Array:
        from rhubm_qp.weights import WeightComponents

        if self.mode == "identity":
            self.components = None
            return np.ones(10)
        w = self._fixed if self._fixed is not None else np.asarray(self.model.link_weights, float)
        zeros = np.zeros(10)
        self.components = WeightComponents(link=w, joint_limit=zeros, gradient=zeros, A=0.0, B=0.0)
        return w

    def error_and_jacobian(self, kinematics: Kinematics) -> tuple[Array, Array]:
        return np.zeros(10), np.diag(np.sqrt(self.weights(kinematics.q, kinematics.posture)))

    def objective(self, kinematics: Kinematics) -> Objective:
        return Objective(np.diag(self.weights(kinematics.q, kinematics.posture)), np.zeros(10))

    def is_least_squares(self) -> bool:
        return True  # objective() is the least-squares form, written out for speed

    def __repr__(self) -> str:
        return f"JointWeightTask(weights={self.mode!r})"
