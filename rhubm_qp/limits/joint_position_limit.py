"""Hard joint position limits."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from rhubm_qp.body.validation import nonnegative
from rhubm_qp.exceptions import TaskDefinitionError
from rhubm_qp.limits.limit import Array, Bounds, Constraint, Limit, box_constraint

if TYPE_CHECKING:
    from rhubm_qp.body.joint_ranges import JointRanges
    from rhubm_qp.body.kinematics import PostureKinematics
    from rhubm_qp.body.model import UpperBodyModel
    from rhubm_qp.criteria.step_state import StepState


class JointPositionLimit(Limit):
    r"""Keep every joint inside its range after the step: ``qmin <= q + dq <= qmax``.

    As a box on the step (the exact form of mink's :class:`mink.ConfigurationLimit` for hinge
    joints, with its ``gain``)::

        min(0, gain (qmin + margin - q)) <= dq <= max(0, gain (qmax - margin - q))

    Inside the range that is ``qmin - q <= dq <= qmax - q`` (gain 1: ``q + dq`` stays inside,
    exactly, since joint positions are linear in ``dq``). **A joint already outside** its range
    (a start pose outside the limits) gets the bound 0 on the outer side: it may stay where it is
    or move back toward the range, never further out, and the box always contains ``dq = 0``,
    so the limit alone can never make the QP infeasible. The ranges are those of the step's
    model (``kinematics.model``), or the limit's own (``ranges=``, e.g.
    :func:`rhubm_qp.body.anatomical_ranges.anatomical_ranges` for ``qp_human``).

    Args:
        model: The model, for :func:`mink.solve_ik` only (see :class:`~rhubm_qp.limits.Limit`).
        gain: Fraction of the distance to a limit one step may cover, in (0, 1].
        margin: Distance [rad] >= 0 kept from each limit (below half of every range).
        ranges: The limit's own joint ranges (a :class:`~rhubm_qp.body.joint_ranges.JointRanges`),
            or None: the model's.
    """

    keeps_joint_ranges = True

    def __init__(
        self,
        model: UpperBodyModel | None = None,
        gain: float = 1.0,
        margin: float = 0.0,
        ranges: JointRanges | None = None,
    ) -> None:
        super().__init__(model)
        if not 0.0 < gain <= 1.0:
            raise TaskDefinitionError(f"JointPositionLimit gain: expected in (0, 1], got {gain!r}")
        if ranges is not None and not hasattr(ranges, "lower"):
            raise TaskDefinitionError(
                f"JointPositionLimit ranges: expected a JointRanges or None, got {ranges!r}"
            )
        self.gain = float(gain)
        self.margin = nonnegative(margin, "JointPositionLimit margin", TaskDefinitionError)
        self.ranges = ranges
        self._ranges: JointRanges | None = None
        self._box = (np.zeros(10), np.zeros(10))
        if model is not None or ranges is not None:
            self.limits(model)  # check the margin against the ranges now

    def limits(self, model: UpperBodyModel | None) -> tuple[Array, Array]:
        """``(qmin + margin, qmax - margin)`` [rad] of the limit's ranges, else ``model``'s
        (cached per ranges).

        Raises:
            TaskDefinitionError: The margin is not below half of every range.
        """
        ranges = self.ranges if self.ranges is not None else model.ranges  # type: ignore[union-attr]
        if ranges is not self._ranges:
            lower, upper = ranges.lower + self.margin, ranges.upper - self.margin
            if not np.all(lower < upper):
                raise TaskDefinitionError(
                    f"JointPositionLimit margin: expected below half of every range, got "
                    f"{self.margin!r}"
                )
            self._box, self._ranges = (lower, upper), ranges
        return self._box

    def bounds(
        self, kinematics: PostureKinematics, dt: float, state: StepState | None = None
    ) -> Bounds:
        q = kinematics.q
        ranges = self.ranges if self.ranges is not None else kinematics.model.ranges
        lower, upper = self._box if ranges is self._ranges else self.limits(kinematics.model)
        return Bounds(
            np.minimum(0.0, self.gain * (lower - q)),
            np.maximum(0.0, self.gain * (upper - q)),
        )

    def inequalities(
        self, kinematics: PostureKinematics, dt: float, state: StepState | None = None
    ) -> Constraint:
        return box_constraint(self.bounds(kinematics, dt, state))

    def constraint_values(
        self, kinematics: PostureKinematics, state: StepState | None = None
    ) -> Array:
        """``[q; -q]``: the rows ``[I; -I]`` are their derivatives."""
        q = kinematics.q
        return np.concatenate([q, -q])

    def __repr__(self) -> str:
        own = "" if self.ranges is None else f", ranges={self.ranges.source!r}"
        return f"JointPositionLimit(gain={self.gain}, margin={self.margin}{own})"
