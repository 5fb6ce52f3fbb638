"""The combined weights of eq. 6.20 for one posture at a time: the WLN_CWM and QP hot path.

:func:`~rhubm_qp.criteria.weights.combined_weights` validates its input and handles batches; a
tracking step needs the weights of one posture whose kinematics it has already computed.
:class:`CombinedWeights` is bound to a model and returns the same
:class:`~rhubm_qp.criteria.weights.WeightComponents` (equal to rounding; the joint-limit and link
parts bit for bit) without validating again:

* the link weights are computed once per subject (read-only arrays, shared between calls);
* the joint-limit weights are eqs. 6.13-6.17 (cases C1-C4) for one posture in plain floats:
  the operations of :mod:`rhubm_qp.criteria.weights.joint_limit` in the same order, so the same
  bits, without ``numpy.errstate`` (a joint inside its range by less than ``_SAFE_GAP``, where
  numpy's overflow rules decide, takes that module's code);
* the gradient weights come from the criterion's ``gradient_at`` on a
  :class:`~rhubm_qp.body.kinematics.PostureKinematics` (the caller's, or the object's own).

Input it cannot take unchecked (not one (10,) posture, or an angle that could be degrees or
non-finite) goes to :func:`~rhubm_qp.criteria.weights.combined_weights`, which computes or raises
exactly as before.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from rhubm_qp._plumbing.jit import njit
from rhubm_qp.body.joints import NUM_JOINTS
from rhubm_qp.criteria import Criterion, CriterionContext, get_criterion
from rhubm_qp.criteria.criterion import DEFAULT_STEP
from rhubm_qp.criteria.weights.combined import WeightComponents, combined_weights, link_weights
from rhubm_qp.criteria.weights.joint_limit import (
    JOINT_LIMIT_WEIGHT_CAP,
    _gain,
    _joint_limit_weights,
)
from rhubm_qp.exceptions import CriterionError

if TYPE_CHECKING:
    from rhubm_qp.body.joint_ranges import JointRanges
    from rhubm_qp.body.kinematics import PostureKinematics
    from rhubm_qp.body.model import UpperBodyModel
    from rhubm_qp.body.subject import Subject

Array = NDArray[np.float64]

__all__ = ["CombinedWeights"]

#: Largest |angle| the checked path accepts as radians [rad].
_MAX_ANGLE = 4.0 * math.pi
#: With ranges inside +-4 pi, ``(qmax - q)(q - qmin)`` above this [rad^2] keeps eq. 6.14 finite
#: (below 1e204): no division by zero or overflow in plain floats (``k |dH/dq|`` may still
#: overflow to inf, which the cap turns into the cap, as numpy's minimum does).
_SAFE_GAP = 1e-100


def _read_only(values: Array) -> Array:
    values.setflags(write=False)
    return values


def joint_limit_into(
    q: Array,
    q_prev: Array,
    has_prev: bool,
    lower: Array,
    upper: Array,
    span2: Array,
    k: float,
    out: Array,
) -> bool:
    """:meth:`CombinedWeights._joint_limit` on arrays, written into ``out`` (10,): the same
    operations in the same order (so the same bits); False where that method returns None
    (``out`` is then not complete). Compiled as :data:`JOINT_LIMIT` (numba), and called by the
    QP twins' compiled step (:mod:`rhubm_qp.ik.fast_step`)."""
    cap = JOINT_LIMIT_WEIGHT_CAP
    for i in range(q.shape[0]):
        qi, lo, hi, s2 = q[i], lower[i], upper[i], span2[i]
        gap = (hi - qi) * (qi - lo)
        if gap > _SAFE_GAP:  # inside: |dH/dq| of eq. 6.14
            inside = True
            magnitude = abs(s2 * (2.0 * qi - hi - lo) / (4.0 * gap * gap))
        elif gap > 0.0 or not -_MAX_ANGLE <= qi <= _MAX_ANGLE:
            return False
        else:  # at or beyond a limit: "infinite" (C3)
            inside = False
            magnitude = math.inf
        w = k * magnitude
        w = w if w < cap else cap  # C1, eq. 6.15, and the cap
        if has_prev:
            pi = q_prev[i]
            gap = (hi - pi) * (pi - lo)
            if gap > _SAFE_GAP:
                before = abs(s2 * (2.0 * pi - hi - lo) / (4.0 * gap * gap))
            elif gap > 0.0 or not -_MAX_ANGLE <= pi <= _MAX_ANGLE:
                return False
            else:
                before = math.inf
            if inside:
                if magnitude < before:  # moving away: C2 (as _joint_limit)
                    w = 0.0
            elif max(max(lo - qi, qi - hi), 0.0) < max(max(lo - pi, pi - hi), 0.0):
                w = 0.0  # beyond the limit but less far than before: C4
        out[i] = w
    return True


#: :func:`joint_limit_into` compiled (numba, the ``fast`` extra), or None.
JOINT_LIMIT = njit(joint_limit_into)


class CombinedWeights:
    """``W = W_link + A W_joint_limit + B W_gradient`` (eq. 6.20) for one posture per call.

    Args:
        model: The model (its link weights and joint limits; both re-read if the model's
            subject or ranges are replaced).
        A, B, k: Tuning factors >= 0, as in :func:`~rhubm_qp.criteria.weights.combined_weights`.
        numeric: The gradient by central differences per joint (eq. 6.19, ``h = 1e-6`` rad as
            in :func:`~rhubm_qp.criteria.weights.combined_weights`): ``(f(q + h e_i) - f(q - h e_i))
            / 2h``, 20 single-posture evaluations of the criterion (forward kinematics and
            value each), instead of the analytic gradient.

    Raises:
        JointLimitError: ``A`` or ``k`` negative or not finite.
        CriterionError: ``B`` negative or not finite.
    """

    def __init__(
        self,
        model: UpperBodyModel,
        A: float = 1.0,
        B: float = 1.0,
        k: float = 1.0,
        numeric: bool = False,
    ) -> None:
        self.model = model
        self.A, self.B = _gain(A, "A"), _gain(B, "B", CriterionError)
        self.k = _gain(k, "k")
        self.numeric = bool(numeric)
        self._kinematics: PostureKinematics | None = None
        self._perturbed: PostureKinematics | None = None  # the numeric gradient's postures
        self._subject: Subject | None = None
        self._link = _read_only(np.ones(NUM_JOINTS))
        self._ranges: JointRanges | None = None
        self._lower = self._upper = self._span2 = np.zeros(NUM_JOINTS)
        self._limits: list[tuple[float, float, float]] = []  # (lower, upper, span^2) per joint
        self._fit = False  # every range within +-4 pi
        self._zeros = _read_only(np.zeros(NUM_JOINTS))

    def __call__(
        self,
        q: Array,
        q_prev: Array | None = None,
        criterion: Criterion | str | None = None,
        context: CriterionContext | None = None,
        kinematics: PostureKinematics | None = None,
    ) -> WeightComponents:
        """The weight components at ``q`` [rad] (10,) (a float array).

        Args:
            q: The posture; q_prev: the previous one (10,), or None.
            criterion: The phase's dominant criterion (or its name), or None.
            context: The criterion's context.
            kinematics: A :class:`~rhubm_qp.body.kinematics.PostureKinematics` of the model,
                ideally already at ``q`` (``kinematics.at(q)`` recomputes it otherwise); None
                uses the object's own.

        Returns:
            :class:`~rhubm_qp.criteria.weights.WeightComponents` of (10,) arrays (the link part and
            zero parts are shared read-only arrays).
        """
        if not (_is_posture(q) and (q_prev is None or _is_posture(q_prev))):
            return self._checked(q, q_prev, criterion, context)
        if self.model.ranges is not self._ranges:
            self._set_limits(self.model.ranges)
        joint_limit: Array | None = None
        if self.k != 0.0 and self._fit:
            if JOINT_LIMIT is not None:  # compiled (numba): the same operations, the same bits
                joint_limit = np.empty(NUM_JOINTS)
                has_prev = q_prev is not None
                if not JOINT_LIMIT(
                    q,
                    q_prev if has_prev else q,
                    has_prev,
                    self._lower,
                    self._upper,
                    self._span2,
                    self.k,
                    joint_limit,
                ):
                    joint_limit = None
            else:
                joint_limit = self._joint_limit(
                    q.tolist(), None if q_prev is None else q_prev.tolist()
                )
        if joint_limit is None:  # k = 0, a joint just inside a limit, or maybe not radians
            x = q.tolist()
            x_prev = None if q_prev is None else q_prev.tolist()
            if not (_radians(x) and (x_prev is None or _radians(x_prev))):
                return self._checked(q, q_prev, criterion, context)  # raises as before
            joint_limit = self._zeros if self.k == 0.0 else self._joint_limit_at_limit(q, q_prev)
        if criterion is None:
            gradient = self._zeros
        else:
            if not isinstance(criterion, Criterion):
                criterion = get_criterion(criterion)
            if kinematics is None:
                if self._kinematics is None:
                    self._kinematics = self.model.single_kinematics()
                kinematics = self._kinematics
            if self.numeric:
                grad = self._numeric_gradient(criterion, q, context)
            else:
                grad = criterion.gradient_at(self.model, kinematics.at(q), context)
            gradient = np.maximum(-grad if criterion.maximize else grad, 0.0)  # eq. 6.19
        return WeightComponents(self._link_weights(), joint_limit, gradient, self.A, self.B)

    def _numeric_gradient(
        self, criterion: Criterion, q: Array, context: CriterionContext | None
    ) -> Array:
        """Eq. 6.19 joint by joint: the perturbed postures of ``evaluate_numeric_gradient``."""
        if self._perturbed is None:
            self._perturbed = self.model.single_kinematics()
        kinematics, h, model = self._perturbed, DEFAULT_STEP, self.model
        x, grad = q.copy(), np.empty(NUM_JOINTS)
        for i in range(NUM_JOINTS):  # a loop over joints, as eq. 6.19 reads
            x[i] = q[i] + h
            kinematics(x)
            plus = criterion.value_at(model, kinematics, context)
            x[i] = q[i] - h
            kinematics(x)
            grad[i] = (plus - criterion.value_at(model, kinematics, context)) / (2.0 * h)
            x[i] = q[i]
        return grad

    def _checked(
        self, q: Any, q_prev: Any, criterion: Any, context: CriterionContext | None
    ) -> WeightComponents:
        return combined_weights(
            self.model, q, q_prev, criterion, context, self.A, self.B, self.k, self.numeric
        )

    def _set_limits(self, ranges: JointRanges) -> None:
        lower, upper = ranges.lower.copy(), ranges.upper.copy()
        self._lower, self._upper = lower, upper
        self._span2 = (upper - lower) ** 2
        span2 = self._span2.tolist()
        self._limits = list(zip(lower.tolist(), upper.tolist(), span2, strict=True))
        self._fit = bool(np.all((-_MAX_ANGLE <= lower) & (upper <= _MAX_ANGLE)))
        self._ranges = ranges

    def _link_weights(self) -> Array:
        subject = self.model.subject
        if subject is not self._subject:
            self._link = _read_only(link_weights(subject))
            self._subject = subject
        return self._link

    def _joint_limit(self, x: list[float], x_prev: list[float] | None) -> Array | None:
        """Eqs. 6.13-6.17 in plain floats: ``_joint_limit_weights`` joint by joint, the same
        operations in the same order (so the same bits; about 3x faster for one posture).

        None where that code's numpy rules matter (a joint inside its range by less than
        _SAFE_GAP) or an angle may not be radians (beyond a limit and beyond 4 pi, or not
        finite): the caller decides with the checked code.
        """
        k, cap, out = self.k, JOINT_LIMIT_WEIGHT_CAP, []
        previous = x if x_prev is None else x_prev  # (unused without x_prev)
        for qi, pi, (lo, hi, span2) in zip(x, previous, self._limits, strict=True):
            gap = (hi - qi) * (qi - lo)
            if gap > _SAFE_GAP:  # inside: |dH/dq| of eq. 6.14
                inside, magnitude = True, abs(span2 * (2.0 * qi - hi - lo) / (4 * gap * gap))
            elif gap > 0.0 or not -_MAX_ANGLE <= qi <= _MAX_ANGLE:
                return None
            else:  # at or beyond a limit: "infinite" (C3)
                inside, magnitude = False, math.inf
            w = k * magnitude
            w = w if w < cap else cap  # C1, eq. 6.15, and the cap
            if x_prev is not None:
                gap = (hi - pi) * (pi - lo)
                if gap > _SAFE_GAP:
                    before = abs(span2 * (2.0 * pi - hi - lo) / (4 * gap * gap))
                elif gap > 0.0 or not -_MAX_ANGLE <= pi <= _MAX_ANGLE:
                    return None
                else:
                    before = math.inf
                if inside:
                    if magnitude < before:  # moving away (or back inside): C2, eq. 6.16
                        w = 0.0
                elif max(max(lo - qi, qi - hi), 0.0) < max(max(lo - pi, pi - hi), 0.0):
                    w = 0.0  # beyond the limit but less far than before: C4
            out.append(w)
        return np.array(out)

    def _joint_limit_at_limit(self, q: Array, q_prev: Array | None) -> Array:
        """Within _SAFE_GAP of a limit: the checked code (its numpy overflow rules)."""
        prev = None if q_prev is None else q_prev[None, :]
        return _joint_limit_weights(q[None, :], self._lower, self._upper, self.k, prev)[0]

    def __repr__(self) -> str:
        numeric = ", numeric=True" if self.numeric else ""
        return f"CombinedWeights(A={self.A}, B={self.B}, k={self.k}{numeric})"


def _is_posture(q: Any) -> bool:
    """A float array of shape (10,) (anything else goes to the checked path)."""
    return isinstance(q, np.ndarray) and q.shape == (NUM_JOINTS,) and q.dtype.kind == "f"


def _radians(values: list[float]) -> bool:
    """Finite and within +-4 pi: what the checked path accepts as radians."""
    return all(-_MAX_ANGLE <= v <= _MAX_ANGLE for v in values)
