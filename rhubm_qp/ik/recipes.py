"""The named step methods as recipes: plain functions ``recipe(**options) -> StepMethod``.

=========  ==============================================  =================================
name       method                                          recipe
=========  ==============================================  =================================
ln         least norm, eq. 6.4                             :func:`ln` -> ``LN``
wln        weighted least norm, link weights, eq. 6.10     :func:`wln` -> ``WLN``
wln_cwm    WLN with combined weights, eq. 6.20             :func:`wln_cwm` -> ``WLNCWM``
qp         QP twin of LN                                   :func:`qp` -> ``QPMethod``
qp_wln     QP twin of WLN                                  :func:`qp_wln` -> ``QPMethod``
qp_cwm     QP twin of WLN_CWM                              :func:`qp_cwm` -> ``QPMethod``
=========  ==============================================  =================================

The QP twins are :func:`qp_method` with the joint weights of their closed form: tasks
``JointWeightTask(weights=...)``, ``HandPoseTask(hard=True)`` (and, on request, criterion and
joint-limit-potential tasks), limits ``JointPositionLimit()`` (and velocity bounds, criterion
floors); ``tasks=`` and ``limits=`` add yours. A closed form and its QP twin check their shared
options with one rule each (:func:`rhubm_qp.body.validation.nonnegative` for ``A``, ``B``, ``k``,
``damping``, ``joint_limit_potential``; :func:`~rhubm_qp.body.validation.positive` for ``dt`` and
``soft_hand_weight``), before any step. The QP modules (mink, qpsolvers) are imported only
when a QP recipe runs.

Options reach a recipe as Python values, or as text from ``"qp_cwm:solver=osqp;A=2"`` and the
CLI, converted to the types of the recipe's signature (:mod:`rhubm_qp.ik.registry`).
"""

from __future__ import annotations

import inspect
import math
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any, Literal

from rhubm_qp.body.validation import nonnegative, positive
from rhubm_qp.ik.closed_form import LN, WLN, WLNCWM
from rhubm_qp.ik.least_norm import VARIABLE_DAMPING, DampingSpec

if TYPE_CHECKING:
    from rhubm_qp.ik.qp import QPMethod

__all__ = ["SOFT_HAND_SCALE", "ln", "qp", "qp_cwm", "qp_method", "qp_wln", "wln", "wln_cwm"]

#: Position and orientation tolerances [m, rad] that scale the hand task's costs (the units of
#: the relaxed hand task of the soft fallback: 1 mm and 1 degree).
SOFT_HAND_SCALE = (1e-3, math.radians(1.0))

_NAMES = {"identity": "qp", "none": "qp", "link": "qp_wln", "cwm": "qp_cwm"}


def ln(damping: DampingSpec = VARIABLE_DAMPING) -> LN:
    """``ln``: least norm (eq. 6.4). ``damping``: None (exact), lambda >= 0, or a Damping."""
    return LN(damping=damping)


def wln(weights: Any = "link", damping: DampingSpec = VARIABLE_DAMPING) -> WLN:
    """``wln``: weighted least norm with the link weights (eq. 6.10) or fixed ``weights``."""
    return WLN(weights=weights, damping=damping)


def wln_cwm(
    A: float = 1.0,
    B: float = 1.0,
    k: float = 1.0,
    damping: DampingSpec = VARIABLE_DAMPING,
    numeric: bool = False,
) -> WLNCWM:
    """``wln_cwm``: WLN with the combined weights of eq. 6.20 (``A``, ``B``, ``k`` >= 0)."""
    return WLNCWM(A=A, B=B, k=k, damping=damping, numeric=numeric)


def qp_method(
    weights: Any = "identity",
    solver: str | None = "daqp",
    hard_limits: bool = True,
    hand: Literal["hard", "soft"] = "hard",
    A: float = 1.0,
    B: float = 1.0,
    k: float = 1.0,
    criteria: Sequence[Any] = (),
    project_criteria: bool = True,
    joint_limit_potential: float = 0.0,
    max_joint_velocity: float | None = None,
    dt: float = 1.0,
    floors: Sequence[Any] = (),
    damping: float = 0.0,
    fallback: bool = True,
    soft_hand_weight: float = 100.0,
    tasks: Sequence[Any] = (),
    limits: Sequence[Any] = (),
    name: str | None = None,
    restarts: bool = True,
) -> QPMethod:
    """A :class:`~rhubm_qp.ik.QPMethod` of the built-in terms (and yours).

    Args:
        weights: ``"identity"`` or ``"none"`` (``qp``: LN as a QP), ``"link"`` (``qp_wln``),
            ``"cwm"`` (``qp_cwm``: eq. 6.20) or fixed weights (10,); see
            :class:`~rhubm_qp.tasks.JointWeightTask`.
        solver: ``"daqp"``, ``"osqp"``, ``"proxqp"`` or ``"quadprog"``.
        hard_limits: Hard joint position limits (:class:`~rhubm_qp.limits.JointPositionLimit`).
        hand: ``"hard"`` (the hand task an equality) or ``"soft"`` (a cost, scaled as in the
            fallback).
        A, B, k: Factors of the combined weights (``"cwm"``), >= 0.
        criteria: Extra criterion terms: criteria (weight 1) or ``(criterion, weight)`` pairs,
            each a :class:`~rhubm_qp.tasks.CriterionTask`; names resolve through
            :func:`rhubm_qp.criteria.get_criterion`.
        project_criteria: Project the criterion gradients into the hand task's null space.
        joint_limit_potential: Weight >= 0 of :class:`~rhubm_qp.tasks.JointLimitPotentialTask`
            (0: none).
        max_joint_velocity: Joint speed bounds [rad/s] (number, (10,) or by joint name), or None.
        dt: Step duration [s] > 0 for the velocity bounds.
        floors: ``(criterion, bound)`` pairs kept above their bound
            (:class:`~rhubm_qp.limits.CriterionFloorLimit`).
        damping: Tikhonov term >= 0 on the diagonal of ``P``.
        fallback: Relax the hand task when the QP is infeasible (:mod:`rhubm_qp.ik.qp`).
        soft_hand_weight: Weight > 0 of the relaxed hand task relative to the mean joint weight.
        tasks: Your :class:`~rhubm_qp.tasks.Task` objects, added to the built-in ones.
        limits: Your :class:`~rhubm_qp.limits.Limit` objects, added to the built-in ones.
        name: The method's name (default: ``qp``, ``qp_wln`` or ``qp_cwm`` by ``weights``).
        restarts: A point trapped at the joint limits is solved again from other starts
            (:func:`rhubm_qp.ik.track`, *Restarts*; flagged ``"restarted"``).
    """
    from rhubm_qp.ik.qp import QPMethod
    from rhubm_qp.limits import CriterionFloorLimit, JointPositionLimit, JointVelocityLimit
    from rhubm_qp.tasks import (
        CriterionTask,
        HandPoseTask,
        JointLimitPotentialTask,
        JointWeightTask,
    )

    for label, value in (("A", A), ("B", B), ("k", k), ("damping", damping)):
        nonnegative(value, label)
    joint_limit_potential = nonnegative(joint_limit_potential, "joint_limit_potential")
    positive(dt, "dt")
    positive(soft_hand_weight, "soft_hand_weight")
    if max_joint_velocity is not None and not hasattr(max_joint_velocity, "__len__"):
        positive(max_joint_velocity, "max_joint_velocity")
    if isinstance(weights, str) and weights == "none":
        weights = "identity"  # the name the qp recipe's table uses
    weight = JointWeightTask(weights=weights, A=A, B=B, k=k)
    hand_task = HandPoseTask(
        position_cost=1.0 / SOFT_HAND_SCALE[0],
        orientation_cost=1.0 / SOFT_HAND_SCALE[1],
        hard=True,
    )
    terms: list[Any] = [weight]
    if joint_limit_potential > 0.0:
        terms.append(JointLimitPotentialTask(weight=joint_limit_potential))
    projection = hand_task if project_criteria else None
    for item in criteria:
        criterion, criterion_weight = item if isinstance(item, tuple) else (item, 1.0)
        terms.append(
            CriterionTask(
                criterion=criterion,
                weight=float(criterion_weight),
                null_space_of=projection,
                metric=weight,
            )
        )
    terms.extend(tasks)
    terms.append(hand_task)
    bounds: list[Any] = []
    if hard_limits:
        bounds.append(JointPositionLimit())
    if max_joint_velocity is not None:
        bounds.append(JointVelocityLimit(max_velocity=max_joint_velocity))
    bounds.extend(CriterionFloorLimit(criterion=c, bound=float(b)) for c, b in floors)
    bounds.extend(limits)
    if name is None:
        name = _NAMES.get(weights, "qp") if isinstance(weights, str) else "qp"
    return QPMethod(
        terms,
        bounds,
        solver,
        name=name,
        equalities=hand,
        dt=dt,
        damping=damping,
        fallback=fallback,
        soft_hand_weight=soft_hand_weight,
        restarts=restarts,
    )


def _twin(weights: str, name: str, factors: bool, doc: str) -> Callable[..., QPMethod]:
    """The recipe of a QP twin: :func:`qp_method` with ``weights`` fixed (and without ``A``,
    ``B``, ``k`` unless ``factors``), its signature the options it takes."""
    drop = {"weights", "name"} | (set() if factors else {"A", "B", "k"})

    def recipe(**options: Any) -> QPMethod:
        return qp_method(weights=weights, name=name, **options)

    signature = inspect.signature(qp_method)
    parameters = [
        p.replace(kind=inspect.Parameter.KEYWORD_ONLY)
        for n, p in signature.parameters.items()
        if n not in drop
    ]
    recipe.__signature__ = signature.replace(parameters=parameters)  # type: ignore[attr-defined]
    recipe.__annotations__ = {
        n: a for n, a in qp_method.__annotations__.items() if n not in drop or n == "return"
    }
    recipe.__name__ = recipe.__qualname__ = name
    recipe.__doc__ = doc
    return recipe


qp = _twin("identity", "qp", False, "``qp``: LN as a QP (:func:`qp_method`, unit weights).")
qp_wln = _twin(
    "link", "qp_wln", False, "``qp_wln``: WLN as a QP (:func:`qp_method`, link weights)."
)
qp_cwm = _twin(
    "cwm", "qp_cwm", True, "``qp_cwm``: WLN_CWM as a QP (:func:`qp_method`, eq. 6.20 weights)."
)

#: The built-in recipes by name (registered by :mod:`rhubm_qp.ik.registry`, with the methods of
#: the learned posture prior: :data:`rhubm_qp.ik.human.HUMAN`).
BUILTIN: dict[str, Callable[..., Any]] = {
    "ln": ln,
    "wln": wln,
    "wln_cwm": wln_cwm,
    "qp": qp,
    "qp_wln": qp_wln,
    "qp_cwm": qp_cwm,
}
