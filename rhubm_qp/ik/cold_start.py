"""A track with nothing of the arm measured: the prior's start posture, and a hand path
without orientation.

Used by :func:`rhubm_qp.predict` and by the evaluation's cold protocols
(:mod:`rhubm_qp.evaluate.protocols`), so that both start and track the same way.

* **The start posture** (:func:`prior_start`): the prior's posture for the first hand pose,
  ``prior.predict(model, targets[:1])``, moved onto that pose by the method itself without
  its per-frame speed limits (:func:`without_frame_velocity`: a predicted posture is not a
  measured one, and may be further from the pose than one frame's change allows), at most
  :data:`START_ITERATIONS` steps.
* **Position-only tracking** (:func:`position_only_method`): the QP methods hold only the palm
  centre (:class:`~rhubm_qp.tasks.HandPositionTask`: the three position rows of
  :class:`~rhubm_qp.tasks.HandPoseTask`, hard or soft as the method had it), and the tracker
  ignores the orientation error for convergence and does not command it (the method's
  ``tracks_orientation = False``, read by :func:`rhubm_qp.ik.track`): the method's other terms
  (in ``qp_human`` the posture prior) set the hand's rotation. A method with no such task (the
  closed forms) is returned unchanged: it tracks the estimated orientation as its target
  (:func:`rhubm_qp.prior.orientation.lookup_orientation`, or :func:`estimate_orientation`).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from rhubm_qp.tasks.hand_pose_task import HandPoseTask, HandPositionTask

Array = NDArray[np.float64]

#: Most steps that move the prior's start posture onto the first hand pose.
START_ITERATIONS = 200
#: Rounds of the orientation fixed point of :func:`estimate_orientation`.
ORIENTATION_ITERATIONS = 6


def _rebuilt(stepper: Any, tasks: Any, limits: Any) -> Any:
    from rhubm_qp.ik.qp import QPMethod

    out = QPMethod(
        tasks,
        limits,
        stepper.solver,
        name=stepper.name,
        equalities=stepper.equalities,
        dt=stepper.dt,
        damping=stepper.damping,
        fallback=stepper.fallback,
        soft_hand_weight=stepper.soft_hand_weight,
        step_every_frame=stepper.step_every_frame,
    )
    for name in ("training_participants", "tracks_orientation"):
        if hasattr(stepper, name):
            setattr(out, name, getattr(stepper, name))
    return out


def without_frame_velocity(stepper: Any) -> Any:
    """A QP method without its per-frame speed limits (:class:`~rhubm_qp.limits.
    FrameVelocityLimit`), for moving a start posture onto the first hand pose: a posture
    that is not a measured one may be further from it than one frame's change allows. Any
    other method unchanged."""
    from rhubm_qp.ik.qp import QPMethod
    from rhubm_qp.limits import FrameVelocityLimit

    if not isinstance(stepper, QPMethod):
        return stepper
    limits = [b for b in stepper.limits if not isinstance(b, FrameVelocityLimit)]
    if len(limits) == len(stepper.limits):
        return stepper
    return _rebuilt(stepper, stepper.tasks, limits)


def position_only_method(stepper: Any) -> Any:
    """A QP method with its :class:`~rhubm_qp.tasks.HandPoseTask` replaced by a
    :class:`HandPositionTask` and ``tracks_orientation = False``; any other method unchanged
    (module docstring)."""
    from rhubm_qp.ik.qp import QPMethod

    if not isinstance(stepper, QPMethod):
        return stepper
    if not any(type(t) is HandPoseTask for t in stepper.tasks):
        return stepper
    tasks = [
        HandPositionTask(position_cost=t.cost[:3], gain=t.gain, hard=t.hard)
        if type(t) is HandPoseTask
        else t
        for t in stepper.tasks
    ]
    out = _rebuilt(stepper, tasks, stepper.limits)
    out.tracks_orientation = False
    return out


def estimate_orientation(prior: Any, model: Any, position: Array) -> Array:
    """Hand rotations (N, 3, 3) for palm positions (N, 3): the fixed point of the prior's own
    posture, :data:`ORIENTATION_ITERATIONS` rounds of ``R <- R(q*(p, R))`` from the anatomical
    orientation (the fallback for a prior without a lookup table; on the shipped people it is
    about 45 deg off, median, :mod:`rhubm_qp.prior.orientation`)."""
    n = position.shape[0]
    poses = np.zeros((n, 4, 4))
    poses[:, :3, 3] = position
    poses[:, 3, 3] = 1.0
    poses[:, :3, :3] = np.eye(3)
    for _ in range(ORIENTATION_ITERATIONS):
        q_star = prior.predict(model, poses).q
        poses[:, :3, :3] = model.hand_pose(q_star)[:, :3, :3]
    return poses[:, :3, :3].copy()


def prior_start(
    model: Any,
    targets: Array,
    stepper: Any,
    prior: Any,
    *,
    tol_mm: float = 1.0,
    tol_deg: float = 1.0,
    task: str | None = None,
) -> Array:
    """The start posture [rad] (10,) for hand poses ``targets`` (N, 4, 4): the prior's posture
    for the first pose, moved onto it by ``stepper`` without its per-frame speed limits
    (module docstring). The move stops after :data:`START_ITERATIONS` steps; the track that
    follows converges from there or flags the frames it cannot reach."""
    from rhubm_qp.ik.tracking import track

    q0 = np.asarray(prior.predict(model, targets[:1]).q[0], float)
    first = track(
        model,
        targets[:1],
        q0,
        method=without_frame_velocity(stepper),
        tol_mm=tol_mm,
        tol_deg=tol_deg,
        max_iter=START_ITERATIONS,
        task=task,
    )
    return np.asarray(first.q[0], float)


__all__ = [
    "ORIENTATION_ITERATIONS",
    "START_ITERATIONS",
    "estimate_orientation",
    "position_only_method",
    "prior_start",
    "without_frame_velocity",
]
