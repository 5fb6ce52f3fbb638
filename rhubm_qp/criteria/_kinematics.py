"""The hand Jacobian and its derivative (the kinematic Hessian), shared by the criteria.

For revolute joints with unit axes ``z_i`` (positive direction, base frame) through points
``o_i``, and the palm centre ``p``, the geometric Jacobian columns are ``Jv_i = z_i x (p - o_i)``
and ``Jw_i = z_i``. Their derivatives (Haviland and Corke, "Manipulator differential kinematics,
part I", IEEE RAM 2023, eq. 45; the ``hessian0`` of robotics-toolbox-python) are::

    d Jw_i / d q_j = z_j x z_i            (j < i),  0 otherwise
    d Jv_i / d q_j = z_min(i,j) x Jv_max(i,j)

The same linear rule holds for the Jacobian of any point fixed to the chain, and so for a
mass-weighted sum of such Jacobians (used by the gravity load).

Every criterion gradient here is a contraction ``g_j = sum_i K_i . d columns_i / d q_j`` with
some (N, 10, 3) ``K``. :func:`contract_hessian` evaluates it in O(n) without forming the
n x n Hessian, by the triple-product identity ``a . (b x c) = b . (c x a)``::

    linear:  g_j = z_j . sum_{i >= j} (Jv_i x K_i)  +  Jv_j . sum_{i < j} (K_i x z_i)
    angular: g_j = z_j . sum_{i > j} (z_i x K_i)

:func:`hessian` forms the full tensor (for reference and tests).

**One posture** (the criteria's ``value_at`` / ``gradient_at`` on a
:class:`~rhubm_qp.body.kinematics.PostureKinematics`): there numpy's per-call cost, not the
arithmetic, sets the time, and the full Hessian in the layout of
:func:`rhubm_qp.body.kinematics.chain_hessian` (four numpy calls, cached per posture) makes every
contraction two matrix-vector products (:meth:`rhubm_qp.body.kinematics.ChainHessian.contract`).
The Gram matrices of one posture are inverted by cofactors (:func:`gram_adjugate_single`).

Layout: ``columns[n, i, :]`` is column i of the 3 x 10 block, ``hessian[n, j, i, :]`` is
``d columns[n, i, :] / d q_j``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, NamedTuple

import numpy as np
from numpy.typing import NDArray

from rhubm_qp.body.joints import NUM_JOINTS
from rhubm_qp.body.kinematics import LEVI_CIVITA_9, dh_frames
from rhubm_qp.criteria.context import Part

if TYPE_CHECKING:
    from rhubm_qp.body.kinematics import PostureKinematics
    from rhubm_qp.body.model import UpperBodyModel

Array = NDArray[np.float64]

_JOINT = np.arange(NUM_JOINTS)
LO = np.minimum.outer(_JOINT, _JOINT)  # [j, i] -> min(i, j)
HI = np.maximum.outer(_JOINT, _JOINT)  # [j, i] -> max(i, j)
_BEFORE = (_JOINT[:, None] < _JOINT[None, :])[..., None]  # [j, i]: j < i

#: det(A) <= SINGULAR_RTOL * (trace(A) / 3)^3 counts as singular for a 3 x 3 Gram matrix A.
SINGULAR_RTOL = 1e-12


_LEVI_CIVITA = LEVI_CIVITA_9.reshape(3, 3, 3)
#: Below this many elements one einsum beats the component formula (per-call overhead).
_SMALL = 600


def cross(a: Array, b: Array) -> Array:
    """``a x b`` over the last axis, faster than numpy.cross for both small and large batches."""
    if a.size <= _SMALL and b.size <= _SMALL:
        return np.einsum("ijk,...j,...k->...i", _LEVI_CIVITA, a, b)
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


def axes_origins(model: UpperBodyModel, frames: Array) -> tuple[Array, Array]:
    """Signed joint axes and points on them, each (N, 10, 3), from DH frames (N, 11, 4, 4)."""
    return frames[:, 1:, :3, 2] * model.sign[None, :, None], frames[:, 1:, :3, 3]


def hand_axes_columns(model: UpperBodyModel, q: Array, part: Part) -> tuple[Array, Array]:
    """Joint axes and the hand's linear or angular Jacobian columns, each (N, 10, 3), at
    validated postures ``q`` (N, 10)."""
    frames = dh_frames(model.geometry, q)
    axes, origins = axes_origins(model, frames)
    if part == "angular":
        return axes, axes
    palm = frames[:, 10, :3, :3] @ model.transform_10_to_hand[:3, 3] + frames[:, 10, :3, 3]
    return axes, cross(axes, palm[:, None, :] - origins)


def contract_hessian(axes: Array, columns: Array, k: Array, part: Part) -> Array:
    """``g[n, j] = sum_i k[n, i] . d columns[n, i] / d q_j``, (N, 10), in O(n) per posture."""
    if part == "angular":
        c = cross(axes, k)
        after = np.cumsum(c[:, ::-1], axis=1)[:, ::-1] - c  # sum over i > j
        return np.einsum("nja,nja->nj", axes, after)
    c = cross(columns, k)
    from_j = np.cumsum(c[:, ::-1], axis=1)[:, ::-1]  # sum over i >= j
    d = cross(k, axes)
    before = np.cumsum(d, axis=1) - d  # sum over i < j
    return np.einsum("nja,nja->nj", axes, from_j) + np.einsum("nja,nja->nj", columns, before)


def hessian(axes: Array, columns: Array, part: Part) -> Array:
    """The full derivative ``d columns_i / d q_j`` as (N, 10, 10, 3) [n, j, i]."""
    if part == "angular":
        return cross(axes[:, :, None, :], axes[:, None, :, :]) * _BEFORE
    return cross(axes[:, LO], columns[:, HI])


# ------------------------------------------------------------------------- one posture
def jacobian_block(kinematics: PostureKinematics, part: Part) -> Array:
    """``Jv`` (``"linear"``) or ``Jw`` (``"angular"``, the signed axes) (3, 10) of the posture
    ``kinematics`` holds."""
    jacobian = kinematics.jacobian
    return jacobian[:3] if part == "linear" else jacobian[3:]


class GramAdjugate(NamedTuple):
    """Adjugate (3, 3), determinant and regularity of a 3 x 3 matrix: the inverse is
    ``adjugate / det`` where ``regular`` (the adjugate is zeros where not)."""

    adjugate: Array
    det: float
    regular: bool


def gram_adjugate_single(matrix: Array) -> GramAdjugate:
    """:func:`gram_inverse` of one symmetric 3 x 3 matrix by cofactors, the division by the
    determinant left to the caller (who folds it into a scale it applies anyway)."""
    a, b, c, d, e, f, g, h, i = matrix.ravel().tolist()
    c00, c01, c02 = e * i - f * h, f * g - d * i, d * h - e * g
    det = a * c00 + b * c01 + c * c02
    scale = (a + e + i) / 3.0
    if not det > SINGULAR_RTOL * scale**3:
        return GramAdjugate(np.zeros((3, 3)), det, False)
    col1 = (c * h - b * i, a * i - c * g, b * g - a * h)  # columns 1 and 2 of the adjugate
    col2 = (b * f - c * e, c * d - a * f, a * e - b * d)
    adjugate = (c00, col1[0], col2[0], c01, col1[1], col2[1], c02, col1[2], col2[2])
    return GramAdjugate(np.array(adjugate).reshape(3, 3), det, True)


def det3(matrix: Array) -> float:
    """Determinant of one 3 x 3 matrix (the cofactor expansion of :func:`gram_adjugate_single`)."""
    a, b, c, d, e, f, g, h, i = matrix.ravel().tolist()
    return float(a * (e * i - f * h) + b * (f * g - d * i) + c * (d * h - e * g))


# ----------------------------------------------------------------------------- batches
def gram(columns: Array, weights: Array | None = None) -> Array:
    """``J W^-1 J^T`` (or ``J J^T``), (N, 3, 3), from columns (N, 10, 3) and ``1/W`` (10,)."""
    if weights is None:
        return np.einsum("nia,nib->nab", columns, columns)
    return np.einsum("nia,i,nib->nab", columns, weights, columns)


def gram_inverse(matrix: Array) -> tuple[Array, Array, NDArray[np.bool_]]:
    """Inverse (N, 3, 3), determinant (N,) and regular-mask (N,) of 3 x 3 Gram matrices.

    The inverse is 0 where the matrix is singular (``det <= SINGULAR_RTOL (trace / 3)^3``);
    never raises.
    """
    det: Array = np.linalg.det(matrix)
    scale = np.einsum("nii->n", matrix) / 3.0
    regular: NDArray[np.bool_] = det > SINGULAR_RTOL * scale**3
    if regular.all():
        inverse = np.linalg.inv(matrix).astype(np.float64, copy=False)
        return inverse, det, regular
    inverse = np.zeros_like(matrix)
    if regular.any():
        inverse[regular] = np.linalg.inv(matrix[regular])
    return inverse, det, regular
