"""The methods of the learned posture prior: ``qp_human``, its closed-form twin ``wln_human``,
and the ``lookup`` reference.

=============  ===========================================================================
name           method
=============  ===========================================================================
qp_human       QP: the hand task hard; in its null space the posture-prior task (the
               prior's posture for the point's target hand pose, blended per point,
               per-joint weights, carrying the start posture's residual from the prior:
               :class:`~rhubm_qp.tasks.FramePrior`) and the elbow-prior task; anatomical
               joint limits (:func:`~rhubm_qp.body.anatomical_ranges.anatomical_ranges`)
               with the linear limit on the shoulder's axial rotation ``q4 + q6``; joint
               speed limits on each point's total change. Fallback (hand target out of
               reach within the limits): the hand task relaxed to a stiff cost *inside the
               same limits*, so the fallback never moves a joint faster than its limit
               either.
wln_human      the same costs in closed form (:class:`~rhubm_qp.ik.null_space.NullSpaceMethod`,
               damped like WLN), no inequality: equal to ``qp_human`` wherever no limit
               binds, so the two side by side show what the limits do
lookup         no IK: the mean posture of the 5 most alike measured frames of the same task
               (:class:`~rhubm_qp.ik.lookup_method.LookupMethod`)
=============  ===========================================================================

All three read one prior file (:mod:`rhubm_qp.prior`; ``prior=PATH``, default the shipped
:data:`~rhubm_qp.prior.shipped.SHIPPED_PRIOR`): the prior, its IK gains, its velocity limits
and its lookup table. An option given here (``alpha``, ``weights``, ``elbow_cost``,
``max_velocity``) overrides the file's. Each method carries ``training_participants`` (the
prior's), which the evaluation uses to mark results on those people as training data; a
personal prior (:mod:`rhubm_qp.prior.personal`) gives ``qp_human`` and ``wln_human`` the shared
prior's people there and the person's adapted-on trials in ``personal_trials`` (participant,
side, task), so that only those tasks of that person count as training data.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

from rhubm_qp.body.validation import positive
from rhubm_qp.exceptions import MethodError
from rhubm_qp.ik.least_norm import VARIABLE_DAMPING, DampingSpec
from rhubm_qp.ik.recipes import SOFT_HAND_SCALE

if TYPE_CHECKING:
    from rhubm_qp.ik.lookup_method import LookupMethod
    from rhubm_qp.ik.null_space import NullSpaceMethod
    from rhubm_qp.ik.qp import QPMethod
    from rhubm_qp.prior import PosturePrior

__all__ = ["HUMAN", "load_method_prior", "lookup", "qp_human", "wln_human"]


def load_method_prior(prior: Any = None) -> PosturePrior:
    """The prior of a method: a :class:`~rhubm_qp.prior.PosturePrior`, a file (read once per
    process), or None (the shipped one)."""
    if prior is not None and hasattr(prior, "for_model"):
        return prior
    from rhubm_qp.prior.shipped import cached_prior

    return cached_prior(None if prior is None else str(prior))


def _weights(value: Any) -> Any:
    """Weights from Python (10 numbers) or text (``60/60/60/1/1/1/4/0.01/5/5``)."""
    if isinstance(value, str):
        try:
            return [float(v) for v in value.replace(",", "/").split("/") if v.strip()]
        except ValueError:
            raise MethodError(
                f"weights: expected 10 numbers separated by '/', got {value!r}", option="weights"
            ) from None
    return value


def _gains(
    prior: PosturePrior,
    alpha: float | None,
    elbow_cost: float | None,
    weights: Any,
    start_offset: float | None = None,
) -> tuple[float, Any, float, float]:
    from rhubm_qp.prior.gains import IKGains

    gains = IKGains.from_dict(prior.ik)
    return (
        gains.alpha if alpha is None else float(alpha),
        gains.weights if weights is None else _weights(weights),
        gains.elbow_cost if elbow_cost is None else float(elbow_cost),
        gains.start_offset if start_offset is None else float(start_offset),
    )


def _prior_tasks(
    prior: PosturePrior, alpha: float, weights: Any, elbow_cost: float, start_offset: float
) -> list[Any]:
    from rhubm_qp.tasks import ElbowPriorTask, FramePrior, PosturePriorTask

    shared = FramePrior(prior, start_offset=start_offset)
    tasks: list[Any] = [PosturePriorTask(prior=shared, alpha=alpha, weights=weights)]
    if elbow_cost > 0.0:
        tasks.append(ElbowPriorTask(prior=shared, cost=elbow_cost, alpha=alpha))
    return tasks


def qp_human(
    prior: str | None = None,
    alpha: float | None = None,
    weights: Any = None,
    elbow_cost: float | None = None,
    start_offset: float | None = None,
    max_velocity: Any = None,
    velocity_scale: float = 1.0,
    velocity: bool = True,
    anatomical: bool = True,
    frame_rate: float = 100.0,
    solver: str | None = "daqp",
    soft_hand_weight: float = 100.0,
    fallback: bool = True,
) -> QPMethod:
    """``qp_human``: the learned prior in the hand task's null space, anatomical and velocity
    limits (module docstring).

    Args:
        prior: The prior file (None: the shipped one); from Python also a PosturePrior.
        alpha: Blend per point in (0, 1] (None: the file's).
        weights: Posture weights (10,) >= 0 [1/rad^2], or text ``a/b/.../j`` (None: the file's).
        elbow_cost: Elbow-position cost >= 0 [1/m^2] (0: no elbow term; None: the file's).
        start_offset: Share in [0, 1] of the start posture's residual from the prior carried
            along the trajectory (:class:`~rhubm_qp.tasks.FramePrior`; None: the file's).
        max_velocity: Joint speed limits [rad/s] (number, (10,), by joint name; None: the
            file's, :mod:`rhubm_qp.body.joint_speeds`).
        velocity_scale: Factor > 0 on the speed limits.
        velocity: Apply the speed limits.
        anatomical: The anatomical limits and the axial-rotation limit (False: the model's
            ranges, Table 3.8 by default).
        frame_rate: Points per second [Hz] when the tracker has no times.
        solver: The QP solver.
        soft_hand_weight: Weight > 0 of the relaxed hand task in the fallback.
        fallback: Relax the hand task when the QP is infeasible.
    """
    from rhubm_qp.body.anatomical_ranges import anatomical_ranges
    from rhubm_qp.ik.qp import QPMethod
    from rhubm_qp.limits import FrameVelocityLimit, JointPositionLimit, axial_rotation_limit
    from rhubm_qp.prior.gains import IKGains
    from rhubm_qp.tasks import HandPoseTask

    positive(velocity_scale, "velocity_scale")
    loaded = load_method_prior(prior)
    a, w, c_e, k = _gains(loaded, alpha, elbow_cost, weights, start_offset)
    tasks = _prior_tasks(loaded, a, w, c_e, k)
    tasks.append(
        HandPoseTask(
            position_cost=1.0 / SOFT_HAND_SCALE[0],
            orientation_cost=1.0 / SOFT_HAND_SCALE[1],
            hard=True,
        )
    )
    limits: list[Any] = []
    if anatomical:
        # the axial rows only within 0.5 rad of a bound: with the velocity limits one point
        # changes q4 + q6 by at most (470 + 370) deg/s x 0.01 s = 0.15 rad
        axial = axial_rotation_limit(activation=0.5 if velocity else None)
        limits += [JointPositionLimit(ranges=anatomical_ranges()), axial]
    else:
        limits.append(JointPositionLimit())
    if velocity:
        if max_velocity is None:
            speeds = np.deg2rad(IKGains.from_dict(loaded.ik).velocity_limits_deg_s)
        else:
            speeds = max_velocity
        limit = FrameVelocityLimit(max_velocity=speeds, frame_rate=frame_rate)
        limit.max_velocity = limit.max_velocity * float(velocity_scale)
        limits.append(limit)
    method = QPMethod(
        tasks,
        limits,
        solver,
        name="qp_human",
        soft_hand_weight=soft_hand_weight,
        fallback=fallback,
        step_every_frame=True,
    )
    _mark_learned(method, loaded)
    return method


def _mark_learned(method: Any, prior: Any) -> None:
    """``training_participants`` (the shared prior's people) and ``personal_trials`` (the
    ``(participant, side, task)`` a personal prior was adapted on, :mod:`rhubm_qp.prior.
    personal`) of a method reading ``prior``: what the evaluation marks as training data."""
    from rhubm_qp.prior.personal import learned_trials

    shared, personal = learned_trials(prior)
    method.training_participants = shared
    method.personal_trials = personal


def wln_human(
    prior: str | None = None,
    alpha: float | None = None,
    weights: Any = None,
    elbow_cost: float | None = None,
    damping: DampingSpec = VARIABLE_DAMPING,
    start_offset: float | None = None,
) -> NullSpaceMethod:
    """``wln_human``: ``qp_human``'s costs in closed form, no inequality limits (module
    docstring). Options as :func:`qp_human`; ``damping`` as WLN's."""
    from rhubm_qp.body.anatomical_ranges import anatomical_ranges
    from rhubm_qp.ik.null_space import NullSpaceMethod

    loaded = load_method_prior(prior)
    a, w, c_e, k = _gains(loaded, alpha, elbow_cost, weights, start_offset)
    method = NullSpaceMethod(_prior_tasks(loaded, a, w, c_e, k), name="wln_human", damping=damping)
    _mark_learned(method, loaded)
    # not held (no inequality in a closed form): the ranges its results are checked against,
    # those of its QP twin
    method.joint_ranges = anatomical_ranges()  # type: ignore[attr-defined]
    return method


def lookup(prior: str | None = None, k: int = 5) -> LookupMethod:
    """``lookup``: the k-nearest-neighbour table of the prior file, no IK (module docstring).

    Raises:
        MethodError: The prior file holds no lookup table.
    """
    from rhubm_qp.ik.lookup_method import LookupMethod

    loaded = load_method_prior(prior)
    if loaded.lookup is None:
        raise MethodError(
            "the prior file holds no lookup table (fit it with rhubm-qp fit, without --no-lookup)",
            option="prior",
        )
    return LookupMethod(loaded.lookup, k, training_participants=tuple(loaded.lookup.participants))


#: The recipes of this module by name (registered by :mod:`rhubm_qp.ik.registry`).
HUMAN: dict[str, Callable[..., Any]] = {
    "qp_human": qp_human,
    "wln_human": wln_human,
    "lookup": lookup,
}
