"""The base class of the QP limits: inequalities ``G dq <= h`` on the step.

A limit returns a :class:`mink.limits.Constraint` ``(G, h)``; when it has nothing to say that
is an explicit empty constraint (``G`` of shape (0, 10)), never None. Limits that are a box on
``dq`` (joint positions, joint velocities) also give it as :class:`Bounds`, which the QP fast
path passes to the solver as ``lb <= dq <= ub`` (DAQP treats those as simple bounds); their
``G, h`` form is the same box written as ``[I; -I] dq <= [ub; -lb]``.

Every limit is a :class:`mink.Limit`, so it works with :func:`mink.solve_ik`.
"""

from __future__ import annotations

import abc
from typing import TYPE_CHECKING, NamedTuple

import mink
import numpy as np
from mink.limits.limit import Constraint
from numpy.typing import NDArray

from rhubm_qp.tasks.task import Kinematics

if TYPE_CHECKING:
    from rhubm_qp.model import UpperBodyModel
    from rhubm_qp.steps import StepState

Array = NDArray[np.float64]

__all__ = ["Bounds", "Constraint", "Limit", "empty_constraint"]


class Bounds(NamedTuple):
    """Box ``lower <= dq <= upper`` on the step [rad], each (10,)."""

    lower: Array
    upper: Array


def empty_constraint(nv: int = 10) -> Constraint:
    """The explicit "no inequality": ``G`` (0, nv), ``h`` (0,)."""
    return Constraint(G=np.zeros((0, nv)), h=np.zeros(0))


class Limit(mink.Limit):
    """A limit of the 10-joint model.

    Subclasses implement :meth:`inequalities`; box limits also :meth:`bounds`.

    Args:
        model: The model the limit is built for.
    """

    def __init__(self, model: UpperBodyModel) -> None:
        self.model = model
        self.step_state: StepState | None = None

    @abc.abstractmethod
    def inequalities(self, kinematics: Kinematics, dt: float) -> Constraint:
        """``G dq <= h`` at ``kinematics`` for a step of duration ``dt`` [s]."""

    def bounds(self, kinematics: Kinematics, dt: float) -> Bounds | None:
        """The limit as a box on ``dq``, or None if it is not one."""
        return None

    def set_step_state(self, state: StepState | None) -> None:
        """The step's state (context of a criterion), or None."""
        self.step_state = state

    def compute_qp_inequalities(self, configuration: mink.Configuration, dt: float) -> Constraint:
        return self.inequalities(Kinematics.from_configuration(configuration), dt)

    def __repr__(self) -> str:
        return f"{type(self).__name__}()"


def box_constraint(bounds: Bounds) -> Constraint:
    """``[I; -I] dq <= [upper; -lower]``."""
    eye = np.eye(bounds.lower.shape[0])
    return Constraint(G=np.vstack([eye, -eye]), h=np.concatenate([bounds.upper, -bounds.lower]))
