"""The QP step method :class:`QPMethod` (see :mod:`rhubm_qp.qp`)."""

from __future__ import annotations

import math
import weakref
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any, Literal

import mujoco
import numpy as np
import qpsolvers
from numpy.typing import NDArray

from rhubm_qp.exceptions import QPError
from rhubm_qp.limits import CriterionFloorLimit, JointPositionLimit, JointVelocityLimit, Limit
from rhubm_qp.qp.solve import build_ik, check_solver, solve_ik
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
    from rhubm_qp.kinematics import PostureKinematics
    from rhubm_qp.model import UpperBodyModel

Array = NDArray[np.float64]

#: Position and orientation tolerances [m, rad] that scale the soft hand task of the fallback.
SOFT_HAND_SCALE = (1e-3, math.radians(1.0))

_NAMES = {"identity": "qp", "link": "qp_wln", "cwm": "qp_cwm"}


class _Setup:
    """The tasks and limits of one :class:`QPMethod` for one model."""

    def __init__(self, method: QPMethod, model: UpperBodyModel) -> None:
        self.configuration: Any = None
        self.site_id = -1
        self.posture: PostureKinematics | None = None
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
        self.floors = [CriterionFloorLimit(model, c, bound) for c, bound in method.floors]
        limits.extend(self.floors)
        self.limits = limits
        self.stateful: list[Task | Limit] = [*costs, *limits]

    def kinematics(self, q: Array, state: StepState) -> Kinematics:
        """``q``, the hand Jacobian and the single-posture kinematics the criteria read.

        The tracker's, if the state carries them (``state.jacobian``, ``state.kinematics``);
        else MuJoCo's Jacobian (about 3 us), adopted by our own single-posture kinematics when
        a criterion gradient is evaluated (which computes the DH frames only if it reads them).
        """
        posture = state.kinematics
        if posture is not None:
            posture = posture.at(q)
        jacobian = state.jacobian
        if jacobian is None and posture is not None:
            jacobian = posture.jacobian
        if jacobian is None:
            jacobian = self._mujoco_jacobian(q)
            if self._needs_frames(state):
                if self.posture is None:
                    self.posture = self.model.single_kinematics()
                posture = self.posture.adopt(q, jacobian)
        return Kinematics(q, jacobian, posture=posture)

    def _mujoco_jacobian(self, q: Array) -> Array:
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
        return jacobian

    def _needs_frames(self, state: StepState) -> bool:
        """Whether some term of this step evaluates a criterion gradient."""
        if self.criterion_tasks or self.floors:
            return True
        weight = self.weight
        criterion = weight.criterion if weight.criterion is not None else state.criterion
        return weight.mode == "cwm" and criterion is not None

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
