"""Norm of the gravity and payload torques (GL, section 2.3.2, eq. 2.7), minimised.

    GL = sqrt(sum_i (tau_LW,i + tau_PL,i)^2)   [N m]

``tau_LW`` are the static joint torques that hold the segment masses (Table 3.4 fractions of
body mass) at their centres of mass (Winter 2009, Table 4.1: see :mod:`rhubm_qp.body.subject`),
``tau_PL`` those that hold the payload (``context.payload`` [kg], Table 3.3) at the palm
centre; gravity is ``GRAVITY`` along the base frame's -y. The torques are the ones MuJoCo
reports as ``qfrc_bias`` at rest for ``model.mjcf(payload_mass=...)``.

Point masses ``m_b`` at ``p_b`` moved by joints ``i``: with the mass-weighted Jacobian columns
``G_i = sum_b m_b z_i x (p_b - o_i)``, ``tau_i = -g . G_i``. The gradient is analytic: the
rule ``dG_i/dq_j = z_min(i,j) x G_max(i,j)`` (see :mod:`rhubm_qp.criteria._kinematics`) gives
``dtau_i/dq_j`` and ``dGL/dq_j = sum_i tau_i dtau_i/dq_j / GL`` (0 where GL = 0).
"""

from __future__ import annotations

import math
import weakref
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from rhubm_qp.body.joints import NUM_JOINTS
from rhubm_qp.body.kinematics import chain_hessian, cross_rows, dh_frames
from rhubm_qp.body.validation import as_configuration
from rhubm_qp.criteria._kinematics import axes_origins, contract_hessian, cross
from rhubm_qp.criteria.context import CriterionContext
from rhubm_qp.criteria.criterion import Criterion

if TYPE_CHECKING:
    from rhubm_qp.body.kinematics import PostureKinematics
    from rhubm_qp.body.model import UpperBodyModel

Array = NDArray[np.float64]

#: Gravitational acceleration [m/s^2] (the MJCF's ``gravity="0 -9.81 0"``).
GRAVITY = 9.81
_G = np.array([0.0, -GRAVITY, 0.0])

_CACHE: weakref.WeakKeyDictionary[Any, tuple[Any, NDArray[np.intp], Array, Array]] = (
    weakref.WeakKeyDictionary()
)


def _mass_points(model: UpperBodyModel) -> tuple[NDArray[np.intp], Array, Array]:
    """DH body indices (P,), masses [kg] (P,), points in their body frames [m] (P, 3).

    The last point is the payload at the palm centre, with mass 0 (set per call).
    """
    cached = _CACHE.get(model)
    if cached is not None and cached[0] is model.subject:
        return cached[1], cached[2], cached[3]
    inertials = model.segment_inertials()
    bodies = np.array([b for b, _, _, _ in inertials] + [NUM_JOINTS], dtype=np.intp)
    masses = np.array([m for _, m, _, _ in inertials] + [0.0])
    points = np.array([c for _, _, c, _ in inertials] + [model.transform_10_to_hand[:3, 3]])
    _CACHE[model] = (model.subject, bodies, masses, points)
    return bodies, masses, points


def _weighted_columns(model: UpperBodyModel, q: Array, payload: float) -> tuple[Array, Array]:
    """Joint axes (N, 10, 3) and mass-weighted Jacobian columns ``G_i`` (N, 10, 3) [kg m]."""
    bodies, masses, points = _mass_points(model)
    masses = masses.copy()
    masses[-1] = payload
    frames = dh_frames(model.geometry, q)
    body_frames = frames[:, bodies]
    positions = np.einsum("npab,pb->npa", body_frames[..., :3, :3], points)
    positions += body_frames[..., :3, 3]
    moved = np.arange(NUM_JOINTS)[None, :] < bodies[:, None]  # (P, 10): joint i moves body p
    carried = masses[:, None] * moved
    axes, origins = axes_origins(model, frames)
    moments = np.einsum("pi,npa->nia", carried, positions) - carried.sum(0)[None, :, None] * origins
    return axes, cross(axes, moments)


def _weighted_columns_single(
    model: UpperBodyModel, kinematics: PostureKinematics, payload: float
) -> Array:
    """:func:`_weighted_columns` for one posture: the columns ``G_i`` as rows (10, 3) [kg m]."""
    bodies, masses, points = _mass_points(model)
    masses = masses.copy()
    masses[-1] = payload
    body_frames = kinematics.frames[bodies]
    positions = np.einsum("pab,pb->pa", body_frames[:, :3, :3], points) + body_frames[:, :3, 3]
    carried = masses[:, None] * (np.arange(NUM_JOINTS)[None, :] < bodies[:, None])
    moments = carried.T @ positions - carried.sum(axis=0)[:, None] * kinematics.origins
    return cross_rows(kinematics.axes, moments)


def gravity_torques(model: UpperBodyModel, q: Any, payload: float = 0.0) -> Array:
    """Joint torques [N m] that hold the segments and a payload [kg] at the palm against gravity.

    (10,) or (N, 10); equal to MuJoCo's ``qfrc_bias`` at rest (the torque gravity exerts is the
    negative).
    """
    arr, single = as_configuration(q)
    context = CriterionContext(payload=payload)  # validates the mass
    tau = -(_weighted_columns(model, arr, context.payload)[1] @ _G)
    return tau[0] if single else tau


class GravityLoad(Criterion):
    """GL: the norm of the gravity and payload torques [N m] (minimised).

    Uses ``context.payload`` (default 0 kg).
    """

    name = "GL"
    maximize = False

    def evaluate(self, model: UpperBodyModel, q: Array, context: CriterionContext | None) -> Array:
        payload = 0.0 if context is None else context.payload
        tau = -(_weighted_columns(model, q, payload)[1] @ _G)
        return np.sqrt(np.einsum("ni,ni->n", tau, tau))

    def evaluate_gradient(
        self, model: UpperBodyModel, q: Array, context: CriterionContext | None
    ) -> Array:
        payload = 0.0 if context is None else context.payload
        axes, columns = _weighted_columns(model, q, payload)
        tau = -(columns @ _G)
        value = np.sqrt(np.einsum("ni,ni->n", tau, tau))
        scale = np.where(value > 0.0, 1.0 / np.where(value > 0.0, value, 1.0), 0.0)
        # dGL/dq_j = sum_i (tau_i / GL) d tau_i / d q_j,  d tau_i / d q_j = -g . dG_i / dq_j
        k = (tau * -scale[:, None])[:, :, None] * _G
        return contract_hessian(axes, columns, k, "linear")

    def value_at(
        self,
        model: UpperBodyModel,
        kinematics: PostureKinematics,
        context: CriterionContext | None = None,
    ) -> float:
        payload = 0.0 if context is None else context.payload
        tau = -(_weighted_columns_single(model, kinematics, payload) @ _G)
        return math.sqrt(float(tau @ tau))

    def gradient_at(
        self,
        model: UpperBodyModel,
        kinematics: PostureKinematics,
        context: CriterionContext | None = None,
    ) -> Array:
        payload = 0.0 if context is None else context.payload
        columns = _weighted_columns_single(model, kinematics, payload)
        tau = -(columns @ _G)
        value = math.sqrt(float(tau @ tau))
        scale = 1.0 / value if value > 0.0 else 0.0
        k = np.outer(_G, tau * -scale)  # (tau_i / GL) d tau_i / d G_i, (3, 10)
        return chain_hessian(kinematics.axes, columns).contract(k)


GL = GravityLoad()
