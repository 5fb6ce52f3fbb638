"""Hard joint position limits."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from rhubm_qp.exceptions import TaskDefinitionError
from rhubm_qp.limits.limit import Bounds, Constraint, Limit, box_constraint
from rhubm_qp.tasks.task import Kinematics

if TYPE_CHECKING:
    from rhubm_qp.model import UpperBodyModel


class JointPositionLimit(Limit):
    r"""Keep every joint inside its range after the step: ``qmin <= q + dq <= qmax``.

    As a box on the step (the exact form of mink's :class:`mink.ConfigurationLimit` for hinge
    joints, with its ``gain``)::

        min(0, gain (qmin + margin - q)) <= dq <= max(0, gain (qmax - margin - q))

    Inside the range that is ``qmin - q <= dq <= qmax - q`` (gain 1: ``q + dq`` stays inside,
    exactly, since joint positions are linear in ``dq``). **A joint already outside** its range
    (a start pose outside the limits) gets the bound 0 on the outer side: it may stay where it is
    or move back toward the range, never further out, and the box always contains ``dq = 0``,
    so the limit alone can never make the QP infeasible.

    Args:
        model: The model (its ``lower``, ``upper`` [rad]).
        gain: Fraction of the distance to a limit one step may cover, in (0, 1].
        margin: Distance [rad] >= 0 kept from each limit.
    """

    def __init__(self, model: UpperBodyModel, gain: float = 1.0, margin: float = 0.0) -> None:
        super().__init__(model)
        if not 0.0 < gain <= 1.0:
            raise TaskDefinitionError(f"JointPositionLimit gain: expected in (0, 1], got {gain!r}")
        lower, upper = model.lower + margin, model.upper - margin
        if not (margin >= 0.0 and np.all(lower < upper)):
            raise TaskDefinitionError(
                f"JointPositionLimit margin: expected >= 0 and below half of every range, "
                f"got {margin!r}"
            )
        self.gain = float(gain)
        self.margin = float(margin)
        self.lower = lower
        self.upper = upper

    def bounds(self, kinematics: Kinematics, dt: float) -> Bounds:
        q = kinematics.q
        return Bounds(
            np.minimum(0.0, self.gain * (self.lower - q)),
            np.maximum(0.0, self.gain * (self.upper - q)),
        )

    def inequalities(self, kinematics: Kinematics, dt: float) -> Constraint:
        return box_constraint(self.bounds(kinematics, dt))

    def __repr__(self) -> str:
        return f"JointPositionLimit(gain={self.gain}, margin={self.margin})"
