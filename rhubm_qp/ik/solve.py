"""Build and solve the step's QP: :func:`build_ik`, :func:`solve_ik` and the solver table.

Each step solves, for the joint step ``dq`` [rad]::

    minimise    1/2 dq^T P dq + q^T dq          P = sum of the cost terms
    subject to  G dq <= h,  lb <= dq <= ub      the limits
                A dq = b                        the equality tasks (the hard hand task)

:func:`build_ik` assembles it from any :class:`~rhubm_qp.tasks.Task` and
:class:`~rhubm_qp.limits.Limit` objects (an inspectable :class:`qpsolvers.Problem`), asking each
task whether it is an equality (:meth:`~rhubm_qp.tasks.Task.is_equality`) and each limit whether
it is a box (:meth:`~rhubm_qp.limits.Limit.bounds`); :func:`solve_ik` solves it with the backend
named ``solver`` and its tolerances from :data:`SOLVER_TOLERANCES`.

**Shapes checked once.** The first time :func:`build_ik` meets a term that is not one of the
package's own (a user's :class:`~rhubm_qp.tasks.Task` or :class:`~rhubm_qp.limits.Limit`), it
checks what the term returned: an error ``e`` (k,) and a Jacobian (k, n) with the same k (and a
cost of k entries or one), an objective ``H`` (n, n) and ``c`` (n,), an equality ``A`` (k, n)
and ``b`` (k,), a box of (n,) bounds, inequalities ``G`` (m, n) and ``h`` (m,). A wrong one
raises :class:`~rhubm_qp.exceptions.TermShapeError` naming the class, the method and the shapes
expected, instead of numpy's broadcasting error or a solver that fails at every frame (the
tracker lets it through: :mod:`rhubm_qp.ik.tracking`). The package's own terms are not checked
(they are tested). A cost is computed once for its check; an equality task's or a relaxed
task's arrays are computed once more at the first step only. Finiteness is not checked here (a
NaN step is the tracker's ``step_failed``).
"""

from __future__ import annotations

import math
import threading
import warnings
import weakref
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any, Literal

import daqp
import numpy as np
import qpsolvers
from numpy.typing import NDArray

from rhubm_qp.exceptions import QPError, TermShapeError
from rhubm_qp.limits import Limit
from rhubm_qp.tasks import Task, least_squares

if TYPE_CHECKING:
    from rhubm_qp.body.kinematics import PostureKinematics
    from rhubm_qp.criteria.step_state import StepState

Array = NDArray[np.float64]
SolverName = Literal["daqp", "osqp", "proxqp", "quadprog"]

__all__ = [
    "FEASIBILITY_TOL",
    "RELAXED_WEIGHT",
    "SOLVER_TOLERANCES",
    "SolverName",
    "available_solvers",
    "build_ik",
    "check_solver",
    "solve_ik",
]

#: Tolerances of every solve, per backend (keyword arguments of the solver).
SOLVER_TOLERANCES: dict[str, dict[str, Any]] = {
    # Active set: equalities and active bounds hold to rounding; primal_tol is the slack
    # allowed on inactive inequalities.
    "daqp": {"primal_tol": 1e-10, "dual_tol": 1e-12},
    # ADMM: tight stopping tolerances, then polishing recovers the exact active set.
    "osqp": {
        "eps_abs": 1e-9,
        "eps_rel": 1e-9,
        "polishing": True,
        "polish_refine_iter": 10,
        "max_iter": 100_000,
    },
    # Proximal augmented Lagrangian, dense backend (10 variables). A relative tolerance as
    # well: with the relaxed hand task's costs (1 mm and 1 deg units, ~1e8 on P's diagonal) an
    # absolute 1e-10 on the dual residual is below rounding, and proxqp ran its 10000
    # iterations to report no solution (every point after an out-of-reach stretch failed).
    "proxqp": {"eps_abs": 1e-10, "eps_rel": 1e-12, "max_iter": 10_000, "backend": "dense"},
    # Goldfarb-Idnani dual active set: exact, no tolerance to set.
    "quadprog": {},
}
#: Largest residual [m, rad] of the constraints a solution may have (checked after every solve).
FEASIBILITY_TOL = 1e-6
_INSTALLED = frozenset(SOLVER_TOLERANCES) & frozenset(qpsolvers.available_solvers)


def available_solvers() -> tuple[str, ...]:
    """The backends of :data:`SOLVER_TOLERANCES` that are installed."""
    installed = set(qpsolvers.available_solvers)
    return tuple(name for name in SOLVER_TOLERANCES if name in installed)


def check_solver(solver: str) -> str:
    """``solver`` if it is known and installed, else :class:`QPError` listing the options."""
    if solver not in SOLVER_TOLERANCES or solver not in qpsolvers.available_solvers:
        raise QPError(f"solver {solver!r} is not available; installed: {list(available_solvers())}")
    return solver


# ------------------------------------------------------------------- build and solve
#: Weight of an equality task relaxed to a cost, relative to the mean diagonal of the costs'
#: Hessian (for the built-in methods: the mean joint weight). See :func:`build_ik`.
RELAXED_WEIGHT = 100.0


#: The user terms whose shapes were checked (module docstring), by object.
_CHECKED: weakref.WeakSet[Any] = weakref.WeakSet()


def _unchecked(term: Any) -> bool:
    """True the first time a term that is not the package's own is met (module docstring)."""
    if type(term).__module__.startswith("rhubm_qp."):
        return False
    try:
        return term not in _CHECKED
    except TypeError:  # not weakly referable or not hashable: checked every time
        return True


def _mark(term: Any) -> None:
    try:
        _CHECKED.add(term)
    except TypeError:
        pass


def _shape_error(term: Any, method: str, got: str, expected: str) -> TermShapeError:
    return TermShapeError(
        f"{type(term).__name__}.{method} returned {got}; expected {expected} (n = 10 joints)"
    )


def _check_pair(term: Any, method: str, names: str, first: Any, second: Any, n: int) -> None:
    """``first`` (k, n) and ``second`` (k,): a Jacobian-like matrix and its vector."""
    a, b = np.shape(first), np.shape(second)
    if len(a) != 2 or a[1] != n or b != (a[0],):
        m1, m2 = names.split(",")
        raise _shape_error(
            term, method, f"{m1} of shape {a} and {m2} of shape {b}", f"(k, {n}) and (k,)"
        )


def _check_task(term: Any, kinematics: Any, state: Any, n: int, *, cost: bool) -> Any:
    """The term's objective (a cost) after its shapes are checked; None for an equality."""
    if term.is_least_squares() or not cost:
        error, jacobian = term.error_and_jacobian(kinematics, state)
        e, j = np.shape(error), np.shape(jacobian)
        if len(e) != 1 or len(j) != 2 or j != (e[0], n):
            raise _shape_error(
                term,
                "error_and_jacobian",
                f"an error of shape {e} and a Jacobian of shape {j}",
                f"an error (k,) and a Jacobian (k, {n}) with the same k",
            )
        if np.shape(term.cost) not in ((e[0],), (1,)):
            raise _shape_error(
                term,
                "error_and_jacobian",
                f"an error of shape {e} for a cost of shape {np.shape(term.cost)}",
                "a cost of k entries or one",
            )
        if not cost:
            return None
        objective = least_squares(term.cost, term.gain, term.lm_damping, error, jacobian)
    else:
        objective = term.objective(kinematics, state)
    H, c = objective
    if np.shape(H) != (n, n) or np.shape(c) != (n,):
        raise _shape_error(
            term,
            "objective",
            f"H of shape {np.shape(H)} and c of shape {np.shape(c)}",
            f"H ({n}, {n}) and c ({n},)",
        )
    return objective


def build_ik(
    kinematics: PostureKinematics,
    tasks: Sequence[Task],
    constraints: Sequence[Task] = (),
    limits: Sequence[Limit] = (),
    dt: float = 1.0,
    damping: float = 0.0,
    *,
    state: StepState | None = None,
    relaxed: Sequence[Task] = (),
    relaxed_weight: float = RELAXED_WEIGHT,
) -> qpsolvers.Problem:
    """The step's QP ``(P, q, G, h, A, b, lb, ub)`` at ``kinematics``.

    Args:
        kinematics: The posture's kinematics (:class:`~rhubm_qp.body.kinematics.PostureKinematics`).
        tasks: The terms: a task that is an equality (``task.is_equality()``) is held exactly,
            the others are costs (their :meth:`~rhubm_qp.tasks.Task.objective`).
        constraints: Tasks held exactly whatever they say (mink's ``constraints=``).
        limits: Box limits become ``lb, ub`` (intersected); the others ``G dq <= h``.
        dt: Step duration [s] (velocity limits).
        damping: Tikhonov term added to the diagonal of ``P``.
        state: The step's state, handed to every task and limit (None outside a method).
        relaxed: Equality tasks relaxed to least-squares costs (the soft fallback): the cost
            ``1/2 |s C (J dq + gain e)|^2`` with the task's own cost vector ``C`` and
            ``s = sqrt(relaxed_weight * mean(diag P))``, ``P`` the Hessian of the other costs.
        relaxed_weight: See ``relaxed``.
    """
    P: Array | None = None
    c: Array | None = None
    n = kinematics.jacobian.shape[1]
    equalities: list[Task] = list(constraints) if constraints else []
    for task in tasks:
        if task.is_equality():
            equalities.append(task)
            continue
        if _unchecked(task):
            H_task, c_task = _check_task(task, kinematics, state, n, cost=True)
            _mark(task)
        else:
            H_task, c_task = task.objective(kinematics, state)
        if P is None or c is None:  # the first cost: a copy (what 0 + H would be)
            P, c = np.array(H_task, dtype=float), np.array(c_task, dtype=float)
        else:
            P += H_task
            c += c_task
    if P is None or c is None:
        P, c = np.zeros((n, n)), np.zeros(n)
    if relaxed:
        scale = math.sqrt(relaxed_weight * float(np.mean(np.diag(P))))
        for task in relaxed:
            if _unchecked(task):
                _check_task(task, kinematics, state, n, cost=False)
            error, jacobian = task.error_and_jacobian(kinematics, state)
            term = least_squares(task.cost * scale, task.gain, task.lm_damping, error, jacobian)
            P += term.H
            c += term.c
    if damping:
        P.flat[:: P.shape[0] + 1] += damping
    A: Array | None = None
    b: Array | None = None
    for task in equalities:
        if _unchecked(task):
            _check_pair(task, "equality", "A,b", *task.equality(kinematics, state), n)
            _mark(task)
    if len(equalities) == 1:
        A, b = equalities[0].equality(kinematics, state)
    elif equalities:
        rows = [task.equality(kinematics, state) for task in equalities]
        A, b = np.vstack([r[0] for r in rows]), np.concatenate([r[1] for r in rows])
    lb: Array | None = None
    ub: Array | None = None
    g_rows: list[Array] = []
    h_rows: list[Array] = []
    for limit in limits:
        box = limit.bounds(kinematics, dt, state)
        fresh = _unchecked(limit)
        if fresh and box is not None and (np.shape(box[0]), np.shape(box[1])) != ((n,), (n,)):
            raise _shape_error(
                limit,
                "bounds",
                f"bounds of shapes {np.shape(box[0])} and {np.shape(box[1])}",
                f"lower and upper of shape ({n},)",
            )
        if box is not None:
            if fresh:
                _mark(limit)
            if lb is None or ub is None:
                lb, ub = box.lower, box.upper
            else:
                lb, ub = np.maximum(lb, box.lower), np.minimum(ub, box.upper)
            continue
        G_limit, h_limit = limit.inequalities(kinematics, dt, state)
        if fresh:
            if G_limit is not None or h_limit is not None:
                _check_pair(limit, "inequalities", "G,h", G_limit, h_limit, n)
            _mark(limit)
        if G_limit is not None and h_limit is not None and G_limit.shape[0] > 0:
            g_rows.append(G_limit)
            h_rows.append(h_limit)
    G: Array | None = None
    h: Array | None = None
    if g_rows:
        G, h = np.vstack(g_rows), np.concatenate(h_rows)
    return qpsolvers.Problem(P, c, G, h, A, b, lb, ub)


def solve_ik(problem: qpsolvers.Problem, solver: str = "daqp") -> Array:
    """Solve a problem of :func:`build_ik`: the step ``dq`` [rad].

    The solution is checked (finite; for the iterative and dual solvers also the constraints,
    to :data:`FEASIBILITY_TOL`) and clipped to ``[lb, ub]`` (a correction no larger than the
    solver's tolerance) so box limits hold exactly.

    Raises:
        QPError: Unknown solver, or no solution; ``error.problem`` is the problem.
    """
    if solver not in _INSTALLED:
        check_solver(solver)
    try:
        x = _solve_daqp(problem) if solver == "daqp" else _solve_qpsolvers(problem, solver)
    except (qpsolvers.QPError, ValueError, ArithmeticError, np.linalg.LinAlgError) as error:
        raise QPError(f"{solver} failed: {error}", problem=problem) from None
    if x is None or not math.isfinite(float(x.sum())):
        raise QPError(f"{solver} found no solution (infeasible or failed)", problem=problem)
    # DAQP's exit flag is trusted (active set: equalities and active bounds hold to rounding);
    # the iterative solvers' answers are checked.
    violation = 0.0 if solver == "daqp" else _violation(problem, x)
    if violation > FEASIBILITY_TOL:
        raise QPError(
            f"{solver} returned a step violating its constraints by {violation:.3g} "
            f"(> {FEASIBILITY_TOL:g}): infeasible",
            problem=problem,
        )
    if problem.lb is not None:
        np.maximum(x, problem.lb, out=x)
    if problem.ub is not None:
        np.minimum(x, problem.ub, out=x)
    return x


class _DaqpWorkspace:
    """DAQP's stacked constraint arrays for one problem shape, filled in place every solve.

    DAQP takes ``blower <= [x; A x] <= bupper``: the box first, then the inequality rows
    ``G`` (lower bound -1e30), then the equality rows (``sense`` 5, both bounds ``b``). The
    constant parts (the open lower bounds, ``sense``) are written once; a solve copies ``G``,
    ``A``, ``h``, ``b`` and the box into the kept arrays, so the solver sees the same numbers
    as a freshly stacked problem (and returns the same step) without any array being built.
    """

    __slots__ = ("A", "blower", "box", "bupper", "m_eq", "m_in", "sense")

    def __init__(self, n: int, box: bool, m_in: int, m_eq: int) -> None:
        rows = (n if box else 0) + m_in + m_eq
        self.box = n if box else 0
        self.m_in, self.m_eq = m_in, m_eq
        self.A = np.zeros((m_in + m_eq, n))
        self.bupper = np.full(rows, 1e30)
        self.blower = np.full(rows, -1e30)
        self.sense = np.zeros(rows, dtype=np.intc)
        if m_eq:
            self.sense[rows - m_eq :] = 5

    def fill(self, problem: qpsolvers.Problem) -> None:
        box, m_in = self.box, self.m_in
        if box:
            self.bupper[:box] = 1e30 if problem.ub is None else problem.ub
            self.blower[:box] = -1e30 if problem.lb is None else problem.lb
        if m_in:
            self.A[:m_in] = problem.G
            self.bupper[box : box + m_in] = problem.h
        if self.m_eq:
            self.A[m_in:] = problem.A
            self.bupper[box + m_in :] = problem.b
            self.blower[box + m_in :] = problem.b


#: The workspaces by problem shape, per thread (a step method's problems keep one shape).
_WORKSPACES = threading.local()
_DAQP_SETTINGS = SOLVER_TOLERANCES["daqp"]
_FLOAT = np.dtype(np.float64)


def _workspace(problem: qpsolvers.Problem) -> _DaqpWorkspace:
    n = problem.q.shape[0]
    box = problem.lb is not None or problem.ub is not None
    G, h, A, b = problem.G, problem.h, problem.A, problem.b
    m_in = h.shape[0] if G is not None and h is not None else 0
    m_eq = b.shape[0] if A is not None and b is not None else 0
    key = (n, box, m_in, m_eq)
    kept = getattr(_WORKSPACES, "by_shape", None)
    if kept is None:
        kept = _WORKSPACES.by_shape = {}
    workspace = kept.get(key)
    if workspace is None:
        workspace = kept[key] = _DaqpWorkspace(n, box, m_in, m_eq)
    return workspace


def _contiguous(a: Array) -> Array:
    if a.__class__ is np.ndarray and a.dtype is _FLOAT and a.flags.c_contiguous:
        return a
    return np.ascontiguousarray(a, dtype=float)


def _solve_daqp(problem: qpsolvers.Problem) -> Array | None:
    """DAQP called directly (qpsolvers' wrapper costs about 8 us per call), on the kept
    constraint arrays of the problem's shape (:class:`_DaqpWorkspace`)."""
    workspace = _workspace(problem)
    workspace.fill(problem)
    x, _, exitflag, _ = daqp.solve(
        _contiguous(problem.P),
        _contiguous(problem.q),
        workspace.A,
        workspace.bupper,
        workspace.blower,
        workspace.sense,
        **_DAQP_SETTINGS,
    )
    return x if exitflag > 0 else None


def _solve_qpsolvers(problem: qpsolvers.Problem, solver: str) -> Array | None:
    with warnings.catch_warnings():  # OSQP warns on failure; we raise instead
        warnings.simplefilter("ignore")
        solution = qpsolvers.solve_problem(problem, solver=solver, **SOLVER_TOLERANCES[solver])
    return (
        np.asarray(solution.x, dtype=float) if solution.found and solution.x is not None else None
    )


def _violation(problem: qpsolvers.Problem, x: Array) -> float:
    """Largest constraint violation of ``x`` (ndarray methods: cheaper than np.max here)."""
    worst = 0.0
    G, h, A, b = problem.G, problem.h, problem.A, problem.b
    if A is not None and b is not None:
        worst = max(worst, float(np.abs(A @ x - b).max()))
    if G is not None and h is not None and h.shape[0]:
        worst = max(worst, float((G @ x - h).max()))
    if problem.lb is not None:
        worst = max(worst, float((problem.lb - x).max()))
    if problem.ub is not None:
        worst = max(worst, float((x - problem.ub).max()))
    return worst
