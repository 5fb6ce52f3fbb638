"""The built-in QP methods' step in one compiled pass: :func:`fast_step_for`.

A :class:`~rhubm_qp.ik.QPMethod` step is, in general, a loop over task and limit objects, each
returning small arrays that :func:`~rhubm_qp.ik.build_ik` stacks into a
:class:`qpsolvers.Problem` (about 30 numpy calls of 1-1.5 us each, plus the objects' own
Python), then DAQP. For the configurations the package builds itself the same QP is assembled
here by one numba kernel (the ``fast`` extra, :mod:`rhubm_qp._plumbing.jit`) straight into DAQP's
kept arrays, and DAQP is called once on them:

=========================  ================================================================
kind                       the method's terms (exact types, in the recipes' order)
=========================  ================================================================
weights (qp, qp_wln,       ``JointWeightTask`` (identity, link, fixed or cwm weights; the
qp_cwm)                    joint-limit weights of eqs. 6.13-6.17 in the kernel, the
                           criterion gradient, where the phase has one, from the criterion's
                           ``gradient_at`` as before), ``HandPoseTask(hard=True)``; limits none
                           or one ``JointPositionLimit``
prior (qp_human)           ``PosturePriorTask``, optionally ``ElbowPriorTask`` (the elbow
                           point and Jacobian from the step's frames in the kernel),
                           ``HandPoseTask(hard=True)``; limits ``JointPositionLimit``,
                           optionally the axial ``LinearJointLimit`` and a
                           ``FrameVelocityLimit``
=========================  ================================================================

**Same problem, same solver.** The kernel does the operations of the tasks' and limits' own
methods in their order (the weights bit for bit; sums of products may differ from numpy's BLAS
in the last bit) and lays the rows out as :func:`~rhubm_qp.ik.solve._solve_daqp` does (box,
inequality rows, equality rows), so DAQP is handed the same problem as by the general path and
returns the same step (``tests/test_fast_step.py`` checks every step of the sample tracks
against the general path, and both against MuJoCo and finite differences).

**DAQP from the kernel.** ``daqp.solve`` spends most of its ~8 us in its Python wrapper
(argument parsing, memoryviews, the result arrays and dict); its C function
``daqp_quadprog`` takes ~2-3 us on these problems. The kernel calls that C function itself
(:func:`daqp_solve_into`: a numba external function, the symbol of the ``daqp`` extension
module, resolved in every process, so the compiled code stays cacheable) with the structs
``daqp.solve`` builds: the settings from DAQP's own ``daqp_default_settings`` with the two
tolerances of :data:`~rhubm_qp.ik.solve.SOLVER_TOLERANCES` (the other fields are ``daqp.solve``'s
defaults), the problem and result structs of DAQP 0.11. **Decision: guarded twice**: only for
the DAQP releases in :data:`_DAQP_RELEASES` (the lock's), and only after a check problem
solved both ways gave the same exit flag and the same solution bit for bit (once per process,
:func:`_c_solver`); otherwise the kernel assembles and ``daqp.solve`` is called from Python
on its arrays. So a DAQP upgrade can cost speed, never a wrong step: add the release to
:data:`_DAQP_RELEASES` after ``tests/test_fast_step.py`` passes with it.

**Everything else takes the general path**: any other task or limit (yours, a subclass of the
package's, a criterion task, velocity bounds per step, ...), another solver, soft equalities,
no numba; and, per step, anything out of the ordinary: weights that need the checked code (a
joint within 1e-100 rad^2 of a limit), weights that are not finite and positive, a DAQP exit
flag other than optimal, a non-finite step. The general path then builds and solves the step
from scratch (and falls back, raises or flags as documented in :mod:`rhubm_qp.ik.qp`), so the
fast path never changes what a step returns, only what it costs.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import daqp
import numpy as np
from numpy.typing import NDArray

from rhubm_qp._plumbing.jit import ENABLED, njit
from rhubm_qp.criteria import Criterion, get_criterion
from rhubm_qp.criteria.weights import WeightComponents
from rhubm_qp.criteria.weights.single import JOINT_LIMIT
from rhubm_qp.ik.solve import SOLVER_TOLERANCES
from rhubm_qp.ik.state import Status, StepResult
from rhubm_qp.limits import FrameVelocityLimit, JointPositionLimit, LinearJointLimit
from rhubm_qp.tasks import ElbowPriorTask, HandPoseTask, JointWeightTask, PosturePriorTask

if TYPE_CHECKING:
    from rhubm_qp.criteria.step_state import StepState

#: A :class:`~rhubm_qp.ik.QPMethod` (typed Any: ``ik.qp`` imports this module, not back).
QPMethod = Any

Array = NDArray[np.float64]

__all__ = ["FastStep", "fast_step_for", "prior_qp", "weights_qp"]

_N = 10
_INF = 1e30  # DAQP's open bound, as solve._DaqpWorkspace writes it
_TOL = SOLVER_TOLERANCES["daqp"]
_PRIMAL_TOL, _DUAL_TOL = float(_TOL["primal_tol"]), float(_TOL["dual_tol"])
_NO_BREAKS = np.zeros(0, dtype=np.intc)

# The flat work array's regions (offsets into one float64 buffer).
_H, _F = 0, 100
_A8 = _F + 10  # (8, 10): the two axial rows, then the hand rows (qp_human's active limit)
_A6 = _A8 + 80  # (6, 10): the hand rows
_BU, _BL = _A6 + 60, _A6 + 60 + 18  # upper and lower bounds (box, inequalities, equalities)
_LB, _UB = _BL + 18, _BL + 28  # the box, kept for the clip after the solve
_JL = _UB + 10  # the joint-limit weights
_W = _JL + 10  # the joint weights
_LAM = _W + 10  # DAQP's multipliers (18)
_SETTINGS = _LAM + 18  # DAQP's settings (64 slots: the struct is smaller)
_WORK = _SETTINGS + 64
# The int64 control array of DAQP's C call: the problem struct, the result struct, the senses.
_PROBLEM, _RESULT, _SENSE32 = 0, 32, 96  # int64, int64, int32 offsets
_CONTROL = 64


# --------------------------------------------------------------------------- kernels
def weights_qp(
    q: Array,
    q_prev: Array,
    has_prev: bool,
    jac: Array,
    error6: Array,
    gradient: Array,
    consts: Array,
    mode: int,
    box: bool,
    work: Array,
) -> int:
    """The QP of a ``JointWeightTask`` + hard ``HandPoseTask`` (+ ``JointPositionLimit``) step
    into ``work``; 0 when it is there, else what the general path must do (1: the checked
    joint-limit weights, 2: weights not finite and > 0).

    ``consts``: weights or link weights (10), lower, upper, span^2 of the weights' ranges
    (10 each), box lower, upper (10 each), then ``k, A, B, hand gain, box gain, damping``.
    ``mode``: 0 fixed weights (``consts[:10]``), 1 combined weights (eq. 6.20).
    """
    w = work[_W : _W + 10]
    if mode == 1:
        jl = work[_JL : _JL + 10]
        k, a_gain, b_gain = consts[60], consts[61], consts[62]
        if k != 0.0:
            if not JOINT_LIMIT(
                q, q_prev, has_prev, consts[10:20], consts[20:30], consts[30:40], k, jl
            ):
                return 1
        else:
            for i in range(10):
                jl[i] = 0.0
        unit = a_gain == 1.0 and b_gain == 1.0
        low, total = math.inf, 0.0
        for i in range(10):
            if unit:  # WeightComponents.total: the same sum
                w[i] = consts[i] + jl[i] + gradient[i]
            else:
                w[i] = consts[i] + a_gain * jl[i] + b_gain * gradient[i]
            low = min(low, w[i])
            total += w[i]
        if not (low > 0.0 and math.isfinite(total)):
            return 2
    else:
        for i in range(10):
            w[i] = consts[i]
    damping = consts[65]
    for i in range(10):
        for j in range(10):
            work[_H + 10 * i + j] = 0.0
        work[_H + 11 * i] = w[i] + damping if damping != 0.0 else w[i]
        work[_F + i] = 0.0
    gain = consts[63]
    off = 10 if box else 0
    for r in range(6):
        for j in range(10):
            work[_A6 + 10 * r + j] = jac[r, j]
        b = gain * error6[r]
        work[_BU + off + r] = b
        work[_BL + off + r] = b
    if box:
        box_gain = consts[64]
        for i in range(10):
            lo = box_gain * (consts[40 + i] - q[i])
            hi = box_gain * (consts[50 + i] - q[i])
            lo = lo if lo < 0.0 else 0.0
            hi = hi if hi > 0.0 else 0.0
            work[_BU + i] = hi
            work[_BL + i] = lo
            work[_UB + i] = hi
            work[_LB + i] = lo
    return 0


def prior_qp(
    q: Array,
    jac: Array,
    frames: Array,
    error6: Array,
    posture_target: Array,
    elbow_target: Array,
    frame_start: Array,
    start_frames: Array,
    predicted_q: Array,
    predicted_elbow: Array,
    consts: Array,
    flags: Array,
    work: Array,
) -> int:
    """The QP of ``qp_human``'s step into ``work``; the number of inequality rows (0 or 2).

    ``consts``: posture ``c^2`` and ``gain c^2`` (10 each), elbow cost (3), elbow gain,
    elbow LM damping, box lower, upper, box gain (10, 10, 1), joint speeds ``v`` (10),
    linear coefficients (10), its lower, upper and activation (inf: always), hand gain, the
    posture and elbow tasks' alpha, the arm length, the point's ``dt``.
    ``flags``: has elbow, has box, has linear, has velocity, has frame start, the point's
    index in ``predicted_q`` / ``predicted_elbow`` (the prior's predictions for the
    trajectory) or -1 (the targets given in ``posture_target`` and ``elbow_target``).

    With the predictions, the point's targets are formed as the tasks form them
    (:meth:`~rhubm_qp.tasks.PosturePriorTask.target`, :meth:`~rhubm_qp.tasks.ElbowPriorTask.
    target` through :class:`~rhubm_qp.tasks.FramePrior`): ``q_t = q_s + alpha wrap(q* - q_s)``
    from the point's start posture ``q_s``, and ``E_t = E_s + alpha (S_s + arm e* - E_s)``
    with the shoulder ``S_s`` and elbow ``E_s`` of the start posture (``start_frames``, its
    DH frames 4 and 6), into ``posture_target`` and ``elbow_target``.
    """
    has_elbow, has_box, has_linear, has_velocity, has_start = (
        flags[0] != 0,
        flags[1] != 0,
        flags[2] != 0,
        flags[3] != 0,
        flags[4] != 0,
    )
    point = flags[5]
    if point >= 0:
        alpha = consts[70]
        for i in range(10):
            d = predicted_q[point, i] - frame_start[i]
            wrapped = (d + math.pi) % (2.0 * math.pi) - math.pi
            posture_target[i] = frame_start[i] + alpha * wrapped
        if has_elbow:
            alpha, arm = consts[71], consts[72]
            for a in range(3):
                elbow_s = start_frames[6, a, 3]
                star = start_frames[4, a, 3] + arm * predicted_elbow[point, a]
                elbow_target[a] = elbow_s + alpha * (star - elbow_s)
    # the posture prior: H = diag(c^2), c = gain c^2 (q - t)
    for i in range(10):
        for j in range(10):
            work[_H + 10 * i + j] = 0.0
        work[_H + 11 * i] = consts[i]
        work[_F + i] = consts[10 + i] * (q[i] - posture_target[i])
    if has_elbow:  # least squares of the elbow centre (frame 6's origin), joints 0..5
        ex, ey, ez = frames[6, 0, 3], frames[6, 1, 3], frames[6, 2, 3]
        gain, lm = consts[23], consts[24]
        we0 = consts[20] * (-gain * (ex - elbow_target[0]))
        we1 = consts[21] * (-gain * (ey - elbow_target[1]))
        we2 = consts[22] * (-gain * (ez - elbow_target[2]))
        wj = np.zeros((3, 10))
        for j in range(6):
            ax, ay, az = jac[3, j], jac[4, j], jac[5, j]
            lx = ex - frames[j + 1, 0, 3]
            ly = ey - frames[j + 1, 1, 3]
            lz = ez - frames[j + 1, 2, 3]
            wj[0, j] = consts[20] * (ay * lz - az * ly)
            wj[1, j] = consts[21] * (az * lx - ax * lz)
            wj[2, j] = consts[22] * (ax * ly - ay * lx)
        mu = lm * (we0 * we0 + we1 * we1 + we2 * we2)
        for a in range(10):
            for b in range(10):
                h = wj[0, a] * wj[0, b] + wj[1, a] * wj[1, b] + wj[2, a] * wj[2, b]
                if mu > 0.0 and a == b:
                    h = h + mu
                work[_H + 10 * a + b] += h
            work[_F + a] += (-we0) * wj[0, a] + (-we1) * wj[1, a] + (-we2) * wj[2, a]
    # the box: the joint ranges, then the frame's speed bound
    lb = work[_LB : _LB + 10]
    ub = work[_UB : _UB + 10]
    for i in range(10):
        lo, hi = -_INF, _INF
        if has_box:
            g = consts[45]
            lo = g * (consts[25 + i] - q[i])
            hi = g * (consts[35 + i] - q[i])
            lo = lo if lo < 0.0 else 0.0
            hi = hi if hi > 0.0 else 0.0
        if has_velocity:
            step = consts[46 + i] * consts[73]  # v dt (FrameVelocityLimit.frame_bound)
            if has_start:
                offset = frame_start[i] - q[i]
                vlo, vhi = offset - step, offset + step
                vlo = vlo if vlo < 0.0 else 0.0
                vhi = vhi if vhi > 0.0 else 0.0
            else:
                vlo, vhi = -step, step
            if has_box:
                lo = lo if lo > vlo else vlo
                hi = hi if hi < vhi else vhi
            else:
                lo, hi = vlo, vhi
        lb[i], ub[i] = lo, hi
    rows = 0
    h_up = h_down = 0.0
    if has_linear:
        v = 0.0
        for i in range(10):
            v += consts[56 + i] * q[i]
        up, down = consts[67] - v, v - consts[66]
        if not min(up, down) > consts[68]:
            rows = 2
            h_up = up if up > 0.0 else 0.0
            h_down = down if down > 0.0 else 0.0
    gain = consts[69]
    a0 = _A8 if rows else _A6
    box = 10 if (has_box or has_velocity) else 0
    for i in range(box):
        work[_BU + i] = ub[i]
        work[_BL + i] = lb[i]
    if rows:
        for j in range(10):
            work[_A8 + j] = consts[56 + j]
            work[_A8 + 10 + j] = -consts[56 + j]
        work[_BU + box], work[_BL + box] = h_up, -_INF
        work[_BU + box + 1], work[_BL + box + 1] = h_down, -_INF
    for r in range(6):
        for j in range(10):
            work[a0 + 10 * (rows + r) + j] = jac[r, j]
        b = gain * error6[r]
        work[_BU + box + rows + r] = b
        work[_BL + box + rows + r] = b
    return rows


def finish(x: Array, work: Array, box: bool) -> bool:
    """Clip ``x`` to the box (as :func:`~rhubm_qp.ik.solve.solve_ik` does); False if not
    finite."""
    total = 0.0
    for i in range(x.shape[0]):
        total += x[i]
    if not math.isfinite(total):
        return False
    if box:
        for i in range(x.shape[0]):
            lo, hi = work[_LB + i], work[_UB + i]
            v = x[i]
            v = v if v > lo else lo
            x[i] = v if v < hi else hi
    return True


#: the module whose kernel (JOINT_LIMIT) the weights kernels call (the cache's dependency)
_DEPENDS = ("rhubm_qp.criteria.weights.single",)
_WEIGHTS_QP = njit(weights_qp, _DEPENDS)
_PRIOR_QP = njit(prior_qp)
_FINISH = njit(finish)


# ------------------------------------------------------------- DAQP's C entry point
def _daqp_c_functions() -> tuple[Any, Any] | None:
    """DAQP's ``daqp_quadprog`` and ``daqp_default_settings`` as numba external functions (the
    symbols of the ``daqp`` extension module, resolved in each process), or None: no numba,
    another DAQP release than the one whose structs :func:`daqp_solve_into` lays out
    (:data:`_DAQP_RELEASES`), or the library not loadable."""
    if not ENABLED:
        return None
    try:
        from importlib.metadata import version

        if version("daqp") not in _DAQP_RELEASES:
            return None
        import llvmlite.binding as binding
        from numba import types

        binding.load_library_permanently(daqp.__file__)
        signature = types.void(types.intp, types.intp, types.intp)
        quadprog = types.ExternalFunction("daqp_quadprog", signature)
        defaults = types.ExternalFunction("daqp_default_settings", types.void(types.intp))
    except Exception:  # any failure: the Python call of daqp.solve
        return None
    return quadprog, defaults


#: The DAQP releases whose C structs :func:`daqp_solve_into` writes (checked against
#: ``daqp.solve`` on a known problem at first use, :func:`_c_solver_agrees`).
_DAQP_RELEASES = frozenset({"0.11.0"})


def daqp_solve_into(work: Array, control: Any, x: Array, box: int, rows: int) -> int:
    """``daqp.solve`` of the problem in ``work`` (``box`` simple bounds, ``rows`` inequality
    rows, 6 equality rows; the layout of :func:`weights_qp` / :func:`prior_qp`) through DAQP's
    C function ``daqp_quadprog``, the call ``daqp.solve`` makes, on the same arrays and
    settings (``daqp_default_settings``, then the tolerances of
    :data:`~rhubm_qp.ik.solve.SOLVER_TOLERANCES`): the solution into ``x``; the exit flag.

    The structs (``DAQPProblem``: ``n, m, ms`` as ints, then the pointers ``H, f, A, bupper,
    blower, sense, break_points``, then ``nh, problem_type``; ``DAQPResult``: the pointers
    ``x, lam``, two doubles, then the exit flag) are those of DAQP 0.11.
    """
    senses = control.view(np.int32)
    m = box + rows + 6
    for i in range(m):
        senses[_SENSE32 + i] = 5 if i >= box + rows else 0
    base = work.ctypes.data
    problem = _PROBLEM
    senses[0] = 10  # n
    senses[1] = m
    senses[2] = box  # ms: the simple bounds
    control[problem + 2] = base + 8 * _H
    control[problem + 3] = base + 8 * _F
    control[problem + 4] = base + 8 * (_A8 if rows else _A6)
    control[problem + 5] = base + 8 * _BU
    control[problem + 6] = base + 8 * _BL
    control[problem + 7] = control.ctypes.data + 4 * _SENSE32
    control[problem + 8] = 0  # no break points (nh = 0, problem_type 0: a QP)
    senses[2 * (problem + 9)] = 0
    senses[2 * (problem + 9) + 1] = 0
    result = _RESULT
    control[result] = x.ctypes.data
    control[result + 1] = base + 8 * _LAM
    for k in range(2, 8):
        control[result + k] = 0
    _C_QUADPROG(
        control.ctypes.data + 8 * result, control.ctypes.data + 8 * problem, base + 8 * _SETTINGS
    )
    return senses[2 * (result + 4)]


def weights_step(
    q: Array,
    q_prev: Array,
    has_prev: bool,
    jac: Array,
    error6: Array,
    gradient: Array,
    consts: Array,
    mode: int,
    box: bool,
    work: Array,
    control: Any,
    x: Array,
) -> int:
    """:func:`weights_qp`, DAQP's C call and the clip in one pass: 0 when ``x`` holds the
    step, else what the general path must do (weights_qp's codes, 3: DAQP not optimal or the
    step not finite)."""
    status = _WEIGHTS_QP(q, q_prev, has_prev, jac, error6, gradient, consts, mode, box, work)
    if status:
        return status
    if _DAQP_SOLVE(work, control, x, 10 if box else 0, 0) <= 0:
        return 3
    return 0 if _FINISH(x, work, box) else 3


def prior_step(
    q: Array,
    jac: Array,
    frames: Array,
    error6: Array,
    posture_target: Array,
    elbow_target: Array,
    frame_start: Array,
    start_frames: Array,
    predicted_q: Array,
    predicted_elbow: Array,
    consts: Array,
    flags: Array,
    work: Array,
    control: Any,
    x: Array,
) -> int:
    """:func:`prior_qp`, DAQP's C call and the clip in one pass: 0 when ``x`` holds the step,
    3 when the general path must take it."""
    rows = _PRIOR_QP(
        q,
        jac,
        frames,
        error6,
        posture_target,
        elbow_target,
        frame_start,
        start_frames,
        predicted_q,
        predicted_elbow,
        consts,
        flags,
        work,
    )
    box = flags[1] != 0 or flags[3] != 0
    if _DAQP_SOLVE(work, control, x, 10 if box else 0, rows) <= 0:
        return 3
    return 0 if _FINISH(x, work, box) else 3


_C_STATE: list[bool | None] = [None]  # the self-check's verdict (None: not yet run)


def _c_solver() -> bool:
    """True when the kernels call DAQP's C function: available, and equal to ``daqp.solve``
    bit for bit on a check problem (run once per process, :func:`_c_solver_agrees`)."""
    verdict = _C_STATE[0]
    if verdict is None:
        functions = _daqp_c_functions()  # imports numba: at the first QP method, not before
        verdict = False
        if functions is not None and _DAQP_SOLVE is not None:
            global _C_QUADPROG, _C_DEFAULTS
            _C_QUADPROG, _C_DEFAULTS = functions
            try:
                verdict = _c_solver_agrees()
            except Exception:  # a compile or link failure: daqp.solve from Python
                verdict = False
        _C_STATE[0] = verdict
    return verdict


def _c_solver_agrees() -> bool:
    """Solve one QP of the kernels' shape (a box, two inequality rows, six equalities, some
    of each active) by :func:`daqp_solve_into` and by ``daqp.solve``: the same exit flag and
    the same solution bit for bit, or the C call is not used (a DAQP whose structs differ)."""
    views = _Views(True, c=True)
    w = views.work
    rng = np.random.default_rng(29)
    root = rng.normal(size=(10, 10))
    views.H[:] = root @ root.T + 10.0 * np.eye(10)
    views.f[:] = rng.normal(size=10)
    views.A8[:] = rng.normal(size=(8, 10))
    views.bu8[:10], views.bl8[:10] = 0.05, -0.05
    views.bu8[10:12], views.bl8[10:12] = -0.01, -1e30
    views.bu8[12:], views.bl8[12:] = 0.02, 0.02
    expected, _, flag, _ = daqp.solve(
        views.H.copy(),
        views.f.copy(),
        views.A8.copy(),
        views.bu8.copy(),
        views.bl8.copy(),
        views.sense8.copy(),
        primal_tol=_PRIMAL_TOL,
        dual_tol=_DUAL_TOL,
    )
    x = np.full(_N, np.nan)
    try:
        got = _DAQP_SOLVE(w, views.control, x, 10, 2)
    except Exception:
        return False
    return bool(got == flag and flag > 0 and np.array_equal(x, expected))


def _default_settings(work: Array) -> None:
    _C_DEFAULTS(work.ctypes.data + 8 * _SETTINGS)


#: DAQP's C functions as numba external functions (set by :func:`_c_solver`).
_C_QUADPROG: Any = None
_C_DEFAULTS: Any = None
_DAQP_SOLVE = njit(daqp_solve_into)
_WEIGHTS_STEP = njit(weights_step, _DEPENDS)
_PRIOR_STEP = njit(prior_step)
_DEFAULT_SETTINGS = njit(_default_settings)


# --------------------------------------------------------------------------- the plan
class _Views:
    """DAQP's arrays as views of one work buffer, for each problem shape the kernels write
    (``c``: with DAQP's settings for its C call)."""

    def __init__(self, box: bool, c: bool = False) -> None:
        self.work = np.zeros(_WORK)
        w = self.work
        self.H = w[_H : _H + 100].reshape(10, 10)
        self.f = w[_F : _F + 10]
        nb = 10 if box else 0
        self.box = box
        self.A6 = w[_A6 : _A6 + 60].reshape(6, 10)
        self.A8 = w[_A8 : _A8 + 80].reshape(8, 10)
        self.bu6, self.bl6 = w[_BU : _BU + nb + 6], w[_BL : _BL + nb + 6]
        self.bu8, self.bl8 = w[_BU : _BU + nb + 8], w[_BL : _BL + nb + 8]
        self.sense6 = np.zeros(nb + 6, dtype=np.intc)
        self.sense6[nb:] = 5
        self.sense8 = np.zeros(nb + 8, dtype=np.intc)
        self.sense8[nb + 2 :] = 5
        self.jl = w[_JL : _JL + 10]
        self.w = w[_W : _W + 10]
        self.control = np.zeros(_CONTROL, dtype=np.int64)
        if c and _DEFAULT_SETTINGS is not None:  # DAQP's settings for its C call
            _DEFAULT_SETTINGS(w)
            w[_SETTINGS], w[_SETTINGS + 1] = _PRIMAL_TOL, _DUAL_TOL


class FastStep:
    """A :class:`~rhubm_qp.ik.QPMethod`'s step through the compiled kernels (module docstring);
    :meth:`step` returns None where the general path must take the step."""

    def __init__(self, method: QPMethod, kind: str) -> None:
        self.kind = kind
        self.hand: HandPoseTask = next(t for t in method.tasks if isinstance(t, HandPoseTask))
        self.weight: JointWeightTask | None = None
        self.posture: PosturePriorTask | None = None
        self.elbow: ElbowPriorTask | None = None
        self.position: JointPositionLimit | None = None
        self.linear: LinearJointLimit | None = None
        self.velocity: FrameVelocityLimit | None = None
        for task in method.tasks:
            if type(task) is JointWeightTask:
                self.weight = task
            elif type(task) is PosturePriorTask:
                self.posture = task
            elif type(task) is ElbowPriorTask:
                self.elbow = task
        for limit in method.limits:
            if type(limit) is JointPositionLimit:
                self.position = limit
            elif type(limit) is LinearJointLimit:
                self.linear = limit
            elif type(limit) is FrameVelocityLimit:
                self.velocity = limit
        self.damping = float(method.damping)
        self._box = self.position is not None or self.velocity is not None
        self._c = _c_solver()  # DAQP called from the kernels (else daqp.solve from here)
        self._views = _Views(self._box, self._c)
        # the compiled steps themselves (no Kernel indirection per call)
        self._weights_c: Any = _WEIGHTS_STEP.dispatcher if self._c and _WEIGHTS_STEP else None
        self._prior_c: Any = _PRIOR_STEP.dispatcher if self._c and _PRIOR_STEP else None
        self._weights_kind = kind == "weights"
        self._consts = np.zeros(74)
        self._flags = np.zeros(6, dtype=np.int64)
        self._targets = np.zeros(10), np.zeros(3)
        self._no_prediction = np.zeros((1, 10)), np.zeros((1, 3))
        self._start_kinematics: Any = None
        self._for: tuple[Any, ...] = ()  # (model, ranges, subject) the constants were made for
        self._combined: Any = None
        self._fit = True
        self._cwm = self.weight is not None and self.weight.mode == "cwm"
        self._static: Any = None

    # ---------------------------------------------------------------- constants
    def _weights_constants(self, model: Any) -> None:
        """The weights kind's constants for ``model`` (its ranges and subject)."""
        weight = self.weight
        assert weight is not None
        c = self._consts
        if weight.mode != "cwm":  # fixed weights: once per model (and subject)
            kinematics = model.single_kinematics()
            w, self._static = weight.weights_and_components(kinematics, None)
            c[0:10] = w
        else:
            from rhubm_qp.criteria.weights import CombinedWeights

            combined = self._combined
            if combined is None or combined.model is not model:
                combined = self._combined = CombinedWeights(
                    model, weight.A, weight.B, weight.weight_factor
                )
            combined._set_limits(model.ranges)
            c[0:10] = combined._link_weights()
            c[10:20], c[20:30], c[30:40] = combined._lower, combined._upper, combined._span2
            c[60], c[61], c[62] = combined.k, combined.A, combined.B
            self._fit = combined._fit
        if self.position is not None:
            c[40:50], c[50:60] = self.position.limits(model)
            c[64] = self.position.gain
        c[63] = self.hand.gain
        c[65] = self.damping
        self._for = (model, model.ranges, model.subject)

    def _prior_constants(self, model: Any) -> None:
        posture = self.posture
        assert posture is not None
        c = self._consts
        hessian, scaled = posture._diagonal()
        c[0:10] = np.diag(hessian)
        c[10:20] = scaled
        f = self._flags
        f[:] = 0
        if self.elbow is not None:
            c[20:23] = self.elbow.cost
            c[23], c[24] = self.elbow.gain, self.elbow.lm_damping
            f[0] = 1
        if self.position is not None:
            c[25:35], c[35:45] = self.position.limits(model)
            c[45] = self.position.gain
            f[1] = 1
        if self.linear is not None:
            linear = self.linear
            c[56:66] = linear.coefficients
            c[66], c[67] = linear.lower, linear.upper
            c[68] = math.inf if linear.activation is None else linear.activation
            f[2] = 1
        if self.velocity is not None:
            c[46:56] = self.velocity.max_velocity
            f[3] = 1
        c[69] = self.hand.gain
        c[70] = posture.alpha
        if self.elbow is not None:
            c[71] = self.elbow.alpha
        c[72] = float(model.subject.upper_arm + model.subject.forearm)  # FramePrior._arm
        self._start_kinematics = model.single_kinematics()
        self._for = (model, model.ranges, model.subject)

    # --------------------------------------------------------------------- step
    def step(
        self, method: QPMethod, model: Any, q: Array, error6: Array, state: StepState
    ) -> StepResult | None:
        """The step, or None: take the general path (module docstring)."""
        if self._for != (model, model.ranges, model.subject):
            if self.kind == "weights":
                self._weights_constants(model)
            else:
                self._prior_constants(model)
        kinematics = method.kinematics(model, q, state)
        error = np.asarray(error6, dtype=float)
        if self._weights_kind:
            return self._weights_step(model, q, kinematics, error, state)
        return self._prior_step(model, kinematics, error, state)

    def _weights_step(
        self, model: Any, q: Array, kinematics: Any, error: Array, state: StepState
    ) -> StepResult | None:
        """The weights kind's step (``q``: the posture ``kinematics`` holds, bit for bit)."""
        views = self._views
        weights: Any
        if self._cwm:
            if not self._fit:
                return None
            weight = self.weight
            assert weight is not None
            if weight.criterion is None and state.criterion is None:
                gradient = _ZEROS
            else:
                gradient = self._gradient(weight, model, kinematics, state)
            q_prev = state.q_prev
            has_prev = q_prev is not None
            if self._c:  # assembly, DAQP's C call and the clip in one kernel
                x = np.empty(_N)
                if self._weights_c(
                    q,
                    q_prev if has_prev else q,
                    has_prev,
                    kinematics.jacobian,
                    error,
                    gradient,
                    self._consts,
                    1,
                    self._box,
                    views.work,
                    views.control,
                    x,
                ):
                    return None
                return _result(x, _components(views.jl.copy(), gradient, self._combined))
            if _WEIGHTS_QP(
                kinematics.q,
                q_prev if has_prev else kinematics.q,
                has_prev,
                kinematics.jacobian,
                error,
                gradient,
                self._consts,
                1,
                self._box,
                views.work,
            ):
                return None
            weights = _components(views.jl.copy(), gradient, self._combined)
        elif self._c:
            x = np.empty(_N)
            if self._weights_c(
                q,
                q,
                False,
                kinematics.jacobian,
                error,
                _ZEROS,
                self._consts,
                0,
                self._box,
                views.work,
                views.control,
                x,
            ):
                return None
            return _result(x, self._static)
        else:
            weights = self._static
            _WEIGHTS_QP(
                kinematics.q,
                kinematics.q,
                False,
                kinematics.jacobian,
                error,
                _ZEROS,
                self._consts,
                0,
                self._box,
                views.work,
            )
        x, _, exitflag, _ = daqp.solve(
            views.H,
            views.f,
            views.A6,
            views.bu6,
            views.bl6,
            views.sense6,
            _NO_BREAKS,
            False,
            _PRIMAL_TOL,
            _DUAL_TOL,
        )
        if exitflag <= 0 or not _FINISH(x, views.work, self._box):
            return None
        return _result(x, weights)

    def _prior_step(
        self, model: Any, kinematics: Any, error: Array, state: StepState
    ) -> StepResult | None:
        views = self._views
        start = state.frame_start
        flags = self._flags
        flags[4] = start is not None
        if self.velocity is not None:
            dt = state.frame_dt
            self._consts[73] = 1.0 / self.velocity.frame_rate if dt is None else float(dt)
        q_now = kinematics.q
        frames = kinematics.frames
        batch = self._predictions(model, state)
        if batch is not None:  # the targets formed in the kernel
            posture_target, elbow_target = self._targets
            predicted_q, predicted_elbow = batch
            flags[5] = state.frame
            start_q = np.asarray(start, dtype=float)
            if kinematics.key == start_q.tobytes():  # the point's first step
                start_frames = frames
            else:
                start_frames = self._start_kinematics.at(start_q).frames
            prior = self.posture.frame_prior if self.posture is not None else None
            if prior is not None and prior.start_offset > 0.0:  # FramePrior's start offset
                carried = prior.carried_batch(model, state, start_q, start_frames)
                if carried is None:
                    return None
                predicted_q, predicted_elbow = carried
        else:  # the tasks' own targets (outside a tracker, a prior with a phase feature)
            posture, elbow = self.posture, self.elbow
            assert posture is not None
            posture_target = posture.target(kinematics, state)
            elbow_target = self._targets[1] if elbow is None else elbow.target(kinematics, state)
            predicted_q, predicted_elbow = self._no_prediction
            flags[5] = -1
            start_q = q_now if start is None else np.asarray(start, dtype=float)
            start_frames = frames
        if self._c:  # assembly, DAQP's C call and the clip in one kernel
            x = np.empty(_N)
            if self._prior_c(
                q_now,
                kinematics.jacobian,
                frames,
                error,
                posture_target,
                elbow_target,
                start_q,
                start_frames,
                predicted_q,
                predicted_elbow,
                self._consts,
                flags,
                views.work,
                views.control,
                x,
            ):
                return None
            return _result(x, None)
        rows = _PRIOR_QP(
            q_now,
            kinematics.jacobian,
            frames,
            error,
            posture_target,
            elbow_target,
            start_q,
            start_frames,
            predicted_q,
            predicted_elbow,
            self._consts,
            flags,
            views.work,
        )
        if rows:
            A, bu, bl, sense = views.A8, views.bu8, views.bl8, views.sense8
        else:
            A, bu, bl, sense = views.A6, views.bu6, views.bl6, views.sense6
        x, _, exitflag, _ = daqp.solve(
            views.H, views.f, A, bu, bl, sense, _NO_BREAKS, False, _PRIMAL_TOL, _DUAL_TOL
        )
        if exitflag <= 0 or not _FINISH(x, views.work, self._box):
            return None
        return _result(x, None)

    def _predictions(self, model: Any, state: StepState) -> tuple[Array, Array] | None:
        """The prior's predictions for the state's trajectory (:meth:`FramePrior._batch
        <rhubm_qp.tasks.FramePrior>`, computed once per trajectory), or None where the tasks
        form their targets otherwise (no point in the state, no start posture, a prior with a
        phase feature, two different prior objects)."""
        posture = self.posture
        assert posture is not None
        prior = posture.frame_prior
        if self.elbow is not None and self.elbow.frame_prior is not prior:
            return None
        if state.frame_target is None or state.frame_start is None or state.frame is None:
            return None
        return prior._batch(model, state)

    def _gradient(self, weight: JointWeightTask, model: Any, kinematics: Any, state: Any) -> Array:
        """The gradient weights (eq. 6.19) of the step's criterion, as
        :class:`~rhubm_qp.criteria.weights.CombinedWeights` computes them (zeros without one)."""
        criterion = weight.criterion if weight.criterion is not None else state.criterion
        if criterion is None:
            return _ZEROS
        context = weight.context if weight.context is not None else state.context
        if not isinstance(criterion, Criterion):
            criterion = get_criterion(criterion)
        grad = criterion.gradient_at(model, kinematics, context)
        return np.maximum(-grad if criterion.maximize else grad, 0.0)


_OK = Status.OK
_ZEROS = np.zeros(_N)
_ZEROS.setflags(write=False)


def _components(jl: Array, gradient: Array, combined: Any) -> Any:
    """``WeightComponents(link, jl, gradient, A, B)`` as CombinedWeights returns them."""
    return WeightComponents.unchecked(
        combined._link_weights(),
        jl,
        combined._zeros if gradient is _ZEROS else gradient,
        combined.A,
        combined.B,
    )


_NEW = object.__new__
_NAN = math.nan


def _result(dq: Array, weights: Any) -> StepResult:
    """``StepResult(dq, weights, False, Status.OK)`` without the frozen dataclass's
    ``__init__`` (five ``object.__setattr__`` calls, about 1.5 us): the same object, its
    ``__dict__`` filled directly."""
    result = _NEW(StepResult)
    result.__dict__.update(
        dq=dq, weights=weights, damped=False, status=_OK, min_singular_value=_NAN
    )
    return result


def fast_step_for(method: QPMethod) -> FastStep | None:
    """The method's compiled step, or None when it is not one of the built-in configurations
    (module docstring) or numba is not installed."""
    if not ENABLED or JOINT_LIMIT is None or method.solver != "daqp":
        return None
    if method.equalities != "hard":
        return None
    tasks, limits = method.tasks, method.limits
    kinds = [type(t) for t in tasks]
    limit_kinds = [type(limit) for limit in limits]
    hands = [t for t in tasks if type(t) is HandPoseTask]
    if len(hands) != 1 or not hands[0].hard or kinds[-1] is not HandPoseTask:
        return None
    if kinds == [JointWeightTask, HandPoseTask] and limit_kinds in ([], [JointPositionLimit]):
        return FastStep(method, "weights")
    posture = tasks[0]
    shapes = ([PosturePriorTask, HandPoseTask], [PosturePriorTask, ElbowPriorTask, HandPoseTask])
    if kinds in shapes and not getattr(posture, "wrapped", True):
        allowed = (JointPositionLimit, LinearJointLimit, FrameVelocityLimit)
        ordered = [k for k in allowed if k in limit_kinds]
        if limit_kinds == ordered and method.damping == 0.0:
            return FastStep(method, "prior")
    return None
