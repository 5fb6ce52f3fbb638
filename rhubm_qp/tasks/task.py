"""The base class of the QP tasks.

A task is an error ``e(q)`` and its Jacobian ``J(q)`` (mink's convention: the step should give
``J dq = -gain e``), or, for the terms that are not least squares (a criterion's gradient, the
joint-limit potential), directly a quadratic objective ``1/2 dq^T H dq + c^T dq``. It reads the
posture from the one per-posture kinematics record,
:class:`~rhubm_qp.body.kinematics.PostureKinematics` (``kinematics.q``, ``.jacobian``, ``.hand``,
``.frames``, ``.point_jacobian(frame)``, ... and ``kinematics.model``), and what the step
brings from a :class:`~rhubm_qp.ik.StepState` passed as an argument (the previous posture, the
phase's dominant criterion and its context, the error the step removes): a task is configured
once and never told about a step by mutating it.

A task needs no model to be built: it reads ``kinematics.model``, so the same task object serves
every model a method is used with (the recipes of :mod:`rhubm_qp.ik` build their tasks before
they see a model). Every task is also a :class:`mink.Task`, so it works with
:func:`mink.solve_ik` on a :class:`mink.Configuration` of ``model.mjcf()`` (``qpos = q``); for
that path it needs the model (``model=`` at construction), to compute the same kinematics from
the configuration's ``q``. Both paths call the one method a task implements,
:meth:`Task.error_and_jacobian` (or :meth:`Task.objective`), so they cannot drift apart.

mink: only its public API is used (``mink.Task`` with ``cost``, ``gain``, ``lm_damping``,
``compute_error``, ``compute_jacobian``, ``compute_qp_objective``, ``compute_qp_residual``;
``mink.Objective``; ``mink.Configuration``). The least-squares objective and residual are
written out here (:func:`least_squares`, the formulas of mink's ``Task``) instead of calling its
private ``_assemble_qp`` / ``_weighted_residual``.
"""

from __future__ import annotations

import abc
from typing import TYPE_CHECKING, Any, NamedTuple

import mink
import mujoco
import numpy as np
from numpy.typing import NDArray

from rhubm_qp.body.joints import NUM_JOINTS
from rhubm_qp.body.kinematics.posture import configuration_kinematics
from rhubm_qp.body.validation import as_vector
from rhubm_qp.exceptions import TaskDefinitionError

if TYPE_CHECKING:
    from rhubm_qp.body.kinematics import PostureKinematics
    from rhubm_qp.body.model import UpperBodyModel
    from rhubm_qp.criteria.step_state import StepState

Array = NDArray[np.float64]
Objective = mink.Objective

#: Name of the MJCF site at the palm centre (``model.mjcf()``).
HAND_SITE = "hand"

__all__ = [
    "HAND_SITE",
    "Objective",
    "Residual",
    "Task",
    "check_model",
    "configuration_for",
    "least_squares",
]


class Residual(NamedTuple):
    """A least-squares term ``1/2 |W dq - r|^2 + mu/2 |dq|^2`` (mink's ``compute_qp_residual``):
    ``W = C J`` (k, n), ``r = -gain C e`` (k,), ``mu = lm_damping |r|^2``."""

    weighted_jacobian: Array
    weighted_error: Array
    mu: float


def residual(
    cost: Array, gain: float, lm_damping: float, error: Array, jacobian: Array
) -> Residual:
    """The cost-weighted Jacobian and error of a least-squares task (mink's formula)."""
    weighted_error = cost * (-gain * error)
    weighted_jacobian = cost[:, None] * jacobian
    mu = lm_damping * float(weighted_error @ weighted_error)
    return Residual(weighted_jacobian, weighted_error, mu)


def least_squares(
    cost: Array, gain: float, lm_damping: float, error: Array, jacobian: Array
) -> Objective:
    """``(H, c)`` of ``1/2 |C (J dq + gain e)|^2`` with mink's Levenberg-Marquardt term
    ``mu = lm_damping |C gain e|^2`` on the diagonal: ``H = (CJ)^T CJ + mu I``,
    ``c = gain (CJ)^T C e`` (the objective of :class:`mink.Task`, written out)."""
    weighted_jacobian, weighted_error, mu = residual(cost, gain, lm_damping, error, jacobian)
    H = weighted_jacobian.T @ weighted_jacobian
    if mu > 0.0:
        H = H + mu * np.eye(jacobian.shape[1])
    c = -weighted_error @ weighted_jacobian
    return Objective(H, c)


def check_model(model: Any, owner: str) -> Any:
    """``model`` if it is None or has a chain geometry (an UpperBodyModel), else a clear error
    (a task's first parameter is the optional model: its other arguments go by keyword)."""
    if model is not None and not hasattr(model, "geometry"):
        raise TaskDefinitionError(
            f"{owner}: the first argument is the (optional) model, got {model!r}; pass the "
            "other arguments by keyword"
        )
    return model


def configuration_for(model: UpperBodyModel, q: Array | None = None) -> mink.Configuration:
    """A :class:`mink.Configuration` of ``model.mjcf()`` at ``q`` (default: zeros)."""
    mj_model = mujoco.MjModel.from_xml_string(model.mjcf())
    return mink.Configuration(mj_model, np.zeros(NUM_JOINTS) if q is None else q)


class Task(mink.Task):
    """A task of the 10-joint model, for :class:`rhubm_qp.ik.QPMethod` and :func:`mink.solve_ik`.

    Subclasses implement :meth:`error_and_jacobian` (least-squares tasks, objective
    ``1/2 |cost (J dq + gain e)|^2`` as in mink) or override :meth:`objective` (any convex
    quadratic term). Both take the step's kinematics and its :class:`~rhubm_qp.ik.StepState`
    (None outside a QP method's step, e.g. under :func:`mink.solve_ik`).

    Args:
        model: The model, needed only for :func:`mink.solve_ik` (the QP methods read
            ``kinematics.model``); None by default.
        cost: Cost vector (k,) or a number, as in mink.
        gain: Task gain in [0, 1] (mink's alpha).
        lm_damping: Levenberg-Marquardt damping (mink's).

    Class attributes a subclass may set:
        jacobian_is_derivative: True (the default) if the Jacobian is ``d e / d q`` (the tests
            check it by finite differences); False for a metric or regularising term whose
            "Jacobian" is not a derivative (the joint weights, the joint-limit potential).
        uses_criterion: True if the task reads ``state.criterion`` or ``state.context`` (the
            tracker then builds the per-point criterion context).
    """

    jacobian_is_derivative: bool = True
    uses_criterion: bool = False

    def __init__(
        self,
        model: UpperBodyModel | None = None,
        cost: Any = 1.0,
        gain: float = 1.0,
        lm_damping: float = 0.0,
    ) -> None:
        owner = type(self).__name__
        cost_vector = np.atleast_1d(as_vector(cost, np.size(cost), "cost", TaskDefinitionError))
        if np.any(cost_vector < 0.0):
            raise TaskDefinitionError(f"{owner}: costs must be >= 0, got {cost_vector.tolist()}")
        if not 0.0 <= gain <= 1.0:
            raise TaskDefinitionError(f"{owner} gain: expected a number in [0, 1], got {gain!r}")
        if not lm_damping >= 0.0:
            raise TaskDefinitionError(f"{owner} lm_damping: expected >= 0, got {lm_damping!r}")
        super().__init__(cost=cost_vector, gain=gain, lm_damping=lm_damping)
        self.model = check_model(model, owner)
        self._mink_kinematics: PostureKinematics | None = None

    # ------------------------------------------------------------- to implement
    @abc.abstractmethod
    def error_and_jacobian(
        self, kinematics: PostureKinematics, state: StepState | None = None
    ) -> tuple[Array, Array]:
        """The task error ``e`` (k,) and Jacobian ``J`` (k, 10) at ``kinematics``."""

    def objective(self, kinematics: PostureKinematics, state: StepState | None = None) -> Objective:
        """The task's term ``(H, c)`` of ``1/2 dq^T H dq + c^T dq``; mink's least squares."""
        error, jacobian = self.error_and_jacobian(kinematics, state)
        return least_squares(self.cost, self.gain, self.lm_damping, error, jacobian)

    def is_least_squares(self) -> bool:
        """True if :meth:`objective` is the least-squares form of :meth:`error_and_jacobian`."""
        return type(self).objective is Task.objective

    def is_equality(self) -> bool:
        """True if the QP holds this task exactly (``A dq = b``, :meth:`equality`) instead of as
        a cost. False by default; the hard hand task says True."""
        return False

    def equality(
        self, kinematics: PostureKinematics, state: StepState | None = None
    ) -> tuple[Array, Array]:
        """The task held exactly, ``A dq = b``: ``A = J``, ``b = -gain e`` (mink's constraints)."""
        error, jacobian = self.error_and_jacobian(kinematics, state)
        return jacobian, -self.gain * error

    def weight_components(
        self, kinematics: PostureKinematics, state: StepState | None = None
    ) -> Any:
        """The joint weights (:class:`~rhubm_qp.criteria.weights.WeightComponents`) this task
        applies at ``kinematics``, or None (only the joint-weight task has them); recorded per
        frame."""
        return None

    # --------------------------------------------------------------- mink API
    def with_state(self, state: StepState | None) -> mink.Task:
        """This task for :func:`mink.solve_ik` at one step: a view that hands ``state`` (the
        previous posture, the phase's criterion, ...) to the task's methods, since mink passes
        only the configuration. The task itself is not changed."""
        return _WithState(self, state)

    def _kinematics_of(self, configuration: mink.Configuration) -> PostureKinematics:
        """This task's kinematics at a mink configuration's ``q``."""
        kinematics = configuration_kinematics(self, self._mink_kinematics, configuration)
        self._mink_kinematics = kinematics
        return kinematics

    def compute_error(self, configuration: mink.Configuration) -> np.ndarray:
        return self.error_and_jacobian(self._kinematics_of(configuration))[0]

    def compute_jacobian(self, configuration: mink.Configuration) -> np.ndarray:
        return self.error_and_jacobian(self._kinematics_of(configuration))[1]

    def compute_qp_objective(self, configuration: mink.Configuration) -> Objective:
        return self.objective(self._kinematics_of(configuration))

    def compute_qp_residual(  # type: ignore[override]
        self, configuration: mink.Configuration
    ) -> tuple[np.ndarray, np.ndarray, float] | None:
        # mink >= 1.3 asks every task for its weighted residual first; older mink never calls
        # this and uses compute_qp_objective (the same numbers).
        if not self.is_least_squares():
            return None  # mink then adds compute_qp_objective densely
        error, jacobian = self.error_and_jacobian(self._kinematics_of(configuration))
        term = residual(self.cost, self.gain, self.lm_damping, error, jacobian)
        return term.weighted_jacobian, term.weighted_error, term.mu

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        state["_mink_kinematics"] = None  # rebuilt on use
        return state

    def __repr__(self) -> str:
        return f"{type(self).__name__}()"


class _WithState(mink.Task):
    """A task seen by mink with a step's state (:meth:`Task.with_state`)."""

    def __init__(self, task: Task, state: StepState | None) -> None:
        super().__init__(cost=task.cost, gain=task.gain, lm_damping=task.lm_damping)
        self.task, self.state = task, state

    def _terms(self, configuration: mink.Configuration) -> tuple[Array, Array]:
        return self.task.error_and_jacobian(self.task._kinematics_of(configuration), self.state)

    def compute_error(self, configuration: mink.Configuration) -> np.ndarray:
        return self._terms(configuration)[0]

    def compute_jacobian(self, configuration: mink.Configuration) -> np.ndarray:
        return self._terms(configuration)[1]

    def compute_qp_objective(self, configuration: mink.Configuration) -> Objective:
        return self.task.objective(self.task._kinematics_of(configuration), self.state)

    def compute_qp_residual(  # type: ignore[override]
        self, configuration: mink.Configuration
    ) -> tuple[np.ndarray, np.ndarray, float] | None:
        if not self.task.is_least_squares():
            return None
        error, jacobian = self._terms(configuration)
        term = residual(self.cost, self.gain, self.lm_damping, error, jacobian)
        return term.weighted_jacobian, term.weighted_error, term.mu

    def __repr__(self) -> str:
        return f"{self.task!r}.with_state(...)"
