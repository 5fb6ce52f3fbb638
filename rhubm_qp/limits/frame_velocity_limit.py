"""Joint velocity limits on a trajectory point's total change (all its iterations together)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np

from rhubm_qp.body.joint_speeds import human_speed_limits
from rhubm_qp.body.joints import JOINT_NAMES, NUM_JOINTS
from rhubm_qp.exceptions import TaskDefinitionError
from rhubm_qp.limits.limit import Array, Bounds, Constraint, Limit, box_constraint

if TYPE_CHECKING:
    from rhubm_qp.body.kinematics import PostureKinematics
    from rhubm_qp.body.model import UpperBodyModel
    from rhubm_qp.criteria.step_state import StepState

#: The frame rate [Hz] assumed when the tracker has no times (the UE ADL data: 100 Hz).
DEFAULT_FRAME_RATE_HZ = 100.0


def speed_vector(max_velocity: Any, owner: str) -> Array:
    """Speeds [rad/s] (10,) > 0 from a number, 10 numbers or a mapping by joint name (the
    joints it does not name unbounded).

    Raises:
        TaskDefinitionError: Anything else, an unknown joint, a speed <= 0 or NaN.
    """
    if isinstance(max_velocity, Mapping):
        unknown = sorted(set(max_velocity) - set(JOINT_NAMES))
        if unknown:
            raise TaskDefinitionError(
                f"{owner}: unknown joints {unknown}; valid names are {list(JOINT_NAMES)}"
            )
        speed = np.array([float(max_velocity.get(name, np.inf)) for name in JOINT_NAMES])
    else:
        try:
            speed = np.broadcast_to(np.asarray(max_velocity, dtype=float), (NUM_JOINTS,)).copy()
        except (TypeError, ValueError):
            raise TaskDefinitionError(
                f"{owner}: expected a speed, 10 speeds or a mapping by joint name [rad/s], got "
                f"{max_velocity!r}"
            ) from None
    if np.any(np.isnan(speed)) or np.any(speed <= 0.0):
        raise TaskDefinitionError(f"{owner}: speeds must be > 0 rad/s, got {speed}")
    return speed


class FrameVelocityLimit(Limit):
    r"""No joint faster than its limit over a trajectory point: ``|q + dq - q_frame| <= v dt``.

    The tracker takes several steps per point (until the hand is within tolerance); a bound on
    each step (:class:`~rhubm_qp.limits.JointVelocityLimit`) would let their sum exceed the
    speed. This limit bounds the point's *total* change from the posture it started from
    (``state.frame_start``, the previous point's result), over the time from the previous
    point (``state.frame_dt``; else ``1 / frame_rate``)::

        min(0, q_frame - v dt - q) <= dq <= max(0, q_frame + v dt - q)

    (the box always holds ``dq = 0``, so the limit alone never makes the QP infeasible). So
    the returned postures satisfy ``|q_k - q_{k-1}| <= v dt`` joint by joint, whatever the QP
    does, including its soft fallback (the same limits hold there). Outside a tracker (no frame in
    the state) it bounds each step by ``v / frame_rate``.

    Args:
        model: The model, for :func:`mink.solve_ik` only (see :class:`~rhubm_qp.limits.Limit`).
        max_velocity: Maximum joint speeds [rad/s] > 0: a number, (10,), a mapping by joint
            name, or None: the human limits of :mod:`rhubm_qp.body.joint_speeds`.
        frame_rate: Points per second [Hz] > 0 when the tracker has no times.
    """

    def __init__(
        self,
        model: UpperBodyModel | None = None,
        max_velocity: Any = None,
        frame_rate: float = DEFAULT_FRAME_RATE_HZ,
    ) -> None:
        super().__init__(model)
        if max_velocity is None:
            max_velocity = human_speed_limits()
        self.max_velocity = speed_vector(max_velocity, "FrameVelocityLimit")
        if not (isinstance(frame_rate, int | float) and np.isfinite(frame_rate) and frame_rate > 0):
            raise TaskDefinitionError(
                f"FrameVelocityLimit frame_rate: expected a number > 0 [Hz], got {frame_rate!r}"
            )
        self.frame_rate = float(frame_rate)

    def frame_bound(self, state: StepState | None) -> Array:
        """``v dt`` [rad] (10,): the largest change of each joint over the point."""
        dt = None if state is None else state.frame_dt
        return self.max_velocity * (1.0 / self.frame_rate if dt is None else float(dt))

    def bounds(
        self, kinematics: PostureKinematics, dt: float, state: StepState | None = None
    ) -> Bounds:
        step = self.frame_bound(state)
        start = None if state is None else state.frame_start
        if start is None:
            return Bounds(-step, step)
        offset = start - kinematics.q
        return Bounds(np.minimum(offset - step, 0.0), np.maximum(offset + step, 0.0))

    def inequalities(
        self, kinematics: PostureKinematics, dt: float, state: StepState | None = None
    ) -> Constraint:
        return box_constraint(self.bounds(kinematics, dt, state))

    def __repr__(self) -> str:
        deg = np.round(np.rad2deg(self.max_velocity), 1).tolist()
        return f"FrameVelocityLimit(max_velocity_deg_s={deg}, frame_rate={self.frame_rate})"


__all__ = ["DEFAULT_FRAME_RATE_HZ", "FrameVelocityLimit", "speed_vector"]
