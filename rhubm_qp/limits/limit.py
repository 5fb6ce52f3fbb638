"""The base class of the QP limits: inequalities ``G dq <= h`` on the step.

A limit returns a :class:`mink.Constraint` ``(G, h)``; when it has nothing to say that is an
explicit empty constraint (``G`` of shape (0, 10)), never None. Limits that are a box on ``dq``
(joint positions, joint velocities) also give it as :class:`Bounds`, which the QP fast path
passes to the solver as ``lb <= dq <= ub`` (DAQP treats those as simple bounds); their ``G, h``
form is the same box written as ``[I; -I] dq <= [ub; -lb]``.

Like a task (:mod:`rhubm_qp.tasks`), a limit reads the posture from the one per-posture
kinematics record (:class:`~rhubm_qp.body.kinematics.PostureKinematics`, with ``kinematics.model``)
and the step's :class:`~rhubm_qp.ik.StepState` as an argument, needs no model to be built, and
is a :class:`mink.Limit` (for :func:`mink.solve_ik` it needs ``model=``). mink: public API only
(``mink.Limit``, ``mink.Constraint``, ``mink.Configuration``).
"""

from __future__ import annotations

import abc
from typing import TYPE_CHECKING, Any, NamedTuple

import mink
import numpy as np
from numpy.typing import NDArray

from rhubm_qp.body.kinematics.posture import configuration_kinematics
from rhubm_qp.exceptions import TaskDefinitionError

if TYPE_CHECKING:
    from rhubm_qp.body.kinematics import PostureKinematics
    from rhubm_qp.body.model import UpperBodyModel
    from rhubm_qp.criteria.step_state import StepState

Array = NDArray[np.float64]
Constraint = mink.Constraint

__all__ = ["Bounds", "Constraint", "Limit", "box_constraint", "empty_constraint"]


class Bounds(NamedTuple):
    """Box ``lower <= dq <= upper`` on the step [rad], each (10,)."""

    lower: Array
    upper: Array


def empty_constraint(nv: int = 10) -> Constraint:
    """The explicit "no inequality": ``G`` (0, nv), ``h`` (0,)."""
    return Constraint(G=np.zeros((0, nv)), h=np.zeros(0))


class Limit(mink.Limit):
    """A limit of the 10-joint model.

    Subclasses implement :meth:`inequalities`; box limits also :meth:`bounds`. A limit whose
    rows are the linearisation of functions of ``q`` (``g(q + dq) <= bound`` to first order,
    ``G = dg/dq``) may also give those functions (:meth:`constraint_values`), which the tests
    check against ``G`` by finite differences.

    Args:
        model: The model, needed only for :func:`mink.solve_ik` (the QP methods read
            ``kinematics.model``); None by default.

    Class attributes a subclass may set:
        keeps_joint_ranges: True if the limit keeps ``q + dq`` inside the model's joint ranges
            (a method with such a limit has ``hard_limits``: the tracker starts it from ``q0``
            clipped into the ranges).
        uses_criterion: True if the limit reads ``state.criterion`` or ``state.context``.
    """

    keeps_joint_ranges: bool = False
    uses_criterion: bool = False

    def __init__(self, model: UpperBodyModel | None = None) -> None:
        if model is not None and not hasattr(model, "geometry"):
            raise TaskDefinitionError(
                f"{type(self).__name__}: the first argument is the (optional) model, got "
                f"{model!r}; pass the other arguments by keyword"
            )
        self.model = model
        self._mink_kinematics: PostureKinematics | None = None

    @abc.abstractmethod
    def inequalities(
        self, kinematics: PostureKinematics, dt: float, state: StepState | None = None
    ) -> Constraint:
        """``G dq <= h`` at ``kinematics`` for a step of duration ``dt`` [s]."""

    def bounds(
        self, kinematics: PostureKinematics, dt: float, state: StepState | None = None
    ) -> Bounds | None:
        """The limit as a box on ``dq``, or None if it is not one."""
        return None

    def constraint_values(
        self, kinematics: PostureKinematics, state: StepState | None = None
    ) -> Array | None:
        """``g(q)`` (m,) whose derivative is the rows ``G`` of :meth:`inequalities` (the
        limit holds ``g(q) + G dq <= bound``), or None if the rows are not derivatives of a
        function of ``q`` (a bound on the step itself, e.g. a velocity limit)."""
        return None

    def with_state(self, state: StepState | None) -> mink.Limit:
        """This limit for :func:`mink.solve_ik` at one step: a view handing ``state`` to
        :meth:`inequalities` (mink passes only the configuration and ``dt``)."""
        return _WithState(self, state)

    def _kinematics_of(self, configuration: mink.Configuration) -> PostureKinematics:
        kinematics = configuration_kinematics(self, self._mink_kinematics, configuration)
        self._mink_kinematics = kinematics
        return kinematics

    def compute_qp_inequalities(self, configuration: mink.Configuration, dt: float) -> Constraint:
        return self.inequalities(self._kinematics_of(configuration), dt)

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        state["_mink_kinematics"] = None  # rebuilt on use
        return state

    def __repr__(self) -> str:
        return f"{type(self).__name__}()"


class _WithState(mink.Limit):
    """A limit seen by mink with a step's state (:meth:`Limit.with_state`)."""

    def __init__(self, limit: Limit, state: StepState | None) -> None:
        self.limit, self.state = limit, state

    def compute_qp_inequalities(self, configuration: mink.Configuration, dt: float) -> Constraint:
        kinematics = self.limit._kinematics_of(configuration)
        return self.limit.inequalities(kinematics, dt, self.state)


def box_constraint(bounds: Bounds) -> Constraint:
    """``[I; -I] dq <= [upper; -lower]``."""
    eye = np.eye(bounds.lower.shape[0])
    return Constraint(G=np.vstack([eye, -eye]), h=np.concatenate([bounds.upper, -bounds.lower]))
