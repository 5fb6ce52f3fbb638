"""The IK step as a quadratic program (method.md section 8), with the closed forms' interface.

Each step solves, for the joint step ``dq`` [rad]::

    minimise    1/2 dq^T P dq + q^T dq          P = W + sum of the cost terms
    subject to  G dq <= h,  lb <= dq <= ub      joint limits, velocity limits, criterion floors
                A dq = b                        the hard hand task: J dq = error6

built by :func:`build_ik` from :mod:`rhubm_qp.tasks` and :mod:`rhubm_qp.limits` (an inspectable
:class:`qpsolvers.Problem`) and solved by :func:`solve_ik` with the backend named ``solver``
and its tolerances from :data:`SOLVER_TOLERANCES`. With ``W = diag(w)``, the hand task hard and
no inequality active the solution is the closed-form WLN step ``W^-1 J^T (J W^-1 J^T)^-1
error6`` (LN for ``w = 1``); where they differ is where a limit binds.

:class:`QPMethod` is the step method (``.step(model, q, error6, state) -> StepResult``) that
:func:`rhubm_qp.track` runs for ``method="qp" | "qp_wln" | "qp_cwm"``.

**When the QP has no solution** (the hand target cannot be met within the hard limits, or a
singular Jacobian makes ``J dq = error6`` inconsistent), :func:`solve_ik` raises
:class:`~rhubm_qp.exceptions.QPError` carrying the problem. :meth:`QPMethod.step` then solves
again with the hand task *soft* (a cost ``soft_hand_weight * mean(w)`` times the squared error
in units of 1 mm and 1 degree) under the same hard limits, and returns that step with status
``"soft_fallback"`` (the tracker flags the frame). It never returns a silent zero step: if the
fallback fails as well, it raises :class:`~rhubm_qp.exceptions.QPError`.
"""

from __future__ import annotations

import math
import warnings
import weakref
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any, Literal

import daqp
import mujoco
import numpy as np
import qpsolvers
from numpy.typing import NDArray

from rhubm_qp.exceptions import QPError
from rhubm_qp.limits import CriterionFloorLimit, JointPositionLimit, JointVelocityLimit, Limit
from rhubm_qp.steps import StepResult, StepState
from rhubm_qp.tasks import (
    HAND_SITE,
    CriterionTask,
    HandPoseTask,
    JointLimitPotentialTask,
    JointWeightTask,
    Kinematics,
    Task,
    configuration_for,
)
from rhubm_qp.tasks.joint_weight_task import WEIGHT_MODES

if TYPE_CHECKING:
    from rhubm_qp.model import UpperBodyModel

Array = NDArray[np.float64]
SolverName = Literal["daqp", "osqp", "proxqp", "quadprog"]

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
    # Proximal augmented Lagrangian, dense backend (10 variables).
    "proxqp": {"eps_abs": 1e-10, "eps_rel": 0.0, "max_iter": 10_000, "backend": "dense"},
    # Goldfarb-Idnani dual active set: exact, no tolerance to set.
    "quadprog": {},
}
#: Largest residual [m, rad] of the constraints a solution may have (checked after every solve).
FEASIBILITY_TOL = 1e-6
#: Position and orientation tolerances [m, rad] that scale the soft hand task of the fallback.
SOFT_HAND_SCALE = (1e-3, math.radians(1.0))

_NAMES = {"identity": "qp", "link": "qp_wln", "cwm": "qp_cwm"}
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
def build_ik(
    kinematics: Kinematics,
    tasks: Sequence[Task],
    constraints: Sequence[Task] = (),
    limits: Sequence[Limit] = (),
    dt: float = 1.0,
    damping: float = 0.0,
) -> qpsolvers.Problem:
    """The step's QP ``(P, q, G, h, A, b, lb, ub)`` at ``kinematics``.

    Args:
        kinematics: Posture, hand Jacobian (and pose) of the step.
        tasks: Cost terms (their :meth:`~rhubm_qp.tasks.Task.objective`).
        constraints: Tasks held exactly, ``J dq = -gain e`` (the hard hand task).
        limits: Box limits become ``lb, ub`` (intersected); the others ``G dq <= h``.
        dt: Step duration [s] (velocity limits).
        damping: Tikhonov term added to the diagonal of ``P``.
    """
    n = kinematics.q.shape[0]
    P = np.zeros((n, n))
    c = np.zeros(n)
    for task in tasks:
        term = task.objective(kinematics)
        P += term.H
        c += term.c
    if damping:
        P.flat[:: n + 1] += damping
    A: Array | None = None
    b: Array | None = None
    G: Array | None = None
    h: Array | None = None
    lb: Array | None = None
    ub: Array | None = None
    if constraints:
        rows = [_equality(task, kinematics) for task in constraints]
        A = rows[0][0] if len(rows) == 1 else np.vstack([r[0] for r in rows])
        b = rows[0][1] if len(rows) == 1 else np.concatenate([r[1] for r in rows])
    g_rows: list[Array] = []
    h_rows: list[Array] = []
    for limit in limits:
        box = limit.bounds(kinematics, dt)
        if box is not None:
            lb = box.lower if lb is None else np.maximum(lb, box.lower)
            ub = box.upper if ub is None else np.minimum(ub, box.upper)
            continue
        G_limit, h_limit = limit.inequalities(kinematics, dt)
        if G_limit is not None and h_limit is not None and G_limit.shape[0] > 0:
            g_rows.append(G_limit)
            h_rows.append(h_limit)
    if g_rows:
        G, h = np.vstack(g_rows), np.concatenate(h_rows)
    return qpsolvers.Problem(P, c, G, h, A, b, lb, ub)


def _equality(task: Task, kinematics: Kinematics) -> tuple[Array, Array]:
    if isinstance(task, HandPoseTask):
        return task.equality(kinematics)
    error, jacobian = task.error_and_jacobian(kinematics)
    return jacobian, -task.gain * error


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


def _solve_daqp(problem: qpsolvers.Problem) -> Array | None:
    """DAQP called directly (qpsolvers' wrapper costs about 8 us per call)."""
    n = problem.q.shape[0]
    blocks: list[Array] = []
    upper: list[Array] = []
    lower: list[Array] = []
    if problem.lb is not None or problem.ub is not None:
        upper.append(problem.ub if problem.ub is not None else np.full(n, 1e30))
        lower.append(problem.lb if problem.lb is not None else np.full(n, -1e30))
    G, h, A_eq, b_eq = problem.G, problem.h, problem.A, problem.b
    m_eq = 0
    if G is not None and h is not None:
        blocks.append(G)
        upper.append(h)
        lower.append(np.full(h.shape[0], -1e30))
    if A_eq is not None and b_eq is not None:
        m_eq = b_eq.shape[0]
        blocks.append(A_eq)
        upper.append(b_eq)
        lower.append(b_eq)
    A = np.vstack(blocks) if len(blocks) > 1 else (blocks[0] if blocks else np.zeros((0, n)))
    bupper = np.concatenate(upper) if upper else np.zeros(0)
    blower = np.concatenate(lower) if lower else np.zeros(0)
    sense = np.zeros(bupper.shape[0], dtype=np.intc)
    if m_eq:
        sense[-m_eq:] = 5
    x, _, exitflag, _ = daqp.solve(
        np.ascontiguousarray(problem.P, dtype=float),
        np.ascontiguousarray(problem.q, dtype=float),
        np.ascontiguousarray(A, dtype=float),
        bupper,
        blower,
        sense,
        **SOLVER_TOLERANCES["daqp"],
    )
    return np.array(x, dtype=float) if exitflag > 0 else None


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


# ----------------------------------------------------------------------- the method
class _Setup:
    """The tasks and limits of one :class:`QPMethod` for one model."""

    def __init__(self, method: QPMethod, model: UpperBodyModel) -> None:
        self.configuration: Any = None
        self.site_id = -1
        self.model = model
        self.weight = JointWeightTask(model, method.weights, A=method.A, B=method.B, k=method.k)
        self.hand = HandPoseTask(model)
        self.soft_hand = HandPoseTask(model, 1.0 / SOFT_HAND_SCALE[0], 1.0 / SOFT_HAND_SCALE[1])
        self._soft_cost = self.soft_hand.cost.copy()
        costs: list[Task] = [self.weight]
        if method.joint_limit_potential > 0.0:
            costs.append(JointLimitPotentialTask(model, weight=method.joint_limit_potential))
        self.criterion_tasks = [
            CriterionTask(model, criterion, weight, metric=self.weight)
            for criterion, weight in method.criteria
        ]
        self.project = method.project_criteria
        costs.extend(self.criterion_tasks)
        self.costs = costs
        limits: list[Limit] = []
        if method.hard_limits:
            limits.append(JointPositionLimit(model))
        if method.max_joint_velocity is not None:
            limits.append(JointVelocityLimit(model, method.max_joint_velocity))
        for criterion, bound in method.floors:
            limits.append(CriterionFloorLimit(model, criterion, bound))
        self.limits = limits
        self.stateful: list[Task | Limit] = [*costs, *limits]

    def kinematics(self, q: Array, state: StepState) -> Kinematics:
        """``q`` and the hand Jacobian: the tracker's (``state.jacobian``) or MuJoCo's."""
        if state.jacobian is not None:
            return Kinematics(q, state.jacobian)
        if self.configuration is None:
            self.configuration = configuration_for(self.model, q)
            self.site_id = mujoco.mj_name2id(
                self.configuration.model, mujoco.mjtObj.mjOBJ_SITE, HAND_SITE
            )
        configuration = self.configuration
        configuration.update(q)
        jacobian = np.empty((6, 10))
        mujoco.mj_jacSite(
            configuration.model, configuration.data, jacobian[:3], jacobian[3:], self.site_id
        )
        return Kinematics(q, jacobian)

    def soft_costs(self, mean_weight: float, soft_hand_weight: float) -> list[Task]:
        self.soft_hand.cost[:] = self._soft_cost * math.sqrt(soft_hand_weight * mean_weight)
        return [*self.costs, self.soft_hand]


class QPMethod:
    """The QP step method (closed-form interface: ``.step(model, q, error6, state)``).

    Args:
        weights: ``"identity"`` or ``"none"`` (``"qp"``: LN as a QP), ``"link"``
            (``"qp_wln"``), ``"cwm"`` (``"qp_cwm"``: eq. 6.20) or fixed weights (10,); see
            :class:`~rhubm_qp.tasks.JointWeightTask`.
        solver: ``"daqp"`` (None: the same), ``"osqp"``, ``"proxqp"`` or ``"quadprog"``.
        hard_limits: Hard joint position limits (:class:`~rhubm_qp.limits.JointPositionLimit`).
        hand: ``"hard"`` (equality) or ``"soft"`` (cost, scaled as in the fallback).
        A, B, k: Factors of the combined weights (``"cwm"``).
        criteria: Extra criterion terms: criteria (weight 1) or ``(criterion, weight)`` pairs,
            each a :class:`~rhubm_qp.tasks.CriterionTask`; names resolve through
            :func:`rhubm_qp.criteria.get_criterion`.
        project_criteria: Project the criterion gradients into the hand task's null space.
        joint_limit_potential: Weight of :class:`~rhubm_qp.tasks.JointLimitPotentialTask`
            (0: none).
        max_joint_velocity: Joint speed bounds [rad/s] (number, (10,) or by joint name), or None.
        dt: Step duration [s] for the velocity bounds.
        floors: ``(criterion, bound)`` pairs kept above their bound
            (:class:`~rhubm_qp.limits.CriterionFloorLimit`).
        damping: Tikhonov term on the diagonal of ``P``.
        fallback: Fall back to the soft hand task when the QP is infeasible (module docs).
        soft_hand_weight: Weight of the soft hand task relative to the mean joint weight.
    """

    def __init__(
        self,
        weights: Any = "identity",
        solver: str | None = "daqp",
        hard_limits: bool = True,
        *,
        hand: Literal["hard", "soft"] = "hard",
        A: float = 1.0,
        B: float = 1.0,
        k: float = 1.0,
        criteria: Sequence[Any] = (),
        project_criteria: bool = True,
        joint_limit_potential: float = 0.0,
        max_joint_velocity: Any = None,
        dt: float = 1.0,
        floors: Sequence[tuple[Any, float]] = (),
        damping: float = 0.0,
        fallback: bool = True,
        soft_hand_weight: float = 100.0,
    ) -> None:
        self.solver = check_solver("daqp" if solver is None else solver)
        if isinstance(weights, str) and weights == "none":
            weights = "identity"  # the name rhubm_qp.methods uses for "qp"
        if hand not in ("hard", "soft"):
            raise QPError(f"QPMethod hand: expected 'hard' or 'soft', got {hand!r}")
        if not (dt > 0.0 and damping >= 0.0 and soft_hand_weight > 0.0):
            raise QPError(
                f"QPMethod: expected dt > 0, damping >= 0, soft_hand_weight > 0; got {dt!r}, "
                f"{damping!r}, {soft_hand_weight!r}"
            )
        if isinstance(weights, str) and weights not in WEIGHT_MODES:
            raise QPError(
                f"QPMethod weights: expected one of {WEIGHT_MODES} or 10 values, got {weights!r}"
            )
        self.weights = weights
        self.name = _NAMES.get(weights, "qp") if isinstance(weights, str) else "qp"
        self.hard_limits = bool(hard_limits)
        self.hand = hand
        self.A, self.B, self.k = A, B, k
        self.criteria = [_criterion_term(item) for item in criteria]
        self.project_criteria = bool(project_criteria)
        self.joint_limit_potential = float(joint_limit_potential)
        self.max_joint_velocity = max_joint_velocity
        self.dt = float(dt)
        self.floors = [(_resolve_criterion(c), float(bound)) for c, bound in floors]
        self.damping = float(damping)
        self.fallback = bool(fallback)
        #: Whether the tracker should pass the phase's criterion and context.
        self.uses_criterion = (
            (isinstance(self.weights, str) and self.weights == "cwm")
            or bool(self.criteria)
            or bool(self.floors)
        )
        self.soft_hand_weight = float(soft_hand_weight)
        self._setups: weakref.WeakKeyDictionary[Any, _Setup] = weakref.WeakKeyDictionary()

    def setup(self, model: UpperBodyModel) -> _Setup:
        """The tasks and limits for ``model`` (built once per model)."""
        setup = self._setups.get(model)
        if setup is None:
            setup = self._setups[model] = _Setup(self, model)
        return setup

    def build(
        self, model: UpperBodyModel, q: Array, error6: Array, state: StepState, hard: bool = True
    ) -> qpsolvers.Problem:
        """The step's QP (hand task hard, or soft as in the fallback), for inspection."""
        setup = self.setup(model)
        kinematics = setup.kinematics(np.asarray(q, dtype=float), state)
        return self._build(setup, kinematics, error6, state, hard)

    def _build(
        self, setup: _Setup, kinematics: Kinematics, error6: Array, state: StepState, hard: bool
    ) -> qpsolvers.Problem:
        setup.hand.set_error(error6)
        if not hard:
            setup.soft_hand.set_error(error6)
        # Under the hard hand task the equality already projects the criterion gradients.
        projection = setup.hand if (setup.project and not hard) else None
        for task in setup.criterion_tasks:
            task.null_space_of = projection
        for item in setup.stateful:
            item.set_step_state(state)
        if hard:
            return build_ik(
                kinematics, setup.costs, [setup.hand], setup.limits, self.dt, self.damping
            )
        mean_weight = float(np.mean(setup.weight.weights(kinematics.q)))
        costs = setup.soft_costs(mean_weight, self.soft_hand_weight)
        return build_ik(kinematics, costs, (), setup.limits, self.dt, self.damping)

    def step(self, model: UpperBodyModel, q: Array, error6: Array, state: StepState) -> StepResult:
        """One QP step removing ``error6`` [m; rad] (falls back as in the module docs)."""
        setup = self.setup(model)
        q_arr = np.asarray(q, dtype=float)
        kinematics = setup.kinematics(q_arr, state)
        problem = self._build(setup, kinematics, error6, state, self.hand == "hard")
        try:
            dq = solve_ik(problem, self.solver)
            status = "ok"
        except QPError as error:
            if not (self.fallback and self.hand == "hard"):
                raise
            soft = self._build(setup, kinematics, error6, state, hard=False)
            try:
                dq = solve_ik(soft, self.solver)
            except QPError as soft_error:
                raise QPError(
                    f"{self.name}: no step (hard hand task: {error}; soft fallback: {soft_error})",
                    problem=soft,
                ) from None
            status = "soft_fallback"
        return StepResult(dq, setup.weight.components, False, status)

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        state["_setups"] = None  # rebuilt per model after unpickling (MuJoCo data is not picklable)
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self._setups = weakref.WeakKeyDictionary()

    def __repr__(self) -> str:
        return (
            f"QPMethod(weights={self.weights!r}, solver={self.solver!r}, "
            f"hard_limits={self.hard_limits}, hand={self.hand!r})"
        )


def _resolve_criterion(criterion: Any) -> Any:
    if isinstance(criterion, str):
        from rhubm_qp.criteria import get_criterion

        return get_criterion(criterion)
    return criterion


def _criterion_term(item: Any) -> tuple[Any, float]:
    if isinstance(item, tuple):
        criterion, weight = item
        return _resolve_criterion(criterion), float(weight)
    return _resolve_criterion(item), 1.0
