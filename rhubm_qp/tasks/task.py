"""The base class of the QP tasks, and the kinematics they read.

A task is an error ``e(q)`` and its Jacobian ``J(q)`` (mink's convention: the step should give
``J dq = -gain e``), or, for the terms that are not least squares (a criterion's gradient, the
joint-limit potential), directly a quadratic objective ``1/2 dq^T H dq + c^T dq``.

Every task is a :class:`mink.Task`, so it works with :func:`mink.solve_ik` and a
:class:`mink.Configuration` of the model's MJCF (``model.mjcf()``, ``qpos = q``). The same task
also serves the fast path of :class:`rhubm_qp.qp.QPMethod`, which computes the kinematics once
per step as a :class:`Kinematics` and assembles ``P, q, G, h, A, b`` in numpy. Both paths call
the one method a task implements, :meth:`Task.error_and_jacobian` (or :meth:`Task.objective`),
so they cannot drift apart.

The Jacobian comes from the tracker (``StepState.jacobian``, with its single-posture
kinematics) or from MuJoCo (``mj_jacSite`` at the ``hand`` site, about 3 us) rather than the
checked numpy model (``model.jacobian``, about 50 us); the two agree to 1e-15
(:meth:`Kinematics.from_model` is the independent numpy route, used by the tests). Tasks that
evaluate a criterion gradient read ``Kinematics.posture`` (a
:class:`~rhubm_qp.kinematics.PostureKinematics` at ``q``, holding that Jacobian) when the fast
path sets it.
"""

from __future__ import annotations

import abc
from typing import TYPE_CHECKING, Any

import mink
import mujoco
import numpy as np
from mink.tasks.task import Objective
from numpy.typing import NDArray

from rhubm_qp.exceptions import TaskDefinitionError
from rhubm_qp.joints import NUM_JOINTS

if TYPE_CHECKING:
    from rhubm_qp.kinematics import PostureKinematics
    from rhubm_qp.model import UpperBodyModel
    from rhubm_qp.steps import StepState

Array = NDArray[np.float64]

#: Name of the MJCF site at the palm centre (``model.mjcf()``).
HAND_SITE = "hand"

__all__ = ["HAND_SITE", "Kinematics", "Objective", "Task", "configuration_for"]


class Kinematics:
    """What the tasks read at one posture: ``q`` and the hand's pose and Jacobian.

    Attributes:
        q: Joint angles [rad], (10,).
        jacobian: Geometric Jacobian of the hand (palm centre) in the base frame, (6, 10):
            linear rows [m/rad] then angular rows [1].
        transform_hand_to_base: Hand pose (4, 4) in the base frame [m], or None where the
            caller does not need it (a task given its error directly).
        posture: The model's single-posture kinematics
            (:class:`~rhubm_qp.kinematics.PostureKinematics`) at ``q`` when the caller has
            them (the QP fast path), for the tasks that need the DH frames (criterion
            gradients); None otherwise.
    """

    __slots__ = ("jacobian", "posture", "q", "transform_hand_to_base")

    def __init__(
        self,
        q: Array,
        jacobian: Array,
        transform_hand_to_base: Array | None = None,
        posture: PostureKinematics | None = None,
    ) -> None:
        self.q = q
        self.jacobian = jacobian
        self.transform_hand_to_base = transform_hand_to_base
        self.posture = posture

    @classmethod
    def from_configuration(
        cls, configuration: mink.Configuration, site: str = HAND_SITE
    ) -> Kinematics:
        """From a :class:`mink.Configuration` of ``model.mjcf()`` (forward kinematics done).

        MuJoCo's site Jacobian is world-aligned at the site: the base-frame geometric Jacobian.
        """
        mj_model, data = configuration.model, configuration.data
        site_id = mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_SITE, site)
        jacobian = np.empty((6, mj_model.nv))
        mujoco.mj_jacSite(mj_model, data, jacobian[:3], jacobian[3:], site_id)
        transform = np.eye(4)
        transform[:3, :3] = data.site_xmat[site_id].reshape(3, 3)
        transform[:3, 3] = data.site_xpos[site_id]
        return cls(data.qpos.copy(), jacobian, transform)

    @classmethod
    def from_model(cls, model: UpperBodyModel, q: Array) -> Kinematics:
        """From the numpy model (no MuJoCo): slower, an independent check of the MuJoCo path."""
        arr = np.asarray(q, dtype=float).reshape(1, NUM_JOINTS)
        return cls(arr[0].copy(), model.jacobian(arr)[0], model.hand_pose(arr[0]))


def configuration_for(model: UpperBodyModel, q: Array | None = None) -> mink.Configuration:
    """A :class:`mink.Configuration` of ``model.mjcf()`` at ``q`` (default: zeros)."""
    mj_model = mujoco.MjModel.from_xml_string(model.mjcf())
    return mink.Configuration(mj_model, np.zeros(NUM_JOINTS) if q is None else q)


class Task(mink.Task):
    """A task of the 10-joint model, usable by :func:`mink.solve_ik` and by the QP fast path.

    Subclasses implement :meth:`error_and_jacobian` (least-squares tasks, objective
    ``1/2 |cost (J dq + gain e)|^2`` as in mink) or override :meth:`objective` (any convex
    quadratic term). Tasks whose value depends on the phase (the previous posture, the dominant
    criterion, the direction of motion) read it from :attr:`step_state`, set by
    :meth:`set_step_state` before each solve.

    Args:
        model: The model the task is built for.
        cost: Cost vector (k,), as in mink.
        gain: Task gain in [0, 1] (mink's alpha).
        lm_damping: Levenberg-Marquardt damping (mink's).
    """

    def __init__(
        self,
        model: UpperBodyModel,
        cost: Array,
        gain: float = 1.0,
        lm_damping: float = 0.0,
    ) -> None:
        super().__init__(cost=np.asarray(cost, dtype=float), gain=gain, lm_damping=lm_damping)
        self.model = model
        self.step_state: StepState | None = None
        self._eye = np.eye(NUM_JOINTS)

    # ------------------------------------------------------------- to implement
    @abc.abstractmethod
    def error_and_jacobian(self, kinematics: Kinematics) -> tuple[Array, Array]:
        """The task error ``e`` (k,) and Jacobian ``J`` (k, 10) at ``kinematics``."""

    def objective(self, kinematics: Kinematics) -> Objective:
        """The task's term ``(H, c)`` of ``1/2 dq^T H dq + c^T dq``; mink's least squares."""
        error, jacobian = self.error_and_jacobian(kinematics)
        return self._assemble_qp(error, jacobian, self._eye)

    def is_least_squares(self) -> bool:
        """True if :meth:`objective` is the least-squares form of :meth:`error_and_jacobian`."""
        return type(self).objective is Task.objective

    # ------------------------------------------------------------------ state
    def set_step_state(self, state: StepState | None) -> None:
        """The step's state (previous posture, dominant criterion, context), or None."""
        self.step_state = state

    # --------------------------------------------------------------- mink API
    def compute_error(self, configuration: mink.Configuration) -> np.ndarray:
        return self.error_and_jacobian(Kinematics.from_configuration(configuration))[0]

    def compute_jacobian(self, configuration: mink.Configuration) -> np.ndarray:
        return self.error_and_jacobian(Kinematics.from_configuration(configuration))[1]

    def compute_qp_objective(self, configuration: mink.Configuration) -> Objective:
        return self.objective(Kinematics.from_configuration(configuration))

    def compute_qp_residual(  # type: ignore[override]
        self, configuration: mink.Configuration
    ) -> tuple[np.ndarray, np.ndarray, float] | None:
        if not self.is_least_squares():
            return None  # mink then adds compute_qp_objective densely
        error, jacobian = self.error_and_jacobian(Kinematics.from_configuration(configuration))
        return self._weighted_residual(error, jacobian)

    def __repr__(self) -> str:
        return f"{type(self).__name__}()"


def _as_vector(value: Any, size: int, name: str) -> Array:
    """``value`` broadcast to a float vector (size,)."""
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        arr = np.full(size, float(arr))
    if arr.shape != (size,) or not np.all(np.isfinite(arr)):
        raise TaskDefinitionError(
            f"{name}: expected a finite number or ({size},) array, got {np.shape(value)}"
        )
    return arr
