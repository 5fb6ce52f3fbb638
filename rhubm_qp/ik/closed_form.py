"""The closed-form step methods :class:`LN`, :class:`WLN` and :class:`WLNCWM` (dissertation
sections 6.1.1-6.1.2).

The math (the damped, weighted least-norm step and its damping) is in
:mod:`rhubm_qp.ik.least_norm`; these classes implement :class:`~rhubm_qp.ik.StepMethod` on it:
the Jacobian from the tracker's state, the weights per step, the step's status.

With numba (the ``fast`` extra) each method's step is one compiled kernel,
:mod:`rhubm_qp.ik.fast_closed_form` (the joint-limit weights, ``W^-1``, the eigen-decomposition,
the damping and the step; the same operations, the same numbers); anything out of the ordinary,
and every step without numba, takes the numpy code here
(:func:`~rhubm_qp.ik.least_norm.solve_unchecked`,
:class:`~rhubm_qp.criteria.weights.CombinedWeights`), which stays the reference and raises as
documented.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Literal

import numpy as np
from numpy.typing import NDArray

from rhubm_qp.body.validation import damping_option, joint_weights, nonnegative
from rhubm_qp.criteria.step_state import StepState
from rhubm_qp.criteria.weights import CombinedWeights, WeightComponents
from rhubm_qp.exceptions import TrackingError
from rhubm_qp.ik.fast_closed_form import fast_least_norm
from rhubm_qp.ik.least_norm import (
    VARIABLE_DAMPING,
    DampingSpec,
    StepSolution,
    inverse_weights,
    solve_unchecked,
)
from rhubm_qp.ik.state import Status, StepResult, jacobian_at

if TYPE_CHECKING:
    from rhubm_qp.body.model import UpperBodyModel

Array = NDArray[np.float64]

__all__ = ["LN", "WLN", "WLNCWM"]


_OK, _DAMPED = Status.OK, Status.DAMPED  # module constants: an enum lookup costs ~70 ns


def _result(solution: StepSolution, weights: WeightComponents | None) -> StepResult:
    return StepResult(
        solution.dq,
        weights,
        solution.damped,
        _DAMPED if solution.damped else _OK,
        solution.min_singular_value,
    )


class LN:
    """Least norm, eq. 6.4 (unweighted), damped near singularities.

    Args:
        damping: None (exact eq. 6.4, raising at a singularity), a constant damping factor
            lambda >= 0, or a :class:`~rhubm_qp.ik.least_norm.Damping` (variable, the default);
            see :func:`~rhubm_qp.ik.least_norm.solve_step`.
    """

    name = "ln"
    #: The tracker builds no criterion context for methods that ignore it.
    uses_criterion = False
    #: The closed forms do not enforce the joint limits (the weights only slow a joint).
    hard_limits = False

    def __init__(self, damping: DampingSpec = VARIABLE_DAMPING) -> None:
        self.damping = damping_option(damping)
        self._fast = fast_least_norm()

    def step(self, model: UpperBodyModel, q: Array, error6: Array, state: StepState) -> StepResult:
        """One LN step removing ``error6`` [m; rad] to first order (compiled with numba:
        :mod:`rhubm_qp.ik.fast_closed_form`, the same step)."""
        jacobian = jacobian_at(model, q, state)
        fast = self._fast
        if fast is not None:
            result = fast.step(jacobian, error6, self.damping)
            if result is not None:
                return result
        return _result(solve_unchecked(jacobian, error6, None, self.damping), None)

    def __repr__(self) -> str:
        return f"LN(damping={self.damping!r})"


class WLN:
    """Weighted least norm with static weights, eq. 6.10 (link weights, section 6.1.2.1).

    Args:
        weights: ``"link"`` for the model's link weights [kg], or fixed weights (10,) > 0.
        damping: As for :class:`LN`.
    """

    name = "wln"
    uses_criterion = False
    hard_limits = False

    def __init__(
        self, weights: Literal["link"] | Any = "link", damping: DampingSpec = VARIABLE_DAMPING
    ) -> None:
        if isinstance(weights, str):
            if weights != "link":
                raise TrackingError(f"WLN weights: expected 'link' or 10 values, got {weights!r}")
            self._fixed: Array | None = None
        else:
            self._fixed = joint_weights(weights, "weights", TrackingError)
        self.damping = damping_option(damping)
        self._model: Any = None
        self._inv_w = np.ones(10)
        self._components: WeightComponents | None = None
        self._fast = fast_least_norm()

    def _prepare(self, model: Any) -> None:
        w = self._fixed if self._fixed is not None else np.asarray(model.link_weights, float)
        zeros = np.zeros(10)
        self._components = WeightComponents(link=w, joint_limit=zeros, gradient=zeros, A=0.0, B=0.0)
        self._inv_w = inverse_weights(w)
        self._model = model

    def step(self, model: UpperBodyModel, q: Array, error6: Array, state: StepState) -> StepResult:
        """One WLN step with the static weights (computed once per model)."""
        if model is not self._model:
            self._prepare(model)
        jacobian = jacobian_at(model, q, state)
        fast = self._fast
        if fast is not None:
            result = fast.step(jacobian, error6, self.damping, self._inv_w, self._components)
            if result is not None:
                return result
        solution = solve_unchecked(jacobian, error6, self._inv_w, self.damping)
        return _result(solution, self._components)

    def __repr__(self) -> str:
        kind = "'link'" if self._fixed is None else np.array2string(self._fixed, precision=3)
        return f"WLN(weights={kind}, damping={self.damping!r})"


class WLNCWM:
    """WLN with the combined weights of eq. 6.20 (WLN_CWM, section 6.1.2.4)::

        W = W_link + A W_joint_limit + B W_gradient

    The joint-limit weights (eqs. 6.12-6.16, tuning factor ``k``) use ``state.q_prev``; the
    gradient weights (eq. 6.19) the phase's dominant criterion ``state.criterion`` with
    ``state.context`` (none in a phase without a criterion).

    The weights come from :class:`~rhubm_qp.criteria.weights.CombinedWeights` (equal to
    :func:`~rhubm_qp.criteria.weights.combined_weights` to rounding), reusing ``state.kinematics``.

    Args:
        A: Tuning factor of the joint-limit weights (1 in the study), >= 0.
        B: Tuning factor of the gradient weights (1 in the study), >= 0.
        k: Joint-limit weight factor of eq. 6.15, >= 0.
        damping: As for :class:`LN`.
        numeric: Central differences per joint (eq. 6.19, step 1e-6 rad) instead of the
            analytic criterion gradient (for comparison: about 10x slower).

    Raises:
        MethodError: ``A``, ``B``, ``k`` or ``damping`` negative or not finite (the rule the
            QP twin ``qp_cwm`` shares: :func:`rhubm_qp.body.validation.nonnegative`).
    """

    name = "wln_cwm"
    uses_criterion = True
    hard_limits = False

    def __init__(
        self,
        A: float = 1.0,
        B: float = 1.0,
        k: float = 1.0,
        damping: DampingSpec = VARIABLE_DAMPING,
        numeric: bool = False,
    ) -> None:
        self.A, self.B, self.k = nonnegative(A, "A"), nonnegative(B, "B"), nonnegative(k, "k")
        self.damping = damping_option(damping)
        self.numeric = bool(numeric)
        self._weights: CombinedWeights | None = None  # bound to the model of the last step
        self._fast = fast_least_norm()

    def step(self, model: UpperBodyModel, q: Array, error6: Array, state: StepState) -> StepResult:
        """One WLN step with the combined weights at ``q`` (``state.kinematics`` reused)."""
        weights = self._weights
        if weights is None or weights.model is not model:
            weights = CombinedWeights(model, self.A, self.B, self.k, numeric=self.numeric)
            self._weights = weights
        fast = self._fast
        if fast is not None:  # the same step compiled (rhubm_qp.ik.fast_closed_form)
            result = fast.combined_step(weights, q, error6, state, self.damping)
            if result is not None:
                return result
        components = weights(q, state.q_prev, state.criterion, state.context, state.kinematics)
        # total >= the link weights > 0, so no division by zero (an inf weight gives 0: frozen)
        inv_w = 1.0 / components.total
        solution = solve_unchecked(jacobian_at(model, q, state), error6, inv_w, self.damping)
        return _result(solution, components)

    def __repr__(self) -> str:
        numeric = ", numeric=True" if self.numeric else ""
        return f"WLNCWM(A={self.A}, B={self.B}, k={self.k}, damping={self.damping!r}{numeric})"
