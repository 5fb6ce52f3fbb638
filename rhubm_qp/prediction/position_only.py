"""Position-only tracking: the hand task without its orientation rows.

For a hand path without orientation (a hand marker but no hand cluster) the QP methods hold
only the palm centre (:class:`HandPositionTask`: the three position rows of
:class:`~rhubm_qp.tasks.HandPoseTask`, hard or soft as the method had it), and the tracker
ignores the orientation error for convergence and does not command it (the method's
``tracks_orientation = False``, read by :func:`rhubm_qp.ik.track`): the method's other terms
(in ``qp_human`` the posture prior, whose wrist and forearm angles follow the prior's
orientation estimate, :func:`rhubm_qp.prediction.run.estimate_orientation`) set the hand's
rotation. A method with no such task (the closed forms) is returned unchanged: it tracks the
estimated orientation as its target.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from rhubm_qp.tasks import HandPoseTask

Array = NDArray[np.float64]


class HandPositionTask(HandPoseTask):
    """The hand task's three position rows only (position-only prediction): the palm centre
    held (or pulled) to its target, the orientation left to the other terms."""

    k: int = 3

    def __init__(self, position_cost: Any = 1.0, gain: float = 1.0, *, hard: bool = False):
        super().__init__(position_cost=position_cost, orientation_cost=1.0, gain=gain, hard=hard)
        self.cost = self.cost[:3].copy()

    def error_and_jacobian(self, kinematics: Any, state: Any = None) -> tuple[Array, Array]:
        return -self.error6(kinematics, state)[:3], kinematics.jacobian[:3]

    def equality(self, kinematics: Any, state: Any = None) -> tuple[Array, Array]:
        return kinematics.jacobian[:3], self.gain * self.error6(kinematics, state)[:3]


def _rebuilt(stepper: Any, tasks: Any, limits: Any) -> Any:
    from rhubm_qp.ik import QPMethod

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
    from rhubm_qp.ik import QPMethod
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
    from rhubm_qp.ik import QPMethod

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


__all__ = ["HandPositionTask", "position_only_method", "without_frame_velocity"]
