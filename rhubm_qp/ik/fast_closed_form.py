"""The closed-form methods' step in one compiled pass: :class:`FastLeastNorm`.

A step of :class:`~rhubm_qp.ik.LN`, :class:`~rhubm_qp.ik.WLN` or :class:`~rhubm_qp.ik.WLNCWM`
is, on its general path, :func:`~rhubm_qp.ik.least_norm.solve_unchecked` (about ten numpy
calls around ``numpy.linalg.eigh``, 1-1.5 us of Python each: ~36 us a step on the sample's
tracks, ~12 us compiled, ``benchmarks/bench_closed_form.py``) and, for WLNCWM,
:class:`~rhubm_qp.criteria.weights.CombinedWeights` (the joint-limit weights, the total, the
:class:`~rhubm_qp.criteria.weights.WeightComponents`). With numba (the ``fast`` extra,
:mod:`rhubm_qp._plumbing.jit`) the step is one kernel, :func:`least_norm_into`: the
joint-limit weights (:data:`~rhubm_qp.criteria.weights.single.JOINT_LIMIT`, the kernel the QP
twins' step calls), ``W = W_link + A W_jl + B W_grad`` and ``W^-1``, the gram matrix
``J W^-1 J^T``, its eigen-decomposition, the damping, the step and its finiteness check. The
criterion gradient, where the phase has one, still comes from the criterion's ``gradient_at``
(from Python, as :class:`~rhubm_qp.criteria.weights.CombinedWeights` calls it).

**Same operations, same bits.** The kernel makes the general path's calls in its order:
``J * W^-1`` elementwise, ``J W^-1 @ J^T`` (BLAS ``dgemm``), ``numpy.linalg.eigh`` (numba's:
LAPACK ``dsyevd`` on the lower triangle, as numpy's), then the three products of
``y = V ((dx V) / (s^2 + lambda^2))`` and ``dq = (J W^-1)^T y`` on the eigenvectors in C
order, as numpy holds them (BLAS ``dgemv``), and the damping in plain floats as
:meth:`~rhubm_qp.ik.least_norm.Damping.lambda_squared` computes it. numba calls the BLAS and
LAPACK of scipy's OpenBLAS, numpy its own; with the locked wheels (numpy 2.4, scipy 1.17) they
gave the general path's ``dq`` and ``s_min`` bit for bit on 6000 random Jacobians (unweighted
and weighted), on every step of the sample's tracks (``tests/test_fast_closed_form.py`` holds
the two paths together to 1e-12, and bit for bit on the weights) and the same tracks bit for bit
on the 64 right-arm trials of ``ue_adl`` (``ln`` and ``wln_cwm``, 39 500 steps;
``benchmarks/bench_closed_form.py --folder``). **Decision: numba's eigh, not a Jacobi sweep of
the 6 x 6 matrix**: a cyclic Jacobi solver in the kernel was at best ~2 us faster a step (of
~7-9 us), but its eigenvalues differ from LAPACK's in the last bits: ``dq`` by up to 2.6e-15 rad
on random Jacobians, the 64 trials' tracked angles by up to 1.9e-13 rad and their ``rms_deg`` by
up to 8e-13 deg. The LAPACK call keeps the numbers; its solve is most of the kernel's ~7 us (a
direct ``dsyevd`` call with a kept workspace, without numba's workspace query, took 6.5 us
against 6.6 us for numba's eigh), the rest of a step the Python around the call. Without
``np.ascontiguousarray`` on the eigenvectors (numba holds them in Fortran order) the products
take other BLAS kernels and ``dq`` differs in the last bits in more than nine of ten random
steps.

**Everything else takes the general path**: no numba, a damping other than None, a constant
or a :class:`~rhubm_qp.ik.least_norm.Damping` itself (a subclass may compute anything), the
numeric gradient, ``k = 0``, input not float arrays of the shapes (10,), (6,) and (6, 10)
(C order), and per step anything out of the ordinary: joint-limit weights that need the
checked code (a joint within 1e-100 rad^2 of a limit or maybe not in radians), a gram matrix
that is not finite, a failed eigen-decomposition, a singular Jacobian with ``damping=None``, a
non-finite step. :meth:`FastLeastNorm.step` then returns None and the method takes its
general path from scratch, which computes or raises (the same
:class:`~rhubm_qp.exceptions.TrackingError` messages) as before: the fast path never changes
what a step returns, only what it costs.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from rhubm_qp._plumbing.jit import ENABLED, njit
from rhubm_qp.criteria import Criterion, get_criterion
from rhubm_qp.criteria.weights import WeightComponents
from rhubm_qp.criteria.weights.single import JOINT_LIMIT
from rhubm_qp.ik.least_norm import SINGULAR_RCOND, Damping
from rhubm_qp.ik.state import Status, StepResult, jacobian_at

if TYPE_CHECKING:
    from rhubm_qp.criteria.step_state import StepState
    from rhubm_qp.criteria.weights import CombinedWeights

Array = NDArray[np.float64]

__all__ = ["FastLeastNorm", "fast_least_norm", "least_norm_into"]

_N = 10
# the constants' slots (float64): lower, upper, span^2 of the weights' ranges (10 each), then
# k, A, B, the damping's kind (0 variable, 1 constant, 2 none), eps, lambda_max, the constant
# lambda^2 and SINGULAR_RCOND
_K, _A, _B, _KIND, _EPS, _LMAX, _LAM2, _RCOND = 30, 31, 32, 33, 34, 35, 36, 37
_CONSTS = 38
#: the weights' modes of :func:`least_norm_into`
UNWEIGHTED, INVERSE, COMBINED = 0, 1, 2
#: what :func:`least_norm_into` returns
_DONE, _CHECKED_WEIGHTS, _NOT_FINITE, _SINGULAR = 0, 1, 2, 3


def least_norm_into(
    q: Array,
    q_prev: Array,
    has_prev: bool,
    jac: Array,
    error6: Array,
    weights: Array,
    gradient: Array,
    consts: Array,
    mode: int,
    jl: Array,
    dq: Array,
    out: Array,
) -> int:
    """One closed-form step into ``dq`` (10,), ``s_min`` and ``lambda^2`` into ``out`` (2,):
    0 when they are there, else what the general path must do (1: the checked joint-limit
    weights, 2: something not finite, 3: singular without damping).

    ``mode``: 0 unweighted (LN), 1 the inverse weights ``W^-1`` in ``weights`` (WLN), 2 the
    combined weights of eq. 6.20 (WLNCWM): the link weights in ``weights``, the joint-limit
    weights (into ``jl``, from ``q``, ``q_prev`` and the ranges in ``consts``) and
    ``gradient``. The operations are those of
    :func:`~rhubm_qp.ik.least_norm.solve_unchecked` and ``WeightComponents.total`` in their
    order (module docstring); ``consts``: see ``_CONSTS``.
    """
    if mode == 2:
        k, a_gain, b_gain = consts[_K], consts[_A], consts[_B]
        if not JOINT_LIMIT(q, q_prev, has_prev, consts[0:10], consts[10:20], consts[20:30], k, jl):
            return _CHECKED_WEIGHTS
        inv_w = np.empty(_N)
        unit = a_gain == 1.0 and b_gain == 1.0
        for i in range(_N):
            if unit:  # WeightComponents.total: the same sums
                w = weights[i] + jl[i] + gradient[i]
            else:
                w = weights[i] + a_gain * jl[i] + b_gain * gradient[i]
            inv_w[i] = 1.0 / w
        jw = jac * inv_w
    elif mode == 1:
        jw = jac * weights
    else:
        jw = jac
    gram = jw @ jac.T  # J W^-1 J^T
    total = 0.0
    for a in range(6):
        for b in range(6):
            total += gram[a, b]
    if not math.isfinite(total):  # the general path raises (or numpy's eigh decides)
        return _NOT_FINITE
    s2, vectors = np.linalg.eigh(gram)
    vectors = np.ascontiguousarray(vectors)  # numpy's layout: the same BLAS calls below
    low = s2[0]
    low = 0.0 if 0.0 > low else low  # Python's max(low, 0.0)
    s_min = math.sqrt(low)
    kind = consts[_KIND]
    if kind == 2.0:  # no damping: a singular Jacobian raises on the general path
        high = s2[5]
        high = 0.0 if 0.0 > high else high
        if not s_min > consts[_RCOND] * math.sqrt(high):
            return _SINGULAR
        lam2 = 0.0
    elif kind == 1.0:
        lam2 = consts[_LAM2]
    else:  # Damping.lambda_squared
        eps, lmax = consts[_EPS], consts[_LMAX]
        if s_min >= eps:
            lam2 = 0.0
        else:
            ratio = s_min / eps
            lam2 = (1.0 - ratio * ratio) * lmax * lmax
    y = vectors @ ((error6 @ vectors) / (s2 + lam2))
    step = jw.T @ y
    # numpy's sum of 10 values (pairwise: 8, then 2): the general path's finiteness test
    head = ((step[0] + step[1]) + (step[2] + step[3])) + ((step[4] + step[5]) + (step[6] + step[7]))
    if not math.isfinite(head + step[8] + step[9]):
        return _NOT_FINITE
    for i in range(_N):
        dq[i] = step[i]
    out[0] = s_min
    out[1] = lam2
    return _DONE


#: the module whose kernel (JOINT_LIMIT) the step calls (the cache's dependency)
_DEPENDS = ("rhubm_qp.criteria.weights.single",)
_LEAST_NORM = njit(least_norm_into, _DEPENDS)

_OK, _DAMPED = Status.OK, Status.DAMPED
_NEW = object.__new__
_F64 = np.dtype(np.float64)
#: the kernel's unused inputs (writable: one compiled signature; never written)
_UNUSED = np.zeros(_N)


def _result(dq: Array, weights: Any, out: Array) -> StepResult:
    """``StepResult(dq, weights, damped, status, s_min)`` as ``closed_form._result`` makes it,
    without the frozen dataclass's ``__init__`` (about 1.5 us): the same object."""
    lam2 = float(out[1])
    damped = lam2 > 0.0
    result = _NEW(StepResult)
    result.__dict__.update(
        dq=dq,
        weights=weights,
        damped=damped,
        status=_DAMPED if damped else _OK,
        min_singular_value=float(out[0]),
    )
    return result


def _vector(x: Any, n: int) -> bool:
    """A float64 array of shape (n,) (the kernel's input; anything else: the general path)."""
    return type(x) is np.ndarray and x.shape == (n,) and x.dtype is _F64


def _arrays(jac: Any, error6: Any) -> bool:
    """The Jacobian (6, 10) in C order and the error (6,), float64."""
    return (
        type(jac) is np.ndarray
        and jac.shape == (6, _N)
        and jac.dtype is _F64
        and jac.flags.c_contiguous
        and _vector(error6, 6)
    )


class FastLeastNorm:
    """The compiled step of one closed-form method object (module docstring): :meth:`step`
    (LN, WLN) and :meth:`combined_step` (WLNCWM) return the step, or None (take the general
    path).

    Holds the kernel's constants, made again when the method's damping object, the weights
    object, its link weights or its ranges change.
    """

    def __init__(self) -> None:
        self._consts = np.zeros(_CONSTS)
        self._damping: Any = None
        self._damping_set = False
        self._for: tuple[Any, ...] = ()  # (weights, link, ranges) the constants were made for
        self._link = _UNUSED  # a writable copy of the link weights (one compiled signature)
        self._dispatcher: Any = None

    def _set_damping(self, damping: Any) -> bool:
        """The damping's constants; False for one the kernel does not take."""
        c = self._consts
        if damping is None:
            c[_KIND], c[_RCOND] = 2.0, SINGULAR_RCOND
        elif type(damping) is Damping:
            c[_KIND], c[_EPS], c[_LMAX] = 0.0, damping.threshold, damping.lambda_max
        elif type(damping) in (float, int):
            c[_KIND], c[_LAM2] = 1.0, float(damping) ** 2  # as solve_unchecked squares it
        else:
            self._damping_set = False
            return False
        self._damping, self._damping_set = damping, True
        return True

    def step(
        self, jac: Any, error6: Any, damping: Any, inv_w: Any = None, components: Any = None
    ) -> StepResult | None:
        """An LN step (``inv_w`` None) or a WLN step with the inverse weights ``inv_w`` (10,)
        and its static weight ``components`` (the result's ``weights``), or None."""
        if not (self._damping_set and damping is self._damping) and not self._set_damping(damping):
            return None
        if not _arrays(jac, error6):
            return None
        if inv_w is None:
            mode, weights = UNWEIGHTED, _UNUSED
        elif _vector(inv_w, _N) and inv_w.flags.writeable:
            mode, weights = INVERSE, inv_w
        else:
            return None
        dq = np.empty(_N)
        out = np.empty(2)
        args = (_UNUSED, _UNUSED, False, jac, error6, weights, _UNUSED, self._consts, mode)
        if not self._solved(*args, _UNUSED, dq, out):
            return None
        return _result(dq, components, out)

    def combined_step(
        self,
        weights: CombinedWeights,
        q: Any,
        error6: Any,
        state: StepState,
        damping: Any,
    ) -> StepResult | None:
        """A WLNCWM step with the weights of ``weights`` (a
        :class:`~rhubm_qp.criteria.weights.CombinedWeights` bound to the step's model; the
        Jacobian read after the gradient, as on the general path), or None."""
        if not (self._damping_set and damping is self._damping) and not self._set_damping(damping):
            return None
        if weights.numeric or weights.k == 0.0:
            return None
        q_prev = state.q_prev
        has_prev = q_prev is not None
        if not (_vector(q, _N) and (not has_prev or _vector(q_prev, _N))):
            return None
        model = weights.model
        ranges = model.ranges
        if ranges is not weights._ranges:
            weights._set_limits(ranges)
        if not weights._fit:
            return None
        link = weights._link_weights()
        if self._for != (weights, link, ranges):
            c = self._consts
            c[0:10], c[10:20], c[20:30] = weights._lower, weights._upper, weights._span2
            c[_K], c[_A], c[_B] = weights.k, weights.A, weights.B
            self._link = link.copy()
            self._for = (weights, link, ranges)
        criterion = state.criterion
        if criterion is None:
            gradient = weights._zeros
        else:  # eq. 6.19, as CombinedWeights computes it
            if not isinstance(criterion, Criterion):
                criterion = get_criterion(criterion)
            kinematics = state.kinematics
            if kinematics is None:
                if weights._kinematics is None:
                    weights._kinematics = model.single_kinematics()
                kinematics = weights._kinematics
            grad = criterion.gradient_at(model, kinematics.at(q), state.context)
            gradient = np.maximum(-grad if criterion.maximize else grad, 0.0)
            if not _vector(gradient, _N):
                return None
        jac = jacobian_at(model, q, state)
        if not _arrays(jac, error6):
            return None
        jl = np.empty(_N)
        dq = np.empty(_N)
        out = np.empty(2)
        previous = q_prev if has_prev else q
        used = _UNUSED if criterion is None else gradient
        args = (q, previous, has_prev, jac, error6, self._link, used, self._consts, COMBINED)
        if not self._solved(*args, jl, dq, out):
            return None
        components = WeightComponents.unchecked(link, jl, gradient, weights.A, weights.B)
        return _result(dq, components, out)

    def _solved(self, *args: Any) -> bool:
        """The kernel :func:`least_norm_into` on ``args``: True when the step is in its ``dq``,
        False when the general path must take it (a code, or eigh did not converge: the
        general path then raises)."""
        kernel = self._dispatcher
        if kernel is None:
            kernel = self._dispatcher = _LEAST_NORM.dispatcher
        try:
            return not kernel(*args)
        except np.linalg.LinAlgError:
            return False

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        state["_dispatcher"] = None  # the process's own (numba's dispatchers do not pickle)
        return state


def fast_least_norm() -> FastLeastNorm | None:
    """A closed-form method's compiled step, or None without numba."""
    if not ENABLED or _LEAST_NORM is None or JOINT_LIMIT is None:
        return None
    return FastLeastNorm()
