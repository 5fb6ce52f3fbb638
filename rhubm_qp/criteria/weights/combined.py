"""Link, criterion-gradient and combined weights (dissertation sections 6.1.2.1, 6.1.2.3,
6.1.2.4)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from rhubm_qp.body.subject import link_weights
from rhubm_qp.body.validation import as_configuration
from rhubm_qp.criteria import Criterion, CriterionContext, get_criterion
from rhubm_qp.criteria.criterion import DEFAULT_STEP
from rhubm_qp.criteria.weights.joint_limit import _gain, _joint_limit_weights, _previous
from rhubm_qp.exceptions import CriterionError

if TYPE_CHECKING:
    from rhubm_qp.body.model import UpperBodyModel

Array = NDArray[np.float64]

#: ``link_weights`` lives with the subject (:func:`rhubm_qp.body.subject.link_weights`);
#: re-exported.
__all__ = [
    "WeightComponents",
    "WeightShares",
    "combined_weights",
    "gradient_weights",
    "link_weights",
]


# ------------------------------------------------------------- criterion gradient (6.1.2.3)
def _gradient_weights(
    model: UpperBodyModel,
    q: Array,
    criterion: Criterion,
    context: CriterionContext | None,
    numeric: bool,
    h: float,
) -> Array:
    if numeric:
        grad = criterion.evaluate_numeric_gradient(model, q, context, h)
    else:
        grad = criterion.evaluate_gradient(model, q, context)
    ascent = grad if criterion.maximize else -grad
    return np.maximum(-ascent, 0.0)


def gradient_weights(
    model: UpperBodyModel,
    q: Any,
    criterion: Criterion | str,
    context: CriterionContext | None = None,
    numeric: bool = False,
    h: float = DEFAULT_STEP,
) -> Array:
    """Gradient-based weights of a performance criterion (section 6.1.2.3, eq. 6.19).

    ``w_i = |grad_i|`` where ``grad_i <= 0``, else 0: a joint whose positive motion improves
    the criterion is left free, the others are slowed in proportion to the gradient. ``grad`` is
    the gradient of the objective being maximised: ``df/dq`` for the maximised criteria,
    ``-df/dq`` for a minimised one (GL). Units: those of ``f`` per rad.

    Args:
        criterion: A :class:`~rhubm_qp.criteria.Criterion` or its name (``"LM"``, ...).
        context: Direction of motion, weights, payload (see ``CriterionContext``).
        numeric: Use the central differences of eq. 6.19 (step ``h`` [rad]) instead of the
            analytic gradient.

    Returns:
        (10,) or (N, 10), >= 0.
    """
    arr, single = as_configuration(q)
    if not h > 0.0:
        raise CriterionError(f"h: expected a step > 0 rad, got {h!r}")
    out = _gradient_weights(model, arr, get_criterion(criterion), context, numeric, float(h))
    return out[0] if single else out


# --------------------------------------------------------------------- combined (6.1.2.4)
class WeightShares(NamedTuple):
    """Each component's fraction of the total weight (x 100 for the % rows of Tables 6.3-6.16)."""

    link: Array
    joint_limit: Array
    gradient: Array


@dataclass(frozen=True, eq=False)
class WeightComponents:
    """The three parts of the WLN_CWM weight (eq. 6.20), each (10,) or (N, 10).

    Attributes:
        link: Link weights [kg] (section 6.1.2.1).
        joint_limit: Joint-limit weights (eqs. 6.13-6.17), before the factor ``A``.
        gradient: Criterion-gradient weights (eq. 6.19), before the factor ``B``.
        A, B: The tuning factors of eq. 6.20.
    """

    link: Array
    joint_limit: Array
    gradient: Array
    A: float = 1.0
    B: float = 1.0

    @classmethod
    def unchecked(
        cls, link: Array, joint_limit: Array, gradient: Array, A: float, B: float
    ) -> WeightComponents:
        """``WeightComponents(link, joint_limit, gradient, A, B)`` built without the frozen
        dataclass's ``__init__`` (its five ``object.__setattr__`` calls cost about 1.5 us, a
        tenth of a compiled QP step, :mod:`rhubm_qp.ik.fast_step`): the same object."""
        components = object.__new__(cls)
        components.__dict__.update(link=link, joint_limit=joint_limit, gradient=gradient, A=A, B=B)
        return components

    @property
    def total(self) -> Array:
        """``W = W_link + A W_jointlimit + B W_gradient`` (eq. 6.20), the WLN diagonal."""
        if self.A == 1.0 and self.B == 1.0:  # the study's factors: the same sum, two fewer calls
            return self.link + self.joint_limit + self.gradient
        return self.link + self.A * self.joint_limit + self.B * self.gradient

    def shares(self) -> WeightShares:
        """Fractions of :attr:`total` from the link, ``A`` joint-limit and ``B`` gradient parts."""
        total = self.total
        scale = np.where(total > 0.0, 1.0 / np.where(total > 0.0, total, 1.0), 0.0)
        return WeightShares(
            self.link * scale, self.A * self.joint_limit * scale, self.B * self.gradient * scale
        )

    def mean(self) -> WeightComponents:
        """Components averaged over frames (a (10,) result), as the tables average them."""
        if self.link.ndim == 1:
            return self
        return WeightComponents(
            self.link.mean(axis=0),
            self.joint_limit.mean(axis=0),
            self.gradient.mean(axis=0),
            self.A,
            self.B,
        )


def combined_weights(
    model: UpperBodyModel,
    q: Any,
    q_prev: Any = None,
    criterion: Criterion | str | None = None,
    context: CriterionContext | None = None,
    A: float = 1.0,
    B: float = 1.0,
    k: float = 1.0,
    numeric: bool = False,
) -> WeightComponents:
    """The WLN_CWM weights at ``q``: link + A joint-limit + B criterion-gradient (eq. 6.20).

    Args:
        model: The model (its link weights and joint limits are used).
        q: Joint angles [rad], (10,) or (N, 10); q_prev: the previous posture, or None.
        criterion: The phase's dominant criterion (or its name); None: no gradient weights.
        context: The criterion's context (direction of motion, payload).
        A, B, k: Tuning factors >= 0 (the study uses 1, 1, 1).
        numeric: Central-difference gradient (eq. 6.19) instead of the analytic one.

    Returns:
        :class:`WeightComponents` whose arrays have the shape of ``q``.

    Raises:
        JointLimitError: ``A`` or ``k`` negative or not finite, ``q_prev`` misshapen.
        CriterionError: ``B`` negative or not finite, unknown criterion, bad context.
    """
    arr, single = as_configuration(q)
    prev = _previous(q_prev, arr.shape[0])
    a_gain, b_gain = _gain(A, "A"), _gain(B, "B", CriterionError)
    ranges = model.ranges
    joint_limit = _joint_limit_weights(arr, ranges.lower, ranges.upper, _gain(k, "k"), prev)
    if criterion is None:
        gradient = np.zeros_like(joint_limit)
    else:
        gradient = _gradient_weights(
            model, arr, get_criterion(criterion), context, numeric, DEFAULT_STEP
        )
    link = np.broadcast_to(np.asarray(model.link_weights, dtype=float), arr.shape).copy()
    if single:
        return WeightComponents(link[0], joint_limit[0], gradient[0], a_gain, b_gain)
    return WeightComponents(link, joint_limit, gradient, a_gain, b_gain)
