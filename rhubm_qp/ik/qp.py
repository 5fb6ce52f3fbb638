"""The IK step as a quadratic program of any tasks and limits: :class:`QPMethod`.

Each step solves, for the joint step ``dq`` [rad] (method.md section 8)::

    minimise    1/2 dq^T P dq + q^T dq          P = sum of the cost tasks' terms
    subject to  G dq <= h,  lb <= dq <= ub      the limits
                A dq = b                        the equality tasks: the hard hand task J dq = e

built by :func:`~rhubm_qp.ik.build_ik` from the method's :class:`~rhubm_qp.tasks.Task` and
:class:`~rhubm_qp.limits.Limit` objects (the package's or yours) and solved by
:func:`~rhubm_qp.ik.solve_ik`. With the joint-weight cost ``W = diag(w)``, the hand task hard
and no inequality active the solution is the closed-form WLN step
``W^-1 J^T (J W^-1 J^T)^-1 error6`` (LN for ``w = 1``); where they differ is where a limit binds.
The named methods ``qp``, ``qp_wln``, ``qp_cwm`` are recipes building such a method
(:mod:`rhubm_qp.ik.recipes`).

The hand Jacobian comes from the tracker's state (``state.kinematics`` / ``state.jacobian``),
else from MuJoCo (``mj_jacSite`` on ``model.mjcf()``, about 3 us), adopted by the method's own
:class:`~rhubm_qp.body.kinematics.PostureKinematics` (which computes the DH frames only if a term
reads them), so a ``qp_cwm`` step costs about as much as one ``mink.solve_ik`` with prebuilt
limits.

**When the QP has no solution** (the hand target cannot be met within the hard limits, or a
singular Jacobian makes ``J dq = error6`` inconsistent), :func:`~rhubm_qp.ik.solve_ik` raises
:class:`~rhubm_qp.exceptions.QPError` carrying the problem. :meth:`QPMethod.step` then solves
again with its equality tasks *relaxed* to costs (each its own cost vector, for the hand task
units of 1 mm and 1 degree, times ``sqrt(soft_hand_weight * mean(diag P))``) under the same
limits, and returns that step with status :attr:`~rhubm_qp.ik.Status.QP_FAILED_FALLBACK` (the
tracker flags the frame). It never returns a silent zero step: if the fallback fails as well,
it raises :class:`~rhubm_qp.exceptions.QPError`.
"""

from __future__ import annotations

import weakref
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any, Literal

import mujoco
import numpy as np
import qpsolvers
from numpy.typing import NDArray

from rhubm_qp.body.validation import nonnegative, positive
from rhubm_qp.criteria.step_state import StepState
from rhubm_qp.exceptions import QPError, TaskDefinitionError
from rhubm_qp.ik.fast_step import fast_step_for
from rhubm_qp.ik.solve import RELAXED_WEIGHT, build_ik, check_solver, solve_ik
from rhubm_qp.ik.state import Status, StepResult
from rhubm_qp.limits import Limit
from rhubm_qp.tasks import HAND_SITE, FramePrior, Task, configuration_for

if TYPE_CHECKING:
    from rhubm_qp.body.kinematics import PostureKinematics
    from rhubm_qp.body.model import UpperBodyModel

Array = NDArray[np.float64]

__all__ = ["QPMethod"]

_OK = Status.OK
#: :attr:`QPMethod._fast` not resolved yet (at the method's first step).
_PENDING: Any = object()


class _ModelData:
    """What a method keeps per model: MuJoCo's data for the hand Jacobian and a kinematics
    record to adopt it (built on first use)."""

    def __init__(self, model: UpperBodyModel) -> None:
        self.model = model
        self.configuration: Any = None
        self.site_id = -1
        self.kinematics: PostureKinematics = model.single_kinematics()

    def mujoco_jacobian(self, q: Array) -> Array:
        if self.configuration is None:
            self.configuration = configuration_for(self.model, q)
            self.site_id = mujoco.mj_name2id(
                self.configuration.model, mujoco.mjtObj.mjOBJ_SITE, HAND_SITE
            )
        configuration = self.configuration
        configuration.update(q)
        jacobian = np.empty((6, 10))
        mujoco.mj_jacSite(
            configuration.model, configuration.data, jacobian[:3], jacobian[3:], self.site_id
        )
        return jacobian


class QPMethod:
    """A QP step method of any tasks and limits (``.step(model, q, error6, state)``).

    Args:
        tasks: :class:`~rhubm_qp.tasks.Task` objects: the equality tasks (``is_equality()``:
            the hard hand task) are held exactly, the others are costs. Yours work as the
            package's do.
        limits: :class:`~rhubm_qp.limits.Limit` objects (hard joint ranges, velocity bounds,
            criterion floors, yours).
        solver: ``"daqp"`` (None: the same), ``"osqp"``, ``"proxqp"`` or ``"quadprog"``.
        name: The method's name (``TrackResult.method``).
        equalities: ``"hard"`` (held exactly; relaxed only in the fallback) or ``"soft"``
            (always relaxed to costs, as in the fallback).
        dt: Step duration [s] for the velocity limits, > 0.
        damping: Tikhonov term on the diagonal of ``P``, >= 0.
        fallback: Relax the equality tasks when the QP is infeasible (module docstring).
        soft_hand_weight: Weight of a relaxed equality task relative to the mean diagonal of
            ``P`` (the mean joint weight), > 0.
        step_every_frame: Take at least one step at every trajectory point, even one whose
            hand pose is already within the tolerances (for tasks whose targets move with the
            point: the posture prior).
        restarts: Let the tracker solve a point that does not converge again from other
            starts (:func:`rhubm_qp.ik.track`, *Restarts*): on in the twins' recipes, off by
            default here.

    Attributes:
        uses_criterion: Some task or limit reads the phase's criterion or context.
        hard_limits: Some limit keeps ``q`` inside the joint ranges
            (:class:`~rhubm_qp.limits.JointPositionLimit`).
        joint_ranges: The ranges of a position limit with its own (``ranges=``), else None
            (the model's): what the tracker clips the start to and checks the result against.
        velocity_limits: The joint speeds [rad/s] (10,) of a
            :class:`~rhubm_qp.limits.FrameVelocityLimit`, else None.

    Raises:
        TaskDefinitionError: A task or limit that is not one.
        QPError: An unknown or uninstalled solver, a bad ``equalities``.
        MethodError: ``dt``, ``damping`` or ``soft_hand_weight`` out of range.
    """

    def __init__(
        self,
        tasks: Sequence[Task],
        limits: Sequence[Limit] = (),
        solver: str | None = "daqp",
        *,
        name: str = "qp",
        equalities: Literal["hard", "soft"] = "hard",
        dt: float = 1.0,
        damping: float = 0.0,
        fallback: bool = True,
        soft_hand_weight: float = RELAXED_WEIGHT,
        step_every_frame: bool = False,
        restarts: bool = False,
    ) -> None:
        self.tasks = tuple(tasks)
        self.limits = tuple(limits)
        for item in self.tasks:
            if not isinstance(item, Task):
                raise TaskDefinitionError(
                    f"QPMethod tasks: expected rhubm_qp.tasks.Task objects, got "
                    f"{type(item).__name__}"
                )
        for bound in self.limits:
            if not isinstance(bound, Limit):
                raise TaskDefinitionError(
                    f"QPMethod limits: expected rhubm_qp.limits.Limit objects, got "
                    f"{type(bound).__name__}"
                )
        if equalities not in ("hard", "soft"):
            raise QPError(f"QPMethod equalities: expected 'hard' or 'soft', got {equalities!r}")
        self.solver = check_solver("daqp" if solver is None else solver)
        self.name = str(name)
        self.equalities = equalities
        self.dt = positive(dt, "dt")
        self.damping = nonnegative(damping, "damping")
        self.fallback = bool(fallback)
        self.soft_hand_weight = positive(soft_hand_weight, "soft_hand_weight")
        self._equality_tasks = tuple(t for t in self.tasks if t.is_equality())
        self._costs = tuple(t for t in self.tasks if not t.is_equality())
        self._weight_task = next(
            (t for t in self.tasks if type(t).weight_components is not Task.weight_components),
            None,
        )
        self.uses_criterion = any(t.uses_criterion for t in self.tasks) or any(
            limit.uses_criterion for limit in self.limits
        )
        self.hard_limits = any(limit.keeps_joint_ranges for limit in self.limits)
        self.step_every_frame = bool(step_every_frame)
        self.restarts = bool(restarts)
        self.joint_ranges = next(
            (r for r in (getattr(limit, "ranges", None) for limit in self.limits) if r is not None),
            None,
        )
        speeds = [getattr(limit, "max_velocity", None) for limit in self.limits]
        self.velocity_limits = next(
            (
                np.asarray(v, dtype=float)
                for v, limit in zip(speeds, self.limits, strict=True)
                if v is not None and hasattr(limit, "frame_bound")
            ),
            None,
        )
        self._linear = tuple(limit for limit in self.limits if hasattr(limit, "outside"))
        self._models: weakref.WeakKeyDictionary[Any, _ModelData] = weakref.WeakKeyDictionary()
        self._fast_step: Any = _PENDING

    @property
    def _fast(self) -> Any:
        """The compiled step (:func:`~rhubm_qp.ik.fast_step.fast_step_for`: a ``FastStep`` or
        None), resolved at the first step, not when the method is built. **Decision:** a
        method built only to check its options (``check_methods`` in a command that hands
        its trials to worker processes) loads neither numba nor the kernels nor DAQP's C
        call: about 0.6 s of a ``--jobs 2`` evaluation before its first job went there."""
        fast = self._fast_step
        if fast is _PENDING:
            fast = self._fast_step = fast_step_for(self)
        return fast

    @_fast.setter
    def _fast(self, value: Any) -> None:
        self._fast_step = value

    # ------------------------------------------------------------ kinematics
    def _data(self, model: UpperBodyModel) -> _ModelData:
        data = self._models.get(model)
        if data is None:
            data = self._models[model] = _ModelData(model)
        return data

    def kinematics(self, model: UpperBodyModel, q: Array, state: StepState) -> PostureKinematics:
        """The step's kinematics at ``q``: the tracker's (``state.kinematics``, with
        ``state.jacobian`` if that is another Jacobian), else MuJoCo's Jacobian adopted by the
        method's own record (the DH frames then computed only if a term reads them)."""
        given = state.kinematics
        jacobian = state.jacobian
        if given is not None:
            given = given.at(q)
            if jacobian is None or jacobian is given.jacobian:
                return given
        data = self._data(model)
        if jacobian is None:
            jacobian = data.mujoco_jacobian(q)
        return data.kinematics.adopt(q, jacobian)

    def outside_limits(self, model: UpperBodyModel, q: Array) -> Array:
        """True for the postures (N, 10) outside the method's joint ranges (its own, else the
        model's) or any of its linear joint limits."""
        ranges = self.joint_ranges if self.joint_ranges is not None else model.ranges
        out = np.any((q < ranges.lower) | (q > ranges.upper), axis=1)
        for limit in self._linear:
            out |= limit.outside(q)
        return out

    # ----------------------------------------------------------------- build
    def build(
        self, model: UpperBodyModel, q: Array, error6: Array, state: StepState, hard: bool = True
    ) -> qpsolvers.Problem:
        """The step's QP (equality tasks held, or relaxed as in the fallback), to inspect."""
        q_arr = np.asarray(q, dtype=float)
        kinematics = self.kinematics(model, q_arr, state)
        return self._build(kinematics, error6, state, hard and self.equalities == "hard")[0]

    def _build(
        self, kinematics: PostureKinematics, error6: Array, state: StepState, hard: bool
    ) -> tuple[qpsolvers.Problem, StepState]:
        """The problem, and the record its terms were handed."""
        if hard:
            terms = state.for_terms(kinematics, error6, self._equality_tasks)
            problem = build_ik(
                kinematics,
                self._costs,
                self._equality_tasks,
                self.limits,
                self.dt,
                self.damping,
                state=terms,
            )
            return problem, terms
        terms = state.for_terms(kinematics, error6, ())
        problem = build_ik(
            kinematics,
            self._costs,
            (),
            self.limits,
            self.dt,
            self.damping,
            state=terms,
            relaxed=self._equality_tasks,
            relaxed_weight=self.soft_hand_weight,
        )
        return problem, terms

    def prepare_track(self, model: UpperBodyModel, state: StepState) -> None:
        """Called by the tracker once before a track's first step (``state`` holds the whole
        trajectory, ``state.targets``): work shared by every step of the track done once
        (the posture prior's batch prediction, :class:`~rhubm_qp.tasks.FramePrior`, which
        the first step would otherwise do). Changes no step."""
        if state.targets is None:
            return
        for task in self.tasks:
            prior = getattr(task, "frame_prior", None)
            if isinstance(prior, FramePrior):
                prior.prepare(model, state)

    # ------------------------------------------------------------------ step
    def step(self, model: UpperBodyModel, q: Array, error6: Array, state: StepState) -> StepResult:
        """One QP step removing ``error6`` [m; rad] (falls back as in the module docstring).

        The built-in configurations take it through the compiled kernels when numba is
        installed (:mod:`rhubm_qp.ik.fast_step`: the same problem, the same solver, the same
        step); any other method, and any step the kernels leave, through :meth:`build` and
        :func:`~rhubm_qp.ik.solve_ik`."""
        q_arr = np.asarray(q, dtype=float)
        fast = self._fast
        if fast is not None:
            result = fast.step(self, model, q_arr, error6, state)
            if result is not None:
                return result
        kinematics = self.kinematics(model, q_arr, state)
        hard = self.equalities == "hard"
        problem, terms = self._build(kinematics, error6, state, hard)
        try:
            dq = solve_ik(problem, self.solver)
            status = _OK
        except QPError as error:
            if not (self.fallback and hard and self._equality_tasks):
                raise
            soft, terms = self._build(kinematics, error6, state, hard=False)
            try:
                dq = solve_ik(soft, self.solver)
            except QPError as soft_error:
                raise QPError(
                    f"{self.name}: no step (equality tasks held: {error}; relaxed: {soft_error})",
                    problem=soft,
                ) from None
            status = Status.QP_FAILED_FALLBACK
        weights = None
        if self._weight_task is not None:
            weights = self._weight_task.weight_components(kinematics, terms)
        return StepResult(dq, weights, False, status)

    # ------------------------------------------------------------- pickling
    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        state["_models"] = None  # rebuilt per model after unpickling (MuJoCo data is not picklable)
        del state["_fast_step"]  # its arrays are views of one buffer: rebuilt after unpickling
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self._models = weakref.WeakKeyDictionary()
        self._fast_step = _PENDING

    def __repr__(self) -> str:
        tasks = ", ".join(map(repr, self.tasks))
        limits = ", ".join(map(repr, self.limits))
        return (
            f"QPMethod(name={self.name!r}, tasks=[{tasks}], limits=[{limits}], "
            f"solver={self.solver!r})"
        )
